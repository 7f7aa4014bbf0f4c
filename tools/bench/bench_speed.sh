#!/usr/bin/env bash
# bench_speed: the whole `rgbdvo run` loop at sensor rate, as a robot runs it.
#
# For each source it runs, --reps times each, interleaved so that machine load hits every mode
# alike:
#   replay    as fast as it goes (no pacing): throughput, frames/s, and the VO's median ms/frame
#   paced     --realtime (the recorded 30 Hz): frames dropped, latency capture -> pose published
#   online    --realtime --online: the same with the on-line tuner running
# and prints median [min-max] over the repetitions (a synthetic source is rendered to a folder
# first and replayed from it, see render()). Then one long synthetic run (default 3000
# frames) sampled every second for the process's RSS: peak and growth (MiB per 1000 frames, a
# least-squares slope over the second half of the run).
#
# The side-by-side frame time against OpenCV's RgbdOdometry is bench_vo's "x RgbdOdometry"
# column (same frames, same process); this script measures the runtime around the odometry.
#
# Usage: bash tools/bench/bench_speed.sh [--reps N] [--data DIR] [--long-frames N] [--sources LIST] [--params P]
#   LIST: comma list of rgbdvo sources (default tum:DATA/tum_fr1_xyz,tum:DATA/tum_fr1_rpy,synth:textured)
#   P: `rgbdvo run --params` for every run (default: rgbdvo's own default, keyframe)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
bin=${RGBDVO_BIN:-$here/build/bin/rgbdvo}
reps=3
data=${RGBDVO_DATA:-$here/../shared/data}
long_frames=3000
sources=""
synth_frames=300
params=()
while [ $# -gt 0 ]; do
  case "$1" in
    --reps) reps=$2; shift 2 ;;
    --data) data=$2; shift 2 ;;
    --long-frames) long_frames=$2; shift 2 ;;
    --sources) sources=$2; shift 2 ;;
    --synth-frames) synth_frames=$2; shift 2 ;;
    --params) params=(--params "$2"); shift 2 ;;
    *) echo "bench_speed: unknown option $1 (see the header of $0)" >&2; exit 2 ;;
  esac
done
[ -x "$bin" ] || { echo "bench_speed: $bin not built (bash tools/dev.sh build)" >&2; exit 2; }
if [ -z "$sources" ]; then
  sources="synth:textured"
  for s in tum_fr1_xyz tum_fr1_rpy; do
    if [ -d "$data/$s" ]; then sources="tum:$data/$s,$sources"; else echo "bench_speed: $data/$s absent, skipped" >&2; fi
  done
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# A synthetic source is rendered to a TUM folder first and replayed from there: rendering on the
# fly runs in the capture thread and takes CPU from the VO on a 2-core machine (17 vs 11 ms per
# frame on synth:textured), so the timing would be the renderer's as much as the odometry's.
render() {
  local name=${1#synth:} dir=$tmp/render-${1#synth:}
  if [ ! -d "$dir" ]; then
    "$bin" synth --scenario "$name" --out "$dir" --frames "$synth_frames" --quiet >&2 ||
      { echo "bench_speed: rgbdvo synth --scenario $name failed" >&2; exit 1; }
  fi
  echo "tum:$dir"
}

# One run; prints "throughput median_ms dropped lat_med lat_p99 processed".
one() {
  local src=$1; shift
  local extra=("${params[@]}")
  local out
  if ! out=$("$bin" run --source "$src" "${extra[@]}" --trajectory "$tmp/t.txt" "$@" 2>&1); then
    echo "bench_speed: rgbdvo run --source $src $* failed:" >&2
    echo "$out" | tail -5 >&2
    exit 1
  fi
  awk '
    /^frames:/     { processed = $2; for (i = 1; i <= NF; ++i) if ($(i) == "dropped") dropped = $(i - 1) }
    /^ms\/frame:/  { for (i = 1; i <= NF; ++i) if ($(i) == "total") { v = $(i + 1); gsub(",", "", v); total = v } }
    /^latency:/    { for (i = 1; i <= NF; ++i) { if ($(i) == "median") med = $(i + 1); if ($(i) == "p99") p99 = $(i + 1) } }
    /^throughput:/ { tput = $2 }
    END { print tput, total, dropped, med, p99, processed }' <<<"$out"
}

# median [min-max] of the numbers on stdin
stat() {
  sort -g | awk '{ v[NR] = $1 } END { if (NR == 0) { print "-"; exit } m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
                  printf "%.4g [%.4g-%.4g]", m, v[1], v[NR] }'
}

