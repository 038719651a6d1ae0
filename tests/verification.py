"""The verification of a generated folder, for its own geometry: every declared
function (manifest.json) in C double, C float and CasADi, against the hand-written
references of tests/reference/ and against physics.

`make generate` runs it on the folder it is about to write (and writes nothing if
it fails); the test suite runs it for legs of many sizes, mass distributions and
layouts, and checks that it fails on wrong code. Each check returns its figure, its
bound and the gates that must also hold (statuses, outputs untouched on error). A
check is built so that it fails only wrong code, for any leg:

* everything is in the leg's own units (workspace.Units: l1 + l2, the moving mass,
  sqrt((l1 + l2) / g)): the sampled states, the difference steps, the errors;
* each point's bound follows the conditioning of what is checked there, measured as
  the double build's sensitivity to float-sized rounding (Context.sensitivity):
  double and CasADi meet their reference's precision, raised in proportion to the
  conditioning where the reference's differences lose accuracy; float meets its
  goal, or 100 times the sensitivity, and points where that passes 1e-3 are reported
  as ill-conditioned, not judged (judged; docs/accuracy.md);
* derivatives are compared with differences of the reference in long double
  (eps 1e-19), with a step chosen per point from its distance to the type-1
  boundary (the IK behaves like the square root of that distance) and one
  Richardson step, so they stay exact where J is badly conditioned;
* the forward kinematics is judged within its assembly mode: from a guess near
  the true pose it must return that pose (or another root as near); from the home
  pose any result that closes the loops at the given theta is right (home may
  reach another mode, which is counted and printed, not failed);
* the float build gets the float-rounded inputs, and the reference (or the double
  build) is evaluated at those same inputs, so only its own arithmetic is measured.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tests import workspace
from tests.pmleg_c import E_INPUT, E_SINGULAR, E_UNREACHABLE, OK, PmlegC, manifest
from tests.reference import dynamics as rdyn
from tests.reference import kinematics as ref
from tests.reference import robot as rrobot

BACKENDS = ("double", "float", "casadi")
HEAD = {"double": "C double", "float": "C float", "casadi": "CasADi"}
EPS_F = float(np.finfo(np.float32).eps)
SENTINEL = -12345.0


# --- derivatives of the reference ------------------------------------------------------------
def type1_distance(G, x) -> np.ndarray:
    """min_i Delta_i / (A_i^2 + B_i^2) = sin^2(delta_i): 0 on the type-1 boundary."""
    A, B, C, D = ref.limb_terms(G, x)
    return np.min(D / (A * A + B * B), axis=1)


def adaptive(estimate, h0, levels: int = 8) -> np.ndarray:
    """A difference quotient with its step chosen per point: Richardson-extrapolated
    estimates R_j = (4 E(h_j / 2) - E(h_j)) / 3 for h_j = h0 / 2^j, j = 0 .. levels,
    and of each point the R_j where two successive ones agree best (large steps
    lose to truncation, small ones to rounding; the best step lies between, and
    shrinks near a singularity). ``estimate(h)``: (N, m) for steps h (N,)."""
    h0 = np.asarray(h0, dtype=np.longdouble)
    E = [estimate(h0 / 2 ** j) for j in range(levels + 2)]
    R = np.stack([(4 * E[j + 1] - E[j]) / 3 for j in range(levels + 1)])
    with np.errstate(invalid="ignore"):
        diff = np.abs(np.diff(R, axis=0)).reshape(levels, R.shape[1], -1).max(axis=2)
    best = np.argmin(np.where(np.isfinite(diff), diff, np.inf), axis=0)
    return R[best + 1, np.arange(R.shape[1])].astype(float)


def jacobian_ld(fun, x, unit, h0: float = 1e-5, levels: int = 7) -> np.ndarray:
    """d fun / dx, (N, m, 3): central differences of fun in long double (eps 1e-19),
    the step chosen per point (adaptive) from h0 in the units of x (``unit``, the
    unit of each coordinate: Units.task)."""
    X = np.asarray(x, dtype=np.longdouble)
    cols = []
    for k in range(3):
        d = np.zeros(3, dtype=np.longdouble)
        d[k] = unit[k]

        def central(s, d=d):
            s = s[:, None]
            return (np.asarray(fun(X + s * d), dtype=np.longdouble) - np.asarray(fun(X - s * d), dtype=np.longdouble)) \
                / (2 * s)
        cols.append(adaptive(central, np.full(len(X), h0), levels) / unit[k])
    return np.stack(cols, axis=2)


def motion_time(xd, xdd, u: workspace.Units) -> np.ndarray:
    """Per state, a time over which the motion x + xd t + xdd t^2/2 moves the leg by
    about one unit (of length, or a radian): the leg's time unit, shorter for fast
    motions."""
    speed = np.abs(xd / u.rate).max(axis=1) + np.sqrt(np.abs(xdd / u.acceleration).max(axis=1))
    return u.time / np.maximum(1.0, speed)


def trajectory_ld(fun, x, xd, xdd, u: workspace.Units, h0: float = 1e-3, levels: int = 8) \
        -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives at t = 0 of fun(x + xd t + xdd t^2/2): central
    differences in long double, the step chosen per point (adaptive), starting from
    h0 times the motion's time (motion_time)."""
    X0, V, A = (np.asarray(a, dtype=np.longdouble) for a in (x, xd, xdd))

    def f(t):
        t = np.asarray(t, dtype=np.longdouble)[:, None]
        return np.asarray(fun(X0 + V * t + A * t * t / 2), dtype=np.longdouble)
    f0 = f(np.zeros(len(X0)))
    h = h0 * motion_time(xd, xdd, u)
    v = adaptive(lambda s: (f(s) - f(-s)) / (2 * s[:, None]), h, levels)
    a = adaptive(lambda s: (f(s) - 2 * f0 + f(-s)) / (s * s)[:, None], h, levels)
    return v, a


def rel(a, b, floor: float = 1e-300) -> np.ndarray:
    """Per point: the largest entry error over the largest reference entry (or over
    ``floor``, the quantity's unit times a small number, where the reference can vanish:
    no relative figure divides by zero)."""
    a, b = (np.asarray(v, dtype=float).reshape(len(v), -1) for v in (a, b))
    return np.abs(a - b).max(axis=1) / np.maximum(np.abs(b).max(axis=1), floor)


def wrapped(a, b) -> np.ndarray:
    """Angle differences wrapped to (-pi, pi]."""
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


# --- backends ----------------------------------------------------------------------------------
def struct_values(man: dict, params: dict) -> dict:
    """The geometry struct's fields (``ip`` a list) from runtime values by their
    names in the runtime vector (manifest.json geometry.params)."""
    return {f["field"]: params[f["entries"][0]] if f["size"] == 1 else [params[e] for e in f["entries"]]
            for f in man["struct"]}


class CBackend:
    """The C library of one build, called over arrays (tests.pmleg_c); ``build``: its
    compilation started earlier (tests.pmleg_c.start_library); ``params``: runtime
    values of another leg of the same layout (default: the folder's own)."""

    def __init__(self, gen_dir: Path, scalar: str, source: Path | None = None, build=None, params=None):
        self.kind = scalar
        self.lib = PmlegC(gen_dir, scalar, source, build)
        self.g = self.lib.default if params is None else self.lib.geometry(**struct_values(self.lib.manifest, params))

    def geometry(self, **changes):
        """A copy of this backend's geometry struct with some fields changed."""
        values = {f: (list(v) if hasattr(v, "__len__") else v)
                  for f in (fd["field"] for fd in self.lib.manifest["struct"]) for v in [getattr(self.g, f)]}
        return self.lib.geometry(**(values | changes))

    def seen(self, a):
        """An input as this build sees it (rounded to float for the float build)."""
        return None if a is None else np.asarray(a, dtype=self.lib.dtype).astype(np.float64)

    def has(self, name: str) -> bool:
        return f"pmleg_{name}" in self.lib.functions

    def call(self, name: str, *inputs, g=None, fill=np.nan):
        """(statuses, outputs) of pmleg_<name> over the rows of the inputs."""
        f = self.lib.functions[f"pmleg_{name}"]
        return self.lib.run(f"pmleg_{name}", self.g if g is None else g, list(inputs),
                            [a["size"] for a in f["outputs"]], fill=fill)


class CasadiBackend:
    """The CasADi functions, mapped over the rows; a row whose outputs are not all
    finite has status E_SINGULAR (CasADi's functions have no statuses: they mark a
    failure by NaN)."""

    kind = "casadi"

    def __init__(self, gen_dir: Path, man: dict, params=None):
        import casadi as ca
        self.ca = ca
        self.params = np.array(list((params or man["geometry"]["params"]).values()))
        self.functions = {f["name"]: f for f in man["functions"] if f["casadi"]}
        self.gen_dir = Path(gen_dir)
        self.loaded, self.mapped = {}, {}

    def seen(self, a):
        return None if a is None else np.asarray(a, dtype=float)

    def has(self, name: str) -> bool:
        return name in self.functions

    def function(self, name):
        if name not in self.loaded:
            self.loaded[name] = self.ca.Function.load(str(self.gen_dir / self.functions[name]["casadi"]))
        return self.loaded[name]

    def call(self, name: str, *inputs, params=None, fill=np.nan):
        f = self.function(name)
        params = self.params if params is None else np.asarray(params, dtype=float)
        inputs = [np.atleast_2d(np.asarray(a, dtype=float)) for a in inputs]
        n = inputs[0].shape[0]
        if (name, n) not in self.mapped:
            self.mapped[name, n] = f.map(n)
        res = self.mapped[name, n](np.tile(params[:, None], (1, n)), *[a.T for a in inputs])
        res = [np.array(r).T for r in (res if isinstance(res, tuple) else (res,))]
        good = np.all([np.all(np.isfinite(r), axis=1) for r in res], axis=0)
        status = np.where(good, OK, E_SINGULAR)
        return status, [np.where(good[:, None], r, fill) for r in res]


