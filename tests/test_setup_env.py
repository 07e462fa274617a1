"""scripts/setup_env.sh (the README's set-up) skips the install when the environment is current."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
STAMP = ROOT / ".venv" / ".sb3_mpac-installed"


@pytest.mark.skipif(
    not STAMP.exists() or Path(sys.prefix).resolve() != (ROOT / ".venv").resolve(),
    reason="runs where the tests run in the .venv that setup_env.sh made",
)
def test_a_second_set_up_skips_the_install():
    result = subprocess.run(
        ["bash", str(ROOT / "scripts" / "setup_env.sh")], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert "install skipped" in result.stderr
    assert "pip" not in result.stdout  # nothing was installed or upgraded
