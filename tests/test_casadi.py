"""The CasADi functions (generated/casadi/*.casadi) against the reference."""

import casadi as ca
import numpy as np
import pytest

from tests import workspace
from tests.checks import BOUNDS
from tests.reference import kinematics as ref


@pytest.fixture(scope="module")
def cas(generated):
    names = ["platform", "ik", "foot", "foot_ik", "foot_ik_approx", "fk", "loop_equations"]
    return {n: ca.Function.load(str(generated / "casadi" / f"{n}.casadi")) for n in names}


@pytest.fixture(scope="module")
def params(generated):
    return np.array(list(workspace.manifest(generated)["geometry"]["params"].values()))


def mapped(f, params, *args):
    n = args[0].shape[0]
    F = f.map(n)
    out = F(np.tile(params[:, None], (1, n)), *[a.T for a in args])
    out = out if isinstance(out, tuple) else (out,)
    return [np.array(o).T for o in out]


def test_names_and_signatures(cas):
    assert cas["ik"].name_in() == ["geometry", "x"] and cas["ik"].name_out() == ["theta", "phi"]
    assert cas["fk"].name_in() == ["geometry", "theta", "x0"] and cas["fk"].name_out() == ["x"]
    assert cas["platform"].size1_in(0) == 17 and cas["platform"].size1_out(0) == 6
    assert cas["foot_ik"].name_in() == ["geometry", "foot"]


def test_platform_ik_foot(cas, params, checker):
    x = checker.x
    (pose,) = mapped(cas["platform"], params, x)
    assert np.abs(pose - ref.platform(checker.G, x)).max() <= BOUNDS["pose"]
    th, ph = mapped(cas["ik"], params, x)
    th_r, ph_r, _ = ref.ik(checker.G, x)
    assert np.abs(th - th_r).max() <= BOUNDS["theta"]
    assert np.abs(ph - ph_r).max() <= BOUNDS["phi"]
    assert ref.loop_residual(checker.G, x, th, ph).max() <= BOUNDS["residual"]
    (F,) = mapped(cas["foot"], params, x)
    assert np.abs(F - ref.foot(checker.G, x)).max() <= BOUNDS["foot"]


def test_unreachable_is_nan(cas, params, checker):
    th, _ = mapped(cas["ik"], params, checker.x_far[:200])
    assert np.all(np.any(np.isnan(th), axis=1))


def test_loop_equations_vanish(cas, params, checker):
    x = checker.x[:2000]
    th, _, _ = ref.ik(checker.G, x)
    (f,) = mapped(cas["loop_equations"], params, x, np.cos(th), np.sin(th))
    assert np.abs(f).max() < 1e-15


def test_fk_and_foot_ik_round_trips(cas, params, checker):
    x = checker.x_fk[:300]
    th, _, _ = ref.ik(checker.G, x)
    home = np.tile(ref.home(checker.G), (len(x), 1))
    errs = [np.abs(np.array(cas["fk"](params, th[k], home[k])).ravel() - x[k]).max() for k in range(len(x))]
    assert max(errs) <= BOUNDS["fk"]
    F = ref.foot(checker.G, x)
    errs = [np.abs(np.array(cas["foot_ik"](params, F[k])).ravel() - x[k]).max() for k in range(len(x))]
    assert max(errs) <= BOUNDS["foot_ik"]


def test_casadi_and_c_agree(cas, params, checker):
    x = checker.x[:3000]
    th_cas, _ = mapped(cas["ik"], params, x)
    _, (th_c, _) = checker.c.run("pmleg_ik", checker.g, [x], [3, 3])
    assert np.abs(th_cas - th_c).max() < 1e-13


def test_velocity_functions_agree_with_c(generated, params, checker):
    """jacobian, foot_jacobian, singularity, joint_rates: CasADi equals the C
    (which the finite-difference tests check against the reference)."""
    load = {n: ca.Function.load(str(generated / "casadi" / f"{n}.casadi"))
            for n in ("jacobian", "foot_jacobian", "singularity", "joint_rates")}
    assert load["joint_rates"].name_in() == ["geometry", "x", "xd", "xdd"]
    assert load["joint_rates"].name_out() == ["thetad", "thetadd"]
    x = workspace.reachable(checker.G, 3000, seed=41, margin=4e-4)
    rng = np.random.default_rng(42)
    xd, xdd = rng.normal(size=x.shape), rng.normal(size=x.shape)
    for name, ins, width in [("jacobian", [x], [9]), ("foot_jacobian", [x], [9]),
                             ("singularity", [x], [4]), ("joint_rates", [x, xd, xdd], [3, 3])]:
        outs_cas = mapped(load[name], params, *ins)
        st, outs_c = checker.c.run(f"pmleg_{name}", checker.g, ins, width)
        assert np.all(st == 0)
        for oc, ok in zip(outs_cas, outs_c):
            scale = np.maximum(1.0, np.abs(ok).max(axis=1))
            assert (np.abs(oc - ok).max(axis=1) / scale).max() <= 1e-11, name


