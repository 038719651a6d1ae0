"""Every rule of the geometry and robot files at its edge: the value at the edge is
accepted, one just beyond it refused with a message naming the key, the value and the
rule (derive/geometry.py PARAMETERS, derive/robot.py KEYS; docs/geometry.md,
docs/simulation.md). And what the ranges are for: the float build holds every accepted
combination (the committed library at the corners of the ranges, against the double
build), and its printer never prints a literal the float cannot hold."""

from pathlib import Path

import numpy as np
import pytest

from derive import geometry as geo
from derive import robot as rob
from tests import checks

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = (ROOT / "geometry" / "default.toml").read_text()
ROBOT = (ROOT / "geometry" / "robot.toml").read_text()

#: The default leg 400 times smaller (its longest length 0.625 mm, its shortest p at the
#: smallest length 0.1 mm) and 4000 times larger (l2 at the largest, 1 km), its masses
#: and inertias kept or zero so that they keep their rules; what the edges below edit.
SMALL = dict(b="0.00015", p="0.0001", l1="0.000375", l2="0.000625", leg="0.0005", d1="0.0001875",
             d2="0.0003125", dp="-0.0002", i1="0.0", i2="0.0", ip="[0.0, 0.0, 0.0]")
LARGE = dict(b="240.0", p="160.0", l1="600.0", l2="1000.0", leg="800.0", d1="300.0", d2="500.0", dp="-320.0")

#: (the edits at the edge: accepted, the edits just beyond it: refused, the key named,
#: words of the rule the message must name). The value just beyond is in the message.
EDGES = [
    # ranges: what the float build can hold
    (SMALL, {**SMALL, "p": "9.9999e-5"}, "p", ["a length", "between 0.0001 and 1000 m"]),
    (LARGE, {**LARGE, "l2": "1000.001"}, "l2", ["a length", "between 0.0001 and 1000 m", "float build"]),
    ({"b": "0.06"}, {"b": "0.0"}, "b", ["a length must be positive"]),
    ({"m1": "1e-6", "i1": "0.0"}, {"m1": "9.99e-7", "i1": "0.0"}, "m1", ["a mass", "0 or between 1e-06 and 10000 kg"]),
    ({"m2": "1e4"}, {"m2": "1.0001e4"}, "m2", ["a mass", "10000 kg", "float build"]),
    ({"mp": "0.0", "ip": "[0.0, 0.0, 0.0]"}, {"mp": "-1e-300", "ip": "[0.0, 0.0, 0.0]"}, "mp",
     ["a mass must not be negative"]),
    ({"i1": "1e-14"}, {"i1": "9.9e-15"}, "i1", ["a moment of inertia", "0 or between 1e-14"]),
    ({"i2": "0.0"}, {"i2": "-1e-14"}, "i2", ["must not be negative"]),
    ({"ip": "[1e-14, 1e-14, 1e-14]"}, {"ip": "[1e-14, 9e-15, 1e-14]"}, "ip[1]", ["a principal moment of inertia"]),
    ({"ip": "[0.0022, 0.0022, 0.0003]"}, {"ip": "[1.0001e11, 1e11, 1e11]"}, "ip[0]", ["1e+11", "float build"]),
    ({"g": "0.0"}, {"g": "-1e-300"}, "g", ["gravity", "must not be negative"]),
    ({"g": "1e-6"}, {"g": "9.9e-7"}, "g", ["gravity", "0 or between 1e-06 and 1000 m/s^2"]),
    ({"g": "1000.0"}, {"g": "1000.01"}, "g", ["gravity", "1000 m/s^2"]),
    # proportions (l1 + l2 = 0.4 m, leg + p = 0.24 m)
    ({"l1": "0.0625", "d1": "0.03", "i1": "1e-5"}, {"l1": "0.0624", "d1": "0.03", "i1": "1e-5"}, "l1",
     ["at least (l1 + l2) / 5", "thin shell"]),
    ({"l2": "0.0375", "d2": "0.02", "i2": "1e-5"}, {"l2": "0.0374", "d2": "0.02", "i2": "1e-5"}, "l2",
     ["at least (l1 + l2) / 5"]),
    ({"b": "0.4"}, {"b": "0.40001"}, "b", ["at most l1 + l2"]),
    ({"p": "0.004"}, {"p": "0.00399"}, "p", ["between (l1 + l2) / 100 and (l1 + l2) / 3", "cond(J)"]),
    ({"p": "0.13333333333333333"}, {"p": "0.1334"}, "p", ["between (l1 + l2) / 100 and (l1 + l2) / 3", "folds"]),
    ({"leg": "0.04"}, {"leg": "0.03999"}, "leg", ["between (l1 + l2) / 10 and 5 (l1 + l2)"]),
    ({"leg": "2.0"}, {"leg": "2.0001"}, "leg", ["between (l1 + l2) / 10 and 5 (l1 + l2)", "foot inverse"]),
    ({"d1": "-0.15"}, {"d1": "-0.15001"}, "d1", ["between -l1 and 2 l1", "centre of mass"]),
    ({"d1": "0.3"}, {"d1": "0.30001"}, "d1", ["between -l1 and 2 l1"]),
    ({"d2": "-0.25"}, {"d2": "-0.25001"}, "d2", ["between -l2 and 2 l2"]),
    ({"d2": "0.5"}, {"d2": "0.50001"}, "d2", ["between -l2 and 2 l2"]),
    ({"dp": "-0.24"}, {"dp": "-0.24001"}, "dp", ["between -(leg + p) and leg + p"]),
    ({"dp": "0.24"}, {"dp": "0.24001"}, "dp", ["between -(leg + p) and leg + p"]),
    ({"i1": "0.00225"}, {"i1": "0.002251"}, "i1", ["at most m1 l1^2", "radius of gyration"]),
    ({"i2": "0.0075"}, {"i2": "0.007501"}, "i2", ["at most m2 l2^2"]),
    ({"ip": "[0.02016, 0.02016, 0.02016]"}, {"ip": "[0.02016, 0.020161, 0.02016]"}, "ip[1]",
     ["at most mp (leg + p)^2"]),
    ({"m1": "0.0", "i1": "0.0"}, {"m1": "0.0"}, "i1", ["a body without mass has no inertia"]),
    # the structural angles: one turn, and apart
    ({"limb_angles_deg": "[-360.0, 120.0, 240.0]"}, {"limb_angles_deg": "[-360.001, 120.0, 240.0]"},
     "limb_angles_deg[0]", ["within one turn", "-360 and 360"]),
    ({"platform_angles_deg": "[360.0, 120.0, 240.0]"}, {"platform_angles_deg": "[0.0, 120.0, 1e20]"},
     "platform_angles_deg[2]", ["within one turn"]),
    ({"limb_angles_deg": "[0.0, 5.0, 240.0]", "platform_angles_deg": "[0.0, 5.0, 240.0]"},
     {"limb_angles_deg": "[0.0, 4.999, 240.0]", "platform_angles_deg": "[0.0, 5.0, 240.0]"}, "limb_angles_deg",
     ["at least 5 degrees apart", "(0.0, 4.999)", "ill-conditioned"]),
]


