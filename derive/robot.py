"""Load and validate a robot file (TOML, see docs/simulation.md): the quadruped
built from four legs of one leg geometry.

The robot file's keys are declared once, in :data:`KEYS` (key, meaning, unit,
rule); the validation below and the table of docs/simulation.md come from it.
One validated, immutable :class:`Robot` comes out; a rejected file raises
:class:`RobotError` (a :class:`~derive.geometry.GeometryError`: the file, the key
and the rule, and nothing is written). The leg geometry a robot file names is
loaded and validated as any geometry file (its errors name that file).

The stand must lie inside the legs' stroke: every untilted leg's platform below
its base between the two type-1 singularities (:func:`stroke`, in closed form and
without SymPy: untilted, the platform's parasitic motion is the same at every
height). The checks that need the leg's dynamics (the stand's centre of mass over
the feet, its torques within the motors' stall torque) run where the MuJoCo model
is made (derive/mjcf.py), before anything is written.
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
#: A limb this near a type-1 singularity counts as at it: sin^2 of the angle at its actuator
#: between the lower link and the line to S_i, Delta_i / (A_i^2 + B_i^2) (0 at type 1).
ASSEMBLY_MARGIN = 1e-3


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
        "every foot reaches the ground with its leg untilted inside its stroke (the platform below the base, "
        "between the type-1 singularities)", "number", geo.LENGTH.low, geo.LENGTH.high, why=_LENGTH),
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

    def platform_z(self, body_height: float) -> list[float]:
        """Each leg's platform height z in its base frame (x = (z, 0, 0)) when its
        untilted foot sphere stands on the ground under the level body at
        ``body_height``: the foot centre is ``leg`` below O7, ``foot_radius`` above
        the ground."""
        return [self.foot_radius + self.leg.leg - body_height - m.position[2] for m in self.mounts]

    def stroke_heights(self) -> tuple[float, float]:
        """The body heights at which every untilted leg's platform is inside its stroke
        (:func:`stroke`): from the legs folded to the legs stretched."""
        deep, high = stroke(self.leg)
        base = [self.foot_radius + self.leg.leg - m.position[2] for m in self.mounts]
        return max(b - high for b in base), min(b - deep for b in base)


# --- the untilted leg, in closed form ---------------------------------------------------------
def untilted_radial(leg) -> tuple[float, float, float]:
    """r_i = rho_i - b of each limb with the platform untilted (x = (z, 0, 0)): the
    radial coordinate of S_i in its limb plane, less the actuator's. Untilted,
    R = Rz(psi_z) and the plane constraints n_i . S_i = 0 read
    n_i . O7 + p sin(beta_i + psi_z - alpha_i) = 0 whatever z: psi_z (the root of
    P cos + Q sin = 0 that puts the joints on their own limbs' half-planes, as
    derive/kinematics.py chooses) and O7's x, y (least squares of the three,
    exact) are the same at every height, and so is r_i."""
    al = [math.radians(a) for a in leg.limb_angles_deg]
    be = [math.radians(a) for a in leg.platform_angles_deg]
    w = [math.sin(al[(i + 2) % 3] - al[(i + 1) % 3]) for i in range(3)]
    P = sum(w[i] * math.sin(be[i] - al[i]) for i in range(3))
    Q = sum(w[i] * math.cos(be[i] - al[i]) for i in range(3))
    norm = math.hypot(P, Q)
    cz, sz = Q / norm, -P / norm
    if sum(math.cos(be[i] - al[i]) * cz - math.sin(be[i] - al[i]) * sz for i in range(3)) <= 1e-12:
        cz, sz = -cz, -sz
    psi = math.atan2(sz, cz)
    n = [(-math.sin(a), math.cos(a)) for a in al]
    h = [-leg.p * math.sin(be[i] + psi - al[i]) for i in range(3)]
    sxx = sum(v[0] * v[0] for v in n)
    sxy = sum(v[0] * v[1] for v in n)
    syy = sum(v[1] * v[1] for v in n)
    bx, by = sum(v[0] * c for v, c in zip(n, h)), sum(v[1] * c for v, c in zip(n, h))
    det = sxx * syy - sxy * sxy
    ox, oy = (syy * bx - sxy * by) / det, (sxx * by - sxy * bx) / det
    return tuple(math.cos(al[i]) * ox + math.sin(al[i]) * oy + leg.p * math.cos(be[i] + psi - al[i]) - leg.b
                 for i in range(3))


def untilted_margin(leg, z: float) -> tuple[float, float, float]:
    """Delta_i / (A_i^2 + B_i^2) of each limb at x = (z, 0, 0): sin^2 of the angle at
    the actuator between the lower link and the line to S_i; 0 at a type-1
    singularity, negative where the limb cannot close (docs/conventions.md's
    A_i, B_i, C_i with z_i = z)."""
    out = []
    for r in untilted_radial(leg):
        A, B, C = -2 * leg.l1 * r, 2 * leg.l1 * z, r * r + z * z + leg.l1 ** 2 - leg.l2 ** 2
        out.append((A * A + B * B - C * C) / (A * A + B * B))
    return tuple(out)


def stroke(leg) -> tuple[float, float]:
    """The untilted leg's vertical stroke: the platform heights z (its base frame) from
    ``deep`` (a limb stretched, |S_i - O_0i| = l1 + l2) to ``high`` (a limb folded,
    |S_i - O_0i| = l2 - l1, or the base plane z = 0 if no limb folds), the two
    type-1 singularities, with the platform below the base. Above the base the
    closed form continues (a mirror image), which is no stance of the leg.
    (None, None) if an untilted limb cannot close at any height."""
    r = untilted_radial(leg)
    reach = leg.l1 + leg.l2
    if max(abs(v) for v in r) >= reach:
        return None, None
    deep = -min(math.sqrt(reach * reach - v * v) for v in r)
    high = -max(math.sqrt(max(0.0, (leg.l2 - leg.l1) ** 2 - v * v)) for v in r)
    return (deep, high) if deep < high else (None, None)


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
    """The rules that need more than one value: the body's mass, the legs' footprints,
    the stand inside the legs' stroke."""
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
    _check_stand(r)


