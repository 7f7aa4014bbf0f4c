#!/usr/bin/env bash
# Sanitizer stage (tools/dev.sh sanitize and .ci/sanitize run it; .ci/run calls .ci/sanitize
# after the test command):
#   asan   clang, -fsanitize=address,undefined,float-cast-overflow (UB is fatal), the libraries,
#          every test and the fuzz harnesses (no benchmarks) in build-asan/; runs the ctest suite
#          less the tests listed in asan() below (the Release stage runs them), then test_lcm 10
#          times more (its dispatch once failed only under ASan), then each fuzz harness for
#          RGBDVO_FUZZ_SECONDS (default 30 s).
#   tsan   clang, -fsanitize=thread, in build-tsan/: the runtime, LCM and on-line tuner tests.
# Usage: bash tools/sanitize.sh [asan|tsan|all|configure-asan|configure-tsan]   (default all)
# Third-party reports are suppressed by name in tools/sanitize/*.supp (never by turning a
# sanitizer off); each stage prints its wall time and a one-line summary.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
mode=${1:-all}
jobs=${RGBDVO_JOBS:-2}
supp=$here/tools/sanitize
export RGBDVO_DATA=${RGBDVO_DATA:-$here/../shared/data}

# No install rules: the downstream and package tests link the installed static libraries into a
# project built without sanitizers (their ASan symbols cannot resolve there); the Release run
# covers packaging.
common=(-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=None -DRGBDVO_BUILD_BENCH=OFF -DRGBDVO_INSTALL=OFF)
configure_asan() {
  cmake -S . -B build-asan "${common[@]}" -DRGBDVO_BUILD_FUZZERS=ON -DRGBDVO_TEST_TIMEOUT=1500 \
    -DCMAKE_CXX_FLAGS="-O1 -g1 -fno-omit-frame-pointer -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=undefined,float-cast-overflow" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
}
configure_tsan() {
  cmake -S . -B build-tsan "${common[@]}" -DCMAKE_CXX_COMPILER_LAUNCHER="$supp/tsan-launcher.sh" \
    -DCMAKE_CXX_FLAGS="-O1 -g1 -fno-omit-frame-pointer -fsanitize=thread" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=thread" >/dev/null
}

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1:strict_string_checks=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp"
# (The TSan build compiles files with target_clones uninstrumented: see tsan-launcher.sh.)

