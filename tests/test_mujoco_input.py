"""Bad input for the MuJoCo models: a geometry whose home pose does not assemble, a
robot file whose legs overlap or whose feet cannot reach the ground, and the robot
file's own rules. Each gives one message naming the file, the key and the reason,
and nothing is written."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from derive import robot as rob
from derive.geometry import GeometryError
from tests import checks

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = (ROOT / "geometry" / "default.toml").read_text()
ROBOT = (ROOT / "geometry" / "robot.toml").read_text()


def edited(text, key, value):
    """``text`` with the first line assigning ``key`` set to ``value`` (None: removed)."""
    return checks.edited(text, **{key: value})


def run(tmp_path, geometry_text=DEFAULT, robot_text=None):
    """The generation, without the verification, of a geometry file and a robot file of
    its legs (or none) in tmp_path (tests/file_fuzz.py generate)."""
    from tests.file_fuzz import generate
    robot = None if robot_text is None else robot_text.replace('"default.toml"', '"leg.toml"')
    return generate(tmp_path, geometry_text, robot, verify=False)


def assert_rejected(r, tmp_path, *words):
    assert r.returncode == 2, r.stderr
    first = r.stderr.splitlines()[0]
    for w in words:
        assert w in first, (w, r.stderr)
    assert "nothing was written" in r.stderr
    inputs = ["leg.toml"] + (["robot.toml"] if (tmp_path / "robot.toml").exists() else [])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(inputs)


def test_home_pose_that_does_not_assemble(tmp_path):
    """A geometry whose workspace is not empty but whose home pose leaves limb 2 open is
    refused by the generator (its MuJoCo model), nothing written. Inside the file's
    proportions (p at most (l1 + l2) / 3) none was found: the file refuses this one first,
    so it is made past the file's rules."""
    import dataclasses

    from derive import generation, geometry
    text = checks.edited(DEFAULT, limb_angles_deg="[0.0, 100.0, 200.0]", p="0.3", l1="0.1", d1="0.05")
    with pytest.raises(GeometryError, match="p: must be between"):
        geometry.parse(text, source="leg.toml")
    g = dataclasses.replace(geometry.parse(checks.edited(text, p="0.04"), source="leg.toml"), p=0.3)
    with pytest.raises(GeometryError) as exc:
        generation.generate(g, tmp_path / "out", figures=False)
    for w in ("leg.toml: l1, l2, b, p:", "home pose", "does not assemble", "limb 2 cannot close"):
        assert w in str(exc.value), (w, str(exc.value))
    assert not (tmp_path / "out").exists() and not list(tmp_path.iterdir())


def test_overlapping_legs(tmp_path):
    text = ROBOT.replace("position = [0.25, -0.215, 0.0]", "position = [0.25, -0.1, 0.0]")
    r = run(tmp_path, robot_text=text)
    assert_rejected(r, tmp_path, "robot.toml: mounts.fr.position:", "legs fl and fr overlap")


def test_feet_that_cannot_reach_the_ground(tmp_path):
    r = run(tmp_path, robot_text=edited(ROBOT, "stand_height", "0.8"))
    assert_rejected(r, tmp_path, "robot.toml: stand_height:", "foot cannot reach the ground")
    r = run(tmp_path, robot_text=edited(ROBOT, "stand_height", "0.2"))          # above the stroke's top
    assert_rejected(r, tmp_path, "robot.toml: stand_height:", "foot cannot reach the ground")
    # the platforms 0.12 m above their bases, where the closed form's mirror image closes the limbs
    r = run(tmp_path, robot_text=edited(ROBOT, "stand_height", "0.1"))
    assert_rejected(r, tmp_path, "robot.toml: stand_height: 0.1 m:", "foot cannot reach the ground",
                    "z = 0.12 m", "above its base", "stand_height in (0.318, 0.6195) m")


def test_stand_beyond_the_stall_torque(tmp_path):
    r = run(tmp_path, robot_text=edited(ROBOT, "stall_torque", "0.5"))
    assert_rejected(r, tmp_path, "robot.toml: stall_torque:", "more than the stall torque")


