#!/usr/bin/env bash
# Create .venv and install the project (idempotent; a second run takes seconds).
# torch is pinned and installed first so pip never pulls a multi-GB CUDA build.
#   bash setup.sh             # .[dev]: everything the slip test, training and the suite need
#   bash setup.sh --cluster   # also .[cluster] (Ray Tune, Optuna; ~530 MB)
#   bash setup.sh --gpu       # also .[gpu] (MuJoCo Warp; its CPU device runs the parity tests)
# The test command passes both, so that the Ray and Warp tests run instead of skipping.
set -euo pipefail
cd "$(dirname "$0")"
extras=dev
for arg in "$@"; do
  case "$arg" in
    --cluster) extras="$extras,cluster" ;;
    --gpu) extras="$extras,gpu" ;;
    *) echo "setup.sh: unknown option '$arg' (--cluster, --gpu)" >&2; exit 2 ;;
  esac
done
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
stamp=.venv/.installed-$( (cat pyproject.toml setup.sh; echo "$extras") | sha1sum | cut -c1-12)
if [ ! -f "$stamp" ]; then
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q "torch==2.13.0"
  .venv/bin/python -m pip install -q -e ".[$extras]"
  rm -f .venv/.installed-*
  touch "$stamp"
fi
