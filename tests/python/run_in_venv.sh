#!/usr/bin/env bash
# run_in_venv.sh PYTHON TEST.py ARGS...: runs a Python test with the venv's interpreter; exit 77
# (ctest: skipped) when the venv is absent, exit 1 under CI (a missing venv must not pass there).
py=$1
shift
if [ ! -x "$py" ]; then
  msg="no Python venv at $py (bash tools/dev.sh test creates it)"
  if [ -n "${CI:-}" ]; then echo "FAIL: $msg"; exit 1; fi
  echo "skipped: $msg"
  exit 77
fi
exec "$py" "$@"
