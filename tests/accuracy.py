"""Single vs double precision across the workspace, and how the verification bounds
each check (`make accuracy` writes docs/accuracy.md).

The float build's errors against the double build at the same float-rounded inputs,
binned by the conditioning of each quantity itself: kappa = sigma / EPS_F, sigma the
double build's sensitivity to float-sized rounding of the inputs and of the geometry
(tests/verification.py Context.sensitivity). The bounds' section is written from
tests/verification.py's constants, so that the documentation states what the code
does."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from tests import verification as V
from tests import workspace
from tests.pmleg_c import OK
from tests.reference import kinematics as ref

ROOT = Path(__file__).resolve().parent.parent
BINS = [(1.0, 1e1), (1e1, 1e2), (1e2, 1e3), (1e3, 1e4), (1e4, np.inf)]
#: the documented goals where the quantity is well conditioned (issue 5)
GOALS = {"theta": V.BOUND["angle"][1], "tau": V.BOUND["dynamics"][1]}


def measure(gen_dir, n: int = 10_000, seed: int = 81) -> dict:
    """Per point: the float build's error and the quantity's sensitivity sigma, for the
    inverse kinematics (theta, phi [rad]), J (columns in task units, relative) and the
    inverse dynamics (tau, relative), on a running leg's states in the leg's units."""
    ctx = V.Context(gen_dir, n=200, n_dyn=60)
    c64, c32 = ctx.backends["double"], ctx.backends["float"]
    G = ctx.G
    x = workspace.reachable(G, n, seed=seed)
    rng = np.random.default_rng(seed + 1)
    xd, xdd, f = workspace.running(x, rng, ctx.units)
    # inputs as the float build sees them, so only its arithmetic is measured
    x, xd, xdd, f = (c32.seen(a) for a in (x, xd, xdd, f))
    out = {"n": len(x)}
    for key, name, inputs, metric in (("theta", "ik", [x], V.angular), ("J", "jacobian", [x], V.task_matrix),
                                      ("tau", "inverse_dynamics", [x, xd, xdd, f], V.relative)):
        s64, o64 = c64.call(name, *inputs)
        s32, o32 = c32.call(name, *inputs)
        ok = (s64 == OK) & (s32 == OK)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[key] = np.where(ok, metric(ctx, o32, o64), np.nan)
        out[f"sigma_{key}"] = ctx.sensitivity(name, inputs, metric)
        out[f"ok_{key}"] = ok
        if key == "theta":
            out["residual"] = np.where(ok, ref.loop_residual(G, x, o32[0], o32[1]) / ctx.span, np.nan)
    return out


def within(m: dict, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(the points where the verification judges the float build's key, its bound there):
    max(goal, FLOAT_MARGIN sigma), judged where that bound is at most max(goal, FLOAT_ILL)."""
    goal = {"theta": V.BOUND["angle"][1], "J": V.BOUND["derivative"][1], "tau": V.BOUND["dynamics"][1]}[key]
    b = np.fmax(goal, V.FLOAT_MARGIN * m[f"sigma_{key}"])
    return m[f"ok_{key}"] & (b <= max(goal, V.FLOAT_ILL)), b


