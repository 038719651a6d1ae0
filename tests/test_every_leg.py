"""Every leg verified (issue 16): the verification in the leg's own units passes right
code for legs from 0.05x to 20x the default and for any mass distribution, gives
similar legs the same figures, and still fails wrong code on small and large legs.

The legs of the default layout share the default folder's libraries: the limb and
platform angles are the only structural values, so its code serves every leg of its
layout with that leg's runtime values (verification.Context ``values``). Legs of other
layouts, and the extremes of size, are generated and verified by `python -m derive
generate` as a user would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests import checks, similar
from tests import verification as V

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = (ROOT / "geometry" / "default.toml").read_text()


def default_values(generated) -> dict:
    return dict(V.manifest(generated)["geometry"]["params"])


def changed(values: dict, **changes) -> dict:
    return dict(values) | changes


#: the legs of the default layout: name -> the change of the default leg's values
SIZES = (0.05, 0.3, 1.0, 3.0, 20.0)
OTHERS = {
    "g = 0": lambda v: changed(v, g=0.0),
    "zero link masses": lambda v: changed(v, m1=0.0, m2=0.0, i1=0.0, i2=0.0),
    "no mass at all": lambda v: changed(v, m1=0.0, m2=0.0, mp=0.0, i1=0.0, i2=0.0, ip_xx=0.0, ip_yy=0.0, ip_zz=0.0),
    "platform 10x heavier": lambda v: changed(v, mp=10 * v["mp"], ip_xx=10 * v["ip_xx"], ip_yy=10 * v["ip_yy"],
                                              ip_zz=10 * v["ip_zz"]),
    "leg link 2.5x longer": lambda v: changed(v, leg=2.5 * v["leg"], dp=2.5 * v["dp"]),
    "l2 1.6x longer": lambda v: changed(v, l2=1.6 * v["l2"], d2=1.6 * v["d2"], i2=1.6 ** 3 * v["i2"]),
    "larger, other proportions": lambda v: changed(v, b=0.09, p=0.07, l1=0.22, l2=0.36, leg=0.30, m1=0.30, m2=0.35,
                                                   mp=1.2, d1=0.10, d2=0.20, dp=-0.12, i1=1.3e-3, i2=3.9e-3,
                                                   ip_xx=1.2e-2, ip_yy=1.1e-2, ip_zz=2.0e-3),
}


@pytest.fixture(scope="module")
def rows_of(generated):
    """The verification's rows of a leg of the default layout, by name (cached)."""
    cache = {}

    def rows(name):
        if name not in cache:
            cache[name] = V.checked(V.Context(generated, n=4000, n_dyn=300, values=leg_values(generated, name)))
        return cache[name]
    return rows


def leg_values(generated, name) -> dict:
    """The runtime values of a leg of the default layout by its name (``x<s>`` or OTHERS')."""
    v = default_values(generated)
    return similar.values(v, float(name[1:])) if name.startswith("x") else OTHERS[name](v)


def geometry_of(values: dict):
    """The default geometry with another leg's runtime values (derive.geometry.Geometry)."""
    from derive import geometry as geo
    base = geo.load(ROOT / "geometry" / "default.toml")
    return base.replace(**{k: v for k, v in values.items() if not k.startswith("ip_")},
                        ip=(values["ip_xx"], values["ip_yy"], values["ip_zz"]))


LEGS = [f"x{s:g}" for s in SIZES] + sorted(OTHERS)


def failures(rows) -> list:
    return [(r.function, r.check, {k: (c.text(), [g for g in c.gates if not g[1]]) for k, c in r.cells.items()
                                   if not c.ok}) for r in rows if not r.ok]


