#!/usr/bin/env bash
# rgbdvo developer entry point: installs what is missing (Debian bookworm, apt), builds, and
#   demo  runs the main job on the embedded default (no camera, no download)
#   test      runs the whole test suite
#   sanitize  ASan+UBSan build + the test suite (less figure/timing tests) + short fuzz runs,
#             TSan build + the threaded tests (tools/sanitize.sh, .ci/sanitize: CI's second stage)
#   fuzz      long fuzz runs: bash tools/dev.sh fuzz [SECONDS] [NAME...] (tools/fuzz.sh)
#   build     only builds
# Usage: bash tools/dev.sh demo|test|sanitize|fuzz|build
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
mode=${1:-demo}
build_dir=${RGBDVO_BUILD_DIR:-build}
jobs=${RGBDVO_JOBS:-$(nproc)}

# Debian packages the build, the tests and the benchmarks need.
pkgs=(build-essential cmake pkg-config
      libeigen3-dev libopencv-dev libopencv-contrib-dev libyaml-cpp-dev catch2
      libopenni2-dev liblcm-dev liblcm-bin libglib2.0-dev
      python3 python3-venv python3-numpy python3-matplotlib libpagmo-dev iproute2 util-linux
      python3-dev pybind11-dev python3-pybind11 python3-pytest  # import rgbdvo (python/) and its pytest test
      dpkg-dev file  # dpkg-dev, file: `cpack -G DEB` (dpkg-shlibdeps) in the package test
      help2man lintian  # the manual pages from --help; the package test's lintian check
      libopenmpi-dev openmpi-bin)  # rgbdvo-mpi (`mpirun -n R rgbdvo-mpi tune`) and its test

# The sanitizer and fuzz stages also need clang with its sanitizer runtimes and libFuzzer
# (libclang-rt-14-dev is only a Recommends of clang) and llvm-symbolizer for readable reports.
sanitize_pkgs=(clang libclang-rt-14-dev llvm-14)

install_missing() {
  local missing=()
  for p in "${pkgs[@]}" "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "rgbdvo: installing ${missing[*]}" >&2
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo=sudo
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

# The Python tools (tools/listen.py, lcm2mcap.py, mcap_listen.py, live_view.py, foxglove_bridge.py) and their tests
# run in a venv under the build folder with PyPI's LCM bindings (the wheel carries its own
# liblcm.so.1: Python only, never linked by C++), mcap + mcap-ros2-support (the MCAP writer and
# ROS 2 CDR codec, no ROS install), matplotlib (the live view), foxglove-sdk (the Foxglove WebSocket
# bridge) and, for that bridge's test client, websockets and protobuf.
py_pkgs=('lcm==1.5.*' 'mcap>=1.2,<2' 'mcap-ros2-support>=0.5,<1' 'matplotlib>=3.6' 'foxglove-sdk==0.30.*'
         'websockets>=15' 'protobuf>=4')
python_env() {
  local py="$build_dir/pyenv/bin/python"
  if [ ! -x "$py" ] || ! "$py" -c 'import lcm, mcap, mcap_ros2, matplotlib, foxglove, websockets, google.protobuf' 2>/dev/null; then
    [ -x "$py" ] || python3 -m venv "$build_dir/pyenv"
    "$build_dir/pyenv/bin/pip" install -q --disable-pip-version-check "${py_pkgs[@]}"
  fi
}

build() {
  cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$build_dir" -j "$jobs"
}

case "$mode" in
  build) install_missing; build ;;
  demo)
    install_missing; build
    exec "$build_dir/bin/rgbdvo" demo ;;
  test)
    install_missing; build; python_env
    ctest --test-dir "$build_dir" --output-on-failure --no-tests=error -j "$jobs" ;;
  sanitize)
    install_missing "${sanitize_pkgs[@]}"
    build_dir=build-asan python_env
    RGBDVO_JOBS=$jobs bash tools/sanitize.sh all ;;
  fuzz)
    install_missing "${sanitize_pkgs[@]}"
    shift
    RGBDVO_JOBS=$jobs bash tools/fuzz.sh "${1:-600}" "${@:2}" ;;
  *) echo "usage: bash tools/dev.sh demo|test|sanitize|fuzz|build" >&2; exit 2 ;;
esac
