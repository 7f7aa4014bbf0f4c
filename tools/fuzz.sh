#!/usr/bin/env bash
# Runs the libFuzzer harnesses of tests/fuzz/ (clang, ASan + UBSan), each for SECONDS, one after
# the other, niced: the corpus of each starts from seeds made now (generated cases written by the
# harness itself, plus heads of the shared data's lists, YAML files and .oni files; nothing of it
# is committed) and grows in BUILD/fuzz_corpus/NAME.
# Usage: bash tools/fuzz.sh [SECONDS] [NAME...]   (default 60 s each, every harness)
# Env: RGBDVO_FUZZ_BUILD_DIR (default build-asan: the sanitizer build of tools/sanitize.sh),
#      RGBDVO_DATA (default ../shared/data), RGBDVO_JOBS (build jobs, default 2),
#      RGBDVO_FUZZ_ARGS (more libFuzzer flags, e.g. -max_len=4096).
# Prints one line per harness with its executions; exits 1 when one finds a crash (the input is
# left in BUILD/fuzz_artifacts/).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
secs=${1:-60}
shift || true
build=${RGBDVO_FUZZ_BUILD_DIR:-build-asan}
data=${RGBDVO_DATA:-$here/../shared/data}
jobs=${RGBDVO_JOBS:-2}
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(fuzz_tum_lists fuzz_yaml_config fuzz_oni_header fuzz_lcm_decode)

if [ ! -f "$build/CMakeCache.txt" ] || ! grep -q "RGBDVO_BUILD_FUZZERS:BOOL=ON" "$build/CMakeCache.txt"; then
  bash tools/sanitize.sh configure-asan
fi
cmake --build "$build" -j "$jobs" --target "${names[@]}" >/dev/null

seeds() {  # NAME DIR: the seeds of one harness
  local name=$1 dir=$2
  rm -rf "$dir"
  mkdir -p "$dir"
  RGBDVO_FUZZ_WRITE_SEEDS="$dir" "$build/bin/$name" >/dev/null
  local i=0
  case "$name" in
    fuzz_tum_lists)
      for d in "$data"/*/; do
        if [ -f "$d/rgb.txt" ] && [ -f "$d/depth.txt" ]; then
          { printf '\001'; head -c 6000 "$d/rgb.txt"; printf '\000'; head -c 6000 "$d/depth.txt"; } > "$dir/data_$i"; i=$((i + 1))
        fi
        for a in associations.txt associate.txt; do
          [ -f "$d/$a" ] && { printf '\000'; head -c 12000 "$d/$a"; } > "$dir/data_$i" && i=$((i + 1))
        done
      done ;;
    fuzz_yaml_config)
      for f in config/*.yaml $(find "$data" -maxdepth 3 -name '*.yaml' 2>/dev/null | head -20); do
        head -c 16000 "$f" > "$dir/data_$i"; i=$((i + 1))
      done ;;
    fuzz_oni_header)
      for f in $(find "$data" -maxdepth 3 -name '*.oni' 2>/dev/null | head -10); do
        head -c 64 "$f" > "$dir/data_$i"; i=$((i + 1))
      done ;;
  esac
  return 0
}

# ASan's quarantine of freed memory (256 MB by default) is most of a long run's RSS growth: one
# input repeated 30 000 times reached 503 MB with it and stayed at 112 MB with 8 MB.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:quarantine_size_mb=32}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export LSAN_OPTIONS=suppressions=$here/tools/sanitize/lsan.supp:print_suppressions=0
status=0
mkdir -p "$build/fuzz_artifacts"
for name in "${names[@]}"; do
  corpus="$build/fuzz_corpus/$name"
  seed_dir="$build/fuzz_seeds/$name"
  mkdir -p "$corpus"
  seeds "$name" "$seed_dir"
  log="$build/fuzz_artifacts/$name.log"
  t0=$(date +%s)
  # shellcheck disable=SC2086  # RGBDVO_FUZZ_ARGS is a list of flags
  if nice -n 10 "$build/bin/$name" -max_total_time="$secs" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 ${RGBDVO_FUZZ_ARGS:-} \
       -artifact_prefix="$build/fuzz_artifacts/$name-" "$corpus" "$seed_dir" > "$log" 2>&1; then
    result=clean
  else
    result="FAILED (see $log)"
    status=1
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
  echo "fuzz $name: $execs executions in $(( $(date +%s) - t0 )) s, corpus $(ls "$corpus" | wc -l) inputs ($(ls "$seed_dir" | wc -l) seeds): $result"
done
exit $status