def test_passive_rates(generated, params, checker):
    """phidot, phiddot (CasADi only: the contract has no C function for them) against
    differences of the reference phi along smooth trajectories."""
    f = ca.Function.load(str(generated / "casadi" / "passive_rates.casadi"))
    x = workspace.reachable(checker.G, 2000, seed=43, margin=4e-4)
    rng = np.random.default_rng(44)
    xd = rng.uniform(-1, 1, x.shape) * np.array([0.2, 0.5, 0.5])
    xdd = rng.uniform(-1, 1, x.shape) * np.array([2.0, 5.0, 5.0])
    phid, phidd = mapped(f, params, x, xd, xdd)
    from tests.checks import rel_err, trajectory_derivatives
    v, a = trajectory_derivatives(lambda q: ref.ik(checker.G, q)[1], x, xd, xdd)
    assert rel_err(phid, v).max() < 1e-7
    assert rel_err(phidd, a).max() < 1e-7


def _inputs_for(name, G, rng, n=1500):
    """Arguments (by name) for every function, from reachable states of the leg."""
    x = workspace.reachable(G, n, seed=71, margin=4e-4)
    th = ref.ik(G, x)[0]
    args = {"x": x, "xd": rng.uniform(-1, 1, x.shape) * [1.0, 4.0, 4.0],
            "xdd": rng.uniform(-1, 1, x.shape) * [30.0, 100.0, 100.0],
            "f_foot": rng.uniform(-1, 1, x.shape) * [50.0, 50.0, 300.0], "theta": th,
            "x0": x + rng.uniform(-1, 1, x.shape) * [1e-3, 5e-3, 5e-3], "foot": ref.foot(G, x),
            "tau": rng.uniform(-1, 1, x.shape) * [2.0, 2.0, 2.0], "cos_theta": np.cos(th), "sin_theta": np.sin(th),
            "k_theta": rng.uniform(1.0, 40.0, x.shape)}
    return args


def test_every_casadi_function_equals_its_c_twin(generated, params, checker):
    """Every declared function that has both: the CasADi function (which evaluates the
    same derivation steps, solves and guards) equals the C on the same inputs, and
    fails (NaN) exactly where the C refuses; a far point of each is refused by both."""
    from derive import api
    rng = np.random.default_rng(72)
    args = _inputs_for("all", checker.G, rng)
    far = workspace.unreachable(checker.G, 200, seed=73)
    args_far = dict(args) | {"x": np.concatenate([far, args["x"][200:]])}
    for decl in api.FUNCTIONS:
        if not (decl.c and decl.casadi) or decl.on == "robot":    # body_ik: tests/test_c_body_ik.py
            continue
        f = ca.Function.load(str(generated / "casadi" / f"{decl.casadi}.casadi"))
        assert f.name_in() == ["geometry"] + [a.name for a in decl.inputs], decl.name
        assert f.name_out() == [a.name for a in decl.outputs], decl.name
        for case in (args, args_far):
            ins = [case[a.name] for a in decl.inputs]
            st, outs_c = checker.c.run(f"pmleg_{decl.name}", checker.g, ins, [a.size for a in decl.outputs])
            outs_cas = mapped(f, params, *ins)
            fin = np.all([np.all(np.isfinite(o), axis=1) for o in outs_cas], axis=0)
            assert np.array_equal(st == 0, fin), (decl.name, int(np.sum((st == 0) != fin)))
            assert fin.mean() > 0.5
            for oc, ok in zip(outs_cas, outs_c):
                scale = np.maximum(1.0, np.abs(ok[fin]).max(axis=1))
                err = (np.abs(oc[fin] - ok[fin]).max(axis=1) / scale).max()
                assert err <= 1e-10, (decl.name, err)
