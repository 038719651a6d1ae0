"""Load and validate a robot file (TOML, see docs/simulation.md): the quadruped
built from four legs of one leg geometry.

The robot file's keys are declared once, in :data:`KEYS` (key, meaning, unit,
rule); the validation below and the table of docs/simulation.md come from it.
One validated, immutable :class:`Robot` comes out; a rejected file raises
:class:`RobotError` (a :class:`~derive.geometry.GeometryError`: the file, the key
and the rule, and nothing is written). The leg geometry a robot file names is
loaded and validated as any geometry file (its errors name that file).

The checks that need the leg's kinematics (the feet reach the ground at the stand
height, the stand torques within the motors' stall torque) run where the MuJoCo
model is made (derive/mjcf.py), before anything is written.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

from . import geometry as geo
from .geometry import GeometryError

#: The legs, in the order of the model's bodies, joints and actuators.
LEGS = ("fl", "fr", "rl", "rr")


class RobotError(GeometryError):
    """A robot file breaks a rule: ``source`` the file, ``key`` the key, ``rule`` the reason."""


@dataclass(frozen=True)
class Key:
    key: str
    meaning: str
    unit: str
    rule: str          # the rules beyond the range, as the docs say them ("" for none)
    kind: str          # number, triple, string
    low: float | None = None     # every number's range [low, high] (0 too, where zero)
    high: float | None = None
    zero: bool = False
    why: str = ""      # why that range, in messages

    @property
    def text(self) -> str:
        """The rule as docs/simulation.md says it."""
        if self.kind == "string":
            return self.rule
        span = f"between {self.low:g} and {self.high:g}" + (f" {self.unit}" if self.unit else "")
        span = ("0 or " if self.zero else "") + span
        return ("3 numbers, each " if self.kind == "triple" else "") + span + (f"; {self.rule}" if self.rule else "")


_LENGTH = "a length of the leg geometry's range (docs/geometry.md)"
#: The robot file's top-level keys (the mounts are tables [mounts.fl] ... with MOUNT_KEYS).
#: The ranges: mount positions and yaws are held by the float build too
#: (PMLEGF_DEFAULT_ROBOT), so they keep the geometry file's ranges of a length and an
#: angle; the rest only the MuJoCo models and the applications read (in double), with
#: ranges far beyond any physical robot's.
KEYS = (
    Key("leg_geometry", "the leg geometry file of all four legs, relative to the robot file", "", "a file name",
        "string"),
    Key("body_size", "body box: length (x), width (y), thickness (z), centred on the body frame", "m", "",
        "triple", geo.LENGTH.low, geo.LENGTH.high, why=_LENGTH),
    Key("mass", "the whole robot: body and four legs (the body's mass is what the legs leave)", "kg",
        f"at least {geo.MASS.low:g} kg more than the legs' moving mass", "number", geo.MASS.low, 1e6,
        why="a robot of 1 mg to 1000 t"),
    Key("stand_height", "height of the body frame's origin above the ground at the keyframe stand", "m",
        "every foot reaches the ground", "number", geo.LENGTH.low, geo.LENGTH.high, why=_LENGTH),
    Key("foot_radius", "radius of the foot sphere (its centre is pmleg's foot centre)", "m", "", "number",
        geo.LENGTH.low, geo.LENGTH.high, why=_LENGTH),
    Key("friction", "sliding friction of feet and ground", "", "", "number", 1e-5, 100.0,
        why="from MuJoCo's smallest friction coefficient (mjMINMU) to far above any material pair's "
            "(rubber on concrete about 1)"),
    Key("servo_kp", "position servos' stiffness", "N m/rad", "", "number", 1e-6, 1e9,
        why="from feebler than any servo to stiffer than any actuator"),
    Key("servo_kv", "position servos' damping", "N m s/rad", "", "number", 1e-9, 1e7, zero=True,
        why="none, or from feebler than any servo's to more than any actuator's"),
    Key("stall_torque", "motor envelope: stall torque (limits every actuator's force)", "N m",
        "above the stand torques", "number", 1e-6, 1e9,
        why="from below a micro servo's to beyond any actuator's"),
    Key("no_load_speed", "motor envelope: no-load speed", "rad/s", "", "number", 1e-3, 1e5,
        why="from 0.01 rpm to about a million rpm"),
)
MOUNT_KEYS = (
    Key("position", "the leg's base frame origin (actuator circle centre) in the body frame", "m",
        "legs do not overlap", "triple", -geo.LENGTH.high, geo.LENGTH.high,
        why="the float build holds it (PMLEGF_DEFAULT_ROBOT): at most a length of the leg geometry's range"),
    Key("yaw_deg", "the leg's base frame yaw about the body's z axis", "deg", "", "number", -geo.ANGLE_LIMIT,
        geo.ANGLE_LIMIT, why="within one turn, as the leg geometry's structural angles"),
)


@dataclass(frozen=True)
class Mount:
    name: str
    position: tuple
    yaw_deg: float


@dataclass(frozen=True)
class Robot:
    leg_geometry: str
    body_size: tuple
    mass: float
    stand_height: float
    foot_radius: float
    friction: float
    servo_kp: float
    servo_kv: float
    stall_torque: float
    no_load_speed: float
    mounts: tuple                  # Mount, in the order of LEGS
    leg: object                    # the leg's geometry.Geometry
    source: str = "<memory>"
    sha256: str = ""

    @property
    def leg_mass(self) -> float:
        """The moving parts of one leg: three lower and three upper links, the platform body."""
        return 3 * self.leg.m1 + 3 * self.leg.m2 + self.leg.mp

    @property
    def body_mass(self) -> float:
        return self.mass - 4 * self.leg_mass


def key_table() -> str:
    """The table of the robot file's keys (docs/simulation.md)."""
    rows = ["| key | meaning | unit | rule |", "|---|---|---|---|"]
    rows += [f"| `{k.key}` | {k.meaning} | {k.unit} | {k.text} |" for k in KEYS]
    rows += [f"| `mounts.<leg>.{k.key}` | {k.meaning} | {k.unit} | {k.text} |" for k in MOUNT_KEYS]
    return "\n".join(rows)


