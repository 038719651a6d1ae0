"""Workspace, singularity maps and figures of merit, evaluated from the derived programs.

Pure numerics: a Model (the derived programs) and its geometry in, arrays and a
summary dict out; no files. Sampling is on fixed grids, so results are
deterministic. Used by derive.plots (figures) and by the generator's summary.

Measures used here (docs/velocity.md):

* type 1, per limb: sin(delta_i) = sqrt(Delta_i / (A_i^2 + B_i^2)), 0 on the
  boundary of the reachable workspace (limb stretched or folded);
* type 2: det(J_x) normalised, |det(J_x D)| / prod_i |row_i(J_x D)| with
  D = diag(l1 + l2, 1, 1) so that the z column has the units of the tilt columns;
  it lies in [0, 1] and is 0 where J_x is singular;
* conditioning of J: the inverse condition number sigma_min / sigma_max of
  J D^-1 (thetadot per radian-equivalent of task motion), in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kinematics as kin


@dataclass
class Evaluators:
    params: tuple
    span: float                  # l1 + l2 [m]
    z_home: float
    limbs: object                # x -> (Delta_1..3, R2_1..3)
    jac: object                  # x -> (E, R2, Delta, J (9), Jx (9), det_Jx)
    foot: object                 # x -> (F (3), JF (9))


def evaluators(model) -> Evaluators:
    g = model.geometry
    prog, out = model.programs["ik"]
    limbs = kin.numeric(prog.pruned(out["Delta"] + out["R2"]), out["Delta"] + out["R2"])
    prog, out = model.programs["jacobian"]
    keys = out["E"] + out["R2"] + out["Delta"] + out["J"] + out["Jx"] + out["det_Jx"]
    jac = kin.numeric(prog, keys)
    prog, out = model.programs["foot_newton"]
    foot = kin.numeric(prog, out["foot"] + out["J"], inputs=kin.X)
    home = kin.numeric(model.programs["home"][0], model.programs["home"][1]["z_home"])
    params = g.params()
    return Evaluators(params, g.l1 + g.l2, float(home(params)[0]), limbs, jac, foot)


def _cols(x):
    x = np.asarray(x, dtype=float)
    return x[..., 0], x[..., 1], x[..., 2]


def sin_delta(ev: Evaluators, x) -> np.ndarray:
    """min_i sin(delta_i); NaN where some Delta_i < 0 (unreachable)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.array(ev.limbs(ev.params, *_cols(x)))
        D, R2 = r[:3], r[3:]
        s = np.sqrt(D / R2).min(axis=0)
    return np.where(np.all(D >= 0, axis=0), s, np.nan)


def reachable(ev: Evaluators, x) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return ~np.isnan(sin_delta(ev, x))


def type2_measure(ev: Evaluators, x) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.array(ev.jac(ev.params, *_cols(x)))
    Jx = r[18:27].reshape(3, 3, -1).copy()
    Jx[:, 0, :] *= ev.span
    return np.abs(_det3(Jx)) / np.prod(np.sqrt((Jx ** 2).sum(axis=1)), axis=0)


def _det3(M):
    return (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]) - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
            + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))


def inverse_condition(ev: Evaluators, x) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.array(ev.jac(ev.params, *_cols(x)))
    J = r[9:18].reshape(3, 3, -1).transpose(2, 0, 1).copy()
    J[:, :, 0] /= ev.span
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, -1] / s[:, 0]


def _bisect(ok_fn, inside, outside, iters=50):
    """Vectorised bisection between an inside and an outside parameter value."""
    lo, hi = np.array(inside, dtype=float), np.array(outside, dtype=float)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        ok = ok_fn(mid)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return lo


def stroke(ev: Evaluators):
    """Untilted vertical stroke [m]: the reachable z interval around the home pose."""
    def ok(zv):
        return reachable(ev, np.stack([zv, 0 * zv, 0 * zv], axis=-1))
    zh = np.array([ev.z_home])
    deep = _bisect(ok, zh, zh - 2 * ev.span)[0]
    high = _bisect(ok, zh, np.array([0.0]))[0]
    return deep, high


def max_tilt(ev: Evaluators, z: float, directions: int = 360, steps: int = 1550):
    """Usable tilt at height z along each tilt direction: the largest |psi| such
    that the whole ray from the untilted pose to it stays reachable and clear of
    singularities (min_i sin(delta_i) >= 0.02 and the type-2 measure >= 1e-3),
    sampled every 1 mrad up to 1.55 rad. Limb closure alone allows nearly 90
    degrees at mid-stroke, through singular and useless poses."""
    phi = np.linspace(0, 2 * np.pi, directions, endpoint=False)
    t = np.linspace(0.0, 1.55, steps + 1)
    T, P = np.meshgrid(t, phi, indexing="ij")
    x = np.stack([np.full_like(T, z), T * np.cos(P), T * np.sin(P)], axis=-1).reshape(-1, 3)
    with np.errstate(invalid="ignore"):
        good = (sin_delta(ev, x) >= 0.02) & (type2_measure(ev, x) >= 1e-3)
    good = good.reshape(T.shape)
    first_bad = np.where(good.all(axis=0), steps, np.argmin(good, axis=0))
    return phi, t[np.maximum(first_bad - 1, 0)]


def task_grid(ev: Evaluators, nz=120, nt=81, tilt=1.2):
    zs = np.linspace(-2 * ev.span, 0.0, nz + 1)[:-1] + ev.span / nz
    ts = np.linspace(-tilt, tilt, nt)
    Z, PX, PY = np.meshgrid(zs, ts, ts, indexing="ij")
    return np.stack([Z, PX, PY], axis=-1), (zs[1] - zs[0]) * (ts[1] - ts[0]) ** 2


