"""Foot accuracy against joint errors: the parallel leg and a serial leg of the same
reach (`make accuracy` writes docs/foot-accuracy.md and docs/foot-accuracy.png).

The report claims that the parallel leg places its foot more accurately than a
serial one. Here each servo of the generated leg is off by up to +-DELTA_DEG, and
the foot error is the largest over the 8 corners of that box (the foot moves
monotonically with each joint error this small), exactly: theta + delta through
pmleg_fk (warm-started at the true pose) and pmleg_foot, against pmleg_foot at the
true pose. The serial leg, hand-written here from its geometry, has a hip
abduction joint about the body's forward axis x at the base origin, then a hip and
a knee pitch joint, thigh and shank of equal length a, with 2 a = the largest
distance from the base origin to the parallel leg's foot over its workspace (the
same reach); its knee points forward (-x side free), its errors the same +-DELTA_DEG
per joint, its foot error the same corner maximum.
"""

from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import numpy as np

from tests import workspace
from tests.pmleg_c import OK, PmlegC
from tests.reference import kinematics as ref

ROOT = Path(__file__).resolve().parent.parent
DELTA_DEG = 0.5
CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))


# --- the parallel leg, through the generated C -------------------------------------------
def _worst(errors: list) -> np.ndarray:
    """(N, 3): the largest over the corners of the error's norm, its horizontal part
    and its vertical part, each maximised on its own."""
    d = np.stack(errors)                                     # (corners, N, 3)
    return np.stack([np.linalg.norm(d, axis=2).max(axis=0), np.linalg.norm(d[:, :, :2], axis=2).max(axis=0),
                     np.abs(d[:, :, 2]).max(axis=0)], axis=1)


def parallel_error(c: PmlegC, x: np.ndarray, delta: float, g=None) -> tuple[np.ndarray, np.ndarray]:
    """(worst foot error over the corners [m]: total, horizontal, vertical, (N, 3);
    the linear estimate's relative error at the corners, (N,)) at task points x; NaN
    where a corner has no solution (ik or fk refused: next to a type-2 singularity
    the perturbed angles close no loop nearby)."""
    n = len(x)
    g = c.default if g is None else g
    st, (th, _) = c.run("pmleg_ik", g, [x], [3, 3])
    _, (F0,) = c.run("pmleg_foot", g, [x], [3])
    _, (J,) = c.run("pmleg_jacobian", g, [x], [9])
    _, (Jf,) = c.run("pmleg_foot_jacobian", g, [x], [9])
    bad = st != OK
    errors, lin = [], np.zeros(n)
    for s in CORNERS:
        sf, (xe,) = c.run("pmleg_fk", g, [th + s * delta, x], [3])
        _, (Fe,) = c.run("pmleg_foot", g, [xe], [3])
        bad |= sf != OK
        errors.append(Fe - F0)
        dx = np.linalg.solve(J.reshape(-1, 3, 3), np.tile(s * delta, (n, 1))[:, :, None])[:, :, 0]
        dF = np.einsum("nij,nj->ni", Jf.reshape(-1, 3, 3), dx)
        with np.errstate(invalid="ignore", divide="ignore"):
            lin = np.maximum(lin, np.linalg.norm(dF - errors[-1], axis=1) / np.linalg.norm(errors[-1], axis=1))
    return np.where(bad[:, None], np.nan, _worst(errors)), np.where(bad, np.nan, lin)


# --- the serial leg, hand-written -----------------------------------------------------------
def serial_foot(q: np.ndarray, a: float) -> np.ndarray:
    """Foot of the serial leg: q = (abduction about x, hip pitch, knee pitch), both
    pitches about the abducted y axis, 0 = straight down, positive swinging the foot
    to -x (forward kick back: the usual knee-forward leg bends with q3 < 0)."""
    q1, q2, q3 = q[:, 0], q[:, 1], q[:, 2]
    # in the abducted leg plane: the foot at (u, w), w down
    u = -a * np.sin(q2) - a * np.sin(q2 + q3)
    w = a * np.cos(q2) + a * np.cos(q2 + q3)
    return np.column_stack([u, w * np.sin(q1), -w * np.cos(q1)])


