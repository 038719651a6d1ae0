"""The applications (python -m derive gait and jump) in the robot's own units: the
singularity measure free of units, the defaults from the robot file, similar
robots of other sizes planned with the defaults alone, and stands or plans outside
the legs' stroke refused."""

from __future__ import annotations

import numpy as np
import pytest

from derive import motion as mo
from derive.binding import PmlegC
from derive.robot import load as load_robot
from tests import similar

SCALES = (0.3, 0.5, 1.0, 3.0)


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """The robots similar to the default at SCALES (1.0: a copy of the default)."""
    base = tmp_path_factory.mktemp("similar")
    return {s: load_robot(similar.write(base / f"s{s:g}", s)) for s in SCALES}


@pytest.fixture(scope="module")
def lib(generated):
    return PmlegC(generated)


def test_similar_robots_are_similar(robots):
    r1 = robots[1.0]
    for s, r in robots.items():
        assert r.leg.l2 == pytest.approx(s * r1.leg.l2, rel=1e-15) and r.leg.ip[0] == pytest.approx(s ** 5 * r1.leg.ip[0])
        assert r.stand_height == pytest.approx(s * r1.stand_height) and r.mass == pytest.approx(s ** 3 * r1.mass)
        assert r.leg_mass == pytest.approx(s ** 3 * r1.leg_mass, rel=1e-12)


def test_the_singularity_measure_is_free_of_units(lib, robots):
    """1/cond(J D) at similar task points of similar legs is the same at every scale
    (J's z column in rad/m, scaled by l1 + l2; dividing by it instead made the half-size
    robot's trot "near a singularity" and the 0.3 one's everywhere)."""
    rng = np.random.default_rng(7)
    x1 = np.column_stack([rng.uniform(-0.38, -0.12, 300), rng.uniform(-0.5, 0.5, 300), rng.uniform(-0.5, 0.5, 300)])
    base = mo.inverse_condition(lib, mo.leg_struct(lib, robots[1.0].leg), x1)
    assert np.all(base > 0) and base.max() > mo.NEAR_SINGULAR
    for s, r in robots.items():
        x = x1 * [s, 1.0, 1.0]
        got = mo.inverse_condition(lib, mo.leg_struct(lib, r.leg), x)
        assert np.abs(got - base).max() <= 1e-9 * base.max(), s


def test_near_a_singularity_is_where_it_was_for_the_reports_leg(lib):
    """NEAR_SINGULAR with the measure free of units flags, for the report's leg, the
    samples that 2e-3 of the measure before (J's z column divided by l1 + l2) flagged:
    on z sweeps at five tilts through both ends of the stroke, within 2 %."""
    g = lib.default
    z = np.linspace(-0.41, -0.09, 64001)
    for t, d in ((0.0, 0.0), (0.3, 0.0), (0.6, 0.0), (0.4, 1.0), (0.7, 2.0)):
        x = np.column_stack([z, t * np.cos(d) + 0 * z, t * np.sin(d) + 0 * z])
        st = lib.run("pmleg_ik", g, [x], [3, 3])[0]
        s, (J,) = lib.run("pmleg_jacobian", g, [x], [9])
        J = np.where(np.isfinite(J), J, 0.0).reshape(-1, 3, 3)
        J[:, :, 0] /= g.l1 + g.l2
        sv = np.linalg.svd(J, compute_uv=False)
        before = (st == 0) & (s == 0) & (sv[:, -1] < 2e-3 * np.maximum(sv[:, 0], 1e-300))
        now = (st == 0) & (mo.inverse_condition(lib, g, x) < mo.NEAR_SINGULAR)
        assert abs(int(now.sum()) - int(before.sum())) <= 0.02 * before.sum() + 2, (t, d, now.sum(), before.sum())
        assert (now ^ before).sum() <= 0.02 * before.sum() + 2