def _value_of(edits: dict, key: str) -> str | None:
    """The offending entry's text as the message shows it (the repr of its float; the
    default file's where the row keeps it); None for a list named as a whole (its row's
    words name the entries)."""
    name, _, index = key.partition("[")
    text = edits.get(name, repr(next((p.default for p in geo.PARAMETERS if p.key == name), None)))
    if index:
        text = text.strip("[]").split(",")[int(index.rstrip("]"))]
    return None if text.startswith("[") else repr(float(text) + 0.0)


@pytest.mark.parametrize("good, bad, key, words", EDGES, ids=[f"{e[2]}-{k}" for k, e in enumerate(EDGES)])
def test_edge(good, bad, key, words):
    geo.parse(checks.edited(DEFAULT, **good))
    with pytest.raises(geo.GeometryError) as exc:
        geo.parse(checks.edited(DEFAULT, **bad), source="bad.toml")
    e = exc.value
    assert e.key == key and str(e).startswith(f"bad.toml: {key}: "), str(e)
    value = _value_of(bad, key)
    assert value is None or value in e.rule, str(e)
    for w in words:
        assert w in e.rule, (w, str(e))


def test_every_rule_has_its_edge():
    """Each key's range and proportion is at the edge of some row above."""
    named = {key.split("[")[0] for _, _, key, _ in EDGES}
    assert named == set(geo.ANGLE_KEYS + geo.STRUCT_KEYS)
    text = " ".join(" ".join(w) for *_, w in EDGES)
    for prm in geo.PARAMETERS:
        assert prm.relation is None or prm.relation.text in text, prm.key
    assert "within one turn" in text and f"at least {geo.ANGLE_SEPARATION:g} degrees apart" in text