def foot_workspace(ev: Evaluators, nz=120, nt=101, tilt=1.0):
    """Reachable task grid points (platform below the base, |psi| <= tilt), their
    foot positions, and the volume [m^3] of their image, sum |det dF/dx| dV over
    the reachable task cells. For |psi| <= 1 rad the foot map is one-to-one
    (det dF/dx keeps its sign; it folds only beyond about 1.29 rad)."""
    grid, cell = task_grid(ev, nz, nt, tilt)
    x = grid.reshape(-1, 3)
    ok = reachable(ev, x)
    xr = x[ok]
    r = np.array(ev.foot(ev.params, *_cols(xr)))
    F, JF = r[:3].T, r[3:12].reshape(3, 3, -1)
    volume = float(np.abs(_det3(JF)).sum() * cell)
    return xr, F, volume


def boundary_surface(ev: Evaluators, n=61, tilt=1.0):
    """For each (psi_x, psi_y) on an n x n grid: the deep and the high end of the
    reachable z interval through the home height (the type-1 surface), NaN where
    the home height itself is unreachable at that tilt."""
    ts = np.linspace(-tilt, tilt, n)
    PX, PY = np.meshgrid(ts, ts, indexing="ij")
    px, py = PX.ravel(), PY.ravel()
    zh = np.full(px.shape, ev.z_home)
    inside = reachable(ev, np.stack([zh, px, py], axis=-1))

    def ok(zv):
        return reachable(ev, np.stack([zv, px, py], axis=-1))
    deep = _bisect(ok, zh, zh - 2 * ev.span)
    high = _bisect(ok, zh, np.zeros_like(zh))
    deep[~inside] = np.nan
    high[~inside] = np.nan
    return ts, deep.reshape(n, n), high.reshape(n, n)


def type3_search(ev: Evaluators, n=121, tilt=1.0, iters=60):
    """Look for type-3 configurations (type 1 and type 2 at once): walk the whole
    type-1 surface (both ends of the reachable z interval for every tilt on an
    n x n grid) and take the smallest normalised |det J_x| there; then refine the
    best few by a local pattern search on the surface."""
    ts = np.linspace(-tilt, tilt, n)
    PX, PY = np.meshgrid(ts, ts, indexing="ij")
    px, py = PX.ravel(), PY.ravel()

    def on_surface(px, py, end):
        zh = np.full(px.shape, ev.z_home)
        inside = reachable(ev, np.stack([zh, px, py], axis=-1))
        target = zh - 2 * ev.span if end == "deep" else np.zeros_like(zh)
        z = _bisect(lambda zv: reachable(ev, np.stack([zv, px, py], axis=-1)), zh, target, iters=60)
        x = np.stack([z, px, py], axis=-1)
        m = type2_measure(ev, x)
        return x, np.where(inside & np.isfinite(m), m, np.inf)

    best = []
    for end in ("deep", "high"):
        x, m = on_surface(px, py, end)
        for k in np.argsort(m)[:5]:
            best.append((m[k], x[k], end))
    refined = []
    for m0, x0, end in best:
        step = ts[1] - ts[0]
        cur, cm = x0, m0
        while step > 1e-6:
            cand = np.clip([[cur[1] + dx, cur[2] + dy] for dx in (-step, 0, step) for dy in (-step, 0, step)],
                           -tilt, tilt)
            xs, ms = on_surface(cand[:, 0], cand[:, 1], end)
            k = int(np.argmin(ms))
            if ms[k] < cm:
                cur, cm = xs[k], ms[k]
            else:
                step /= 2
        refined.append((cm, cur))
    cm, cur = min(refined, key=lambda t: t[0])
    return {"min_type2_on_type1": float(cm), "at_x": [float(v) for v in cur],
            "sin_delta_there": float(sin_delta(ev, cur[None])[0])}


def summary(model) -> dict:
    """Figures of merit of one geometry (SI units)."""
    ev = evaluators(model)
    deep, high = stroke(ev)
    _, tilts = max_tilt(ev, 0.5 * (deep + high))
    _, _, volume = foot_workspace(ev)
    # the standard working box: +-0.1 (l1 + l2) around mid-stroke, |psi| <= 0.3 rad
    zs = 0.5 * (deep + high) + np.linspace(-0.1, 0.1, 21) * ev.span
    ts = np.linspace(-0.3, 0.3, 21)
    box = np.stack(np.meshgrid(zs, ts, ts, indexing="ij"), axis=-1).reshape(-1, 3)
    ok = reachable(ev, box)
    inv_cond = inverse_condition(ev, box[ok])
    t3 = type3_search(ev)
    t3_small = type3_search(ev, n=61, tilt=0.5)
    return {
        "vertical_stroke_m": float(high - deep),
        "stroke_range_z_m": [float(deep), float(high)],
        "max_tilt_at_mid_stroke_rad": {"all_directions": float(tilts.min()), "best_direction": float(tilts.max())},
        "foot_workspace_volume_m3": volume,
        "foot_workspace_tilt_limit_rad": 1.0,
        "working_box": {"z_m": [float(zs[0]), float(zs[-1])], "tilt_rad": 0.3, "reachable_fraction": float(ok.mean()),
                        "min_inverse_condition_of_J": float(inv_cond.min())},
        "type3_search": {"tilt_up_to_1.0_rad": t3, "tilt_up_to_0.5_rad": t3_small},
    }
