#!/usr/bin/env bash
# Consumers' view of rgbdvo, run by ctest (tests/CMakeLists.txt):
#   check.sh install BUILD SRC  cmake --install into an empty prefix; find_package downstream
#                               project (two_frames + an lcm-gen subscriber of an installed
#                               `rgbdvo run`'s LCM log); pkg-config compile and link
#   check.sh subdir  BUILD SRC  the downstream project with add_subdirectory(SRC)
#   check.sh deb     BUILD SRC  cpack -G DEB; control fields, file lists, stripped binaries, the
#                               runtime package free of MPI; lintian (when installed): no errors;
#                               dpkg -x into a fresh root; rgbdvo --version, a short run, and
#                               (source and build trees hidden) rgbdvo demo and eval --plot there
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
# The library folder under the prefix: lib/<multiarch triplet> on Debian (CMakeLists.txt).
libdir=$(sed -n 's/^CMAKE_INSTALL_LIBDIR:[A-Z]*=//p' "$build/CMakeCache.txt")
[ -n "$libdir" ] || fail "no CMAKE_INSTALL_LIBDIR in $build/CMakeCache.txt"

# hide SCRIPT DIR...: runs bash SCRIPT in a private mount namespace with every DIR covered by an
# empty tmpfs, so what an installed executable finds is only what its prefix holds (exit 77 when
# the namespace cannot be made).
hide() {
  unshare -rm bash -c 'for d in "${@:2}"; do [ -d "$d" ] || continue; mount -t tmpfs none "$d" || exit 77; done; exec bash "$1"' _ "$@"
}
can_hide() { echo true >"$tmp/true.sh"; hide "$tmp/true.sh" "$src" "$build" 2>/dev/null; }

frames() {  # two synthetic frames with ground truth, rendered by the given rgbdvo
  "$1" synth --scenario textured --frames 2 --out "$tmp/frames" --quiet >/dev/null
}

case "$mode" in
install)
  P=$tmp/prefix
  cmake --install "$build" --prefix "$P" >/dev/null
  for f in bin/rgbdvo include/rgbdvo/core/odometry.hpp include/rgbdvo/version.hpp include/rgbdvo/pose_t.hpp \
           "$libdir/cmake/rgbdvo/rgbdvoConfig.cmake" "$libdir/cmake/rgbdvo/rgbdvoConfigVersion.cmake" "$libdir/pkgconfig/rgbdvo.pc" \
           "$libdir/pkgconfig/rgbdvo-core.pc" \
           share/rgbdvo/config/op2.yaml share/rgbdvo/config/rgbdvo.yaml share/rgbdvo/lcm/pose_t.lcm \
           share/rgbdvo/python/rgbdvo/pose_t.py share/rgbdvo/tools/listen.py share/doc/rgbdvo/LICENSE; do
    [ -e "$P/$f" ] || fail "$f not installed"
  done
  [ "$("$P/bin/rgbdvo" --version)" = "rgbdvo $version" ] || fail "installed rgbdvo --version: $("$P/bin/rgbdvo" --version)"
  frames "$P/bin/rgbdvo"

  # find_package(rgbdvo) against the prefix.
  cmake -S "$here" -B "$tmp/ds" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$P" >"$tmp/configure.log" 2>&1 \
    || { cat "$tmp/configure.log"; fail "downstream configure (find_package) failed"; }
  grep -q "rgbdvo $version from $P/$libdir/cmake/rgbdvo" "$tmp/configure.log" || { cat "$tmp/configure.log"; fail "rgbdvo not found in the prefix"; }
  cmake --build "$tmp/ds" -j "$jobs" >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; fail "downstream build failed"; }
  "$tmp/ds/two_frames" "$tmp/frames" || fail "two_frames (find_package build)"

  # The installed executable: its config dir, an LCM log, and the lcm-gen subscriber on that log.
  "$P/bin/rgbdvo" run --config "$P/share/rgbdvo/config/rgbdvo.yaml" --frames 8 --trajectory "$tmp/t.txt" \
    --lcm "file://$tmp/run.lcmlog?mode=w" --log-level warn >"$tmp/run.log" 2>&1 || { cat "$tmp/run.log"; fail "installed rgbdvo run"; }
  "$tmp/ds/lcm_subscriber" "$tmp/run.lcmlog" "$tmp/t.txt" "$version" || fail "lcm_subscriber on the installed rgbdvo's log"

  # pkg-config: compile and link a program with nothing but its flags.
  export PKG_CONFIG_PATH="$P/$libdir/pkgconfig"
  pkg-config --modversion rgbdvo | grep -qx "$version" || fail "pkg-config --modversion rgbdvo"
  # A core-only user: rgbdvo-core.pc gives core's flags only (no LCM, glib, OpenNI2, other
  # rgbdvo libraries or unneeded OpenCV modules) and -I<prefix>/include, nothing under it.
  core_flags=$(pkg-config --cflags --libs rgbdvo-core) || fail "pkg-config rgbdvo-core"
  echo "pkg-config --cflags --libs rgbdvo-core: $core_flags"
  for bad in lcm glib OpenNI2 rgbdvo_config rgbdvo_app opencv_ml opencv_dnn; do
    case " $core_flags" in *"$bad"*) fail "rgbdvo-core.pc gives '$bad': $core_flags" ;; esac
  done
  for want in -lrgbdvo_core -lopencv_imgcodecs -lopencv_core /eigen3; do
    case " $core_flags" in *"$want"*) ;; *) fail "rgbdvo-core.pc lacks '$want': $core_flags" ;; esac
  done
  inc_ok=0
  for tok in $core_flags; do
    case "$tok" in -I*) ;; *) continue ;; esac
    d=$(realpath -m "${tok#-I}")
    [ "$d" = "$(realpath -m "$P/include")" ] && inc_ok=1
    case "$d/" in "$(realpath -m "$P/include")"/?*) fail "rgbdvo-core.pc puts a folder inside include/ on the path: $tok" ;; esac
  done
  [ "$inc_ok" = 1 ] || fail "rgbdvo-core.pc has no -I for $P/include: $core_flags"
  # The downstream two_frames (odometry on two frames read with imgcodecs) built with those flags alone.
  # shellcheck disable=SC2086
  g++ -O1 -o "$tmp/core_only" "$here/two_frames.cpp" $core_flags || fail "compile two_frames.cpp with pkg-config --cflags --libs rgbdvo-core only"
  LD_LIBRARY_PATH="$P/$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$tmp/core_only" "$tmp/frames" || fail "two_frames (rgbdvo-core.pc build)"
  cat >"$tmp/pc.cpp" <<'CPP'