@pytest.mark.parametrize("edits", [
    dict(m1="0.0", m2="0.0", i1="0.0", i2="0.0"),                               # massless links
    dict(m1="0.0", m2="0.0", mp="0.0", i1="0.0", i2="0.0", ip="[0.0, 0.0, 0.0]"),  # no mass at all
    dict(g="0.0"),
    dict(d1="-0.0", dp="0"),                                                     # integers, a negative zero
])
def test_massless_and_weightless_legs_are_accepted(edits):
    g = geo.parse(checks.edited(DEFAULT, **edits))
    assert all(str(getattr(g, k)) != "-0.0" for k in ("d1", "dp"))


@pytest.mark.parametrize("value, words", [
    ("nan", ["must be finite", "nan"]), ("-inf", ["must be finite", "-inf"]), ("1e400", ["must be finite", "inf"]),
    ("9" * 400, ["must be finite", "an integer of 400 digits", "beyond a double"]),
    ("9" * 5000, ["must be a number", "more than 4300 digits"]),
    ('"0.15"', ["must be a number", "str '0.15'"]), ("true", ["must be a number", "bool"]),
    ("1979-05-27", ["must be a number", "date"]), ("[0.15]", ["must be a number", "list"]),
    ("{ x = 1 }", ["must be a number", "dict"]), ('"' + "x" * 500 + '"', ["must be a number", "..."]),
])
def test_what_is_not_a_number(value, words):
    with pytest.raises(geo.GeometryError) as exc:
        geo.parse(checks.edited(DEFAULT, l1=value), source="bad.toml")
    assert exc.value.key == "l1" and len(str(exc.value)) < 200, str(exc.value)
    for w in words:
        assert w in exc.value.rule, (w, str(exc.value))


# --- the robot file -------------------------------------------------------------------
def robot(**edits):
    return rob.parse(checks.edited(ROBOT, **edits), ROOT / "geometry", "robot.toml")


#: (the key, its value at the edge, just beyond, the key named, words) in the robot file;
#: the mounts by their first line (mounts.fl), which checks.edited edits.
ROBOT_EDGES = [
    ("body_size", "[0.0001, 0.4, 0.05]", "[9.9e-5, 0.4, 0.05]", "body_size[0]", ["between 0.0001 and 1000 m"]),
    ("body_size", "[0.75, 1000.0, 0.05]", "[0.75, 1000.1, 0.05]", "body_size[1]", ["between 0.0001 and 1000 m"]),
    ("mass", "1e6", "1.0001e6", "mass", ["between 1e-06 and 1e+06 kg"]),
    ("mass", repr(4 * 1.01 + 2e-6), repr(4 * 1.01 + 0.5e-6), "mass", ["more than its four legs", "1e-06 kg"]),
    ("stand_height", "1000.0", "1000.1", "stand_height", ["between 0.0001 and 1000 m"]),
    ("foot_radius", "0.0001", "9.9e-5", "foot_radius", ["between 0.0001 and 1000 m"]),
    ("friction", "1e-5", "9.9e-6", "friction", ["between 1e-05 and 100", "mjMINMU"]),
    ("friction", "100.0", "100.1", "friction", ["between 1e-05 and 100"]),
    ("servo_kp", "1e-6", "9.9e-7", "servo_kp", ["between 1e-06 and 1e+09 N m/rad"]),
    ("servo_kp", "1e9", "1.01e9", "servo_kp", ["1e+09 N m/rad"]),
    ("servo_kv", "0.0", "-1e-300", "servo_kv", ["must not be negative"]),
    ("servo_kv", "1e-9", "9.9e-10", "servo_kv", ["0 or between 1e-09 and 1e+07 N m s/rad"]),
    ("servo_kv", "1e7", "1.01e7", "servo_kv", ["1e+07 N m s/rad"]),
    ("stall_torque", "1e9", "1.01e9", "stall_torque", ["between 1e-06 and 1e+09 N m"]),
    ("stall_torque", "1e-6", "9.9e-7", "stall_torque", ["between 1e-06 and 1e+09 N m"]),
    ("no_load_speed", "1e-3", "9.9e-4", "no_load_speed", ["between 0.001 and 100000 rad/s"]),
    ("no_load_speed", "1e5", "1.01e5", "no_load_speed", ["100000 rad/s"]),
    ("position", "[1000.0, 0.215, 0.0]", "[1000.1, 0.215, 0.0]", "mounts.fl.position[0]",
     ["between -1000 and 1000 m", "float build"]),
    ("position", "[0.25, 0.215, -1000.0]", "[0.25, 0.215, -1000.1]", "mounts.fl.position[2]",
     ["between -1000 and 1000 m"]),
    ("yaw_deg", "-360.0", "-360.001", "mounts.fl.yaw_deg", ["between -360 and 360 deg", "one turn"]),
    ("yaw_deg", "360.0", "1e20", "mounts.fl.yaw_deg", ["between -360 and 360 deg"]),
]


