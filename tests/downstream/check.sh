#!/usr/bin/env bash
# Consumers' view of rgbdvo, run by ctest (tests/CMakeLists.txt):
#   check.sh install BUILD SRC  cmake --install into an empty prefix; find_package downstream
#                               project (two_frames + an lcm-gen subscriber of an installed
#                               `rgbdvo run`'s LCM log); pkg-config compile and link
#   check.sh subdir  BUILD SRC  the downstream project with add_subdirectory(SRC)
#   check.sh deb     BUILD SRC  cpack -G DEB; control fields, file lists; dpkg -x into a fresh
#                               root; rgbdvo --version and a short run from there
#   check.sh plot    BUILD SRC  cmake --install into an empty prefix; `rgbdvo eval --plot` from
#                               there with the source and build trees hidden (exit 77: cannot hide)
# Everything goes to a temporary folder, removed at the end.
set -euo pipefail
mode=$1 build=$(cd "$2" && pwd) src=$(cd "$3" && pwd)
here=$src/tests/downstream
tmp=$(mktemp -d "${TMPDIR:-/tmp}/rgbdvo_${mode}_XXXXXX")
trap 'rm -rf "$tmp"' EXIT
jobs=${RGBDVO_JOBS:-2}
fail() { echo "check.sh $mode: FAIL: $*" >&2; exit 1; }
version=$(sed -n 's/^project(rgbdvo VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
[ -n "$version" ] || fail "no project(rgbdvo VERSION x.y.z) in $src/CMakeLists.txt"

frames() {  # two synthetic frames with ground truth, rendered by the given rgbdvo
  "$1" synth --scenario textured --frames 2 --out "$tmp/frames" --quiet >/dev/null
}

case "$mode" in
install)
  P=$tmp/prefix
  cmake --install "$build" --prefix "$P" >/dev/null
  for f in bin/rgbdvo include/rgbdvo/core/odometry.hpp include/rgbdvo/version.hpp include/rgbdvo/pose_t.hpp \
           lib/cmake/rgbdvo/rgbdvoConfig.cmake lib/cmake/rgbdvo/rgbdvoConfigVersion.cmake lib/pkgconfig/rgbdvo.pc \
           share/rgbdvo/config/op2.yaml share/rgbdvo/config/rgbdvo.yaml share/rgbdvo/lcm/pose_t.lcm \
           share/rgbdvo/python/rgbdvo/pose_t.py share/rgbdvo/tools/listen.py share/doc/rgbdvo/LICENSE; do
    [ -e "$P/$f" ] || fail "$f not installed"
  done
  [ "$("$P/bin/rgbdvo" --version)" = "rgbdvo $version" ] || fail "installed rgbdvo --version: $("$P/bin/rgbdvo" --version)"
  frames "$P/bin/rgbdvo"

  # find_package(rgbdvo) against the prefix.
  cmake -S "$here" -B "$tmp/ds" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$P" >"$tmp/configure.log" 2>&1 \
    || { cat "$tmp/configure.log"; fail "downstream configure (find_package) failed"; }
  grep -q "rgbdvo $version from $P/lib/cmake/rgbdvo" "$tmp/configure.log" || { cat "$tmp/configure.log"; fail "rgbdvo not found in the prefix"; }
  cmake --build "$tmp/ds" -j "$jobs" >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; fail "downstream build failed"; }
  "$tmp/ds/two_frames" "$tmp/frames" || fail "two_frames (find_package build)"

  # The installed executable: its config dir, an LCM log, and the lcm-gen subscriber on that log.
  "$P/bin/rgbdvo" run --config "$P/share/rgbdvo/config/rgbdvo.yaml" --frames 8 --trajectory "$tmp/t.txt" \
    --lcm "file://$tmp/run.lcmlog?mode=w" --log-level warn >"$tmp/run.log" 2>&1 || { cat "$tmp/run.log"; fail "installed rgbdvo run"; }
  "$tmp/ds/lcm_subscriber" "$tmp/run.lcmlog" "$tmp/t.txt" "$version" || fail "lcm_subscriber on the installed rgbdvo's log"

  # pkg-config: compile and link a program with nothing but its flags.
  export PKG_CONFIG_PATH="$P/lib/pkgconfig"
  pkg-config --modversion rgbdvo | grep -qx "$version" || fail "pkg-config --modversion rgbdvo"
  cat >"$tmp/pc.cpp" <<'CPP'
#include <rgbdvo/core/odometry.hpp>
#include "config/config.hpp"
#include "rgbdvo/version.hpp"
#include <cstdio>
int main() {
  rgbdvo::Odometry vo(rgbdvo::CameraIntrinsics::preset("ros_default"), rgbdvo::resolveParams("op2"));
  std::printf("pkg-config build: rgbdvo %s, tau_a %g\n", rgbdvo::kVersion, vo.params().tau_a);
  return 0;
}
CPP
  # shellcheck disable=SC2046
  g++ -O1 -o "$tmp/pc" "$tmp/pc.cpp" $(pkg-config --cflags --libs rgbdvo) || fail "compile with pkg-config --cflags --libs rgbdvo"
  # pkg-config gives no RPATH: a shared-library build's program finds them through LD_LIBRARY_PATH.
  LD_LIBRARY_PATH="$P/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$tmp/pc" | grep -q "rgbdvo $version" || fail "pkg-config program"
  ;;
subdir)
  frames "$build/bin/rgbdvo"
  cmake -S "$here" -B "$tmp/ds" -DCMAKE_BUILD_TYPE=Release -DRGBDVO_SOURCE="$src" >"$tmp/configure.log" 2>&1 \
    || { cat "$tmp/configure.log"; fail "downstream configure (add_subdirectory) failed"; }
  cmake --build "$tmp/ds" -j "$jobs" --target two_frames >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; fail "downstream build (add_subdirectory) failed"; }
  "$tmp/ds/two_frames" "$tmp/frames" || fail "two_frames (add_subdirectory build)"
  ;;