@pytest.mark.parametrize("s", SIZES)
def test_similar_legs_pass_with_the_default_legs_figures(rows_of, s):
    """A leg s times the default (lengths s, masses s^3, inertias s^5) passes, and each
    check's figure is within a factor of 10 of the default leg's: the same points and
    states in the leg's units, the same figures to within rounding."""
    rows = rows_of(f"x{s:g}")
    assert all(r.ok for r in rows), failures(rows)
    base = {(r.function, r.check, k): c.value for r in rows_of("x1") for k, c in r.cells.items()}
    for r in rows:
        for k, c in r.cells.items():
            b = base[(r.function, r.check, k)]
            if b == 0.0 or c.value == 0.0:
                assert b == c.value == 0.0 or max(b, c.value) < 1e-15, (r.function, r.check, k, c.value, b)
            else:
                assert 0.1 <= c.value / b <= 10, (r.function, r.check, k, c.value, b)


@pytest.mark.parametrize("name", sorted(OTHERS))
def test_other_mass_distributions_and_proportions_pass(rows_of, name):
    rows = rows_of(name)
    assert all(r.ok for r in rows), failures(rows)


def test_a_leg_without_mass_says_its_forward_dynamics_is_undefined(rows_of):
    rows = {(r.function, r.check): r for r in rows_of("no mass at all")}
    fd = [r for (f, _), r in rows.items() if f == "pmleg_forward_dynamics"]
    assert fd and all("undefined" in " ".join(r.info) or "no free motion" in " ".join(r.info) for r in fd)


def test_similar_legs_get_the_same_points(generated):
    """In the leg's units the sampled task points and states are the same."""
    v = default_values(generated)
    one, big = V.Context(generated, n=500, n_dyn=50), V.Context(generated, n=500, n_dyn=50, values=similar.values(v, 7.0))
    unit = lambda ctx: ctx.units.task                                    # noqa: E731
    assert np.allclose(one.x / unit(one), big.x / unit(big), rtol=1e-12, atol=1e-14)
    for a, b, scale in zip(one.state, big.state, ("task", "rate", "acceleration", "force")):
        ua, ub = getattr(one.units, scale), getattr(big.units, scale)
        assert np.allclose(a / ua, b / ub, rtol=1e-12, atol=1e-14), scale


# --- the MuJoCo models of every leg ----------------------------------------------------------------
@pytest.mark.parametrize("name", LEGS)
def test_the_mujoco_models_of_every_leg_pass_their_checks(generated, default_model, tmp_path, name):
    """mujoco/leg.xml of every leg of the default layout, rendered from the default
    leg's derivation with the leg's values (derive.mjcf.render's ``geometry``), passes
    make generate's model checks (tests.simulate.check_models, in the leg's units)
    against the default folder's C run with those values: 0.05x to 20x, without
    gravity, without link masses or any mass, other proportions."""
    from derive import mjcf
    from tests import simulate as S
    values = leg_values(generated, name)
    for path, text in mjcf.render(default_model, geometry=geometry_of(values)).items():
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text(text)
    rows = S.check_models(generated, tmp_path, values)
    assert len(rows) == 7 and all(v <= bound for _, _, v, bound in rows), [r for r in rows if not r[2] <= r[3]]


# --- wrong code still fails, on small and large legs ---------------------------------------------
class WrongOutput:
    """A backend whose pmleg_<name> returns its first output's first entry off by the
    relative ``error`` (one wrong output of one function)."""

    def __init__(self, be, name: str, error: float):
        self.be, self.name, self.error = be, name, error
        self.kind = be.kind

    def __getattr__(self, attr):
        return getattr(self.be, attr)

    def call(self, name, *inputs, **kw):
        st, outs = self.be.call(name, *inputs, **kw)
        if name == self.name:
            outs = [o.copy() for o in outs]
            outs[0][:, 0] *= 1 + self.error
        return st, outs


#: the error of one output: 1e-6 relative in double (C and CasADi), 1e-2 in float
ERRORS = {"double": 1e-6, "casadi": 1e-6, "float": 1e-2}


@pytest.fixture(scope="module", params=(0.2, 5.0), ids=("x0.2", "x5"))
def scaled_ctx(request, generated):
    return V.Context(generated, n=3000, n_dyn=300, values=similar.values(default_values(generated), request.param))