@pytest.mark.parametrize("key, good, bad, named, words", ROBOT_EDGES,
                         ids=[f"{e[3]}-{k}" for k, e in enumerate(ROBOT_EDGES)])
def test_robot_edge(key, good, bad, named, words):
    try:
        r = robot(**{key: good})
        assert r.mass > 0
    except rob.RobotError as e:     # a stricter rule: the default leg stands inside its stroke
        assert named in ("stand_height", "mounts.fl.position[2]") and e.key == "stand_height" \
            and "inside its stroke" in e.rule, str(e)
    with pytest.raises(rob.RobotError) as exc:
        robot(**{key: bad})
    e = exc.value
    assert e.key == named and str(e).startswith(f"robot.toml: {named}: "), str(e)
    entry = bad.strip("[]").split(",")[int(named[-2])] if named.endswith("]") else bad
    assert repr(float(entry)) in e.rule, str(e)
    for w in words:
        assert w in e.rule, (w, str(e))


def test_every_robot_key_has_its_edge():
    named = {e[3].split("[")[0].replace("mounts.fl.", "") for e in ROBOT_EDGES}
    assert named == {k.key for k in rob.KEYS + rob.MOUNT_KEYS if k.kind != "string"}


@pytest.mark.parametrize("key, value, words", [
    ("friction", "nan", ["must be finite"]), ("stall_torque", "inf", ["must be finite"]),
    ("mass", "9" * 5000, ["more than 4300 digits"]), ("servo_kp", '"stiff"', ["must be a number", "str"]),
    ("body_size", "[1.0, 1.0]", ["list of 3 numbers"]), ("leg_geometry", "7", ["must be a file name", "7"]),
    ("leg_geometry", '""', ["must be a file name"]), ("yaw_deg", "true", ["must be a number", "bool"]),
    ("leg_geometry", '"' + "x" * 300 + '.toml"', ["cannot be a file's name", "File name too long", "..."]),
    ("leg_geometry", '"nowhere.toml"', ["no such file: 'nowhere.toml'"]),
])
def test_robot_values_that_are_not_numbers(key, value, words):
    with pytest.raises(rob.RobotError) as exc:
        robot(**{key: value})
    assert exc.value.key.split(".")[-1].split("[")[0] == key, str(exc.value)
    for w in words:
        assert w in exc.value.rule, (w, str(exc.value))


# --- what the ranges are for ------------------------------------------------------------
def _corner(c, s, sig, inertia, g):
    """The library's default geometry scaled: lengths by s, masses by sig, inertias to
    ``inertia`` times the default's ratio (the relation's edge when None), gravity g."""
    d = {p.key: p.default for p in geo.PARAMETERS}
    v = {k: d[k] * s for k in ("b", "p", "l1", "l2", "leg", "d1", "d2", "dp")}
    v |= {k: d[k] * sig for k in ("m1", "m2", "mp")}
    edge = {"i1": v["m1"] * v["l1"] ** 2, "i2": v["m2"] * v["l2"] ** 2, "ip": v["mp"] * (v["leg"] + v["p"]) ** 2}
    for k in ("i1", "i2"):
        v[k] = edge[k] if inertia is None else inertia
    v["ip"] = [edge["ip"]] * 3 if inertia is None else [inertia] * 3
    v["g"] = g
    return v, c.geometry(**v)


#: The corners of the ranges: the default leg scaled to the smallest length (p = 0.1 mm)
#: and to the largest (l2 = 1 km), its masses to the smallest (m1 = 1 mg) and the largest
#: (mp = 10 t), its inertias at their proportion's edge or the smallest (1e-14), gravity
#: at its least and most.
CORNERS = [(s, sig, inertia, g) for s in (0.0025, 4000.0) for sig in (1e-5, 1e4 / 0.35)
           for inertia in (None, 1e-14) for g in (1e-6, 1e3)]