deb)
  (cd "$tmp" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$tmp/pkg" >"$tmp/cpack.log" 2>&1) \
    || { cat "$tmp/cpack.log"; fail "cpack -G DEB"; }
  arch=$(dpkg --print-architecture)
  rt=$tmp/pkg/rgbdvo_${version}_${arch}.deb dev=$tmp/pkg/rgbdvo-dev_${version}_${arch}.deb
  [ -f "$rt" ] && [ -f "$dev" ] || { ls -l "$tmp/pkg"; fail "expected $(basename "$rt") and $(basename "$dev")"; }
  info=$(dpkg-deb -I "$rt")
  echo "$info" | grep -E "^ (Package|Version|Depends|Recommends):" 
  for want in "Package: rgbdvo" "Version: $version" "Architecture: $arch" "Maintainer: " "Depends: .*libopencv-core" \
              "Depends: .*libyaml-cpp" "Depends: .*liblcm" "Depends: .*libstdc\+\+6"; do
    grep -Eq "^ $want" <<<"$info" || fail "rgbdvo control: no '$want'"
  done
  dinfo=$(dpkg-deb -I "$dev")
  for want in "Package: rgbdvo-dev" "Depends: rgbdvo \(= $version\).*libopencv-dev.*libeigen3-dev.*libyaml-cpp-dev"; do
    grep -Eq "^ $want" <<<"$dinfo" || fail "rgbdvo-dev control: no '$want'"
  done
  files=$(dpkg-deb -c "$rt"; dpkg-deb -c "$dev")
  for f in ./usr/bin/rgbdvo ./usr/share/rgbdvo/config/op2.yaml ./usr/share/rgbdvo/lcm/pose_t.lcm ./usr/share/rgbdvo/tools/listen.py \
           ./usr/share/doc/rgbdvo/LICENSE ./usr/include/rgbdvo/core/odometry.hpp ./usr/lib/cmake/rgbdvo/rgbdvoConfig.cmake \
           ./usr/lib/pkgconfig/rgbdvo.pc; do
    grep -q " $f\$" <<<"$files" || fail "$f not in the packages"
  done
  root=$tmp/root
  dpkg -x "$rt" "$root" && dpkg -x "$dev" "$root"
  out=$("$root/usr/bin/rgbdvo" --version) || fail "rgbdvo --version from the unpacked package"
  [ "$out" = "rgbdvo $version" ] || fail "unpacked rgbdvo --version printed '$out'"
  echo "$out (from $(basename "$rt") unpacked into a fresh root)"
  # A short run from the unpacked tree with its shipped run configuration.
  "$root/usr/bin/rgbdvo" run --config "$root/usr/share/rgbdvo/config/rgbdvo.yaml" --frames 3 --trajectory "$tmp/t.txt" \
    --log-level warn >/dev/null || fail "unpacked rgbdvo run"
  [ "$(grep -vc '^#' "$tmp/t.txt")" -eq 3 ] || fail "unpacked rgbdvo run wrote $(grep -vc '^#' "$tmp/t.txt") poses, expected 3"
  ;;
plot)
  P=$tmp/prefix
  cmake --install "$build" --prefix "$P" >/dev/null
  "$P/bin/rgbdvo" synth --scenario textured --frames 6 --out "$tmp/frames" --quiet >/dev/null
  "$P/bin/rgbdvo" run --source "tum:$tmp/frames" --trajectory "$tmp/t.txt" --log-level warn >/dev/null || fail "installed rgbdvo run"
  # A private mount namespace with empty folders over the source and build trees: what the
  # installed executable finds then is only what the prefix holds.
  hide() {  # hide SCRIPT DIR...: runs bash SCRIPT with every DIR covered by an empty tmpfs
    unshare -rm bash -c 'for d in "${@:2}"; do [ -d "$d" ] || continue; mount -t tmpfs none "$d" || exit 77; done; exec bash "$1"' _ "$@"
  }
  echo true >"$tmp/true.sh"
  if ! hide "$tmp/true.sh" "$src" "$build" 2>/dev/null; then
    echo "check.sh plot: SKIP: cannot hide $src in a mount namespace (unshare -rm)" >&2; exit 77
  fi
  cat >"$tmp/plot.sh" <<SH
set -e
[ ! -e "$src/tools/plot_trajectory.py" ] && [ ! -e "$build/share" ] || { echo "source tree still visible"; exit 1; }
"$P/bin/rgbdvo" eval --gt "$tmp/frames/groundtruth.txt" --est "$tmp/t.txt" --plot "$tmp/plot.png"
SH
  hide "$tmp/plot.sh" "$src" "$build" >"$tmp/plot.log" 2>&1 || { cat "$tmp/plot.log"; fail "installed rgbdvo eval --plot with the source tree hidden"; }
  [ -s "$tmp/plot.png" ] && [ "$(stat -c %s "$tmp/plot.png")" -gt 10000 ] || { cat "$tmp/plot.log"; fail "no plot written"; }
  grep -q "wrote $tmp/plot.png" "$tmp/plot.log" || { cat "$tmp/plot.log"; fail "eval did not report the plot"; }
  echo "installed rgbdvo eval --plot: $(stat -c %s "$tmp/plot.png") bytes with $src hidden"
  ;;
*) echo "usage: check.sh install|subdir|deb|plot BUILD_DIR SOURCE_DIR" >&2; exit 2 ;;
esac
echo "check.sh $mode: ok"
