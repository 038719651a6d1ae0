"""Workspace, singularity maps and figures of merit, evaluated from the derived programs.

Pure numerics: a Model (the derived programs) and its geometry in, arrays and a
summary dict out; no files. Sampling is on fixed grids, so results are
deterministic. Used by derive.plots (figures) and by the generator's summary;
derive.plots.figures computes both from one Evaluators, which keeps the grids
they share (the foot workspace, the stroke).

Speed without changing a bit: the evaluators are the derived programs pruned to
what each measure reads, large batches run in cache-sized pieces, at many
heights with the same tilts the steps that do not depend on z are evaluated
once, a bisection drops the points whose interval no longer changes, the rays
of the usable tilt stop at their first failing sample, and the type-3 pattern
searches run in lockstep, one batch per round (tests/test_analysis.py holds
each against the plain loop).

Measures used here (docs/velocity.md):

* type 1, per limb: sin(delta_i) = sqrt(Delta_i / (A_i^2 + B_i^2)), 0 on the
  boundary of the reachable workspace (limb stretched or folded);
* type 2: det(J_x) normalised, |det(J_x D)| / prod_i |row_i(J_x D)| with
  D = diag(l1 + l2, 1, 1) so that the z column has the units of the tilt columns;
  it lies in [0, 1] and is 0 where J_x is singular;
* conditioning of J: the inverse condition number sigma_min / sigma_max of
  J D (thetadot per unit of task motion: z in units of l1 + l2, as the tilts in
  radians), in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from . import kinematics as kin
from .program import Program

#: Points per call of an evaluator: large arrays are evaluated in pieces of this
#: size (elementwise, so the values are the same; the pieces stay in cache).
CHUNK = 16384


@dataclass
class Evaluators:
    params: tuple
    span: float                  # l1 + l2 [m]
    z_home: float
    limbs: object                # x -> (Delta_1..3, R2_1..3)
    limbs_tilt: object           # (psi_x, psi_y) -> the steps of limbs that do not depend on z
    limbs_z: object              # (z, psi_x, psi_y, *limbs_tilt) -> limbs' outputs
    jx: object                   # x -> J_x (9), df/dx at fixed theta
    jac: object                  # x -> J (9), thetadot = J xdot
    foot: object                 # x -> (F (3), JF (9))
    memo: dict = field(default_factory=dict, repr=False)   # results shared by the summary and the figures


def evaluators(model) -> Evaluators:
    g = model.geometry
    prog, out = model.programs["ik"]
    prog = prog.pruned(out["Delta"] + out["R2"])
    limbs = kin.numeric(prog, out["Delta"] + out["R2"])
    limbs_tilt, limbs_z = _by_height(prog, out["Delta"] + out["R2"])
    prog, out = model.programs["jacobian"]
    jx = kin.numeric(prog.pruned(out["Jx"]), out["Jx"])
    jac = kin.numeric(prog.pruned(out["J"]), out["J"])
    prog, out = model.programs["foot_newton"]
    foot = kin.numeric(prog, out["foot"] + out["J"], inputs=kin.X)
    home = kin.numeric(model.programs["home"][0], model.programs["home"][1]["z_home"])
    params = g.params()
    return Evaluators(params, g.l1 + g.l2, float(home(params)[0]), limbs, limbs_tilt, limbs_z, jx, jac, foot)


def _by_height(prog: Program, outputs):
    """kin.numeric of ``prog`` in two stages, for many heights at the same tilts:
    the steps that do not depend on z (the trigonometry, the platform's pose,
    r_i, A_i), and the others, which take the first stage's values they read as
    inputs. The same steps on the same values: the same outputs."""
    steps = [step for blk in prog.blocks for step in blk.steps]
    on_z = {kin.z}
    for sym, expr in steps:
        if expr.free_symbols & on_z:
            on_z.add(sym)
    read = set().union(*(expr.free_symbols for sym, expr in steps if sym in on_z),
                       *(sp.sympify(o).free_symbols for o in outputs))
    carried = [sym for sym, _ in steps if sym not in on_z and sym in read]
    tilt = Program(prog.name + "_tilt", [kin.psi_x, kin.psi_y], prog.params)
    height = Program(prog.name + "_height", [kin.z, kin.psi_x, kin.psi_y] + carried, prog.params)
    tilt.block("tilt")
    height.block("height")
    for sym, expr in steps:
        (height if sym in on_z else tilt).define(sym.name, expr)
    return kin.numeric(tilt, carried), kin.numeric(height, outputs)


def _memo(ev: Evaluators, key, compute):
    if key not in ev.memo:
        ev.memo[key] = compute()
    return ev.memo[key]


def _cols(x):
    x = np.asarray(x, dtype=float)
    return x[..., 0], x[..., 1], x[..., 2]


def _call(fn, ev: Evaluators, args) -> np.ndarray:
    """fn's outputs at the points whose inputs are the 1-D arrays ``args``: shape
    (outputs, points), in pieces of CHUNK points."""
    n = len(args[0])
    with np.errstate(invalid="ignore", divide="ignore"):
        if n <= CHUNK:
            return np.array(fn(ev.params, *args))
        return np.concatenate([np.array(fn(ev.params, *(a[i:i + CHUNK] for a in args)))
                               for i in range(0, n, CHUNK)], axis=1)


def _run(fn, ev: Evaluators, x) -> np.ndarray:
    """fn's outputs at the points x (..., 3): shape (outputs, ...)."""
    x = np.asarray(x, dtype=float)
    r = _call(fn, ev, _cols(x.reshape(-1, 3)))
    return r.reshape((r.shape[0],) + x.shape[:-1])