stamp() { date +%s; }
asan() {
  local t0 t1 t2 t3
  t0=$(stamp)
  configure_asan
  cmake --build build-asan -j "$jobs" >/dev/null
  t1=$(stamp)
  echo "sanitize asan: build $((t1 - t0)) s"
  # The OpenNI2 tests leak only from libOpenNI2 and its drivers (never freed; the ASan build
  # keeps the drivers mapped to the end, drivers/openni2/openni2_source.cpp): their stacks reach
  # those libraries only with the slow unwinder, which the suppression by name needs. Every
  # other test keeps the fast one.
  # Left out here (run by the Release suite): tests of figures, accuracy, determinism or timing,
  # not of memory safety, whose code paths the tests kept here run too, and the two longest
  # end-to-end runs. The two 300-frame VO accuracy runs take > 10 min each under ASan on 2 busy
  # cores; the keypoint count of one rendered frame (188 vs >= 200) and the paper method's
  # recorded synthetic trajectory differ under clang -O1 from gcc -O3; the .oni-vs-TUM comparison
  # records a real-time fake device that ASan slows below its 2 s frame timeout; test_tuner_mpi's
  # two `rgbdvo tune` resume/MPI runs take 250 s and 100 s in Release and hit the 600 s test
  # timeout under ASan (test_tuner_cli runs `rgbdvo tune` under ASan).
  # Left out to fit CI's 90 minutes (ASan times on the loaded 2-core machine): the cache's
  # bit-for-bit comparison with full re-runs (500 s; the cache runs in the other test_tuner_cache
  # cases), the paper method's recorded TUM trajectories (275 s; the paper method runs in
  # test_odometry), the renderer's seed determinism (175 s) and the textured-vs-TUM keypoint count
  # (75 s; the renderer runs in the other test_synth cases), and three keyframe-method accuracy or
  # determinism runs (140-165 s each; the motion-prior bridge and the optical-flow equality test
  # run keyframe switches, flow tracking and detection).
  local skip='openni2|VO on textured, 300 frames|VO on low-texture: the segment drops|low-texture: the designated segment'
  skip+='|paper method: synthetic frames give the recorded trajectory|^test_tuner_mpi:'
  skip+='|Cached evaluation equals a full re-run|paper method: shared TUM frames give the recorded trajectories'
  skip+='|One seed gives byte-identical frames|AKAZE finds as many keypoints on textured frames'
  skip+='|keyframe method is deterministic per seed|keyframe method recovers a rendered trajectory'
  skip+='|optical-flow tracking detects only for keyframes'
  # The Python module built here would need the ASan runtime preloaded into an uninstrumented
  # python3; the Release stage runs the Python tests (the library code they call runs here too).
  skip+='|^python: import rgbdvo'
  local oni_skip='openni2: rgbdvo run on an .oni of the synthetic device matches its TUM replay'
  local rc=0 log=build-asan/ctest-asan.log
  # The whole output goes to the log; its tail (the summary and any failed test) to stdout.
  ctest --test-dir build-asan --output-on-failure --no-tests=error -j "$jobs" -E "$skip" > "$log" 2>&1 || rc=1
  ASAN_OPTIONS="$ASAN_OPTIONS:fast_unwind_on_malloc=0" \
    ctest --test-dir build-asan --output-on-failure --no-tests=error -j "$jobs" -R 'openni2' -E "$oni_skip" >> "$log" 2>&1 || rc=1
  grep -E '^[0-9]+% tests passed|^Total Test time' "$log" || true
  if [ "$rc" -ne 0 ]; then
    grep -E 'ERROR: (Address|Leak)Sanitizer|runtime error|FAILED|\(Failed\)|\(Timeout\)|Subprocess aborted' "$log" | head -40
    echo "sanitize asan: full ctest output in $log"
  fi
  t2=$(stamp)
  echo "sanitize asan: ctest $((t2 - t1)) s"
  [ "$rc" -eq 0 ] || status=1
  local ok=0
  for i in $(seq 10); do
    ctest --test-dir build-asan --no-tests=error -j "$jobs" -R '^test_lcm:' >/dev/null && ok=$((ok + 1))
  done
  echo "sanitize asan: test_lcm passed $ok of 10 repeated runs"
  [ "$ok" -eq 10 ] || status=1
  t3=$(stamp)
  echo "sanitize asan: test_lcm x10 $((t3 - t2)) s"
  RGBDVO_FUZZ_BUILD_DIR=build-asan bash tools/fuzz.sh "${RGBDVO_FUZZ_SECONDS:-30}" || status=1
  echo "sanitize asan: fuzz $(( $(stamp) - t3 )) s"
}
tsan() {
  local t0 t1
  t0=$(stamp)
  configure_tsan
  cmake --build build-tsan -j "$jobs" --target test_runtime test_lcm test_online_tuner rgbdvo >/dev/null
  t1=$(stamp)
  echo "sanitize tsan: build $((t1 - t0)) s"
  ctest --test-dir build-tsan --output-on-failure --no-tests=error -j "$jobs" -R '^(test_runtime|test_lcm|test_online_tuner):' | tail -n 4 || status=1
  echo "sanitize tsan: ctest $(( $(stamp) - t1 )) s"
}

status=0
case "$mode" in
  configure-asan) configure_asan ;;
  configure-tsan) configure_tsan ;;
  asan) asan ;;
  tsan) tsan ;;
  all) asan; tsan ;;
  *) echo "usage: bash tools/sanitize.sh [asan|tsan|all]" >&2; exit 2 ;;
esac
[ "$status" -eq 0 ] && echo "sanitize: clean" || echo "sanitize: FAILED"
exit "$status"
