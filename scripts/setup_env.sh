#!/usr/bin/env bash
# Creates ./.venv (once) and installs sb3_mpac into it with the test and RL-Zoo extras.
# Sourced by scripts/run_tests.sh and scripts/quickstart.sh; safe to run again: when nothing the
# install depends on changed since the last one (pyproject.toml, setup.cfg, the Python), it is skipped
# (the package is installed editable, so code changes need no reinstall). SB3_MPAC_REINSTALL=1 forces it.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate
STAMP=.venv/.sb3_mpac-installed
WANT="$(cat pyproject.toml setup.cfg | python -c 'import hashlib, sys; print(hashlib.sha256(sys.stdin.buffer.read() + sys.version.encode()).hexdigest())')"
if [ "${SB3_MPAC_REINSTALL:-0}" != 1 ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$WANT" ] \
  && python -c "import importlib.util as u, sys; sys.exit(not all(map(u.find_spec, sys.argv[1:])))" \
    sb3_mpac torch pytest xdist rl_zoo3 && command -v ruff >/dev/null; then
  echo "setup_env.sh: .venv is current (pyproject.toml, setup.cfg and Python unchanged): install skipped" >&2
  return 0 2>/dev/null || exit 0
fi
python -m pip install -q --upgrade pip
if ! python -c "import torch" >/dev/null 2>&1; then
  # A plain `torch` requirement pulls a multi-GB CUDA build. On machines without a GPU
  # take the CPU wheel first: the tested version, from the PyTorch CPU index or from a local
  # wheel that pip's own configuration offers (its "+cpu" build ranks above PyPI's of the same
  # version). The package itself only needs torch>=2.8. The index is tried once, with a short
  # time-out: where it cannot be reached pip would retry it for every package it resolves.
  TORCH_INDEX=https://download.pytorch.org/whl/cpu
  if command -v nvidia-smi >/dev/null 2>&1; then
    python -m pip install -q "torch>=2.8"
  elif python -c "import sys, urllib.request; urllib.request.urlopen(sys.argv[1] + '/torch/', timeout=5)" \
    "$TORCH_INDEX" >/dev/null 2>&1; then
    python -m pip install -q "torch==2.13.0" --extra-index-url "$TORCH_INDEX" \
      || python -m pip install -q "torch>=2.8"
  else
    echo "setup_env.sh: $TORCH_INDEX not reachable; installing torch from pip's own configuration" >&2
    python -m pip install -q "torch==2.13.0" || python -m pip install -q "torch>=2.8"
  fi
fi
python -m pip install -q -e ".[dev,zoo]"
echo "$WANT" > "$STAMP"
