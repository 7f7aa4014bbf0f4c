#!/usr/bin/env bash
# bench_dataset_pso: wall time of a full 5-D PSO 40 x 20 (stall off) with `rgbdvo tune`.
#   a    one 800-frame sequence, one process, 2 threads
#        (SEQ800, default /work/synth/textured800; render it outside the repository with
#         rgbdvo synth --scenario textured --frames 800 --out /work/synth/textured800)
#   b    four sequences (tum_fr1_xyz, tum_fr1_rpy, synth:textured:150:1, synth:robot:150):
#        one process with 2 threads vs `mpirun -n 2` with 1 thread each
#   all  a then b
# Prints wall and CPU time (/usr/bin/time), the load average before and after (the machine may
# be shared), and tune's own split: cache build per sequence and the search (last iteration's
# elapsed). MPI stays on loopback: inside `unshare -rn` when possible, Open MPI limited to
# shared memory and lo. Runs niced (10).
# Usage: bash tools/bench/bench_dataset_pso.sh a|b|all [BUILD_DIR]   (DATA=shared data folder, BASE=op2 or keyframe)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
mode=${1:-all}
build=${2:-$here/build}
bin=$build/bin/rgbdvo
data=${DATA:-${RGBDVO_DATA:-$here/../shared/data}}
seq800=${SEQ800:-/work/synth/textured800}
out=${OUT:-$(mktemp -d /tmp/bench_dataset_pso.XXXXXX)}
common=(--base "${BASE:-op2}" --method pso --params all --particles 40 --iterations 20 --stall 0 --seed 1 --report-seeds 0 --no-plot)
export OMPI_MCA_btl=self,vader OMPI_MCA_btl_tcp_if_include=lo OMPI_MCA_oob_tcp_if_include=lo
# A process waiting for the others yields its core instead of spinning (2 cores, shared).
export OMPI_MCA_mpi_yield_when_idle=1

load() { cut -d' ' -f1-3 /proc/loadavg; }

# run NAME CMD...: times CMD, prints the figures.
run() {
  local name=$1
  shift
  local dir=$out/$name
  mkdir -p "$dir"
  local l0
  l0=$(load)
  /usr/bin/time -f "%e %U %S %P" -o "$dir/time.txt" "$@" --out "$dir" > "$dir/stdout.txt" 2> "$dir/stderr.txt" ||
    { echo "$name: failed, see $dir/stderr.txt"; tail -5 "$dir/stderr.txt"; return 1; }
  read -r wall user sys cpu < "$dir/time.txt"
  local search
  search=$(grep -o 'iteration 20/20.*elapsed [0-9.e+]* s' "$dir/stderr.txt" | grep -o 'elapsed [0-9.e+]*' | cut -d' ' -f2)
  printf '%-28s wall %7.1f s  CPU %7.1f s (%s)  search %s s  load %s -> %s\n' "$name" "$wall" \
    "$(awk "BEGIN { print $user + $sys }")" "$cpu" "${search:-?}" "$l0" "$(load)"
  grep ' frames, .* keypoints' "$dir/stderr.txt" | sed 's/^rgbdvo tune\( \[[^]]*\]\)\{0,1\}: /    /; s/ at tau_A.*; / /' || true
  grep '^best' "$dir/stdout.txt" | sed 's/^/    /'
}

# The launcher of an MPI job of $1 processes on loopback, as a command prefix.
mpi() {
  mpi_cmd=(nice -n 10 mpirun --allow-run-as-root --oversubscribe -n "$1")
  if unshare -rn sh -c 'ip link set lo up' 2> /dev/null; then
    mpi_cmd=(unshare -rn sh -c 'ip link set lo up && exec "$@"' sh "${mpi_cmd[@]}")
  fi
}

echo "bench_dataset_pso: $(nproc) cores, output in $out"
if [ "$mode" = a ] || [ "$mode" = all ]; then
  [ -d "$seq800" ] || { echo "no $seq800: render it with $bin synth --scenario textured --frames 800 --out $seq800"; exit 2; }
  run a_800_frames nice -n 10 "$bin" tune "${common[@]}" --sequence "$seq800" --threads 2
fi
if [ "$mode" = b ] || [ "$mode" = all ]; then
  four=(--sequence "$data/tum_fr1_xyz" --sequence "$data/tum_fr1_rpy" --sequence synth:textured:150:1 --sequence synth:robot:150)
  run b_four_1proc_2threads nice -n 10 "$bin" tune "${common[@]}" "${four[@]}" --threads 2
  mpi 2
  run b_four_mpi2_1thread "${mpi_cmd[@]}" "$bin" tune "${common[@]}" "${four[@]}" --threads 1
  # Every column but seconds.
  strip() { awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "seconds") s = i } { $s = ""; print }' "$1"; }
  if diff <(strip "$out/b_four_1proc_2threads/evaluations.csv") <(strip "$out/b_four_mpi2_1thread/evaluations.csv") > /dev/null; then
    echo "    the two runs evaluated the same candidates with the same fitness and per-sequence errors"
  else
    echo "    THE TWO RUNS DIFFER"
  fi
fi