# --- results -----------------------------------------------------------------------------------
@dataclass
class Cell:
    """One check's figure on one backend: the error ``value`` against its ``bound`` (of
    the point where the error is largest against its own bound, for the checks whose
    bound follows the conditioning of each point), and gates that must also hold."""

    value: float
    bound: float
    gates: list = field(default_factory=list)      # (what, ok, detail)
    info: str = ""

    @property
    def ok(self) -> bool:
        return bool(np.isfinite(self.value) and self.value <= self.bound and all(g[1] for g in self.gates))

    def text(self) -> str:
        return f"{self.value:.1e} <= {self.bound:.0e}" if self.bound else f"{self.value:.1e} == 0"


@dataclass
class Row:
    function: str
    check: str
    cells: dict
    info: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.cells.values())


class Context:
    """The points, references and backends of one generated folder; ``values``: runtime
    values (manifest.json geometry.params names) of another leg of the folder's layout,
    checked with the same libraries (the limb and platform angles are the only
    structural values: the folder's code serves every leg of its layout)."""

    def __init__(self, gen_dir, n: int = 10_000, n_dyn: int = 600, seed: int = 20261213,
                 backends: dict | None = None, builds: dict | None = None, values: dict | None = None):
        self.gen_dir = Path(gen_dir)
        self.manifest = manifest(gen_dir)
        prm = dict(self.manifest["geometry"]["params"]) | dict(values or {})
        if values:
            unknown = set(values) - set(self.manifest["geometry"]["params"])
            if unknown:
                raise KeyError(f"not runtime values of this folder: {sorted(unknown)}")
        self.params = prm
        #: the folder's robot file (mounts), which belongs to its own leg only
        self.robot = self.manifest.get("robot") if values is None else None
        geo = self.manifest["geometry"]
        self.G = ref.Geometry.from_values(prm["b"], prm["p"], prm["l1"], prm["l2"], prm["leg"],
                                          geo["limb_angles_deg"], geo["platform_angles_deg"])
        self.M = rdyn.Masses.from_values(prm["m1"], prm["m2"], prm["mp"], prm["d1"], prm["d2"], prm["dp"],
                                         prm["i1"], prm["i2"], [prm["ip_xx"], prm["ip_yy"], prm["ip_zz"]], prm["g"])
        self.span = self.G.l1 + self.G.l2
        self.units = workspace.Units.of(prm)
        #: no mass and no inertia anywhere: the forward dynamics is undefined (it refuses)
        self.without_mass = not any(prm[k] for k in ("m1", "m2", "mp", "i1", "i2", "ip_xx", "ip_yy", "ip_zz"))
        self.x = workspace.reachable(self.G, n, seed)
        self.x_far = workspace.unreachable(self.G, max(n // 10, 100), seed + 1)
        self.x_fk = workspace.reachable(self.G, n // 5, seed + 2, tilt=0.5)
        # derivatives and dynamics: points with sin(delta_i) > 0.02 (4e-4 in Delta / (A^2 + B^2))
        self.x_d = workspace.reachable(self.G, n // 10, seed + 3, margin=4e-4)
        rng = np.random.default_rng(seed + 4)
        m = n_dyn
        xs = workspace.reachable(self.G, m, seed + 5, margin=4e-4)
        self.state = (xs, *workspace.running(xs, rng, self.units))
        builds = builds or {}
        own = None if values is None else prm
        self.backends = backends if backends is not None else {
            "double": CBackend(self.gen_dir, "double", build=builds.get("double"), params=own),
            "float": CBackend(self.gen_dir, "float", build=builds.get("float"), params=own),
            "casadi": CasadiBackend(self.gen_dir, self.manifest, params=own)}
        self.cache: dict = {}

    def cached(self, key, make):
        if key not in self.cache:
            self.cache[key] = make()
        return self.cache[key]

    def cond(self, x) -> np.ndarray:
        """cond(J D), D = diag(l1 + l2, 1, 1) (joint rates per unit of task motion: z
        in units of l1 + l2), of the double build's J (verified against the reference
        in the same run); inf where it refuses."""
        st, (J,) = self.backends["double"].call("jacobian", x)
        J = np.where(np.isfinite(J), J, 0.0).reshape(-1, 3, 3) * self.units.task
        s = np.linalg.svd(J, compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(st == OK, s[:, 0] / s[:, -1], np.inf)

    def perturbed_geometry(self, rng, values=None):
        """The double build's geometry (with ``values`` changed) with every value changed
        by a random relative EPS_F (the rounding the float build's struct carries)."""
        dbl = self.backends["double"]
        lib = dbl.lib
        base = dbl.geometry(**(values or {}))
        out = {}
        for f in self.manifest["struct"]:
            v = np.array(getattr(base, f["field"]) if f["size"] == 1 else list(getattr(base, f["field"])))
            v = v * (1 + EPS_F * rng.choice([-1.0, 1.0], v.shape))
            out[f["field"]] = float(v) if f["size"] == 1 else list(v)
        return lib.geometry(**out)

    def sensitivity(self, name, inputs, metric, values=None, g=None, trials: int = 3, seed: int = 77) -> np.ndarray:
        """Per point, how far float-sized rounding moves pmleg_<name>'s outputs: the largest
        ``metric(outputs, unperturbed outputs)`` of the double build over ``trials`` random
        relative perturbations of EPS_F of every input and every geometry value (inf
        where a perturbed call refuses). The error a right float build makes at a point
        is of this size times a modest factor (its own rounding inside the computation
        adds to its inputs' and parameters'), whatever the leg. ``values``: geometry
        values changed from the folder's (massless: the statics); ``g``: a fixed struct
        instead of the perturbed geometry (the robot of pmleg_body_ik). A function with no
        C twin (passive_rates, energy) is measured on the CasADi functions."""
        key = ("sensitivity", name, metric, trials, repr(values), g is None) + tuple(a.tobytes() for a in inputs)
        if key in self.cache:
            return self.cache[key]
        dbl = self.backends["double"]
        if dbl.has(name):
            def evaluate(ins, perturb):
                geometry = g if g is not None else \
                    self.perturbed_geometry(rng, values) if perturb else dbl.geometry(**(values or {}))
                return dbl.call(name, *ins, g=geometry)
        else:
            cas, params = self.backends["casadi"], np.array(list((self.params | (values or {})).values()))

            def evaluate(ins, perturb):
                return cas.call(name, *ins, params=params * (1 + EPS_F * rng.choice([-1.0, 1.0], params.shape))
                                if perturb else params)
        rng = np.random.default_rng(seed)
        st0, base = evaluate(inputs, False)
        out = np.zeros(len(inputs[0]))
        for _ in range(trials):
            ins = [a * (1 + EPS_F * rng.choice([-1.0, 1.0], a.shape)) for a in inputs]
            st, res = evaluate(ins, True)
            with np.errstate(invalid="ignore"):
                # a robot's call fails with any of its legs: the measure judges the legs
                good = (st == OK) & (st0 == OK) if g is None else np.ones(len(st), dtype=bool)
                out = np.fmax(out, np.where(good, metric(self, res, base), np.inf))
        self.cache[key] = out
        return out

    def jac_ref(self, x):
        """dtheta/dx of the reference at the points x (cached by their values)."""
        key = ("J", x.tobytes())
        return self.cached(key, lambda: jacobian_ld(lambda v: ref.ik(self.G, v)[0], x, self.units.task))

    def foot_jac_ref(self, x):
        """dF/dx of the reference at the points x (cached by their values; the foot is
        smooth in x: three step levels suffice)."""
        return self.cached(("Jf", x.tobytes()),
                           lambda: jacobian_ld(lambda v: ref.foot(self.G, v), x, self.units.task, 1e-4, 3))


# --- the checks, one per declared function ------------------------------------------------------
def _statuses(st, expect=OK, allowed=None) -> tuple:
    """All statuses ``expect``, except where ``allowed`` (a mask) permits a refusal."""
    bad = int(np.sum((st != expect) & (True if allowed is None else ~allowed)))
    return bad == 0, f"{bad} of {len(st)} points not {_NAMES[expect]}" if bad else ""


_NAMES = {OK: "PMLEG_OK", E_INPUT: "PMLEG_E_INPUT", E_UNREACHABLE: "PMLEG_E_UNREACHABLE", E_SINGULAR: "PMLEG_E_SINGULAR"}
#: Each kind of check's bound where what it checks is well conditioned, in the leg's units
#: or relative: (double and CasADi: the precision of the reference they are compared with;
#: float: the bound of the checks of residuals, which do not amplify rounding).
BOUND = {"pose": (1e-12, 1e-5), "angle": (1e-12, 2e-5), "foot": (1e-12, 1e-5), "residual": (1e-12, 1e-6),
         "derivative": (1e-9, 1e-3), "rates": (1e-8, 1e-3), "dynamics": (1e-7, 1e-3), "statics": (1e-9, 1e-3),
         "round trip": (1e-9, 1e-3), "inverse": (1e-10, 1e-3), "energy": (1e-9, 1e-4), "near pose": (1e-10, 1e-4)}
#: Double and CasADi, where the result is badly conditioned: the finite differences of the
#: references lose accuracy in proportion to the conditioning kappa of what they compute
#: (sensitivity / EPS_F: the relative change of the result per relative change of its inputs
#: and of the geometry), so the bound at a point is max(BOUND, REFERENCE_SLOPE kappa). The
#: slopes are the references' error per unit of kappa, ten times or more the worst seen on
#: the legs of the test suite (docs/accuracy.md).
REFERENCE_SLOPE = {"derivative": 1e-12, "rates": 1e-9, "dynamics": 1e-10, "statics": 2e-11, "energy": 3e-10,
                   "round trip": 1e-12, "inverse": 1e-13,
                   # the closed forms: the builds and the reference round alike, at eps kappa
                   "pose": 1e-14, "angle": 1e-14, "foot": 1e-14}
#: a reference value below TINY times its quantity's unit counts as zero in relative figures
TINY = 1e-9
#: Float, where the result is badly conditioned: the bound at a point is max(BOUND, FLOAT_MARGIN
#: sigma), sigma the double build's sensitivity to float-sized rounding there (Context.sensitivity):
#: the float build rounds inside the computation too, which the sensitivity to its inputs and
#: geometry does not see (the worst ratio of error to sensitivity seen on the legs of the test
#: suite is about 30: docs/accuracy.md).
FLOAT_MARGIN = 100.0
#: A float result whose bound exceeds this (relative, or in the leg's units) is ill-conditioned
#: for float at that point: counted and reported with its reason, not judged.
FLOAT_ILL = 1e-3


def bound(kind: str, backend) -> float:
    b, bf = BOUND[kind]
    return bf if backend.kind == "float" else b


def judged(ctx, be, kind: str, e, sigma=None, gates=()) -> Cell:
    """The cell of the per-point errors e of one check (relative, or in the leg's units),
    each point's bound from ``sigma``, the double build's sensitivity of the checked
    quantity to float-sized rounding there (Context.sensitivity; None: the quantity is
    well conditioned by construction, BOUND applies everywhere). Double and CasADi:
    max(BOUND, slope kappa); float: max(BOUND, FLOAT_MARGIN sigma), the points whose bound
    exceeds FLOAT_ILL reported as ill-conditioned for float and not judged.

    The figure is the largest error where the quantity is well conditioned (its bound
    there BOUND), the same for similar legs; the badly conditioned points, each within
    its own bound, are a gate, and the info line says how many there were."""
    e = np.asarray(e, dtype=float)
    gates = list(gates)
    base = bound(kind, be)
    info = ""
    if sigma is None:
        b = np.full(len(e), base)
        use = np.ones(len(e), dtype=bool)
    elif be.kind == "float":
        b = np.fmax(base, FLOAT_MARGIN * sigma)
        use = b <= max(FLOAT_ILL, base)
        if not use.all():
            info = (f"{int(np.sum(~use))} of {len(e)} points ill-conditioned for float (their bound {FLOAT_MARGIN:g} "
                    f"x the sensitivity is up to {np.nanmax(np.where(use, 0.0, b)):.0e} > {FLOAT_ILL:.0e}): not judged")
    else:
        kappa = np.fmax(sigma / EPS_F, 1.0)
        b = np.fmax(base, REFERENCE_SLOPE[kind] * kappa)
        use = np.isfinite(b)
    if not use.any():
        return Cell(0.0, base, gates, info or "no point to judge")
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(np.isfinite(e), e / b, np.inf)
    well = use & (b <= base)
    raised = use & (b > base)
    if raised.any():
        k = int(np.argmax(np.where(raised, ratio, -1.0)))
        slope = f"{REFERENCE_SLOPE[kind]:.0e} kappa" if be.kind != "float" else f"{FLOAT_MARGIN:g} sigma"
        gates.append((f"badly conditioned points within {slope}", bool(ratio[k] <= 1.0),
                      f"{e[k]:.1e} > {b[k]:.0e}"))
        info = "; ".join(filter(None, [info, f"{int(raised.sum())} of {len(e)} points badly conditioned (bound "
                                              f"{slope}, up to {b[raised].max():.0e}): worst {e[k]:.1e} <= {b[k]:.0e}"]))
    if not well.any():
        return Cell(0.0, base, gates, info)
    return Cell(float(np.where(np.isfinite(e), e, np.inf)[well].max()), base, gates, info)


# The measures of the difference between two evaluations of a function's outputs, per point
# (the checks' errors, and Context.sensitivity's), in the leg's units.
def relative(ctx, res, base) -> np.ndarray:
    """The largest relative error (rel) over the outputs."""
    return np.max([rel(r, b) for r, b in zip(res, base)], axis=0)


def angular(ctx, res, base) -> np.ndarray:
    """The largest angle difference [rad] over the outputs."""
    return np.max([wrapped(r, b).reshape(len(r), -1).max(axis=1) for r, b in zip(res, base)], axis=0)


def in_units(unit):
    """The measure of outputs in units: the largest difference over ``unit(ctx)`` (an
    array over the output's entries, or a number)."""
    def measure(ctx, res, base):
        return np.max([(np.abs(r - b) / unit(ctx)).max(axis=1) for r, b in zip(res, base)], axis=0)
    return measure


#: a pose (O7 [l1 + l2], angles [rad]), a point [l1 + l2], a task point (z [l1 + l2], tilts [rad])
pose_units = in_units(lambda ctx: np.array([ctx.span] * 3 + [1.0] * 3))
length_units = in_units(lambda ctx: ctx.span)
task_units = in_units(lambda ctx: ctx.units.task)


def task_matrix(ctx, res, base) -> np.ndarray:
    """rel of 3 x 3 matrices (row-major) acting on task motions, their columns in the
    task's units (J D, D = diag(l1 + l2, 1, 1))."""
    u = ctx.units.task
    return np.max([rel(r.reshape(-1, 3, 3) * u, b.reshape(-1, 3, 3) * u) for r, b in zip(res, base)], axis=0)


def task_inertia(ctx, res, base) -> np.ndarray:
    """rel of the task-space inertia in the task's units, D M D."""
    u = ctx.units.task
    D = u[:, None] * u[None, :]
    return np.max([rel(r.reshape(-1, 3, 3) * D, b.reshape(-1, 3, 3) * D) for r, b in zip(res, base)], axis=0)


def task_rates(ctx, res, base) -> np.ndarray:
    """rel of task accelerations in the task's units."""
    u = ctx.units.task
    return np.max([rel(r / u, b / u) for r, b in zip(res, base)], axis=0)


def _sigma(ctx, be, name, inputs, measure):
    """The sensitivity of pmleg_<name> at the inputs."""
    return ctx.sensitivity(name, inputs, measure)


def check_platform(ctx, be):
    x = be.seen(ctx.x)
    st, (pose,) = be.call("platform", x)
    ok, why = _statuses(st)
    e = pose_units(ctx, [pose], [ref.platform(ctx.G, x)])
    return judged(ctx, be, "pose", e, _sigma(ctx, be, "platform", [x], pose_units), [("statuses", ok, why)])


def check_ik(ctx, be):
    x = be.seen(ctx.x)
    st, (th, ph) = be.call("ik", x)
    th_r, ph_r, ok_r = ref.ik(ctx.G, x)
    ok, why = _statuses(st)
    e = angular(ctx, [th, ph], [th_r, ph_r])
    res = ref.loop_residual(ctx.G, x, th, ph).max() / ctx.span
    far = be.seen(ctx.x_far)
    stf, (thf, phf) = be.call("ik", far, fill=SENTINEL)
    _, _, okf = ref.ik(ctx.G, far)
    expect = E_UNREACHABLE if be.kind != "casadi" else E_SINGULAR
    untouched = bool(np.all(thf[~okf] == SENTINEL) and np.all(phf[~okf] == SENTINEL))
    okfar = bool(np.all(stf[~okf] == expect)) and untouched
    return judged(ctx, be, "angle", e, _sigma(ctx, be, "ik", [x], angular),
                  [("statuses", ok and bool(np.all(ok_r)), why),
                   (f"loop residual {res:.1e} (l1 + l2)", res <= bound("residual", be), ""),
                   ("unreachable points refused, outputs untouched", okfar,
                    f"{int(np.sum(stf[~okf] != expect))} of {int(np.sum(~okf))} not refused")])


def check_foot(ctx, be):
    x = be.seen(ctx.x)
    st, (F,) = be.call("foot", x)
    ok, why = _statuses(st)
    e = length_units(ctx, [F], [ref.foot(ctx.G, x)])
    return judged(ctx, be, "foot", e, _sigma(ctx, be, "foot", [x], length_units), [("statuses", ok, why)])


#: CasADi's Newton solves (unrolled, every iteration for every point) on this many points
CASADI_NEWTON_POINTS = 2000


def check_foot_ik(ctx, be):
    x = ctx.x[:CASADI_NEWTON_POINTS] if be.kind == "casadi" else ctx.x
    F = be.seen(ref.foot(ctx.G, x))
    st, (xi,) = be.call("foot_ik", F)
    ok, why = _statuses(st)
    good = st == OK
    res = length_units(ctx, [ref.foot(ctx.G, xi[good])], [F[good]]).max() if good.any() else np.inf
    other = int(np.sum(task_units(ctx, [xi[good]], [x[good]]) > 1e-6))
    return Cell(res, bound("foot", be), [("statuses", ok, why)],
                f"{other} of {len(x)} returned another preimage of the foot point" if other else "")


def check_foot_ik_approx(ctx, be):
    """The report's mapping where it is defined (platform below the base, h > 0);
    PMLEG_E_UNREACHABLE where it is not."""
    F = be.seen(ref.foot(ctx.G, ctx.x))
    st, (xa,) = be.call("foot_ik_approx", F)
    below = F[:, 2] + ctx.G.leg < 0
    expect_st = np.where(below, OK, E_UNREACHABLE)
    gates = []
    if be.kind != "casadi":
        bad = int(np.sum(st != expect_st))
        gates.append(("PMLEG_OK where h > 0, else PMLEG_E_UNREACHABLE", bad == 0, f"{bad} of {len(st)} points"))
    expect = ref.foot_ik_report(ctx.G, F[below])
    cell = Cell(task_units(ctx, [xa[below]], [expect]).max(), bound("angle", be), gates)
    if be.kind == "double":
        err = np.linalg.norm(ref.foot(ctx.G, xa[below]) - F[below], axis=1)
        cell.info = f"the report's mapping misses the foot by up to {1e3 * err.max():.1f} mm (as documented)"
    return cell


def _loop_gap(ctx, th, x) -> np.ndarray:
    """Loop-closure gap [l1 + l2] of each limb at the given theta: f_i = |S_i - O_ij|^2 -
    l2^2, so the distance error is about |f_i| / (2 l2)."""
    return np.abs(ref.loop_equations(ctx.G, th, x)).max(axis=1) / (2 * ctx.G.l2 * ctx.span)


def check_fk(ctx, be):
    """From a guess near the true pose (a previous control tick), fk returns that pose,
    or another one that closes the loops at theta within four times the guess's distance
    from the true pose (assembly modes meet at type-2 singularities: two roots can lie so
    close that the guess is not near one of them rather than the other); the float build
    may give up where its Newton steps cannot shrink below
    its tolerance (the double build's sensitivity to float-sized rounding above a tenth
    of it). From home any pose that closes the loops is right (another assembly mode
    is counted, not failed)."""
    x = ctx.x_fk
    th = be.seen(ref.ik(ctx.G, x)[0])
    keep = workspace.type2_measure(ctx.G, x) > 1e-3           # a near guess is unambiguous
    rng = np.random.default_rng(5)
    x0 = be.seen(x + rng.uniform(-1, 1, x.shape) * np.array([2.5e-3, 5e-3, 5e-3]) * ctx.units.task)
    st, (xn,) = be.call("fk", th, x0)
    sigma = ctx.sensitivity("fk", [th, x0], task_units) if be.kind == "float" else None
    refuse = None if sigma is None else 10 * sigma > ctx.manifest["newton"]["tol_float"]
    ok_near, why = _statuses(st[keep], allowed=None if refuse is None else refuse[keep])
    conv_n = keep & (st == OK)
    d_true = task_units(ctx, [xn], [x])
    other_root = conv_n & (_loop_gap(ctx, th, xn) <= bound("residual", be) * 1e2) \
        & (d_true <= 4 * task_units(ctx, [x], [x0]))
    near = judged(ctx, be, "near pose", np.where(conv_n, d_true, 0.0), sigma)
    near_ok = bool(np.all(other_root | ~conv_n | (d_true <= np.fmax(near.bound, bound("near pose", be)))))
    if be.kind == "float":
        near_ok = bool(np.all(other_root | ~conv_n | (d_true <= np.fmax(bound("near pose", be), FLOAT_MARGIN * sigma))))
    n_other = int(np.sum(other_root & (d_true > bound("near pose", be))))
    home = None if be.kind != "casadi" else np.tile(ref.home(ctx.G), (len(x), 1))
    sh, (xh,) = be.call("fk", th, home, fill=SENTINEL)
    conv = sh == OK
    gap = max(_loop_gap(ctx, th[conv], xh[conv]).max() if conv.any() else 0.0,
              _loop_gap(ctx, th[st == OK], xn[st == OK]).max())
    untouched = bool(np.all(xh[~conv] == SENTINEL))
    other = int(np.sum(task_units(ctx, [xh[conv]], [x[conv]]) > 1e-6))
    return Cell(gap, bound("residual", be) * (1e2 if be.kind == "float" else 1.0),
                [("near guess: statuses", ok_near, why),
                 (f"near guess: the same pose to {near.value:.1e} (or a nearer root)", near_ok, ""),
                 ("home: most points converge", conv.mean() > 0.5, f"{int(np.sum(~conv))} of {len(x)} did not"),
                 ("home: outputs untouched on error", untouched, "")],
                f"from home, {other} of {len(x)} points reached another assembly mode and "
                f"{int(np.sum(~conv))} did not converge (both allowed)"
                + (f"; from a near guess, {n_other} reached another root as near as the guess" if n_other else ""))


def against_double(ctx, be, name, inputs, kind, gates, measure=relative):
    """The float build against the double build at the same (float-rounded) inputs: the
    float build's own rounding, nothing else (the double build is checked against the
    reference in the same run), each point against the bound its conditioning allows."""
    st, outs = be.call(name, *inputs)
    sd, outs_d = ctx.backends["double"].call(name, *inputs)
    # float refuses by its own thresholds (PMLEGF_DYN_TOL is 1e-5): allowed within 100 times of them
    ok, why = _statuses(st, allowed=workspace.type2_measure(ctx.G, inputs[0]) < 1e-3)
    ok &= bool(np.all(sd == OK))
    e = np.where(st == OK, measure(ctx, outs, outs_d), 0.0)
    return judged(ctx, be, kind, e, ctx.sensitivity(name, inputs, measure), gates + [("statuses", ok, why)])


def check_jacobian(ctx, be):
    x = be.seen(ctx.x_d)
    if be.kind == "float":
        return against_double(ctx, be, "jacobian", [x], "derivative", [], task_matrix)
    st, (J,) = be.call("jacobian", x)
    ok, why = _statuses(st)
    e = task_matrix(ctx, [J], [ctx.jac_ref(x)])
    return judged(ctx, be, "derivative", e, ctx.sensitivity("jacobian", [x], task_matrix), [("statuses", ok, why)])


def check_foot_jacobian(ctx, be):
    x = be.seen(ctx.x_d)
    if be.kind == "float":
        return against_double(ctx, be, "foot_jacobian", [x], "derivative", [], task_matrix)
    st, (Jf,) = be.call("foot_jacobian", x)
    ok, why = _statuses(st)
    e = task_matrix(ctx, [Jf], [ctx.foot_jac_ref(x)])
    return judged(ctx, be, "derivative", e, ctx.sensitivity("foot_jacobian", [x], task_matrix),
                  [("statuses", ok, why)])


def _motion(ctx, x, seed):
    """Task velocities and accelerations of a moderate motion, in the leg's units."""
    rng = np.random.default_rng(seed)
    return (rng.uniform(-1, 1, x.shape) * 0.1 * ctx.units.rate,
            rng.uniform(-1, 1, x.shape) * 0.2 * ctx.units.acceleration)


def check_joint_rates(ctx, be):
    x = be.seen(ctx.x_d)
    xd, xdd = (be.seen(a) for a in _motion(ctx, x, 32))
    if be.kind == "float":
        return against_double(ctx, be, "joint_rates", [x, xd, xdd], "rates", [])
    st, (v, a) = be.call("joint_rates", x, xd, xdd)
    ok, why = _statuses(st)
    vr, ar = _angle_rates(ctx, x, xd, xdd)
    return judged(ctx, be, "rates", relative(ctx, [v, a], [vr[:, :3], ar[:, :3]]),
                  ctx.sensitivity("joint_rates", [x, xd, xdd], relative), [("statuses", ok, why)])


def _angle_rates(ctx, x, xd, xdd):
    """d/dt and d2/dt2 of the reference's (theta, phi) along the motion (cached)."""
    return ctx.cached(("rates", x.tobytes(), xd.tobytes()),
                      lambda: trajectory_ld(lambda q: np.concatenate(ref.ik(ctx.G, q)[:2], axis=1), x, xd, xdd,
                                            ctx.units))


def check_passive_rates(ctx, be):
    x = be.seen(ctx.x_d)
    xd, xdd = _motion(ctx, x, 32)
    st, (v, a) = be.call("passive_rates", x, xd, xdd)
    ok, why = _statuses(st)
    vr, ar = _angle_rates(ctx, x, xd, xdd)
    return judged(ctx, be, "rates", relative(ctx, [v, a], [vr[:, 3:], ar[:, 3:]]),
                  ctx.sensitivity("passive_rates", [x, xd, xdd], relative), [("statuses", ok, why)])


def check_singularity(ctx, be):
    x = be.seen(ctx.x_d)
    if be.kind == "float":
        return against_double(ctx, be, "singularity", [x], "derivative", [], _singularity_measure)
    st, (s,) = be.call("singularity", x)
    ok, why = _statuses(st)
    A, B, C, D = ref.limb_terms(ctx.G, x)
    e_delta = (np.abs(s[:, :3] - D) / (A * A + B * B)).max(axis=1)

    def det_ref():
        th = ref.ik(ctx.G, x)[0]
        Jx = jacobian_ld(lambda v: ref.loop_equations(ctx.G, th, v), x, ctx.units.task, 1e-4, 3) * ctx.units.task
        return np.linalg.det(Jx), np.prod(np.linalg.norm(Jx, axis=2), axis=1)
    det, scale = ctx.cached(("det", x.tobytes()), det_ref)       # of df/dx D: det(df/dx) (l1 + l2)
    e_det = np.abs(s[:, 3] * ctx.span - det) / scale
    return judged(ctx, be, "derivative", np.fmax(e_det, e_delta), None, [("statuses", ok, why)])


def _singularity_measure(ctx, res, base):
    """pmleg_singularity's outputs: the Delta_i relative to the largest, det(df/dx) relative."""
    return np.fmax(rel(res[0][:, :3], base[0][:, :3]), rel(res[0][:, 3:], base[0][:, 3:]))


def check_loop_equations(ctx, be):
    x = ctx.x[:2000]
    th = ref.ik(ctx.G, x)[0] + np.random.default_rng(9).uniform(-0.1, 0.1, x.shape)
    st, (f,) = be.call("loop_equations", x, np.cos(th), np.sin(th))
    ok, why = _statuses(st)
    fr = ref.loop_equations(ctx.G, th, x)
    return Cell(np.abs(f - fr).max() / ctx.span ** 2, 1e-15, [("statuses", ok, why)])


def _dyn_state(ctx, be):
    return tuple(be.seen(a) for a in ctx.state)


def _tau_ref(ctx, x, xd, xdd, f):
    return ctx.cached(("tau", x.tobytes()), lambda: rdyn.inverse_dynamics(ctx.G, ctx.M, x, xd, xdd, f))


def check_inverse_dynamics(ctx, be):
    x, xd, xdd, f = _dyn_state(ctx, be)
    if be.kind == "float":
        return against_double(ctx, be, "inverse_dynamics", [x, xd, xdd, f], "dynamics", [])
    st, (tau,) = be.call("inverse_dynamics", x, xd, xdd, f)
    ok, why = _statuses(st)
    tau_r = _tau_ref(ctx, *ctx.state)
    fin = np.all(np.isfinite(tau_r), axis=1)
    e = np.where(fin, rel(tau, np.where(fin[:, None], tau_r, 0.0), TINY * ctx.units.torque), 0.0)
    return judged(ctx, be, "dynamics", e, ctx.sensitivity("inverse_dynamics", [x, xd, xdd, f], relative),
                  [("statuses", ok, why), ("reference finite", fin.mean() > 0.95, f"{fin.mean():.1%}")])


def check_power(ctx, be):
    """sum tau_i thetadot_i + f . footdot = d/dt (T + V), the energies of the reference
    differenced in time along the motion (step chosen per point)."""
    x, xd, xdd, f = (a[:200] for a in ctx.state)
    st, (tau,) = be.call("inverse_dynamics", x, xd, xdd, f)

    def reference():
        def energy(t):
            t = np.asarray(t, dtype=float)[:, None]
            T, V = rdyn.energy(ctx.G, ctx.M, x + xd * t + xdd * t * t / 2, xd + xdd * t)
            return (T + V)[:, None]
        dE = adaptive(lambda h: (energy(h) - energy(-h)) / (2 * h[:, None]), 1e-3 * motion_time(xd, xdd, ctx.units),
                      6)[:, 0]
        return rdyn.velocities(ctx.G, x, xd), dE
    (thd, Fd), dE = ctx.cached("power", reference)
    p = np.sum(tau * thd, axis=1) + np.sum(f * Fd, axis=1)
    scale = np.abs(tau * thd).sum(axis=1) + np.abs(f * Fd).sum(axis=1) + np.abs(dE)
    ok, why = _statuses(st)
    e = np.abs(p - dE) / np.fmax(scale, TINY * ctx.units.energy / ctx.units.time)
    # the energies' time differences lose accuracy where the motion is badly conditioned,
    # as the torques' reference does
    return judged(ctx, be, "dynamics", e, ctx.sensitivity("inverse_dynamics", [x, xd, xdd, f], relative),
                  [("statuses", ok, why)])


def check_statics(ctx, be):
    """At rest: the reference's gravity torques; a massless leg: its static foot map."""
    x = ctx.state[0][:300]
    z = np.zeros_like(x)
    st, (tau,) = be.call("inverse_dynamics", x, z, z, z)
    tr, T = ctx.cached("statics", lambda: (rdyn.gravity_torques(ctx.G, ctx.M, x), rdyn.static_foot_map(ctx.G, x)))
    f = np.tile(np.array([0.3, -0.7, 12.0]) * ctx.units.force, (len(x), 1))
    massless = dict(m1=0.0, m2=0.0, mp=0.0, i1=0.0, i2=0.0, ip=[0.0, 0.0, 0.0])
    if be.kind == "casadi":
        prm = dict(ctx.params) | {k: 0.0 for k in ("m1", "m2", "mp", "i1", "i2", "ip_xx", "ip_yy", "ip_zz")}
        st0, (tau0,) = be.call("inverse_dynamics", x, z, z, f, params=list(prm.values()))
    else:
        st0, (tau0,) = be.call("inverse_dynamics", x, z, z, f, g=be.geometry(**massless))
    expect = np.einsum("nij,nj->ni", T, f)
    fin = np.all(np.isfinite(tr), axis=1) & np.all(np.isfinite(expect), axis=1)
    floor = TINY * ctx.units.torque               # g = 0: no gravity torques to compare relative to
    e = np.where(fin, np.fmax(rel(tau, tr, floor), rel(tau0, expect, floor)), 0.0)
    sigma = np.fmax(ctx.sensitivity("inverse_dynamics", [x, z, z, z], relative),
                    ctx.sensitivity("inverse_dynamics", [x, z, z, f], relative, values=massless))
    ok, why = _statuses(np.concatenate([st, st0]))
    return judged(ctx, be, "statics", e, sigma, [("statuses", ok, why)])


def check_multipliers(ctx, be):
    """tau as pmleg_inverse_dynamics; lambda: the platform body obeys Newton and Euler
    under the foot force, gravity and the limbs' reactions -lambda_i at S_i."""
    x, xd, xdd, f = (a[:300] for a in _dyn_state(ctx, be))
    if be.kind == "float":
        return against_double(ctx, be, "inverse_dynamics_multipliers", [x, xd, xdd, f], "dynamics", [])
    st, (tau, lam) = be.call("inverse_dynamics_multipliers", x, xd, xdd, f)
    st1, (tau1,) = be.call("inverse_dynamics", x, xd, xdd, f)
    ok, why = _statuses(st)
    same = float(np.abs(tau - tau1).max())
    G, M = ctx.G, ctx.M

    def body(v):
        pose = ref.platform(G, v)
        R = ref.rotation(pose[:, 3], pose[:, 4], pose[:, 5])
        return np.concatenate([(pose[:, :3] + M.dp * R[:, :, 2]), R.reshape(-1, 9)], axis=1)
    q = body(x)
    v, a = trajectory_ld(body, x, xd, xdd, ctx.units)
    Gc, R = q[:, :3], q[:, 3:].reshape(-1, 3, 3)
    Rd, Rdd = v[:, 3:].reshape(-1, 3, 3), a[:, 3:].reshape(-1, 3, 3)
    w = _vee(np.einsum("nba,nbc->nac", R, Rd))
    alpha = _vee(np.einsum("nba,nbc->nac", R, Rdd))
    L = lam.reshape(-1, 3, 3)
    weight = M.mp * np.array([0.0, 0.0, M.g])
    force = f - L.sum(axis=1) - weight
    S = ref.spherical_joints(G, ref.platform(G, x))
    F = ref.foot(G, x)
    moment = np.cross(F - Gc, f) - np.cross(S - Gc[:, None, :], L).sum(axis=1)
    Ip = M.ip
    euler = np.einsum("nab,nb->na", R, Ip * alpha + np.cross(w, Ip * w))
    # each residual against the size of the terms that cancel in it (a massless platform: all of it)
    size = np.abs(f).max(axis=1) + np.abs(L).max(axis=2).sum(axis=1) + M.mp * (M.g + np.abs(a[:, :3]).max(axis=1))
    e_f = np.abs(force - M.mp * a[:, :3]).max(axis=1) / np.fmax(size, TINY * ctx.units.force)
    e_m = np.abs(moment - euler).max(axis=1) / np.fmax(size * ctx.span, TINY * ctx.units.torque)
    return judged(ctx, be, "dynamics", np.fmax(e_f, e_m),
                  ctx.sensitivity("inverse_dynamics_multipliers", [x, xd, xdd, f], relative),
                  [("statuses", ok, why), (f"tau as inverse_dynamics ({same:.0e})",
                                           same == 0.0 or be.kind == "casadi" and same <= 1e-12, "")])


def _vee(S):
    A = 0.5 * (S - np.swapaxes(S, -1, -2))
    return np.stack([A[..., 2, 1], A[..., 0, 2], A[..., 1, 0]], axis=-1)


def check_foot_force(ctx, be):
    """foot_force(x, xd, xdd, inverse_dynamics(f)) = f, away from type 2 (measure > 1e-4);
    float: against the double build at the double build's torques."""
    x, xd, xdd, f = _dyn_state(ctx, be)
    keep = workspace.type2_measure(ctx.G, x) > 1e-4
    x, xd, xdd, f = x[keep], xd[keep], xdd[keep], f[keep]
    _, (tau,) = ctx.backends["double"].call("inverse_dynamics", x, xd, xdd, f)
    if be.kind == "float":
        return against_double(ctx, be, "foot_force", [x, xd, xdd, be.seen(tau)], "round trip", [])
    if be.kind == "casadi":
        _, (tau,) = be.call("inverse_dynamics", x, xd, xdd, f)
    st, (fr,) = be.call("foot_force", x, xd, xdd, tau)
    ok, why = _statuses(st)
    return judged(ctx, be, "round trip", rel(fr, f, TINY * ctx.units.force),
                  ctx.sensitivity("foot_force", [x, xd, xdd, tau], relative), [("statuses", ok, why)])


def check_leg_update(ctx, be):
    """Bit for bit theta of ik, J of jacobian and tau of inverse_dynamics, and the
    first failing status of the three (on states in and out of the workspace)."""
    x, xd, xdd, f = (a.copy() for a in _dyn_state(ctx, be))
    x[: len(x) // 4, 0] -= ctx.span          # out of the workspace
    s1, (th, _) = be.call("ik", x)
    s2, (J,) = be.call("jacobian", x)
    s3, (tau,) = be.call("inverse_dynamics", x, xd, xdd, f)
    st, (th_u, J_u, tau_u) = be.call("leg_update", x, xd, xdd, f, fill=SENTINEL)
    first = np.where(s1 != OK, s1, np.where(s2 != OK, s2, s3))
    good = st == OK
    diff = max(np.abs(th_u[good] - th[good]).max(), np.abs(J_u[good] - J[good]).max(),
               np.abs(tau_u[good] - tau[good]).max()) if good.any() else 0.0
    untouched = bool(np.all(th_u[~good] == SENTINEL) and np.all(tau_u[~good] == SENTINEL))
    return Cell(diff, 0.0, [("statuses of the three calls", bool(np.array_equal(st, first)), ""),
                            ("outputs untouched on error", untouched, "")])


def check_energy(ctx, be):
    x, xd = ctx.state[0][:300], ctx.state[1][:300]
    st, (T, V) = be.call("energy", x, xd)
    Tr, Vr = rdyn.energy(ctx.G, ctx.M, x, xd)
    ok, why = _statuses(st)
    floor = TINY * ctx.units.energy               # a leg without mass or gravity: no energy to compare to
    e = np.fmax(np.abs(T[:, 0] - Tr) / np.fmax(np.abs(Tr), floor), np.abs(V[:, 0] - Vr) / max(np.abs(Vr).max(), floor))
    return judged(ctx, be, "energy", e, ctx.sensitivity("energy", [x, xd], relative), [("statuses", ok, why)])


def check_mass_matrix(ctx, be):
    """1/2 xd^T M xd = the reference's kinetic energy; M symmetric (exactly) and
    positive definite at every point."""
    x, xd = (be.seen(a[:300]) for a in ctx.state[:2])
    st, (Mf,) = be.call("mass_matrix", x)
    ok, why = _statuses(st)
    M = Mf.reshape(-1, 3, 3)
    sym = bool(np.all(M == np.swapaxes(M, 1, 2)))
    if ctx.without_mass:             # a leg without mass or inertia has none to move
        gates = [("statuses", ok, why), ("symmetric", sym, ""), ("M = 0 (no mass)", bool(np.all(M == 0)), "")]
    else:
        with np.errstate(invalid="ignore"):
            spd = int(np.sum(~(np.linalg.eigvalsh(np.where(np.isfinite(M), M, 0.0)).min(axis=1) > 0)))
        gates = [("statuses", ok, why), ("symmetric", sym, ""), ("positive definite", spd == 0, f"{spd} points not")]
    if be.kind == "float":
        return against_double(ctx, be, "mass_matrix", [x], "energy", gates[1:], task_inertia)
    Tr = ctx.cached(("T", x.tobytes(), xd.tobytes()), lambda: rdyn.energy(ctx.G, ctx.M, x, xd)[0])
    e = np.abs(0.5 * np.einsum("ni,nij,nj->n", xd, M, xd) - Tr) / np.fmax(np.abs(Tr), TINY * ctx.units.energy)
    return judged(ctx, be, "energy", e, ctx.sensitivity("mass_matrix", [x], task_inertia), gates)


def _random_torques(ctx, n):
    """Torques of the leg's scale: within +- 0.4 of its unit (the moving mass's weight
    on a lever of l1 + l2)."""
    return np.random.default_rng(17).uniform(-1, 1, (n, 3)) * 0.4 * ctx.units.torque


def check_forward_dynamics(ctx, be):
    """inverse_dynamics(x, xd, forward_dynamics(x, xd, tau, f), f) = tau for random
    torques and foot forces, where the inverse dynamics is defined (away from type 2:
    its refusals there are allowed)."""
    x, xd, _, f = _dyn_state(ctx, be)
    fin = np.all(np.isfinite(_tau_ref(ctx, *ctx.state)), axis=1)
    x, xd, f = x[fin], xd[fin], f[fin]
    tau = be.seen(_tau_ref(ctx, *ctx.state)[fin] + _random_torques(ctx, len(x)))
    if ctx.without_mass:             # undefined: no inertia to accelerate
        st, _ = be.call("forward_dynamics", x, xd, tau, f)
        return Cell(0.0, 0.0, [("PMLEG_E_SINGULAR at every point", bool(np.all(st == E_SINGULAR)), "")],
                    "a leg without mass or inertia: the forward dynamics is undefined and refuses, as documented")
    st, (xdd,) = be.call("forward_dynamics", x, xd, tau, f)
    ok, why = _statuses(st)
    # the float build's accelerations are judged by the double build's inverse dynamics: their
    # error is the size of the terms that cancel in them, which is what the inverse's
    # sensitivity measures (the accelerations themselves are often ill-conditioned)
    s2, (tau2,) = (ctx.backends["double"] if be.kind == "float" else be).call("inverse_dynamics", x, xd, xdd, f)
    gates = [("statuses", ok, why)]
    good = (st == OK) & (s2 == OK)
    refused = int(np.sum(s2 != OK))
    near2 = workspace.type2_measure(ctx.G, x) < 1e-3
    gates.append(("the inverse dynamics refuses only near type 2", bool(np.all(near2[s2 != OK])), f"{refused} refused"))
    e = np.where(good, rel(tau2, tau, TINY * ctx.units.torque), 0.0)
    xdd = np.where(good[:, None], xdd, 0.0)
    return judged(ctx, be, "round trip" if be.kind == "float" else "inverse", e,
                  ctx.sensitivity("inverse_dynamics", [x, xd, xdd, f], relative), gates)


def rk4(acc, x, v, h):
    """One classical Runge-Kutta step of x'' = acc(x, x') (numpy arrays or CasADi
    expressions alike)."""
    a1 = acc(x, v)
    a2 = acc(x + h / 2 * v, v + h / 2 * a1)
    a3 = acc(x + h / 2 * (v + h / 2 * a1), v + h / 2 * a2)
    a4 = acc(x + h * (v + h / 2 * a2), v + h * a3)
    return x + h * (v + h / 6 * (a1 + a2 + a3)), v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


def foot_spring(ctx, omega: float):
    """(f0, F0, K) of a conservative foot spring f = f0 - K (F(x) - F0) that holds the
    unactuated leg at home against gravity (f0: the static force, from the reference's
    gravity torques and static foot map), stiff enough that every mode at home has
    the angular frequency ``omega``: K = Jf^-T (omega^2 M - H) Jf^-1 (M from the
    reference's kinetic energy, Jf its foot Jacobian, H the Hessian at home of the
    potential V - f0 . F without the spring: gravity and the constant force f0 on a long
    leg link stiffen or soften the leg, and the spring makes up for them)."""
    G, Ms = ctx.G, ctx.M
    x0 = ref.home(G)[None, :]
    F0 = ref.foot(G, x0)[0]
    f0 = -np.linalg.solve(rdyn.static_foot_map(G, x0)[0], rdyn.gravity_torques(G, Ms, x0)[0])
    E = np.eye(3)
    d = 2 * rdyn.energy(G, Ms, np.tile(x0, (6, 1)), np.array([E[0], E[1], E[2], E[0] + E[1], E[0] + E[2],
                                                                  E[1] + E[2]]))[0]
    Mx = np.diag(d[:3])
    for (j, c), t in zip(((0, 1), (0, 2), (1, 2)), d[3:]):
        Mx[j, c] = Mx[c, j] = (t - d[j] - d[c]) / 2
    Ji = np.linalg.inv(jacobian_ld(lambda v: ref.foot(G, v), x0, ctx.units.task)[0])
    h = 1e-4 * ctx.units.task

    def potential(v):
        return rdyn.energy(G, Ms, v, np.zeros_like(v))[1] - ref.foot(G, v) @ f0
    H = np.empty((3, 3))
    for j in range(3):
        for c in range(3):
            dj, dc = E[j] * h[j], E[c] * h[c]
            vp = potential(x0[0] + np.array([dj + dc, dj - dc, -dj + dc, -dj - dc]))
            H[j, c] = (vp[0] - vp[1] - vp[2] + vp[3]) / (4 * h[j] * h[c])
    return x0[0], f0, F0, Ji.T @ (omega ** 2 * Mx - (H + H.T) / 2) @ Ji


#: The free motion's initial velocities at home, in the leg's units (Units.rate): about
#: 0.025 (l1 + l2) and 0.1 rad of swing at its angular frequency 4 / Units.time.
FREE_VELOCITIES = np.array([[0.1, 0.0, 0.0], [0.0, 0.4, 0.0], [0.05, 0.3, -0.3]])


def free_motion(ctx, be, omega: float = 4.0, h: float = 5e-3, t_end: float = 10.0, every: int = 10):
    """The unactuated (tau = 0), frictionless leg on the foot spring of foot_spring,
    integrated by RK4 through the backend's forward_dynamics (and foot, for the
    spring's force) from home with FREE_VELOCITIES. ``omega``, the step ``h`` and the
    duration ``t_end`` are in the leg's time unit. Returns (t [s], x, xd, statuses,
    total energy T + V + V_spring, T), every ``every`` steps, the energies from
    the reference (V_spring = -f0 . dF + 1/2 dF^T K dF, dF = F(x) - F0 of the
    reference's foot map)."""
    u = ctx.units
    x0, f0, F0, K = foot_spring(ctx, omega / u.time)
    n, m = int(round(t_end / h)), len(FREE_VELOCITIES)
    h *= u.time
    v0 = FREE_VELOCITIES * u.rate
    if be.kind == "casadi":
        X, XD, status = _free_casadi(be, x0, v0, f0, F0, K, h, n, every)
    else:
        (xi, vi, ti, fi), (ai,), st, run = be.lib.bound("pmleg_forward_dynamics", be.g, m)
        (xf,), (Ff,), sf, run_foot = be.lib.bound("pmleg_foot", be.g, m)
        status = np.full(m, OK)

        def acc(x, v):
            xf[...] = x
            run_foot()
            xi[...], vi[...], fi[...] = x, v, f0 - (Ff - F0) @ K.T
            run()
            status[(st != OK) | (sf != OK)] = np.where(st != OK, st, sf)[(st != OK) | (sf != OK)]
            return ai.astype(float)
        x, v = np.tile(x0, (m, 1)), v0.copy()
        xs, vs = [x], [v]
        for k in range(n):
            x, v = rk4(acc, x, v, h)
            if (k + 1) % every == 0:
                xs.append(x)
                vs.append(v)
        X, XD = np.stack(xs), np.stack(vs)
    flat, flatd = X.reshape(-1, 3), XD.reshape(-1, 3)
    T, V = rdyn.energy(ctx.G, ctx.M, flat, flatd)
    dF = ref.foot(ctx.G, flat) - F0
    total = T + V - dF @ f0 + 0.5 * np.einsum("ni,ij,nj->n", dF, K, dF)
    return np.arange(0, n + 1, every) * h, X, XD, status, total.reshape(len(X), m), T.reshape(len(X), m)


def _free_casadi(be, x0, v0, f0, F0, K, h, n, every):
    """free_motion's integration as one CasADi function: the RK4 step built of the
    forward_dynamics and foot functions, accumulated over the steps (mapaccum)."""
    ca = be.ca
    m = len(FREE_VELOCITIES)
    geo = ca.DM(be.params)
    fd, foot = be.function("forward_dynamics").map(m), be.function("foot").map(m)
    G = ca.repmat(geo, 1, m)
    zero = ca.DM.zeros(3, m)

    def acc(x, v):
        return fd(G, x, v, zero, ca.repmat(ca.DM(f0), 1, m) - ca.mtimes(ca.DM(K), foot(G, x) - ca.repmat(ca.DM(F0), 1, m)))
    state = ca.MX.sym("s", 6, m)
    x, v = state[:3, :], state[3:, :]
    for _ in range(every):
        x, v = rk4(acc, x, v, h)
    block = ca.Function("free_block", [state], [ca.vertcat(x, v)])
    traj = block.mapaccum("free", n // every)
    s0 = ca.vertcat(ca.repmat(ca.DM(x0), 1, m), ca.DM(v0.T))
    out = np.array(traj(s0)).reshape(6, n // every, m)          # (6, samples, trajectories)
    S = np.concatenate([np.array(s0)[:, None, :], out], axis=1).transpose(1, 2, 0)
    status = np.where(np.all(np.isfinite(S), axis=(0, 2)), OK, E_SINGULAR)
    return S[:, :, :3], S[:, :, 3:], status


def check_free_motion(ctx, be):
    """Energy conservation: max |E(t) - E(0)| over max T along each trajectory of
    free_motion (10 time units, RK4, 2000 steps): the forward dynamics' inertia,
    velocity terms, gravity and foot force against the reference's energies."""
    if ctx.without_mass:
        return Cell(0.0, 0.0, [], "a leg without mass or inertia has no free motion (its forward dynamics refuses)")
    t, X, XD, status, total, T = ctx.cached(("free", id(be)), lambda: free_motion(ctx, be))
    ok, why = _statuses(status)
    e = (np.abs(total - total[0]).max(axis=0) / T.max(axis=0)).max()
    moved = float((np.abs(X - X[0]) / ctx.units.task).max())
    return Cell(e, 1e-6, [("statuses", ok, why), ("the leg moves", moved > 1e-3, f"{moved:.1e}")])


def check_foot_stiffness(ctx, be):
    """K = Jf^-T J^T diag(k) J Jf^-1 with J and Jf differentiated from the reference
    (long double, adaptive steps: those of the Jacobian checks), random positive
    joint stiffnesses (0.25 to 12.5 torque units per radian); K symmetric. Float: against
    the double build."""
    x = be.seen(ctx.x_d)
    k = be.seen(np.random.default_rng(23).uniform(0.25, 12.5, (len(x), 3)) * ctx.units.torque)
    st, (K,) = be.call("foot_stiffness", x, k)
    Km = K.reshape(-1, 3, 3)[st == OK]
    gates = [("symmetric", bool(np.all(Km == np.swapaxes(Km, 1, 2))), "")]
    if be.kind == "float":
        return against_double(ctx, be, "foot_stiffness", [x, k], "derivative", gates)
    B = np.linalg.solve(np.swapaxes(ctx.foot_jac_ref(x), 1, 2), np.swapaxes(ctx.jac_ref(x), 1, 2))  # Jf^-T J^T
    Kr = np.einsum("nai,ni,nbi->nab", B, k, B).reshape(-1, 9)
    ok, why = _statuses(st, allowed=workspace.type2_measure(ctx.G, x) < 1e-3)
    good = st == OK
    return judged(ctx, be, "derivative", np.where(good, rel(K, Kr), 0.0), ctx.sensitivity("foot_stiffness", [x, k], relative),
                  gates + [("statuses", ok, why)])


#: The robot of the body_ik check when the folder has none: the layout of
#: geometry/robot.toml in units of the leg's length l1 + l2.
TEST_MOUNTS = ((0.625, 0.5375, 0.0), (0.625, -0.5375, 0.0), (-0.625, 0.5375, 0.0), (-0.625, -0.5375, 0.0))
TEST_YAWS = (0.0, 0.0, np.pi, np.pi)
#: Four calibrated legs: the folder's lengths scaled per leg (runtime struct values).
TEST_SCALES = (1.0, 1.002, 0.998, 1.001)


def test_robot(ctx):
    """(reference legs, C length values per leg, mounts, yaws) of the body_ik check: the
    folder's robot file mounts if it has one, else TEST_MOUNTS; the legs' lengths scaled
    by TEST_SCALES (a calibrated robot, whose legs differ)."""
    rob = ctx.robot
    mounts = np.array(rob["mount"], dtype=float) if rob else np.array(TEST_MOUNTS) * ctx.span
    yaws = np.array(rob["yaw"] if rob else TEST_YAWS, dtype=float)
    G = ctx.G
    legs, values = [], []
    for s in TEST_SCALES:
        v = {k: getattr(G, k) * s for k in ("b", "p", "l1", "l2", "leg")}
        legs.append(ref.Geometry(v["b"], v["p"], v["l1"], v["l2"], v["leg"], G.alpha, G.beta))
        values.append(v)
    return legs, values, mounts, yaws


def _body_ik_case(ctx, n: int = 300, seed: int = 41):
    """Bodies, world feet and the reference's answer: each leg's foot from a reachable
    task point of that leg, a tenth of the feet far out of reach."""
    legs, values, mounts, yaws = test_robot(ctx)
    rng = np.random.default_rng(seed)
    L = ctx.span
    body = np.column_stack([rng.uniform(-0.125, 0.125, (n, 2)) * L, rng.uniform(0.875, 1.25, n) * L,
                            rng.uniform(-0.2, 0.2, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    feet = []
    for k in range(4):
        x = workspace.reachable(legs[k], n, seed + 1 + k, tilt=0.5, margin=4e-4)
        F = ref.foot(legs[k], x)
        far = rng.uniform(size=n) < 0.1
        F[far] = F[far] * np.array([1.0, 1.0, 3.0])
        feet.append(rrobot.foot_in_world(body, mounts[k], yaws[k], F))
    feet = np.concatenate(feet, axis=1)
    return body, feet, rrobot.body_ik(legs, mounts, yaws, body, feet)


def check_leg_frame(ctx, be):
    legs, values, mounts, yaws = test_robot(ctx)
    body, feet, _ = ctx.cached("body_ik", lambda: _body_ik_case(ctx))
    e = 0.0
    for k in range(4):
        st, (F,) = be.call("leg_frame", body, feet[:, 3 * k: 3 * k + 3], np.tile(mounts[k], (len(body), 1)),
                           np.full((len(body), 1), yaws[k]))
        e = max(e, float(np.abs(F - rrobot.foot_in_leg(body, mounts[k], yaws[k], feet[:, 3 * k: 3 * k + 3])).max()))
    return Cell(e / ctx.span, 1e-14, [])


def check_body_ik(ctx, be):
    """x and theta of each leg against the reference's frames, foot inverse and IK, for a
    calibrated robot (legs of different lengths); the same legs fail; in C, a failing
    leg's outputs untouched and the return value the first failing leg's status
    (CasADi marks a failing leg by NaN)."""
    legs, values, mounts, yaws = test_robot(ctx)
    body, feet, (x_r, th_r, st_r) = ctx.cached("body_ik", lambda: _body_ik_case(ctx))
    body, feet = be.seen(body), be.seen(feet)
    gates = []
    if be.kind == "casadi":
        names = list(ctx.params)
        rv = []
        for k in range(4):
            prm = dict(ctx.params) | values[k]
            rv += [prm[n] for n in names] + list(mounts[k]) + [yaws[k]]
        n = len(body)          # not be.call: a failing leg is NaN, the row's other legs are not
        x, th = (np.array(r).T for r in be.function("body_ik").map(n)(np.tile(np.array(rv)[:, None], (1, n)),
                                                                      body.T, feet.T))
        legs_ok = np.isfinite(x.reshape(-1, 4, 3)).all(axis=2) & np.isfinite(th.reshape(-1, 4, 3)).all(axis=2)
        gates.append(("a failing leg's x and theta both NaN",
                      bool(np.array_equal(np.isfinite(x.reshape(-1, 4, 3)).all(axis=2), legs_ok)), ""))
    else:
        lib = be.lib
        robot = lib.robot(legs=[be.geometry(**v) for v in values], mount=mounts, yaw=yaws)
        ret, (x, th, status) = be.call("body_ik", body, feet, g=robot, fill=SENTINEL)
        legs_ok = status == OK
        first = np.array([next((v for v in row if v != OK), OK) for row in status])
        gates += [("return value: the first failing leg's status", bool(np.array_equal(ret, first)), ""),
                  ("failing legs' outputs untouched", bool(np.all(x.reshape(-1, 4, 3)[~legs_ok] == SENTINEL)
                                                           and np.all(th.reshape(-1, 4, 3)[~legs_ok] == SENTINEL)), "")]
    same = legs_ok == (st_r == OK)
    both = legs_ok & (st_r == OK)
    e = _legs_measure(ctx, [np.where(np.repeat(both, 3, axis=1), x, np.nan), th], [x_r, th_r])
    limit = 0.01 if be.kind == "float" else 0.0          # float: legs right at a threshold may fall either side
    gates += [("the same legs fail as in the reference", (~same).mean() <= limit, f"{int((~same).sum())} legs differ"),
              ("some legs fail, most succeed", 0.02 < 1 - legs_ok.mean() < 0.3, f"{1 - legs_ok.mean():.0%} fail")]
    dbl = ctx.backends["double"]
    robot = dbl.lib.robot(legs=[dbl.geometry(**v) for v in values], mount=mounts, yaw=yaws)
    sigma = ctx.sensitivity("body_ik", [be.seen(body), be.seen(feet)], _legs_measure, g=robot)
    return judged(ctx, be, "angle", e, sigma, gates)


def _legs_measure(ctx, res, base):
    """pmleg_body_ik's x (task units) and theta [rad], per row the largest over the legs
    that succeed in both (NaN marks a failing leg)."""
    x, th = (np.asarray(a, dtype=float).reshape(len(a), 4, 3) for a in res[:2])
    xr, thr = (np.asarray(a, dtype=float).reshape(len(a), 4, 3) for a in base[:2])
    with np.errstate(invalid="ignore"):
        per_leg = np.fmax((np.abs(x - xr) / ctx.units.task).max(axis=2), wrapped(th, thr).max(axis=2))
        per_leg = np.where(np.isfinite(x).all(axis=2) & np.isfinite(xr).all(axis=2), per_leg, 0.0)
    return per_leg.max(axis=1)


#: function -> [(what the check compares, check)]; every declared function has at least one.
CHECKS = {
    "platform": [("pose vs reference [l1 + l2, rad]", check_platform)],
    "ik": [("theta, phi vs reference [rad]; unreachable refused", check_ik)],
    "foot": [("foot centre vs reference [l1 + l2]", check_foot)],
    "foot_ik": [("foot(x) of the result vs the foot point [l1 + l2]", check_foot_ik)],
    "foot_ik_approx": [("x vs the report's mapping (reference)", check_foot_ik_approx)],
    "fk": [("loop gap at theta [l1 + l2]; near guess: same pose", check_fk)],
    "jacobian": [("J vs reference derivative (rel.)", check_jacobian)],
    "foot_jacobian": [("Jf vs reference derivative (rel.)", check_foot_jacobian)],
    "joint_rates": [("thetad, thetadd vs reference (rel.)", check_joint_rates)],
    "singularity": [("Delta, det(J_x) vs reference (rel.)", check_singularity)],
    "inverse_dynamics": [("tau vs reference (Kane, rel.)", check_inverse_dynamics),
                         ("power balance vs reference energy (rel.)", check_power),
                         ("statics: gravity, massless foot map (rel.)", check_statics)],
    "inverse_dynamics_multipliers": [("lambda: platform Newton-Euler (rel.)", check_multipliers)],
    "leg_update": [("the same as ik, jacobian, inverse_dynamics", check_leg_update)],
    "foot_force": [("foot_force(inverse_dynamics(f)) vs f (rel.)", check_foot_force)],
    "loop_equations": [("f vs reference [m^2 / (l1 + l2)^2]", check_loop_equations)],
    "passive_rates": [("phid, phidd vs reference (rel.)", check_passive_rates)],
    "energy": [("T, V vs reference (rel.)", check_energy)],
    "mass_matrix": [("1/2 xd^T M xd vs reference T (rel.); M SPD", check_mass_matrix)],
    "forward_dynamics": [("inverse_dynamics(forward_dynamics(tau)) vs tau (rel.)", check_forward_dynamics),
                         ("free leg on a foot spring, RK4: energy drift / max T", check_free_motion)],
    "foot_stiffness": [("K vs Jf^-T J^T diag(k) J Jf^-1 of the reference (rel.)", check_foot_stiffness)],
    "body_ik": [("x, theta of each leg vs reference frames, foot inverse, IK [rad]", check_body_ik)],
    "leg_frame": [("a foot in a leg's frame vs the reference [l1 + l2]", check_leg_frame)],
}
#: checks run on some backends only: the physics that needs the reference's precision
#: (not float), and the free motion, 2000 RK4 steps, in double (the other backends'
#: forward dynamics equal the double's by their round-trip rows; tests/
#: test_c_forward_dynamics.py runs the free motion in CasADi too)
ONLY_ON = {check_power: {"double", "casadi"}, check_statics: {"double", "casadi"}, check_free_motion: {"double"}}


#: the functions whose checks a second process runs (verify with ``split``): the
#: dynamics, whose references (tests/reference/dynamics.py) the others do not share
DYNAMICS = frozenset({"inverse_dynamics", "inverse_dynamics_multipliers", "leg_update", "foot_force", "energy",
                      "mass_matrix", "forward_dynamics"})


def run(ctx: Context, only=None) -> list[Row]:
    """The rows of every declared function's checks, in the manifest's order (``only``:
    of the functions for which it is true, by name)."""
    rows = []
    for f in ctx.manifest["functions"]:
        if only is not None and not only(f["name"]):
            continue
        for what, check in CHECKS[f["name"]]:
            cells, info = {}, []
            for kind, be in ctx.backends.items():
                if not be.has(f["name"]) or kind not in ONLY_ON.get(check, {kind}):
                    continue
                cell = check(ctx, be)
                cells[kind] = cell
                if getattr(cell, "info", ""):
                    info.append(f"{HEAD[kind]}: {cell.info}")
                for gate, ok, detail in cell.gates:
                    if not ok:
                        info.append(f"{HEAD[kind]}: FAILED {gate}" + (f" ({detail})" if detail else ""))
            rows.append(Row(f["c"] or f["name"], what, cells, info))
    return rows


def table(rows: list[Row]) -> list[str]:
    head = ["function", "check"] + [HEAD[k] for k in BACKENDS] + ["result"]
    body = []
    last = None
    for r in rows:
        cells = [r.cells[k].text() if k in r.cells else "-" for k in BACKENDS]
        body.append([r.function if r.function != last else "", r.check] + cells + ["PASS" if r.ok else "FAIL"])
        last = r.function
        body += [["", "  " + line, "", "", "", ""] for line in r.info]
    widths = [max(len(line[k]) for line in [head] + body if not line[1].startswith("  ") or k != 1)
              for k in range(len(head))]
    out = []
    for line in [head] + body:
        if line[1].startswith("  "):
            out.append("  " + " " * (widths[0] + 2) + line[1].strip())
        else:
            out.append("  " + "  ".join(v.ljust(w) for v, w in zip(line, widths)).rstrip())
    return out


def checked(ctx: Context, split: bool = False) -> list[Row]:
    """run(ctx); with ``split``, the checks of DYNAMICS in a forked process meanwhile
    (the same points, references and libraries), the rows in the same order."""
    if not split:
        return run(ctx)
    from derive.forked import Forked
    dynamics = Forked(run, ctx, DYNAMICS.__contains__, what="the dynamics' checks")
    try:
        rows = run(ctx, lambda name: name not in DYNAMICS) + dynamics.wait()
    except BaseException:
        dynamics.stop()             # it reads the folder the caller may remove next
        raise
    order = {(f["c"] or f["name"]): k for k, f in enumerate(ctx.manifest["functions"])}
    return sorted(rows, key=lambda r: order[r.function])      # stable: each function's checks keep their order


class Verifier:
    """The verification as make generate runs it: ``prepare(folder)`` once the C and
    the manifest are written (the two libraries compile meanwhile), then
    ``verifier(folder)`` runs every check (verify, the dynamics' in a second process)."""

    def __init__(self, quiet: bool = False, label: str | None = None):
        self.quiet, self.label, self.builds = quiet, label, None

    def prepare(self, gen_dir) -> None:
        from tests.pmleg_c import start_library
        self.builds = {scalar: start_library(gen_dir, scalar) for scalar in ("double", "float")}

    def __call__(self, gen_dir) -> bool:
        return verify(gen_dir, self.quiet, self.label, self.builds, split=True)


def verify(gen_dir, quiet: bool = False, label: str | None = None, builds: dict | None = None,
           split: bool = False) -> bool:
    """Run every check on ``gen_dir`` and print the table (with ``quiet``, only when a
    check fails); True if all pass. A failure names the function, the check, the
    backend and the figure against its bound. With ``split``, the checks of DYNAMICS
    run in a forked process meanwhile (the same points, references and libraries)."""
    t = time.perf_counter()
    ctx = Context(gen_dir, builds=builds)
    rows = checked(ctx, split)
    good = all(r.ok for r in rows)
    if not quiet or not good:
        src = ctx.manifest["geometry"]["source"]
        print(f"verification of {label or gen_dir} for {src} against tests/reference ({len(ctx.x)} reachable task "
              f"points, {len(ctx.state[0])} dynamic states), in {time.perf_counter() - t:.1f} s:")
        print("\n".join(table(rows)))
        print("all checks passed" if good else "SOME CHECKS FAILED")
        for r in rows:
            for k, c in r.cells.items():
                if not c.ok:
                    gates = "; ".join(g for g, ok, _ in c.gates if not ok)
                    print(f"FAILED: {r.function}, {r.check}, {HEAD[k]}: {c.text()}" + (f" ({gates})" if gates else ""))
    return good
