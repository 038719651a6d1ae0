"""Every saved fuzzer finding (tests/fuzz_regressions/) replayed through the fuzz
harness (tests/c/fuzz.c) under AddressSanitizer and UBSan, double and float: the
harness aborts on a bad status, NaN/inf under PMLEG_OK or a touched output."""

import subprocess
from pathlib import Path

import pytest

from tests.pmleg_c import STRICT

ROOT = Path(__file__).resolve().parent.parent
FINDINGS = ROOT / "tests" / "fuzz_regressions"


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_saved_findings_replay_clean(generated, tmp_path, scalar):
    # Inputs found on one scalar type are replayed on both: the other is just as hostile.
    files = sorted(str(f) for f in FINDINGS.glob("*.bin"))
    assert files, "no saved findings: tests/fuzz_regressions/ is missing"
    f32 = scalar == "float"
    exe = tmp_path / "replay"
    r = subprocess.run(["gcc", *STRICT[:1], "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                        *(["-DFUZZ_FLOAT"] if f32 else []), "-I", str(generated / "c"),
                        str(ROOT / "tests" / "c" / "fuzz_replay.c"), str(ROOT / "tests" / "c" / "fuzz.c"),
                        str(generated / "c" / ("pmleg_f32.c" if f32 else "pmleg.c")), "-lm", "-o", str(exe)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(exe), *files], capture_output=True, text=True)
    assert r.returncode == 0, f"a saved finding fails again:\n{r.stdout}{r.stderr[-2000:]}"
    assert r.stdout.count("ok ") == len(files)