def _sin_delta(r) -> np.ndarray:
    """sin_delta from the limbs' outputs (Delta_1..3, R2_1..3)."""
    D, R2 = r[:3], r[3:]
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.sqrt(D / R2).min(axis=0)
    return np.where(np.all(D >= 0, axis=0), s, np.nan)


def sin_delta(ev: Evaluators, x) -> np.ndarray:
    """min_i sin(delta_i); NaN where some Delta_i < 0 (unreachable)."""
    return _sin_delta(_run(ev.limbs, ev, x))


def reachable(ev: Evaluators, x) -> np.ndarray:
    return ~np.isnan(sin_delta(ev, x))


def type2_measure(ev: Evaluators, x) -> np.ndarray:
    Jx = _run(ev.jx, ev, x).reshape((3, 3) + np.shape(x)[:-1])
    Jx[:, 0] *= ev.span
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.abs(_det3(Jx)) / np.prod(np.sqrt((Jx ** 2).sum(axis=1)), axis=0)


def _det3(M):
    return (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]) - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
            + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))


def inverse_condition(ev: Evaluators, x) -> np.ndarray:
    J = _run(ev.jac, ev, x).reshape(3, 3, -1).transpose(2, 0, 1).copy()
    J[:, :, 0] *= ev.span
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, -1] / s[:, 0]


def _bisect_z(ev: Evaluators, z_in, z_out, px, py, iters):
    """Vectorised bisection in z at fixed tilts between an inside and an outside
    height: the last reachable midpoint of ``iters`` halvings. A point whose
    interval stops changing (the midpoint rounds to an end) keeps it for every
    further halving, so it leaves the batch: the result is that of all ``iters``.
    The steps of the limbs that do not depend on z are evaluated once."""
    lo, hi = np.array(z_in, dtype=float), np.array(z_out, dtype=float)
    px, py = np.broadcast_to(px, lo.shape).astype(float), np.broadcast_to(py, lo.shape).astype(float)
    act = np.arange(lo.size)
    if not lo.size:
        return lo
    fixed = [px, py, *_call(ev.limbs_tilt, ev, [px, py])]        # the active points' values that z does not change
    for _ in range(iters):
        l, h = lo[act], hi[act]
        mid = 0.5 * (l + h)
        ok = ~np.isnan(_sin_delta(_call(ev.limbs_z, ev, [mid, *fixed])))
        nl, nh = np.where(ok, mid, l), np.where(ok, h, mid)
        lo[act], hi[act] = nl, nh
        keep = (nl != l) | (nh != h)
        if not keep.all():
            act, fixed = act[keep], [a[keep] for a in fixed]
            if not act.size:
                break
    return lo


def stroke(ev: Evaluators):
    """Untilted vertical stroke [m]: the reachable z interval around the home pose."""
    def compute():
        zh = np.full(2, ev.z_home)
        deep, high = _bisect_z(ev, zh, np.array([ev.z_home - 2 * ev.span, 0.0]), 0.0, 0.0, 50)
        return float(deep), float(high)
    return _memo(ev, "stroke", compute)