@pytest.mark.parametrize("function", ["inverse_dynamics", "jacobian", "foot_force", "joint_rates", "mass_matrix",
                                      "forward_dynamics", "ik"])
@pytest.mark.parametrize("kind", ["double", "float", "casadi"])
def test_wrong_output_fails_on_small_and_large_legs(scaled_ctx, function, kind):
    ctx = scaled_ctx
    be = ctx.backends[kind]
    what, check = V.CHECKS[function][0]
    good = check(ctx, be)
    assert good.ok, (what, good.text(), good.gates, good.info)
    bad = check(ctx, WrongOutput(be, function, ERRORS[kind]))
    assert not bad.ok, (what, bad.text(), bad.gates, bad.info)


# --- legs a user generates: other layouts at other scales, and the extremes of size ------------
def random_leg(seed: int) -> tuple[str, float]:
    """A leg of a random layout (each limb and platform angle within 15 degrees of the
    symmetric ones), random proportions and masses, at a random size between 0.05x and
    20x: its geometry file's text and the size."""
    rng = np.random.default_rng(seed)
    s = float(np.exp(rng.uniform(np.log(0.05), np.log(20.0))))
    alpha = np.sort(rng.uniform(-15, 15, 3) + np.array([0.0, 120.0, 240.0]))
    beta = np.sort(rng.uniform(-15, 15, 3) + np.array([0.0, 120.0, 240.0]))
    l1 = rng.uniform(0.1, 0.2)
    l2 = l1 * rng.uniform(1.3, 2.2)
    leg = rng.uniform(0.1, 0.5)
    m1, m2, mp = rng.uniform(0.05, 0.3), rng.uniform(0.05, 0.3), rng.uniform(0.2, 3.0)
    ipx = rng.uniform(1e-3, 5e-3) * mp / 0.35
    ipz = ipx * rng.uniform(0.25, 0.8)             # principal moments: each at most the sum of the others
    values = dict(b=rng.uniform(0.03, 0.09), p=rng.uniform(0.02, 0.07), l1=l1, l2=l2, leg=leg, m1=m1, m2=m2, mp=mp,
                  d1=l1 * rng.uniform(0.3, 0.7), d2=l2 * rng.uniform(0.3, 0.7), dp=-leg * rng.uniform(0.1, 0.6),
                  i1=m1 * l1 ** 2 / 12, i2=m2 * l2 ** 2 / 12)
    text = checks.edited(
        DEFAULT, limb_angles_deg=str([round(float(a), 3) for a in alpha]),
        platform_angles_deg=str([round(float(b), 3) for b in beta]),
        **{k: repr(float(v) * s ** similar.power(k)) for k, v in values.items()},
        ip=str([float(v) * s ** 5 for v in (ipx, ipx * rng.uniform(0.8, 1.0), ipz)]))
    return text, s


#: the legs generated as a user would (the extremes of size, 0.05x and 20x, with robot files of
#: their own: tests/test_file_fuzz.py)
GENERATED = {"random layout 1": lambda: random_leg(3)[0], "random layout 2": lambda: random_leg(8)[0]}


@pytest.mark.parametrize("name", sorted(GENERATED))
def test_a_users_leg_generates_verified(tmp_path, name):
    """python -m derive generate verifies the leg (C double, C float, CasADi, and its
    MuJoCo model) and writes it."""
    geo = tmp_path / "leg.toml"
    geo.write_text(GENERATED[name]())
    r = subprocess.run([sys.executable, "-m", "derive", "generate", "--geometry", str(geo), "--out",
                        str(tmp_path / "gen"), "--no-figures"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "all checks passed" in r.stdout and "FAIL" not in r.stdout
    assert "MuJoCo models against the C library" in r.stdout          # tests.simulate.check_models ran
    assert (tmp_path / "gen" / "manifest.json").is_file()
