"""The generated C under AddressSanitizer and UndefinedBehaviorSanitizer, on
ordinary and hostile inputs, double and float (tests/c/vectors.c)."""

import subprocess

import numpy as np
import pytest

from tests import workspace
from tests.pmleg_c import STRICT

HOSTILE = [np.nan, np.inf, -np.inf, 0.0, -0.0, 5e-324, 1e-310, 1e300, -1e300, 1e38, 3.4e38, 1.5707963267948966,
           -1.5707963267948966, np.pi, 1e-8]


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_vectors_under_sanitizers(generated, tmp_path, scalar):
    f32 = scalar == "float"
    src = generated / "c" / ("pmleg_f32.c" if f32 else "pmleg.c")
    exe = tmp_path / "vectors"
    flags = STRICT[:1] + ["-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                          "-fno-omit-frame-pointer"] + ([] if f32 else ["-DVECTORS_DOUBLE"])
    r = subprocess.run(["gcc", *flags, "-I", str(generated / "c"), str(generated.parent / "tests" / "c" / "vectors.c"),
                        str(src), "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    G = workspace.reference_geometry(generated)
    rng = np.random.default_rng(101)
    good = workspace.reachable(G, 3000, seed=102)
    n = len(good)
    rec = np.hstack([good, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 10, rng.normal(size=(n, 3)) * 50])
    hostile = rng.choice(HOSTILE, size=(3000, 12))
    mixed = rec.copy()[:3000]
    mask = rng.uniform(size=mixed.shape) < 0.15
    mixed[mask] = rng.choice(HOSTILE, size=mask.sum())
    with np.errstate(over="ignore"):          # huge doubles become inf in float: intended
        data = np.vstack([rec, hostile, mixed]).astype(np.float32 if f32 else np.float64)
    inp = tmp_path / "in.bin"
    data.tofile(inp)
    r = subprocess.run([str(exe), str(inp), str(tmp_path / "out.bin")], capture_output=True, text=True,
                       env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr
    assert r.stdout.strip() == f"{len(data)} vectors"