def max_tilt(ev: Evaluators, z: float, directions: int = 360, steps: int = 1550, block: int = 50):
    """Usable tilt at height z along each tilt direction: the largest |psi| such
    that the whole ray from the untilted pose to it stays reachable and clear of
    singularities (min_i sin(delta_i) >= 0.02 and the type-2 measure >= 1e-3),
    sampled every 1 mrad up to 1.55 rad. Limb closure alone allows nearly 90
    degrees at mid-stroke, through singular and useless poses.

    Every sample of a ray up to its first bad one is evaluated (a thin bad band
    is not skipped); the rays are walked outward ``block`` samples at a time and
    a ray leaves once it has failed, so the samples beyond are not evaluated."""
    phi = np.linspace(0, 2 * np.pi, directions, endpoint=False)
    t = np.linspace(0.0, 1.55, steps + 1)
    c, s = np.cos(phi), np.sin(phi)
    first_bad = np.full(directions, steps)
    alive = np.arange(directions)
    for k0 in range(0, steps + 1, block):
        if not alive.size:
            break
        T = t[k0:k0 + block, None]
        x = np.stack(np.broadcast_arrays(z, T * c[alive], T * s[alive]), axis=-1)
        with np.errstate(invalid="ignore"):
            good = sin_delta(ev, x) >= 0.02
            good[good] = type2_measure(ev, x[good]) >= 1e-3
        bad = ~good.all(axis=0)
        first_bad[alive[bad]] = k0 + np.argmin(good[:, bad], axis=0)
        alive = alive[~bad]
    return phi, t[np.maximum(first_bad - 1, 0)]


def _task_axes(ev: Evaluators, nz, nt, tilt):
    """Heights (cell centres, platform below the base) and tilts of the task grid, and its cell volume."""
    zs = np.linspace(-2 * ev.span, 0.0, nz + 1)[:-1] + ev.span / nz
    ts = np.linspace(-tilt, tilt, nt)
    return zs, ts, (zs[1] - zs[0]) * (ts[1] - ts[0]) ** 2


def task_grid(ev: Evaluators, nz=120, nt=81, tilt=1.2):
    zs, ts, cell = _task_axes(ev, nz, nt, tilt)
    Z, PX, PY = np.meshgrid(zs, ts, ts, indexing="ij")
    return np.stack([Z, PX, PY], axis=-1), cell


def foot_workspace(ev: Evaluators, nz=120, nt=101, tilt=1.0):
    """Reachable task grid points (platform below the base, |psi| <= tilt), their
    foot positions, and the volume [m^3] of their image, sum |det dF/dx| dV over
    the reachable task cells. For |psi| <= 1 rad the foot map is one-to-one
    (det dF/dx keeps its sign; it folds only beyond about 1.29 rad). Computed
    once per evaluators (the summary's volume and the workspace figure)."""
    def compute():
        zs, ts, cell = _task_axes(ev, nz, nt, tilt)        # task_grid's points, one height at a time
        PX, PY = (a.ravel() for a in np.meshgrid(ts, ts, indexing="ij"))
        fixed = [PX, PY, *_call(ev.limbs_tilt, ev, [PX, PY])]       # the same tilts at every height
        xr = []
        for zv in zs:
            Z = np.full_like(PX, zv)
            ok = ~np.isnan(_sin_delta(_call(ev.limbs_z, ev, [Z, *fixed])))
            xr.append(np.stack([Z[ok], PX[ok], PY[ok]], axis=-1))
        xr = np.concatenate(xr)
        r = _run(ev.foot, ev, xr)
        F, JF = r[:3].T, r[3:12].reshape(3, 3, -1)
        volume = float(np.abs(_det3(JF)).sum() * cell)
        return xr, F, volume
    return _memo(ev, ("foot_workspace", nz, nt, tilt), compute)


def boundary_surface(ev: Evaluators, n=61, tilt=1.0):
    """For each (psi_x, psi_y) on an n x n grid: the deep and the high end of the
    reachable z interval through the home height (the type-1 surface), NaN where
    the home height itself is unreachable at that tilt."""
    ts = np.linspace(-tilt, tilt, n)
    PX, PY = np.meshgrid(ts, ts, indexing="ij")
    px, py = PX.ravel(), PY.ravel()
    zh = np.full(px.shape, ev.z_home)
    k = reachable(ev, np.stack([zh, px, py], axis=-1))
    deep, high = np.full(px.shape, np.nan), np.full(px.shape, np.nan)
    deep[k] = _bisect_z(ev, zh[k], zh[k] - 2 * ev.span, px[k], py[k], 50)
    high[k] = _bisect_z(ev, zh[k], np.zeros(k.sum()), px[k], py[k], 50)
    return ts, deep.reshape(n, n), high.reshape(n, n)