# --- the stroke and the stand ------------------------------------------------------------------
def test_the_stroke_in_closed_form_is_the_derivations(generated):
    """derive/robot.py's untilted stroke (no SymPy) against figures/summary.json (the
    derivation's bisection on its evaluators) for the default leg, and its limb margins
    against tests/reference for layouts whose untilted platform turns and moves aside."""
    import json
    from derive import geometry as geo
    from derive import robot as rb
    from tests import checks
    from tests.reference import kinematics as ref
    default = geo.load(similar.ROOT / "geometry" / "default.toml")
    summary = json.loads((generated / "figures" / "summary.json").read_text())
    assert rb.stroke(default) == pytest.approx(tuple(summary["stroke_range_z_m"]), rel=1e-12, abs=0)
    text = (similar.ROOT / "geometry" / "default.toml").read_text()
    aside = []
    # the default; two whose platform moves aside and turns; one turned by 30 degrees; one numbered the other
    # way round (the root of P cos + Q sin = 0 kinematics.py takes is then the other one)
    for limbs, plats in (("[0.0, 120.0, 240.0]", "[0.0, 120.0, 240.0]"), ("[0.0, 100.0, 230.0]", "[10.0, 120.0, 250.0]"),
                         ("[15.0, 140.0, 260.0]", "[0.0, 90.0, 200.0]"), ("[0.0, 120.0, 240.0]", "[30.0, 150.0, 270.0]"),
                         ("[0.0, 240.0, 120.0]", "[0.0, 240.0, 120.0]")):
        leg = geo.parse(checks.edited(text, limb_angles_deg=limbs, platform_angles_deg=plats), "leg.toml")
        G = ref.Geometry.from_values(leg.b, leg.p, leg.l1, leg.l2, leg.leg, leg.limb_angles_deg,
                                     leg.platform_angles_deg)
        deep, high = rb.stroke(leg)
        z = np.concatenate([[deep, high], np.linspace(deep, high, 41)[1:-1], [deep - 0.01, high + 0.01, 0.05]])
        x = np.column_stack([z, 0 * z, 0 * z])
        A, B, _, D = ref.limb_terms(G, x)
        want = D / (A * A + B * B)
        got = np.array([rb.untilted_margin(leg, v) for v in z])
        assert np.abs(got - want).max() <= 1e-12, (limbs, plats)
        assert np.abs(want[:2]).min(axis=1).max() <= 1e-9          # a limb at type 1 at both ends
        assert np.all(want[2:-3] > 0) and np.all(want[-3:-1].min(axis=1) < 0)
        aside.append(np.ptp(rb.untilted_radial(leg)))
    assert max(aside) > 0.01


@pytest.mark.parametrize("height, says", [("0.1", "z = 0.12 m in its base frame, above its base (where the closed "
                                                  "form's mirror image closes the limbs: no stance of the leg)"),
                                          ("0.2", "z = 0.02 m in its base frame, above its base;"),
                                          ("0.3", "z = -0.08 m in its base frame, above the stroke's top"),
                                          ("0.8", "z = -0.58 m in its base frame, below the stroke's bottom"),
                                          ("0.6194", "limb 1 at a type-1 singularity")])
def test_a_stand_outside_the_stroke_is_refused(height, says):
    from derive import robot as rb
    from tests import checks
    text = checks.edited((similar.ROOT / "geometry" / "robot.toml").read_text(), stand_height=height)
    with pytest.raises(rb.RobotError) as exc:
        rb.parse(text, similar.ROOT / "geometry", "robot.toml")
    msg = str(exc.value)
    assert msg.startswith(f"robot.toml: stand_height: {height} m: leg fl's foot cannot reach the ground") and says in msg
    assert "the untilted stroke of geometry/default.toml is z in (-0.3995, -0.09798) m" in msg
    assert "stand_height in (0.318, 0.6195) m" in msg
    for ok in ("0.3181", "0.45", "0.6193"):
        assert rb.parse(checks.edited(text, stand_height=ok), similar.ROOT / "geometry", "robot.toml").stand_height == \
            float(ok)


@pytest.mark.parametrize("what", ["gait", "jump"])
def test_the_applications_refuse_a_stand_outside_the_stroke(tmp_path, what):
    """The robot file whose platforms would stand 0.12 m above their bases: exit 2,
    the rule on stderr, nothing written (derive gait planned it with exit 0)."""
    import subprocess
    import sys
    from tests import checks
    text = checks.edited((similar.ROOT / "geometry" / "robot.toml").read_text(), stand_height="0.1")
    (tmp_path / "robot.toml").write_text(text.replace('"default.toml"',
                                                      f'"{(similar.ROOT / "geometry" / "default.toml").as_posix()}"'))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "derive", what, "--robot", str(tmp_path / "robot.toml"), "--out", str(out)],
                       cwd=similar.ROOT, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert "stand_height: 0.1 m: leg fl's foot cannot reach the ground" in r.stderr and "above its base" in r.stderr
    assert "nothing was written" in r.stderr and not out.exists()


