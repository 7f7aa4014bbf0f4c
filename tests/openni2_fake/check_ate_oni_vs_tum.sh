#!/usr/bin/env bash
# `rgbdvo run --source openni2:REC.oni` on a recording of the synthetic OpenNI2 device gives an
# ATE within 10 % of replaying the same frames from a TUM folder.
#
#   1. rgbdvo record-oni records FRAMES pairs from the synthetic device (private driver folder),
#      serving the synthetic bench's SCENARIO (e.g. textured; "" = the driver's own box room)
#   2. rgbdvo_fake_tool oni-to-tum writes those frames as a TUM folder (+ camera.yaml with the
#      source's intrinsics and depth_scale, + the device's ground truth)
#   3. rgbdvo run on openni2:REC.oni (the README's command: no ?speed=, so every frame must be
#      processed) and on tum:DIR (same camera), each trajectory scored by rgbdvo_fake_tool ate
#      against the ground truth
#
# usage: check_ate_oni_vs_tum.sh BIN_DIR FAKE_ROOT [FRAMES] [WORK_DIR] [SCENARIO]
# Exit 0 pass, 1 fail, 77 skipped (this build has no `rgbdvo run` or no tum: source yet).
set -euo pipefail
bin=$1
root=$2
frames=${3:-150}
work=${4:-}
[ -n "$work" ] || work=$(mktemp -d "${TMPDIR:-/tmp}/rgbdvo_ate_oni.XXXXXX")
scenario=${5:-}
mkdir -p "$work"

if ! "$bin/rgbdvo" --help 2>/dev/null | grep -q '^  run '; then
  echo "skipped: this build has no 'rgbdvo run'"
  exit 77
fi

export LD_LIBRARY_PATH=$root  # the private libOpenNI2 that loads the synthetic device
unset RGBDVO_FAKE_DEVICES RGBDVO_FAKE_DISCONNECT_AFTER RGBDVO_FAKE_RECONNECT_AFTER_MS RGBDVO_FAKE_STALL_AFTER \
  RGBDVO_FAKE_NO_REGISTRATION RGBDVO_FAKE_FPS_SCALE RGBDVO_FAKE_SCENARIO RGBDVO_FAKE_SEED RGBDVO_FAKE_FRAMES
if [ -n "$scenario" ]; then
  export RGBDVO_FAKE_SCENARIO=$scenario
  gt_opt=(--scenario "$scenario")
else
  gt_opt=(--fake-groundtruth)
fi

"$bin/rgbdvo" record-oni --out "$work/rec.oni" --frames "$frames"
"$bin/rgbdvo_fake_tool" oni-to-tum "$work/rec.oni" "$work/tum" "${gt_opt[@]}"

run() {  # name source [extra args]
  local name=$1 source=$2
  shift 2
  if ! "$bin/rgbdvo" run --source "$source" --trajectory "$work/$name.txt" --quiet "$@" >"$work/$name.log" 2>&1; then
    if grep -q "unknown kind 'tum'\|tum.*not.*built\|no TUM" "$work/$name.log"; then
      echo "skipped: this build has no tum: source ($(tail -1 "$work/$name.log"))"
      exit 77
    fi
    echo "FAIL: rgbdvo run --source $source:"
    cat "$work/$name.log"
    exit 1
  fi
  "$bin/rgbdvo_fake_tool" ate "$work/tum/groundtruth.txt" "$work/$name.txt" | awk '{print $2}'
}

ate_oni=$(run oni "openni2:$work/rec.oni")
n_oni=$(grep -vc '^#' "$work/oni.txt" || true)
if [ "$n_oni" -ne "$frames" ]; then
  echo "FAIL: rgbdvo run --source openni2:REC.oni wrote $n_oni poses for $frames recorded frames (frames dropped)"
  exit 1
fi
ate_tum=$(run tum "tum:$work/tum" --camera "$work/tum/camera.yaml")
echo "${scenario:-box room}, $frames frames: ATE openni2:REC.oni = $ate_oni m, tum:DIR = $ate_tum m (work dir $work)"
awk -v a="$ate_oni" -v b="$ate_tum" 'BEGIN {
  d = a - b; if (d < 0) d = -d;
  rel = (b > 0) ? d / b : d;
  printf "relative difference %.4f (limit 0.10)\n", rel;
  exit !(rel <= 0.10 || d < 1e-4);
}'
