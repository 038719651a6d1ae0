"""Geometry file: every rule rejects with a message naming the key and the rule."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

from derive import geometry as geo
from tests import checks
from derive.kinematics import check_workspace

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = (ROOT / "geometry" / "default.toml").read_text()


def edited(key, value):
    """The default file with one line's value replaced (or the line removed)."""
    return checks.edited(DEFAULT, **{key: value})


def test_default_loads():
    g = geo.load(ROOT / "geometry" / "default.toml")
    assert g.l1 == 0.15 and g.limb_angles_deg == (0.0, 120.0, 240.0)
    assert len(g.params()) == len(geo.PARAM_NAMES) == 17
    check_workspace(g)


@pytest.mark.parametrize("key, value, words", [
    ("l1", "-0.15", ["l1", "positive"]),
    ("b", "0", ["b", "positive"]),
    ("leg", "nan", ["leg", "finite"]),
    ("p", "inf", ["p", "finite"]),
    ("l2", "-inf", ["l2", "finite"]),
    ("m1", "-0.1", ["m1", "mass", "must not be negative"]),
    ("mp", "-1", ["mp", "negative"]),
    ("l2", '"0.25"', ["l2", "number", "str"]),
    ("g", "true", ["g", "number", "bool"]),
    ("ip", "[1.0, 2.0]", ["ip", "3 numbers"]),
    ("ip", "[1.0, 1.0, 3.0]", ["ip", "triangle"]),
    ("ip", "[1.0, -1.0, 1.0]", ["ip", "negative"]),
    ("i1", "-1e-4", ["i1", "negative"]),
    ("g", "-9.81", ["g", "negative"]),
    ("d1", "nan", ["d1", "finite"]),
    ("limb_angles_deg", "[0.0, 120.0]", ["limb_angles_deg", "3 numbers"]),
    ("limb_angles_deg", "[0.0, 120.0, 120.0]", ["limb_angles_deg", "distinct"]),
    ("limb_angles_deg", "[0.0, 120.0, 360.0]", ["limb_angles_deg", "distinct"]),
    ("platform_angles_deg", "[10.0, 10.0, 250.0]", ["platform_angles_deg", "distinct"]),
    ("platform_angles_deg", "[0.0, 240.0, 120.0]", ["platform_angles_deg", "cannot hold"]),
    ("l1", None, ["l1", "missing"]),
])
def test_rule(key, value, words):
    with pytest.raises(geo.GeometryError) as exc:
        geo.parse(edited(key, value), source="bad.toml")
    msg = str(exc.value)
    assert msg.startswith("bad.toml: ")
    for w in words:
        assert w in msg, msg


def test_unknown_key():
    with pytest.raises(geo.GeometryError, match="l3: unknown key"):
        geo.parse(DEFAULT + "l3 = 0.1\n")


def test_not_toml():
    with pytest.raises(geo.GeometryError, match="not valid TOML"):
        geo.parse("b = = 1\n")


def test_empty_workspace():
    # links far too short to reach from the actuator circle to the platform circle
    g = geo.parse(edited("b", "0.9"))
    with pytest.raises(geo.GeometryError, match="empty workspace"):
        check_workspace(g)


def test_hold_rule_is_the_free_rotation():
    """The rejected layout really leaves psi_z free: at zero tilt, every psi_z
    satisfies the three plane constraints (for some O7x, O7y)."""
    al = [math.radians(a) for a in (0, 120, 240)]
    be = [math.radians(a) for a in (0, 240, 120)]
    w = [math.sin(al[(i + 2) % 3] - al[(i + 1) % 3]) for i in range(3)]
    for psi in (0.0, 0.3, 1.0, 2.5):
        assert abs(sum(w[i] * math.sin(be[i] + psi - al[i]) for i in range(3))) < 1e-12


@pytest.mark.parametrize("text, words", [
    (edited("l1", "-0.15"), ["l1", "positive"]),
    (DEFAULT + "bogus = 1\n", ["bogus", "unknown key"]),
    (edited("b", "0.9"), ["empty workspace"]),
])
def test_cli_rejects_and_writes_nothing(tmp_path, text, words):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "manifest.json").write_text("previous\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    r = subprocess.run([sys.executable, "-m", "derive", "generate", "--geometry", str(bad), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2
    for w in words:
        assert w in r.stderr
    assert "nothing was written" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert [p.name for p in out.iterdir()] == ["manifest.json"]
    assert (out / "manifest.json").read_text() == "previous\n"


def test_default_stroke_and_height_as_documented():
    """docs/geometry.md: untilted stroke 0.3015 m between type-1 singularities
    (not the report's 35 cm), foot centre 0.5995 m below the actuators fully extended.
    Computed with the hand-written reference IK, by scanning z."""
    import numpy as np
    from tests.reference import kinematics as ref
    g = geo.load(ROOT / "geometry" / "default.toml")
    G = ref.Geometry.from_values(g.b, g.p, g.l1, g.l2, g.leg)
    zs = np.linspace(-0.5, 0.0, 500_001)
    ok = ref.ik(G, np.column_stack([zs, 0 * zs, 0 * zs]))[2]
    stroke = zs[ok].max() - zs[ok].min()
    assert abs(stroke - 0.3015) < 2e-5 and stroke < 0.35
    assert abs((zs[ok].min() - g.leg) + 0.5995) < 2e-5
    text = (ROOT / "docs" / "geometry.md").read_text()
    assert "0.3015 m" in text and "0.5995 m" in text


def test_report_foot_map_error_as_documented(checker):
    """docs/kinematics.md quotes the report mapping's foot error: up to 229 mm."""
    import numpy as np
    st, err = checker.foot_ik_approx()
    assert abs(1e3 * err.max() - 229) < 1.0
    assert abs(1e3 * np.median(err) - 50) < 1.0
    assert "229 mm" in (ROOT / "docs" / "kinematics.md").read_text()


def test_declared_defaults_are_the_default_file():
    """geometry.PARAMETERS' defaults (the docs' table) are geometry/default.toml's values."""
    g = geo.load(ROOT / "geometry" / "default.toml")
    for prm in geo.PARAMETERS:
        assert getattr(g, prm.key) == prm.default, prm.key
    for key, _, default in geo.STRUCTURAL:
        assert getattr(g, key) == default, key


def test_docs_table_is_current():
    r = subprocess.run([sys.executable, "-m", "derive", "docs", "--check"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