# --- the defaults in the robot's units ---------------------------------------------------------
def test_the_report_robots_defaults_are_todays(robots):
    """For the report's robot the defaults in its units are exactly the figures chosen
    on it (0.2 m/s, 0.4 s, 30 mm; the jump's 0.2 m squat and 0.5 m), and the jump's
    mass is the robot file's 9.9 kg (it was the report's 10 kg whatever the file said)."""
    from derive import gait, jump
    r = load_robot(similar.ROOT / "geometry" / "robot.toml")
    o = gait.Options().checked(r)
    assert (o.speed, o.period, o.step_height, o.body_height) == (0.2, 0.4, 0.03, 0.45)
    j = jump.Options().checked(r)
    assert (j.mass, j.squat, j.height) == (9.9, 0.2, 0.5)
    u = mo.units(r)
    assert u == mo.reference_units() and u.stroke == pytest.approx(0.3015201, abs=1e-7)
    # the fractions the docs give
    assert (gait.SPEED / u.speed, gait.PERIOD / u.time, gait.STEP_HEIGHT / u.stroke) == \
        (pytest.approx(0.09519, abs=1e-5), pytest.approx(1.8676, abs=1e-4), pytest.approx(0.09950, abs=1e-5))
    assert (jump.SQUAT / u.stroke, jump.HEIGHT / u.stroke) == (pytest.approx(0.6633, abs=1e-4),
                                                               pytest.approx(1.6583, abs=1e-4))
    # what is given stays given
    o = gait.Options(speed=0.25, step_height=0.02).checked(r)
    assert (o.speed, o.period, o.step_height) == (0.25, 0.4, 0.02)
    assert jump.Options(mass=10.0, squat=0.15).checked(r).mass == 10.0


def test_the_defaults_scale_with_the_robot(robots):
    """Similar robots: the speed as sqrt(s), the period as sqrt(s), the step, squat and
    jump heights as s, the jump's mass as s^3."""
    from derive import gait, jump
    o1, j1 = gait.Options().checked(robots[1.0]), jump.Options().checked(robots[1.0])
    for s, r in robots.items():
        o, j = gait.Options().checked(r), jump.Options().checked(r)
        assert (o.speed, o.period, o.step_height, o.body_height) == pytest.approx(
            (o1.speed * s ** 0.5, o1.period * s ** 0.5, o1.step_height * s, o1.body_height * s), rel=1e-12)
        assert (j.mass, j.squat, j.height, j.takeoff_height) == pytest.approx(
            (j1.mass * s ** 3, j1.squat * s, j1.height * s, j1.takeoff_height * s), rel=1e-12)


def test_without_gravity_the_time_scale_is_the_reports(robots):
    """g = 0: the time scale sqrt(L / g) falls back on REFERENCE_G (docs/gait.md); the
    jump needs gravity and says so."""
    from dataclasses import replace
    from derive import gait, jump
    r = robots[0.5]
    r0 = replace(r, leg=r.leg.replace(g=0.0))
    assert mo.units(r0).g == mo.REFERENCE_G == r.leg.g
    assert gait.Options().checked(r0) == gait.Options().checked(r)
    with pytest.raises(mo.MotionError, match="needs gravity: the leg geometry's g is 0.0"):
        jump.Options().checked(r0)


def run(what: str, robot, out, *options):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "derive", what, "--robot", str(robot), "--out", str(out), *options],
                          cwd=similar.ROOT, capture_output=True, text=True)


@pytest.fixture(scope="module")
def runs(tmp_path_factory, robots):
    """python -m derive gait and jump with the robot file alone, for the report's robot
    and the similar ones (0.3, the half-size 0.5, 3)."""
    import json
    out = {}
    for s in SCALES:
        folder = tmp_path_factory.mktemp(f"run{s:g}")
        robot = similar.ROOT / "geometry" / "robot.toml" if s == 1.0 else \
            similar.write(tmp_path_factory.mktemp(f"robot{s:g}"), s)
        for what in ("gait", "jump"):
            r = run(what, robot, folder / what)
            assert r.returncode == 0, (s, what, r.stderr)
            out[s, what] = json.loads((folder / what / f"{what}.json").read_text())
    return out


@pytest.mark.parametrize("s", [0.3, 0.5, 3.0])
def test_similar_robots_trot_and_jump_with_the_defaults(runs, s):
    """Each similar robot's gait and jump with the robot file alone: complete (exit 0),
    the same envelope margins and inverse condition as the report's robot (the plans
    are similar; the sample rates are not scaled, so the peaks differ by their
    sampling), its torques as s^4 and speeds as s^-1/2."""
    for what, tol in (("gait", 0.02), ("jump", 0.01)):
        a, b = runs[1.0, what], runs[s, what]
        assert b["complete"] and not b["problems"]
        assert b["min_inverse_condition_of_J"] == pytest.approx(a["min_inverse_condition_of_J"], rel=0.02)
        for i in ("1", "2", "3"):
            x, y = a["actuators"][i], b["actuators"][i]
            assert y["margin"] == pytest.approx(x["margin"], abs=tol), (what, i)
            assert y["peak_torque_Nm"] == pytest.approx(x["peak_torque_Nm"] * s ** 4, rel=0.03), (what, i)
            assert y["peak_speed_rpm"] == pytest.approx(x["peak_speed_rpm"] * s ** -0.5, rel=0.03), (what, i)
    assert runs[s, "jump"]["mass_kg"] == pytest.approx(9.9 * s ** 3, rel=1e-12)


