"""The generated C's own atan2 (one atan and a division; libm's atan2 costs about
twice its atan) against libm's atan2 in every quadrant, on the axes and at three
radii, double and float builds (tests/c/atan2_check.c)."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_own_atan2_matches_libm(tmp_path):
    exe = tmp_path / "atan2_check"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(ROOT / "generated" / "c"),
                    str(ROOT / "tests" / "c" / "atan2_check.c"), "-lm", "-o", str(exe)], check=True)
    # 1e-15 rad is about 2 ulp of pi in double, 5e-7 about 2 ulp of pi in float
    run = subprocess.run([str(exe), "1e-15", "5e-7"], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout
    # and the check can fail: a bound below the rounding of pi itself is refused
    assert subprocess.run([str(exe), "1e-18", "1e-12"], capture_output=True).returncode == 1