def test_other_geometry_writes_leg_xml_only(tmp_path):
    """A robot file whose legs are another geometry: leg.xml written, robot.xml not, and why."""
    (tmp_path / "leg.toml").write_text(edited(DEFAULT, "l2", "0.26"))
    r = subprocess.run([sys.executable, "-m", "derive", "generate", "--geometry", str(tmp_path / "leg.toml"),
                        "--out", str(tmp_path / "out"), "--no-verify", "--no-figures"], cwd=ROOT, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    assert "robot.xml not written" in r.stderr and "geometry/default.toml, not of leg.toml" in r.stderr
    assert sorted(p.name for p in (tmp_path / "out" / "mujoco").iterdir()) == ["leg.xml"]


def parse(text):
    return rob.parse(text, ROOT / "geometry", "robot.toml")


@pytest.mark.parametrize("key, value, words", [
    ("mass", "4.0", ["mass:", "more than its four legs"]),
    ("mass", '"heavy"', ["mass:", "must be a number"]),
    ("foot_radius", "0.0", ["foot_radius:", "must be > 0"]),
    ("servo_kv", "-1.0", ["servo_kv:", "must not be negative"]),
    ("body_size", "[0.75, 0.4]", ["body_size:", "list of 3 numbers"]),
    ("friction", None, ["friction:", "missing key"]),
    ("leg_geometry", '"nowhere.toml"', ["leg_geometry:", "no such file"]),
])
def test_robot_file_rules(key, value, words):
    with pytest.raises(GeometryError) as exc:
        parse(edited(ROBOT, key, value))
    text = str(exc.value)
    assert text.startswith("robot.toml: ")
    for w in words:
        assert w in text


def test_robot_file_unknown_keys():
    with pytest.raises(rob.RobotError, match="robot.toml: colour: unknown key"):
        parse('colour = "red"\n' + ROBOT)
    with pytest.raises(rob.RobotError, match="mounts.fl.pitch_deg: unknown key"):
        parse(ROBOT.replace("[mounts.fl]\n", "[mounts.fl]\npitch_deg = 1.0\n"))
    with pytest.raises(rob.RobotError, match="mounts.xx: unknown key"):
        parse(ROBOT + "[mounts.xx]\nposition = [0.0, 0.0, 0.0]\nyaw_deg = 0.0\n")


def test_default_robot_file():
    r = rob.load(ROOT / "geometry" / "robot.toml")
    assert r.leg.source == "geometry/default.toml" and [m.name for m in r.mounts] == list(rob.LEGS)
    assert r.body_mass == pytest.approx(9.9 - 4 * 1.01, rel=1e-14)


def test_models_of_a_leg_without_mass_or_gravity_load(tmp_path):
    """Masses and moments of inertia of 0 (a leg without mass, as derive jump --massless
    uses) give MuJoCo models that load: MuJoCo refuses a moving body whose mass or
    moment is below mjMINVAL, so those parts get derive.mjcf's MUJOCO_MIN_MASS and
    MUJOCO_MIN_INERTIA (in the leg's units). And with g = 0 the robot stands on its feet though they carry
    no weight (the stand's check of the feet's support takes their shares of any weight)."""
    import mujoco
    from derive import mjcf
    text = checks.edited(DEFAULT, m1="0.0", m2="0.0", mp="0.0", i1="0.0", i2="0.0", ip="[0.0, 0.0, 0.0]", g="0.0")
    r = run(tmp_path, text, ROBOT)
    assert r.returncode == 0, r.stderr
    from derive import geometry
    leg = geometry.parse(text)
    _, least_mass, least_moment = mjcf.least(leg)
    for name in ("leg", "robot"):
        m = mujoco.MjModel.from_xml_path(str(tmp_path / "out" / "mujoco" / f"{name}.xml"))
        parts = [b for b in range(m.nbody) if re.search(r"(^|_)(lower_\d|upper_\d|platform)$", m.body(b).name)]
        assert len(parts) == 7 * (4 if name == "robot" else 1), name
        for b in parts:
            assert m.body_mass[b] == pytest.approx(least_mass, rel=1e-9), (name, m.body(b).name)
            assert m.body_inertia[b].min() == pytest.approx(least_moment, rel=1e-9), (name, m.body(b).name)
        assert np.all(m.opt.gravity == 0)
        if name == "robot":
            assert m.body("body").mass[0] == pytest.approx(9.9)