# --- plans outside the stroke ------------------------------------------------------------------
ROBOT = similar.ROOT / "geometry" / "robot.toml"


@pytest.mark.parametrize("options, says", [
    (("--body-height", "0.1"), "--body-height 0.1: leg fl's foot cannot reach the ground from inside its stroke: its "
                               "platform would be at z = 0.12 m in its base frame, above its base"),
    (("--body-height", "0.62"), "--body-height 0.62: leg fl's foot cannot reach the ground from inside its stroke: its "
                                "platform would be at z = -0.4 m in its base frame, below the stroke's bottom"),
    (("--step-height", "0.15"), "--step-height 0.15: leg fl's swing foot, 0.15 m above the ground below its hip (the "
                                "body at 0.45 m), is out of reach from inside its stroke: its platform would be at "
                                "z = -0.08 m in its base frame, above the stroke's top"),
])
def test_a_gait_outside_the_stroke_is_refused(tmp_path, options, says):
    """A body height or a swing apex outside the stroke: exit 2, the rule, nothing written
    (--body-height 0.1 trotted the legs' mirror image with exit 0)."""
    r = run("gait", ROBOT, tmp_path / "out", *options)
    assert r.returncode == 2 and says in r.stderr, r.stderr
    assert "nothing was written" in r.stderr and not (tmp_path / "out").exists()


def test_a_jump_outside_the_stroke_is_a_problem(tmp_path):
    """A push whose platforms rise above their bases (body 0.03 .. 0.12 m): body_ik
    closes the legs' mirror image there (the jump was planned with exit 0); now each
    leg's samples there are a problem (exit 1, jump.json alone)."""
    import json
    out = tmp_path / "out"
    r = run("jump", ROBOT, out, "--takeoff-height", "0.12", "--squat", "0.09")
    assert r.returncode == 1, r.stderr
    assert "PMLEG_E_UNREACHABLE (outside the leg's stroke: body height 0.0300 .. 0.1200 m, the untilted legs reach " \
           "the ground at 0.3180 .. 0.6195 m; change --squat or --takeoff-height)" in r.stderr
    info = json.loads((out / "jump.json").read_text())
    assert sorted(p["leg"] for p in info["problems"]) == ["fl", "fr", "rl", "rr"]
    assert sorted(p.name for p in out.iterdir()) == ["jump.json"]


def test_samples_outside_the_stroke_are_problems(lib):
    """motion.evaluate: a stance whose platform body_ik puts above the base (the mirror
    image, PMLEG_OK in the C) or inside the stroke: the first a problem per leg, the
    second none."""
    from derive import gait
    r = load_robot(ROBOT)
    for height, bad in ((0.1, True), (0.45, False)):
        n = 3
        body = np.zeros((n, 6))
        body[:, 2] = height
        feet = np.broadcast_to(gait.neutral_feet(lib, r, 0.45), (n, 4, 3)).copy()
        feet[:, :, 2] = r.foot_radius
        z = np.zeros((n, 4, 3))
        plan = mo.Plan(np.arange(n) * 0.01, body, np.zeros((n, 3)), np.zeros((n, 3)), feet, z, z,
                       np.ones((n, 4), bool), np.zeros((n, 4, 3)))
        m = mo.evaluate(lib, r, plan)
        found = mo.problems(m)
        if bad:
            st, (x, _, _) = lib.run("pmleg_body_ik", mo.robot_struct(lib, r), [body, feet.reshape(n, 12)], [12, 12, 4])
            assert np.all(st == 0) and np.allclose(x[:, 0::3], 0.12)         # the C closes the mirror image
            assert [p["leg"] for p in found] == ["fl", "fr", "rl", "rr"]
            assert {p["reason"] for p in found} == {mo.outside_stroke(r)} and np.all(m.status == -2)
        else:
            assert not found and np.all(m.status == 0)


def test_the_default_step_stays_inside_the_stroke():
    """A robot standing near the top of its legs' stroke: the default step is half the
    room between its platforms and the stroke's top (0.0995 S would lift the swing
    foot's platform out of it), and its trot plans complete."""
    from derive import gait
    from derive import robot as rb
    from tests import checks
    text = checks.edited(ROBOT.read_text(), stand_height="0.34")
    r = rb.parse(text, ROBOT.parent, "robot.toml")
    o = gait.Options().checked(r)
    room = rb.stroke(r.leg)[1] - r.platform_z(0.34)[0]
    assert o.step_height == pytest.approx(room / 2, rel=1e-12) and o.step_height < 0.5 * 0.03
    assert rb.stand_problem(r, 0.34 - 0.03, "swing foot") is not None        # the report's 30 mm would not fit
    lib = mo.library(similar.ROOT / "generated", r)
    m = mo.evaluate(lib, r, gait.plan(lib, r, o))
    assert not mo.problems(m)