def serial_ik(F: np.ndarray, a: float) -> np.ndarray:
    """The serial leg's joint angles for foot points F (knee bent with q3 < 0); NaN
    where out of reach."""
    x, y, z = F[:, 0], F[:, 1], F[:, 2]
    q1 = np.arctan2(y, -z)
    w = np.hypot(y, z)
    d2 = x * x + w * w
    c3 = (d2 - 2 * a * a) / (2 * a * a)
    with np.errstate(invalid="ignore"):
        q3 = -np.arccos(np.where(np.abs(c3) <= 1.0, c3, np.nan))
    # u = -a sin q2 - a sin(q2 + q3), w = a cos q2 + a cos(q2 + q3)
    k1, k2 = a + a * np.cos(q3), a * np.sin(q3)
    q2 = np.arctan2(-x, w) - np.arctan2(k2, k1)
    return np.column_stack([q1, q2, q3])


def serial_error(F: np.ndarray, a: float, delta: float) -> np.ndarray:
    """As parallel_error's first result, for the serial leg at foot points F."""
    q = serial_ik(F, a)
    F0 = serial_foot(q, a)
    return _worst([serial_foot(q + s * delta, a) - F0 for s in CORNERS])


# --- the map ----------------------------------------------------------------------------------
def grid(c: PmlegC, n: int = 61):
    """Foot points on the two vertical planes through the base axis (y = 0 and x = 0),
    mapped to the task coordinates by pmleg_foot_ik (the leg's own exact inverse);
    (foot points, x, ok) per plane."""
    planes = {}
    span = c.default.l1 + c.default.l2 + c.default.leg
    h = np.linspace(-0.45, 0.45, n) * span
    v = np.linspace(-1.25, -0.25, n) * span
    for name, (ix, iy) in {"x-z plane (y = 0)": (0, 2), "y-z plane (x = 0)": (1, 2)}.items():
        H, Z = np.meshgrid(h, v)
        F = np.zeros((H.size, 3))
        F[:, ix], F[:, iy] = H.ravel(), Z.ravel()
        st, (x,) = c.run("pmleg_foot_ik", c.default, [F], [3])
        planes[name] = (F, x, st == OK, H.shape, (ix, iy))
    return planes


#: Variants of the default leg's lengths (runtime fields of the struct: the same
#: generated code), to show what the parallel leg's accuracy depends on.
VARIANTS = {"the default leg": {}, "platform radius p doubled": {"p": 2.0}, "leg link halved": {"leg": 0.5}}


def compare(c: PmlegC, G, scale: dict, n: int, seed: int, delta: float, tilt: float) -> dict:
    """Both legs at the foot points of n random reachable task points of the parallel
    leg with its lengths scaled by ``scale`` (|psi| <= tilt, sin(delta_i) > 0.02)."""
    d = c.default
    values = {k: getattr(d, k) * f for k, f in scale.items()}
    g = c.geometry(**values)
    Gv = ref.Geometry(*(values.get(k, getattr(G, k)) for k in ("b", "p", "l1", "l2", "leg")), G.alpha, G.beta)
    x = workspace.reachable(Gv, n, seed=seed, tilt=tilt, margin=4e-4)
    _, (F,) = c.run("pmleg_foot", g, [x], [3])
    reach = float(np.linalg.norm(F, axis=1).max())
    par, lin = parallel_error(c, x, delta, g)
    ser = serial_error(F, reach / 2, delta)
    keep = np.all(np.isfinite(par), axis=1) & np.all(np.isfinite(ser), axis=1)
    return {"a": reach / 2, "reach": reach, "n": int(keep.sum()), "n_all": len(x), "parallel": par[keep],
            "linear": lin[keep], "serial": ser[keep], "g": g, "values": values}