def table(m: dict) -> str:
    rows = ["| kappa | theta: points | max [rad] | p99 | max / sigma | J: points | max (rel.) | p99 | max / sigma "
            "| tau: points | max (rel.) | p99 | max / sigma |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def cells(key, lo, hi):
        kappa = m[f"sigma_{key}"] / V.EPS_F
        sel = m[f"ok_{key}"] & (kappa >= lo) & (kappa < hi)
        if not sel.any():
            return ["0", "-", "-", "-"]
        e = m[key][sel]
        return [str(int(sel.sum())), f"{e.max():.1e}", f"{np.percentile(e, 99):.1e}",
                f"{(e / np.fmax(m[f'sigma_{key}'][sel], V.EPS_F)).max():.1f}"]
    for lo, hi in BINS:
        rows.append(f"| {lo:.0e} - {hi:.0e} | " + " | ".join(sum((cells(k, lo, hi) for k in ("theta", "J", "tau")), []))
                    + " |")
    return "\n".join(rows)


def bounds_section() -> str:
    """How the verification bounds each kind of check (from tests/verification.py)."""
    kinds = {"pose": "platform pose, foot point, report's mapping (in units of l1 + l2 and rad)",
             "angle": "joint angles of ik and body_ik [rad]", "foot": "foot point, foot_ik's residual [l1 + l2]",
             "residual": "loop closure of ik's angles [l1 + l2]", "near pose": "fk from a near guess (task units)",
             "derivative": "J, Jf, singularity measures, foot stiffness (relative, columns in task units)",
             "rates": "joint and passive rates (relative)", "dynamics": "torques, multipliers (relative)",
             "statics": "gravity torques, massless foot map (relative)",
             "round trip": "foot force from the torques (relative)",
             "inverse": "inverse_dynamics(forward_dynamics(tau)) = tau (relative)",
             "energy": "kinetic energy of the mass matrix (relative)"}
    rows = ["| kind | what | double, CasADi: bound where well conditioned | slope per kappa | float: goal |",
            "|---|---|---|---|---|"]
    for kind, what in kinds.items():
        b, bf = V.BOUND[kind]
        slope = V.REFERENCE_SLOPE.get(kind)
        rows.append(f"| {kind} | {what} | {b:.0e} | {f'{slope:.0e}' if slope else '-'} | {bf:.0e} |")
    return f"""## How the verification bounds each check

Every state the verification samples, every difference step and every error is in the
leg's own units (tests/workspace.py `Units`): a length l1 + l2, a mass (the moving
mass 3 (m1 + m2) + mp) and a time sqrt((l1 + l2) / g) (standard gravity where g = 0; a
leg without masses takes the mass its largest inertia has at the leg's length, one
without any 1 kg). Velocities are drawn in units of length / time, forces in units of
mass g, torques of mass g length; task coordinates z count in units of l1 + l2, and a
Jacobian's conditioning is that of J D, D = diag(l1 + l2, 1, 1). Similar legs (every
length times s, masses times s^3, inertias times s^5) therefore get the same points and
the same figures to within rounding.

Each point's bound follows the conditioning of what is checked there. The
conditioning is measured, not assumed: sigma is how far the double build's result moves
when every input and every geometry value is changed by a random relative EPS_F =
{V.EPS_F:.2e} (the rounding the float build starts from; the largest of three such
changes), kappa = sigma / EPS_F.

- **Double and CasADi** are compared with the hand-written references (long-double
  finite differences, Kane's method, or closed forms). The bound is the reference's
  precision where the quantity is well conditioned, and where it is not, the
  references' differences lose accuracy in proportion to kappa: the bound at a point is
  max(bound, slope kappa). The slopes are at least ten times the worst error per kappa
  seen on the legs of the test suite (similar legs 0.05x to 20x, zero masses, g = 0,
  long links, heavy platforms, random layouts at random scales).
- **Float** is compared with the double build at the same float-rounded inputs (or with
  the reference, for the kinematics): the bound at a point is max(goal,
  {V.FLOAT_MARGIN:g} sigma). The float build also rounds inside the computation, which
  sigma does not see; over those legs the error never exceeded about 30 sigma. Where
  the bound exceeds {V.FLOAT_ILL:.0e} (relative, or in the leg's units) the quantity
  is ill-conditioned for float at that point: those points are counted and reported
  with their reason ("ill-conditioned for float"), never failed. A wrong float build
  (an error of 1e-2 in an output) fails wherever the quantity is not ill-conditioned.
- Residual checks (the loops closed by fk, foot_ik's foot point) do not amplify
  rounding and keep fixed bounds.
- A relative figure whose reference can vanish (gravity torques at g = 0, the energy
  of a leg without mass) is taken relative to {V.TINY:.0e} of the quantity's unit
  instead of zero.

{chr(10).join(rows)}
"""


def main() -> int:
    gen = ROOT / "generated"
    m = measure(gen)
    good = {k: within(m, k)[0] for k in ("theta", "J", "tau")}
    text = f"""# Single-precision accuracy

`generated/c/pmleg_f32.c` (float, for the Cortex-M4F's single-precision FPU)
against `generated/c/pmleg.c` (double) on {m['n']} seeded reachable task points of
the default geometry (|psi| <= 0.9 rad), with running-leg velocities,
accelerations and foot forces (in the leg's units) for the torques. Rows bin the
points by the conditioning kappa of each quantity (below), which grows near
singularities and where large terms cancel. Produced by `make accuracy`; asserted by
`tests/test_f32.py`: the float errors within the verification's bounds at every point,
and the goals (theta within {GOALS['theta']:g} rad, tau within {GOALS['tau']:g}
relative) where the quantity is well conditioned: for the default leg that is
{good['theta'].mean():.0%} of the points for theta and {good['tau'].mean():.0%} for tau.

{table(m)}

"max / sigma" is the largest error over the quantity's sensitivity sigma: the factor by
which the float build's own rounding exceeds that of its inputs. Relative errors are
the largest entry error over the largest entry.

{bounds_section()}"""
    (ROOT / "docs" / "accuracy.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
