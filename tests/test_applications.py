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
    assert np.all(base > 0) and base.max() > 10 * mo.NEAR_SINGULAR
    for s, r in robots.items():
        x = x1 * [s, 1.0, 1.0]
        got = mo.inverse_condition(lib, mo.leg_struct(lib, r.leg), x)
        assert np.abs(got - base).max() <= 1e-9 * base.max(), s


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
