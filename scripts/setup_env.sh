#!/usr/bin/env bash
# Creates ./.venv (once) and installs sb3_mpac into it with the test and RL-Zoo extras.
# Sourced by scripts/run_tests.sh and scripts/quickstart.sh; safe to run again.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install -q --upgrade pip
if ! python -c "import torch" >/dev/null 2>&1; then
  # A plain `torch` requirement pulls a multi-GB CUDA build. On machines without a GPU
  # take the CPU wheel first: the tested version, from the PyTorch CPU index or from a local
  # wheel that pip's own configuration offers (its "+cpu" build ranks above PyPI's of the same
  # version). The package itself only needs torch>=2.8.
  if command -v nvidia-smi >/dev/null 2>&1; then
    python -m pip install -q "torch>=2.8"
  else
    python -m pip install -q "torch==2.13.0" --extra-index-url https://download.pytorch.org/whl/cpu \
      || python -m pip install -q "torch>=2.8"
  fi
fi
python -m pip install -q -e ".[dev,zoo]"
