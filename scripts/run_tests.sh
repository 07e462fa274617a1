#!/usr/bin/env bash
# The test command of the README: installs what it needs, lints, runs the test suite.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/setup_env.sh
. "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
ruff check sb3_mpac tests scripts
python -m pytest -n "${PYTEST_WORKERS:-2}" tests "$@"
