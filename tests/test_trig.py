"""The generated C's own sine, cosine and atan2 (derive/elementary.py) against
libm: sin/cos on |a| <= 2 pi and up to past the reduction limit, atan2 in every
quadrant, on the axes and at three radii, double and float builds
(tests/c/trig_check.c)."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _build(tmp_path):
    exe = tmp_path / "trig_check"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(ROOT / "generated" / "c"),
                    str(ROOT / "tests" / "c" / "trig_check.c"), "-lm", "-o", str(exe)], check=True)
    return exe


def test_own_trig_matches_libm(tmp_path):
    exe = _build(tmp_path)
    # sin, cos: 1.5 ulp of 1 (double 3.3e-16, float 1.8e-7); atan2: 2 ulp of pi
    run = subprocess.run([str(exe), "3.3e-16", "1.8e-7", "1e-15", "5e-7"], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout


def test_the_check_can_fail(tmp_path):
    """Bounds below the results' own rounding are refused, one at a time."""
    exe = _build(tmp_path)
    for k in range(4):
        bounds = ["3.3e-16", "1.8e-7", "1e-15", "5e-7"]
        bounds[k] = "1e-30"
        assert subprocess.run([str(exe), *bounds], capture_output=True).returncode == 1, bounds