echo "# bench_speed: $(date -u +%FT%TZ), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), reps $reps, params ${params[1]:-default}"
echo
echo "| source | mode | frames/s | VO ms/frame median | dropped | latency median ms | latency p99 ms |"
echo "|---|---|---|---|---|---|---|"
IFS=, read -r -a srcs <<<"$sources"
for src in "${srcs[@]}"; do
  : >"$tmp/replay"; : >"$tmp/paced"; : >"$tmp/online"
  run_src=$src
  case "$src" in synth:*) run_src=$(render "$src") ;; esac
  for ((k = 1; k <= reps; ++k)); do
    one "$run_src" >>"$tmp/replay"
    one "$run_src" --realtime >>"$tmp/paced"
    one "$run_src" --realtime --online >>"$tmp/online"
    echo "[bench_speed] $src rep $k/$reps" >&2
  done
  for mode in replay paced online; do
    f=$tmp/$mode
    printf "| %s | %s | %s | %s | %s | %s | %s |\n" "${src##*/}" "$mode" \
      "$(cut -d' ' -f1 "$f" | stat)" "$(cut -d' ' -f2 "$f" | stat)" "$(cut -d' ' -f3 "$f" | stat)" \
      "$(cut -d' ' -f4 "$f" | stat)" "$(cut -d' ' -f5 "$f" | stat)"
  done
done

echo
echo "## Memory over a ${long_frames}-frame synth:textured run (rendered on the fly, no pacing; RSS sampled every second)"
"$bin" run --source synth:textured --frames "$long_frames" "${params[@]}" --trajectory "$tmp/long.txt" --stats "$tmp/long.csv" >"$tmp/long.out" 2>&1 &
pid=$!
t0=$(date +%s.%N)
: >"$tmp/rss"
while kill -0 "$pid" 2>/dev/null; do
  rss=$(awk '/^VmRSS:/ { print $2 }' "/proc/$pid/status" 2>/dev/null || true)
  lines=$( (wc -l <"$tmp/long.csv") 2>/dev/null || echo 0)
  [ -n "$rss" ] && echo "$(date +%s.%N) $rss $lines" >>"$tmp/rss"
  sleep 1
done
wait "$pid" || { echo "bench_speed: the long run failed:" >&2; tail -5 "$tmp/long.out" >&2; exit 1; }
awk -v t0="$t0" '
  { t[NR] = $1 - t0; r[NR] = $2 / 1024; f[NR] = $3; if (r[NR] > peak) peak = r[NR] }
  END {
    if (NR < 4) { print "too few samples"; exit }
    h = int(NR / 2); n = 0; sx = sy = sxx = sxy = 0
    for (i = h; i <= NR; ++i) { n++; sx += f[i]; sy += r[i]; sxx += f[i] * f[i]; sxy += f[i] * r[i] }
    d = n * sxx - sx * sx; slope = d > 0 ? (n * sxy - sx * sy) / d : 0
    printf "samples %d over %.0f s; RSS first %.1f MiB, at half-way %.1f MiB, last %.1f MiB, peak %.1f MiB; slope over the second half %.3f MiB per 1000 frames\n",
           NR, t[NR], r[1], r[h], r[NR], peak, 1000 * slope
  }' "$tmp/rss"
grep -E "^(frames|throughput|accuracy):" "$tmp/long.out" || true