@pytest.fixture(scope="module")
def builds(generated):
    from tests.pmleg_c import PmlegC
    return PmlegC(generated), PmlegC(generated, "float")


def _run(builds, s, sig, inertia, g, x0, xd0, xdd0, f0):
    """Float against double at the same float-rounded inputs, with the inputs of the
    scaled leg (lengths s, time sqrt(s / g) so that every output scales and the figures
    do not: relative errors of the double build's outputs), per function."""
    from tests.pmleg_c import OK
    c64, c32 = builds
    T = np.sqrt(s * 9.81 / g)
    x, xd, xdd = x0 * [s, 1, 1], xd0 * [s, 1, 1] / T, xdd0 * [s, 1, 1] / T ** 2
    f = f0 * sig * s / T ** 2
    x, xd, xdd, f = (a.astype(np.float32).astype(np.float64) for a in (x, xd, xdd, f))
    _, g64 = _corner(c64, s, sig, inertia, g)
    _, g32 = _corner(c32, s, sig, inertia, g)
    out = {}

    def compare(name, ins, width):
        s64, (o64,) = c64.run(name, g64, ins, [width])
        s32, (o32,) = c32.run(name, g32, ins, [width])
        both = (s64 == OK) & (s32 == OK)
        err = np.abs(o32 - o64).max(axis=1) / np.abs(o64).max(axis=1)
        out[name] = (float(np.median(err[both])) if both.any() else np.inf, float(np.mean(s32 == s64)))
        return o64

    compare("pmleg_jacobian", [x], 9)
    compare("pmleg_singularity", [x], 4)
    tau = compare("pmleg_inverse_dynamics", [x, xd, xdd, f], 3).astype(np.float32).astype(np.float64)
    compare("pmleg_mass_matrix", [x], 9)
    compare("pmleg_forward_dynamics", [x, xd, tau, f], 3)
    compare("pmleg_foot_force", [x, xd, xdd, tau], 3)
    compare("pmleg_foot_stiffness", [x, np.ones_like(x) * sig * s * 9.81], 9)
    return out


def test_the_float_build_holds_the_corners_of_the_ranges(generated, builds):
    """At every corner of the accepted ranges the float build agrees with the double
    build as well as for the default leg (median relative error at most 10 times the
    default's, the same statuses at 99 % of the points): nothing it forms overflows
    or underflows. The geometry is a runtime value, so the committed library serves."""
    from tests import workspace
    G = workspace.reference_geometry(generated)
    x0 = workspace.reachable(G, 400, 5, tilt=0.5, margin=0.05)
    rng = np.random.default_rng(3)
    xd0, xdd0, f0 = (rng.normal(size=x0.shape) * w for w in ([0.3, 1, 1], [3, 10, 10], [10, 10, 10]))
    for s, sig, inertia, g in CORNERS:
        # the default leg with the same proportions, mass distribution and time scale
        base = _run(builds, 1.0, 1.0, None if inertia is None else inertia / (sig * s * s), 9.81, x0, xd0, xdd0, f0)
        got = _run(builds, s, sig, inertia, g, x0, xd0, xdd0, f0)
        for name, (err, same) in got.items():
            assert err <= 10 * base[name][0] + 1e-7 and same >= 0.99, ((s, sig, inertia, g), name, err,
                                                                         base[name][0], same)


def test_the_ranges_are_what_the_corners_hold():
    """The corners above are the declared ranges' ends (a change of a range must move them)."""
    assert (geo.LENGTH.low, geo.LENGTH.high) == (0.04 * 0.0025, 0.25 * 4000.0)
    assert (geo.MASS.low, geo.MASS.high) == pytest.approx((0.1 * 1e-5, 0.35 * 1e4 / 0.35))
    assert geo.INERTIA.low == geo.PRINCIPAL.low == 1e-14
    assert (geo.GRAVITY.low, geo.GRAVITY.high) == (1e-6, 1e3)


def test_the_float_printer_refuses_what_a_float_cannot_hold():
    from derive.c_printer import CPrinter
    from derive.emit import UnsupportedError
    f, d = CPrinter("float"), CPrinter("double")
    assert f.literal(3.4e38) == "340000000000000000000000000000000000000.0f"
    assert d.literal(1e308) == "1e+308"
    for printer, value in ((f, 3.5e38), (f, -1e308), (f, float("inf")), (d, float("nan"))):
        with pytest.raises(UnsupportedError, match="is not a finite"):
            printer.literal(value)
