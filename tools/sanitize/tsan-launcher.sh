#!/usr/bin/env bash
# Compiler launcher of the TSan build (tools/sanitize.sh): compiles a source file that uses
# function multiversioning (target_clones, e.g. the POPCNT Hamming distance in core/) without
# -fsanitize=thread. Its ifunc resolver runs while the dynamic loader relocates the program,
# before the TSan runtime is up, and an instrumented resolver crashes there (gcc and clang
# alike). Such files hold single-threaded compute code; every other file is instrumented.
set -euo pipefail
src=""
for a in "$@"; do
  case "$a" in *.cpp|*.cc|*.cxx) src=$a ;; esac
done
if [ -n "$src" ] && [ -f "$src" ] && grep -q 'target_clones' "$src"; then
  args=()
  for a in "$@"; do
    [ "$a" = "-fsanitize=thread" ] || args+=("$a")
  done
  exec "${args[@]}"
fi
exec "$@"
