"""Single vs double precision across the workspace (`make accuracy` writes
docs/accuracy.md). Errors of the float build (pmleg_f32.c) against the double
build, binned by the condition number of J (scaled as in docs/velocity.md:
cond(J diag(1/(l1 + l2), 1, 1))): the distance to a type-1 singularity."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from tests import workspace
from tests.pmleg_c import OK, PmlegC
from tests.reference import kinematics as ref

ROOT = Path(__file__).resolve().parent.parent
BINS = [(1.0, 1e2), (1e2, 1e3), (1e3, 1e4), (1e4, np.inf)]
GOALS = {"theta": 2e-5, "tau": 1e-3}            # where cond(J) < 1e3 (issue 5)


def measure(gen_dir, n: int = 10_000, seed: int = 81) -> dict:
    c64, c32 = PmlegC(gen_dir), PmlegC(gen_dir, "float")
    G = workspace.reference_geometry(gen_dir)
    x = workspace.reachable(G, n, seed=seed)
    rng = np.random.default_rng(seed + 1)
    xd, xdd, f = workspace.running(x, rng)
    # inputs as the float build sees them, so only its arithmetic is measured
    x, xd, xdd, f = (a.astype(np.float32).astype(np.float64) for a in (x, xd, xdd, f))
    out = {}
    s64, (th64, ph64) = c64.run("pmleg_ik", c64.default, [x], [3, 3])
    s32, (th32, ph32) = c32.run("pmleg_ik", c32.default, [x], [3, 3])
    sj64, (J64,) = c64.run("pmleg_jacobian", c64.default, [x], [9])
    sj32, (J32,) = c32.run("pmleg_jacobian", c32.default, [x], [9])
    sd64, (t64,) = c64.run("pmleg_inverse_dynamics", c64.default, [x, xd, xdd, f], [3])
    sd32, (t32,) = c32.run("pmleg_inverse_dynamics", c32.default, [x, xd, xdd, f], [3])
    Js = J64.reshape(-1, 3, 3).copy()
    Js[:, :, 0] /= G.l1 + G.l2
    sv = np.linalg.svd(np.where(np.isfinite(Js), Js, 0.0), compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(sj64 == OK, sv[:, 0] / sv[:, -1], np.inf)
    out["cond"] = cond
    out["theta"] = np.abs(th32 - th64).max(axis=1)
    out["residual"] = ref.loop_residual(G, x, th32, ph32)
    with np.errstate(invalid="ignore", divide="ignore"):
        out["J"] = np.abs(J32 - J64).max(axis=1) / np.abs(J64).max(axis=1)
        out["tau"] = np.abs(t32 - t64).max(axis=1) / np.abs(t64).max(axis=1)
    out["ok"] = {"ik": (s64 == OK) & (s32 == OK), "J": (sj64 == OK) & (sj32 == OK), "tau": (sd64 == OK) & (sd32 == OK)}
    out["status_pairs"] = {"ik": (s64, s32), "jacobian": (sj64, sj32), "inverse_dynamics": (sd64, sd32)}
    out["n"] = len(x)
    return out


def table(m: dict) -> str:
    rows = ["| cond(J) | points | theta max [rad] | theta p99 | residual max [m] | J max (rel.) | J p99 "
            "| tau max (rel.) | tau p99 |", "|---|---|---|---|---|---|---|---|---|"]
    for lo, hi in BINS:
        sel = (m["cond"] >= lo) & (m["cond"] < hi)
        ik, jj, tt = sel & m["ok"]["ik"], sel & m["ok"]["J"], sel & m["ok"]["tau"]

        def stat(v, mask, q):
            return f"{np.percentile(v[mask], q):.1e}" if mask.any() else "-"
        rows.append(f"| {lo:.0e} - {hi:.0e} | {sel.sum()} | {stat(m['theta'], ik, 100)} | {stat(m['theta'], ik, 99)} "
                    f"| {stat(m['residual'], ik, 100)} | {stat(m['J'], jj, 100)} | {stat(m['J'], jj, 99)} "
                    f"| {stat(m['tau'], tt, 100)} | {stat(m['tau'], tt, 99)} |")
    return "\n".join(rows)


def main() -> int:
    gen = ROOT / "generated"
    m = measure(gen)
    text = f"""# Single-precision accuracy

`generated/c/pmleg_f32.c` (float, for the Cortex-M4F's single-precision FPU)
against `generated/c/pmleg.c` (double) on {m['n']} seeded reachable task points of
the default geometry (|psi| <= 0.9 rad), with running-leg velocities,
accelerations and foot forces for the torques. Rows bin the points by the
condition number of J (z scaled by l1 + l2), which grows near type-1
singularities. Produced by `make accuracy`; the goals are asserted by
`tests/test_f32.py`: theta within {GOALS['theta']:g} rad and tau within
{GOALS['tau']:g} relative wherever cond(J) < 1e3, and statuses identical to the
double build away from the thresholds.

{table(m)}

The residual is the loop-closure gap of the float angles, evaluated in double by
the reference. Relative errors are the largest entry error over the largest entry.
"""
    (ROOT / "docs" / "accuracy.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