def _value(k: Key, name: str, value, source: str):
    if k.kind == "string":
        if not isinstance(value, str) or not value:
            raise RobotError(name, f"must be a file name (a string), got {geo.shown(value)}", source)
        return value
    if k.kind == "triple":
        v = geo._triple(name, value, source, RobotError)
    else:
        v = (geo._number(name, value, source, RobotError),)
    for j, x in enumerate(v):
        if (k.zero and x == 0) or k.low <= x <= k.high:
            continue
        sign = "must be " if k.low < 0 or x > 0 else "must not be negative: " if k.zero else "must be > 0: "
        raise RobotError(f"{name}[{j}]" if len(v) > 1 else name,
                         f"{sign}{'0 or ' if k.zero else ''}between {k.low:g} and {k.high:g}"
                         + (f" {k.unit}" if k.unit else "") + f", got {x!r}" + (f" {k.unit}" if k.unit else "")
                         + f": {k.why}", source)
    return v if k.kind == "triple" else v[0]


def from_mapping(data: dict, folder: Path, source: str = "<memory>", sha256: str = "", leg=None) -> Robot:
    """Validate a parsed robot file; ``folder``: where leg_geometry is looked up
    (``leg``: the leg's Geometry already loaded, for tests)."""
    geo.known_keys(data, [k.key for k in KEYS] + ["mounts"], source, "", RobotError)
    values = {k.key: _value(k, k.key, data[k.key], source) for k in KEYS}
    mounts = data["mounts"]
    if not isinstance(mounts, dict):
        raise RobotError("mounts", f"must be a table of the legs {', '.join(LEGS)}, got {mounts!r}", source)
    geo.known_keys(mounts, LEGS, source, "mounts.", RobotError)
    out = []
    for name in LEGS:
        m = mounts[name]
        if not isinstance(m, dict):
            raise RobotError(f"mounts.{name}", f"must be a table (position, yaw_deg), got {m!r}", source)
        geo.known_keys(m, [k.key for k in MOUNT_KEYS], source, f"mounts.{name}.", RobotError)
        v = {k.key: _value(k, f"mounts.{name}.{k.key}", m[k.key], source) for k in MOUNT_KEYS}
        out.append(Mount(name, v["position"], v["yaw_deg"]))
    if leg is None:
        path = folder / values["leg_geometry"]
        try:
            found = path.is_file()
        except (OSError, ValueError) as exc:       # a name too long, a NUL character
            raise RobotError("leg_geometry", f"cannot be a file's name: {geo.shown(values['leg_geometry'])} "
                             f"({getattr(exc, 'strerror', None) or exc})", source) from None
        if not found:
            raise RobotError("leg_geometry", f"no such file: {geo.shown(values['leg_geometry'])} (relative to the "
                             "robot file's folder)", source)
        leg = geo.load(path)          # its own errors name its own file
    robot = Robot(mounts=tuple(out), leg=leg, source=source, sha256=sha256, **values)
    _check(robot)
    return robot


def _check(r: Robot) -> None:
    """The rules that need more than one value: the body's mass, the legs' footprints."""
    if not r.body_mass >= geo.MASS.low:
        raise RobotError("mass", f"the whole robot ({r.mass!r} kg) must weigh more than its four legs' moving "
                         f"parts ({4 * r.leg_mass!r} kg, 3 m1 + 3 m2 + mp each, from {r.leg.source}), by at least "
                         f"{geo.MASS.low:g} kg: the body's own mass, a mass of the leg geometry's range", r.source)
    # A leg's lower links sweep at most b + l1 from its axis (theta_i = 0): two legs whose
    # mounts are closer than twice that can collide.
    reach = r.leg.b + r.leg.l1
    for a in range(4):
        for c in range(a + 1, 4):
            pa, pc = r.mounts[a].position, r.mounts[c].position
            gap = math.hypot(pa[0] - pc[0], pa[1] - pc[1])
            if gap < 2 * reach:
                raise RobotError(f"mounts.{r.mounts[c].name}.position",
                                 f"legs {r.mounts[a].name} and {r.mounts[c].name} overlap: their mounts are "
                                 f"{gap:.4g} m apart, less than twice a leg's reach b + l1 = {reach:.4g} m",
                                 r.source)


def parse(text: str, folder: Path, source: str = "<memory>", leg=None) -> Robot:
    return from_mapping(geo.toml_of(text, source, RobotError), folder, source, hashlib.sha256(text.encode()).hexdigest(),
                        leg)


def load(path: str | Path) -> Robot:
    """Read, parse and validate a robot file (and the leg geometry it names)."""
    path = Path(path)
    text, name = geo.read_text(path, RobotError)
    return parse(text, path.parent, name)