def _on_surface(ev: Evaluators, px, py, deep, iters=60):
    """Points on the type-1 surface through the home height at the tilts (px, py),
    at its deep (``deep`` true) or high end, and their type-2 measure (inf where
    the home height is unreachable at that tilt: no surface through home)."""
    zh = np.full(px.shape, ev.z_home)
    inside = reachable(ev, np.stack([zh, px, py], axis=-1))
    target = np.where(deep, zh - 2 * ev.span, 0.0)
    z = zh.copy()
    z[inside] = _bisect_z(ev, zh[inside], target[inside], px[inside], py[inside], iters)
    x = np.stack([z, px, py], axis=-1)
    m = np.full(px.shape, np.inf)
    m[inside] = type2_measure(ev, x[inside])
    return x, np.where(np.isfinite(m), m, np.inf)


def type3_search(ev: Evaluators, n=121, tilt=1.0, iters=60):
    """Look for type-3 configurations (type 1 and type 2 at once): walk the whole
    type-1 surface (both ends of the reachable z interval for every tilt on an
    n x n grid) and take the smallest normalised |det J_x| there; then refine the
    best few by a local pattern search on the surface."""
    return type3_searches(ev, [(n, tilt)], iters)[0]


def type3_searches(ev: Evaluators, grids, iters=60) -> list:
    """type3_search for each (n, tilt) of ``grids``, all evaluated together: the
    surface points of every grid in one batch, then the pattern searches (five
    per end and grid) in lockstep, each round's candidates of all of them in one
    batch. Each search takes the same steps as it would alone."""
    px, py, deep, group = [], [], [], []               # group: (grid, end) of each surface point
    for g, (n, tilt) in enumerate(grids):
        ts = np.linspace(-tilt, tilt, n)
        PX, PY = np.meshgrid(ts, ts, indexing="ij")
        for j, end in enumerate((True, False)):
            px.append(PX.ravel())
            py.append(PY.ravel())
            deep.append(np.full(n * n, end))
            group.append(np.full(n * n, 2 * g + j))
    px, py, deep, group = (np.concatenate(a) for a in (px, py, deep, group))
    x, m = _on_surface(ev, px, py, deep, iters)
    searches = []            # [grid, current point, its measure, step, tilt, deep end]
    for g, (n, tilt) in enumerate(grids):
        ts = np.linspace(-tilt, tilt, n)
        for j, end in enumerate((True, False)):
            sel = np.flatnonzero(group == 2 * g + j)
            searches += [[g, x[k], m[k], ts[1] - ts[0], tilt, end] for k in sel[np.argsort(m[sel])[:5]]]
    while True:
        live = [s for s in searches if s[3] > 1e-6]
        if not live:
            break
        cand = np.concatenate([np.clip([[cur[1] + dx, cur[2] + dy] for dx in (-step, 0, step)
                                        for dy in (-step, 0, step)], -tilt, tilt) for _, cur, _, step, tilt, _ in live])
        xs, ms = _on_surface(ev, cand[:, 0], cand[:, 1], np.repeat([s[5] for s in live], 9), iters)
        for i, s in enumerate(live):
            k = 9 * i + int(np.argmin(ms[9 * i:9 * i + 9]))
            if ms[k] < s[2]:
                s[1], s[2] = xs[k], ms[k]
            else:
                s[3] /= 2
    out = []
    for g in range(len(grids)):
        cm, cur = min(((s[2], s[1]) for s in searches if s[0] == g), key=lambda t: t[0])
        out.append({"min_type2_on_type1": float(cm), "at_x": [float(v) for v in cur],
                    "sin_delta_there": float(sin_delta(ev, cur[None])[0])})
    return out


def summary(model, ev: Evaluators | None = None) -> dict:
    """Figures of merit of one geometry (SI units). ``ev``: evaluators to share
    with the figures (derive.plots.figures), made here if not given."""
    ev = ev or evaluators(model)
    deep, high = stroke(ev)
    _, tilts = max_tilt(ev, 0.5 * (deep + high))
    _, _, volume = foot_workspace(ev)
    # the standard working box: +-0.1 (l1 + l2) around mid-stroke, |psi| <= 0.3 rad
    zs = 0.5 * (deep + high) + np.linspace(-0.1, 0.1, 21) * ev.span
    ts = np.linspace(-0.3, 0.3, 21)
    box = np.stack(np.meshgrid(zs, ts, ts, indexing="ij"), axis=-1).reshape(-1, 3)
    ok = reachable(ev, box)
    inv_cond = inverse_condition(ev, box[ok])
    t3, t3_small = type3_searches(ev, [(121, 1.0), (61, 0.5)])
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