def _check_stand(r: Robot) -> None:
    """Every untilted leg's platform at the stand inside its stroke (stand_problem)."""
    if stroke(r.leg)[0] is None:
        raise RobotError("leg_geometry", f"the untilted legs of {r.leg.source} have no stroke: a limb cannot close "
                         "at any height", r.source)
    why = stand_problem(r, r.stand_height)
    if why:
        raise RobotError("stand_height", f"{r.stand_height!r} m: {why}, which is stand_height in "
                         f"({r.stroke_heights()[0]:.4g}, {r.stroke_heights()[1]:.4g}) m", r.source)


def stand_problem(r: Robot, body_height: float, what: str = "foot cannot reach the ground") -> str | None:
    """Why the untilted legs cannot stand with their feet on the ground under the level
    body at ``body_height`` from inside their stroke (:func:`stroke`, each limb at
    least ASSEMBLY_MARGIN from a type-1 singularity), or None if they can; ``what``
    says what fails ("leg fl's <what> from inside its stroke")."""
    deep, high = stroke(r.leg)
    for m, z in zip(r.mounts, r.platform_z(body_height)):
        margin = untilted_margin(r.leg, z)
        where = ("above its base" if z >= 0 else "above the stroke's top" if z >= high else
                 "below the stroke's bottom" if z <= deep else None)
        if where is None and min(margin) >= ASSEMBLY_MARGIN:
            continue
        i = min(range(3), key=lambda k: margin[k])
        if where == "above its base" and min(margin) >= 0:
            where += " (where the closed form's mirror image closes the limbs: no stance of the leg)"
        elif where is None:
            where = (f"limb {i + 1} at a type-1 singularity (sin^2 of its link angle {margin[i]:.3g} < "
                     f"{ASSEMBLY_MARGIN:g})")
        return (f"leg {m.name}'s {what} from inside its stroke: its platform would be at "
                f"z = {z:.4g} m in its base frame, {where}; the untilted stroke of {r.leg.source} is z in "
                f"({deep:.4g}, {high:.4g}) m, below the base between the type-1 singularities (z follows from the "
                f"body's height, its mount's z position, foot_radius and the leg link)")
    return None


def parse(text: str, folder: Path, source: str = "<memory>", leg=None) -> Robot:
    return from_mapping(geo.toml_of(text, source, RobotError), folder, source, hashlib.sha256(text.encode()).hexdigest(),
                        leg)


def load(path: str | Path) -> Robot:
    """Read, parse and validate a robot file (and the leg geometry it names)."""
    path = Path(path)
    text, name = geo.read_text(path, RobotError)
    return parse(text, path.parent, name)