def measure(gen_dir, n_grid: int = 61, n_cloud: int = 20_000, seed: int = 131, delta_deg: float = DELTA_DEG,
            tilt: float = 0.5) -> dict:
    c = PmlegC(gen_dir)
    G = workspace.reference_geometry(gen_dir)
    delta = np.radians(delta_deg)
    runs = {name: compare(c, G, scale, n_cloud if not scale else n_cloud // 4, seed, delta, tilt)
            for name, scale in VARIANTS.items()}
    a = runs["the default leg"]["a"]
    planes = {}
    for name, (Fp, xp, ok, shape, axes) in grid(c, n_grid).items():
        e_par = np.full(len(Fp), np.nan)
        if ok.any():
            e_par[ok] = parallel_error(c, xp[ok], delta)[0][:, 0]
        inside = np.linalg.norm(Fp, axis=1) <= 2 * a
        e_ser = np.where(inside, serial_error(Fp, a, delta)[:, 0], np.nan)
        planes[name] = (Fp, e_par.reshape(shape), np.where(np.isfinite(e_par), e_ser, np.nan).reshape(shape), axes)
    x0 = ref.home(G)[None, :]
    _, (J,) = c.run("pmleg_jacobian", c.default, [x0], [9])
    _, (Jf,) = c.run("pmleg_foot_jacobian", c.default, [x0], [9])
    per_deg = np.linalg.inv(J.reshape(3, 3)) * np.radians(1.0)           # dx per degree of each servo
    _, (F0,) = c.run("pmleg_foot", c.default, [x0], [3])
    q0 = serial_ik(F0, a)
    serial_per_deg = [float(np.linalg.norm(serial_foot(q0 + np.radians(1.0) * np.eye(3)[k], a) - F0) * 1e3)
                      for k in range(3)]
    return {"delta_deg": delta_deg, "tilt": tilt, "runs": runs, "planes": planes, "serial_home": serial_per_deg,
            "home": {"tilt_deg_per_deg": np.degrees(np.linalg.norm(per_deg[1:, :], axis=0)),
                     "foot_mm_per_deg": np.linalg.norm(Jf.reshape(3, 3) @ per_deg, axis=0) * 1e3,
                     "vertical_mm_per_deg": np.abs(Jf.reshape(3, 3) @ per_deg)[2] * 1e3}, "c": c}


def stats(v: np.ndarray) -> dict:
    return {"median_mm": float(np.median(v) * 1e3), "p95_mm": float(np.percentile(v, 95) * 1e3),
            "max_mm": float(v.max() * 1e3)}


def figure(m: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), constrained_layout=True)
    both = np.concatenate([np.ravel(e) for p in m["planes"].values() for e in p[1:3]])
    norm = LogNorm(vmin=max(np.nanmin(both) * 1e3, 0.5), vmax=np.nanmax(both) * 1e3)
    for row, (name, (Fp, e_par, e_ser, (ix, iy))) in enumerate(m["planes"].items()):
        H = Fp[:, ix].reshape(e_par.shape) * 1e3
        Z = Fp[:, iy].reshape(e_par.shape) * 1e3
        for col, (label, e) in enumerate((("parallel (pmleg)", e_par), ("serial, same reach", e_ser))):
            ax = axes[row, col]
            im = ax.pcolormesh(H, Z, e * 1e3, shading="auto", norm=norm, cmap="viridis")
            ax.set_aspect("equal")
            rows = np.isfinite(e).any(axis=1)
            ax.set_ylim(Z[rows][:, 0].min() - 20, Z[rows][:, 0].max() + 20)
            ax.set_title(f"{label}: {name}")
            ax.set_xlabel("x [mm]" if ix == 0 else "y [mm]")
            ax.set_ylabel("z [mm]")
    fig.colorbar(im, ax=axes, shrink=0.8, label=f"worst foot error for +-{m['delta_deg']} deg per joint [mm]")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    gen = ROOT / "generated"
    m = measure(gen)
    docs = ROOT / "docs"
    figure(m, docs / "foot-accuracy.png")
    run = m["runs"]["the default leg"]
    d = m["c"].default
    rows, summary = [], {"delta_deg": m["delta_deg"], "tilt_rad": m["tilt"], "legs": {}}
    for name, r in m["runs"].items():
        p = [stats(r["parallel"][:, k]) for k in range(3)]
        s = [stats(r["serial"][:, k]) for k in range(3)]
        ratio = r["serial"][:, 0] / r["parallel"][:, 0]
        lengths = ", ".join(f"{k} = {v * 1e3:.0f} mm" for k, v in r["values"].items()) or \
            f"p = {d.p * 1e3:.0f} mm, leg = {d.leg * 1e3:.0f} mm"
        rows.append(f"| {name} ({lengths}) | {r['n']} of {r['n_all']} | {p[0]['median_mm']:.1f} / {p[0]['max_mm']:.1f} "
                    f"| {p[1]['median_mm']:.1f} | {p[2]['median_mm']:.1f} | {2 * r['a'] * 1e3:.0f} mm "
                    f"| {s[0]['median_mm']:.1f} / {s[0]['max_mm']:.1f} | {s[1]['median_mm']:.1f} "
                    f"| {s[2]['median_mm']:.1f} | {np.median(ratio):.2f}x, {np.mean(ratio > 1):.0%} |")
        summary["legs"][name] = {"lengths_m": r["values"], "points": r["n"], "parallel_mm": p[0], "serial_mm": s[0],
                                 "parallel_horizontal_mm": p[1], "parallel_vertical_mm": p[2],
                                 "serial_horizontal_mm": s[1], "serial_vertical_mm": s[2],
                                 "serial_link_m": r["a"], "serial_over_parallel_median": float(np.median(ratio)),
                                 "parallel_better_fraction": float(np.mean(ratio > 1)),
                                 "linear_estimate_worst_rel": float(np.max(r["linear"]))}
    ratio = run["serial"][:, 0] / run["parallel"][:, 0]
    holds = np.median(ratio) > 1.0
    h = m["home"]
    verdict = ("holds for the default leg: at the same foot points the serial leg's worst-case error is the "
               "larger" if holds else
               "does not hold for the default leg: at the same foot points the serial leg's worst-case error is "
               f"the smaller at {np.mean(ratio < 1):.0%} of them (median {1 / np.median(ratio):.2f}x smaller)")
    text = f"""# Foot accuracy: the parallel leg against a serial leg

The report says the parallel leg places its foot more accurately than a serial leg.
Here each servo is off by up to +-{m['delta_deg']} deg (the size of a hobby servo's
deadband and gear backlash), and the foot error at a pose is the largest over the 8
corners of that box, computed exactly: the perturbed joint angles through `pmleg_fk`
(warm-started at the true pose) and `pmleg_foot`, against `pmleg_foot` at the true pose
(the linear estimate `Jf J^-1 delta` is within {np.median(run['linear']):.0%} of it at
the median point, {np.max(run['linear']):.0%} at the worst). The serial leg for
comparison (hand-written in `tests/foot_accuracy.py`): hip abduction about the forward
axis at the base origin, then hip and knee pitch, thigh = shank, the two together as
long as the parallel leg's largest foot distance from the base origin (the same
reach); the same error per joint, the same corner maximum. Both are evaluated at the
same foot points: those of random reachable task points of the parallel leg
(|psi| <= {m['tilt']} rad, sin(delta_i) > 0.02; the few points where a perturbed corner
closes no loop nearby, next to a type-2 singularity, are left out and counted).

Errors in mm, median / worst, and the medians of the horizontal and vertical parts:

| parallel leg | points | parallel total | horizontal | vertical | serial reach | serial total | horizontal | vertical | serial / parallel (median), parallel better at |
|---|---|---|---|---|---|---|---|---|---|
{chr(10).join(rows)}

The report's claim {verdict}.

Why: the tilts are the weak direction. Vertically the three servos push the platform
together (at home {h['vertical_mm_per_deg'].max():.2f} mm of foot height per degree of any one servo), but the
platform's spherical joints sit only p = {d.p * 1e3:.0f} mm from its centre, so one degree at one
servo tilts the platform by up to {h['tilt_deg_per_deg'].max():.1f} deg, and the {d.leg * 1e3:.0f} mm leg link carries
that tilt to the foot: at home one degree at one servo moves the foot by up to
{h['foot_mm_per_deg'].max():.1f} mm, and the three servos' errors add up in the tilts. At the same foot point
one degree moves the serial leg's foot by {m['serial_home'][0]:.1f} mm (abduction), {m['serial_home'][1]:.1f} mm (hip) and
{m['serial_home'][2]:.1f} mm (knee): each joint by its distance to the foot. Away from home the tilts also reach
the foot's height (the vertical medians). A wider platform or a shorter leg link buys
accuracy back (the last two rows: the same generated code with those runtime
lengths, the serial leg again of the same reach), at the cost of stroke and tilt range.

![foot error maps](foot-accuracy.png)

The parallel leg wins near the top of its stroke around the axis (the dark patch
in its maps, where the lower links stand nearly vertical and their errors barely move
the platform); everywhere else the serial leg does.

Maps: the foot points of the two vertical planes through the base axis that the
parallel leg reaches (its own exact foot inverse, `pmleg_foot_ik`; all tilts), the
worst error of each leg there, one logarithmic colour scale. Produced by `make accuracy` (`tests/foot_accuracy.py`); summary:

```json
{json.dumps(summary, indent=2)}
```
"""
    (docs / "foot-accuracy.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