#include <rgbdvo/core/odometry.hpp>
#include <rgbdvo/config/config.hpp>
#include <rgbdvo/version.hpp>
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
  LD_LIBRARY_PATH="$P/$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$tmp/pc" | grep -q "rgbdvo $version" || fail "pkg-config program"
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
           ./usr/share/doc/rgbdvo/LICENSE ./usr/include/rgbdvo/core/odometry.hpp "./usr/$libdir/cmake/rgbdvo/rgbdvoConfig.cmake" \
           "./usr/$libdir/pkgconfig/rgbdvo.pc" "./usr/$libdir/pkgconfig/rgbdvo-core.pc" ./usr/share/man/man1/rgbdvo.1.gz \
           ./usr/share/doc/rgbdvo/copyright ./usr/share/doc/rgbdvo/changelog.gz \
           ./usr/share/doc/rgbdvo-dev/copyright ./usr/share/doc/rgbdvo-dev/changelog.gz; do
    grep -q " $f\$" <<<"$files" || fail "$f not in the packages"
  done
  debs=("$rt" "$dev")
  # The MPI tuner: its own package, and the runtime package does not pull MPI.
  if [ -x "$build/bin/rgbdvo-mpi" ]; then
    mpi=$tmp/pkg/rgbdvo-mpi_${version}_${arch}.deb
    [ -f "$mpi" ] || { ls -l "$tmp/pkg"; fail "built with rgbdvo-mpi but no $(basename "$mpi")"; }
    mfiles=$(dpkg-deb -c "$mpi")
    for f in ./usr/bin/rgbdvo-mpi ./usr/share/man/man1/rgbdvo-mpi.1.gz ./usr/share/doc/rgbdvo-mpi/copyright; do
      grep -q " $f\$" <<<"$mfiles" || fail "$f not in $(basename "$mpi")"
    done
    dpkg-deb -f "$mpi" Depends | grep -q "libopenmpi" || fail "rgbdvo-mpi does not depend on libopenmpi"
    debs+=("$mpi")
  fi
  if dpkg-deb -f "$rt" Depends | grep -qi "mpi"; then fail "the runtime package depends on MPI: $(dpkg-deb -f "$rt" Depends)"; fi
  root=$tmp/root
  for d in "${debs[@]}"; do dpkg -x "$d" "$root"; done
  # Stripped executables (the debug information goes to -dbgsym packages, if any).
  for exe in "$root"/usr/bin/*; do
    file -L "$exe" | grep -q ", stripped" || fail "$exe is not stripped: $(file -L "$exe")"
  done
  # lintian (Debian's package checker), when installed: no errors. Its warnings and the
  # informational tags left are explained in docs/packaging.md.
  if command -v lintian >/dev/null; then
    lintian --no-cfg "${debs[@]}" >"$tmp/lintian.txt" 2>&1 || true
    grep -v "running with root privileges" "$tmp/lintian.txt" || true
    errors=$(grep -c "^E: " "$tmp/lintian.txt" || true)
    warnings=$(grep -c "^W: " "$tmp/lintian.txt" || true)
    echo "lintian: $errors errors, $warnings warnings on ${#debs[@]} packages"
    [ "$errors" -eq 0 ] || fail "lintian: $errors errors"
  else
    echo "check.sh deb: lintian not installed, not run (apt-get install lintian)" >&2
  fi
  out=$("$root/usr/bin/rgbdvo" --version) || fail "rgbdvo --version from the unpacked package"
  [ "$out" = "rgbdvo $version" ] || fail "unpacked rgbdvo --version printed '$out'"
  echo "$out (from $(basename "$rt") unpacked into a fresh root)"
  # A short run from the unpacked tree with its shipped run configuration.
  "$root/usr/bin/rgbdvo" run --config "$root/usr/share/rgbdvo/config/rgbdvo.yaml" --frames 3 --trajectory "$tmp/t.txt" \
    --log-level warn >/dev/null || fail "unpacked rgbdvo run"
  [ "$(grep -vc '^#' "$tmp/t.txt")" -eq 3 ] || fail "unpacked rgbdvo run wrote $(grep -vc '^#' "$tmp/t.txt") poses, expected 3"
  # rgbdvo demo and eval --plot from the unpacked root with the source and build trees hidden.
  if ! can_hide; then
    echo "check.sh deb: demo and eval --plot with the source tree hidden not run: no mount namespace (unshare -rm)" >&2
  else
    R=$root/usr/bin/rgbdvo
    cat >"$tmp/unpacked.sh" <<SH
set -e
[ ! -e "$src/CMakeLists.txt" ] && [ ! -e "$build/bin" ] || { echo "source or build tree still visible"; exit 1; }
"$R" demo --frames 12
"$R" synth --scenario textured --frames 6 --out "$tmp/dframes" --quiet >/dev/null
"$R" run --source "tum:$tmp/dframes" --trajectory "$tmp/dt.txt" --log-level warn >/dev/null
"$R" eval --gt "$tmp/dframes/groundtruth.txt" --est "$tmp/dt.txt" --plot "$tmp/dplot.png"
SH
    hide "$tmp/unpacked.sh" "$src" "$build" >"$tmp/unpacked.log" 2>&1 || { cat "$tmp/unpacked.log"; fail "unpacked rgbdvo demo / eval --plot with the source tree hidden"; }
    grep -q "^subscriber:" "$tmp/unpacked.log" || { cat "$tmp/unpacked.log"; fail "unpacked rgbdvo demo printed no subscriber line"; }
    grep -q "wrote $tmp/dplot.png" "$tmp/unpacked.log" && [ "$(stat -c %s "$tmp/dplot.png")" -gt 10000 ] \
      || { cat "$tmp/unpacked.log"; fail "unpacked rgbdvo eval --plot wrote no plot"; }
    grep -E "^(frames|subscriber):" "$tmp/unpacked.log"
    echo "unpacked rgbdvo demo and eval --plot ($(stat -c %s "$tmp/dplot.png") bytes) ran with $src hidden"
  fi
  ;;
plot)
  P=$tmp/prefix
  cmake --install "$build" --prefix "$P" >/dev/null
  "$P/bin/rgbdvo" synth --scenario textured --frames 6 --out "$tmp/frames" --quiet >/dev/null
  "$P/bin/rgbdvo" run --source "tum:$tmp/frames" --trajectory "$tmp/t.txt" --log-level warn >/dev/null || fail "installed rgbdvo run"
  # A private mount namespace with empty folders over the source and build trees (hide, above).
  if ! can_hide; then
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
