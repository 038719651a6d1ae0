"""Load and validate a leg geometry file (TOML, see docs/geometry.md).

The geometry's parameters are declared once, in :data:`PARAMETERS` (TOML key,
struct field, unit, default, rule, meaning); the validation below, the C struct
and its default initializer, the CasADi argument order, the tests' ctypes struct
(through the manifest) and the table of docs/geometry.md all come from it.

One validated, immutable object comes out: :class:`Geometry`. Every value is either
accepted or refused: a rejected file raises :class:`GeometryError` whose message names
the offending key, its value and the rule it breaks. Each number has its range (what
the float build can hold, :class:`Rule`) and some their proportion to others
(:class:`Relation`: what keeps the mechanism meaningful). Nothing here touches SymPy:
the checks that need the kinematics (an empty workspace) live in
:mod:`derive.kinematics` and are run by the generator before anything is written.
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from dataclasses import dataclass, field, fields, make_dataclass
from pathlib import Path


# The float build (pmleg_f32.c) holds every runtime value as a float (largest 3.4e38,
# smallest normal 1.2e-38) and forms products of them: length^6 (the type-2 measures of
# the inverse dynamics, three factors of length^2 each), kg^3 m^4 (the determinant of
# the task-space inertia in the forward dynamics, and the threshold it is compared
# with), two entries of that inertia times a generalised force (Cramer's rule for the
# task acceleration). The ranges of the rules below keep them within float for every
# combination of accepted values (docs/geometry.md, "Ranges"); tests/test_file_rules.py
# holds the float build to the double build at the corners of the ranges.


@dataclass(frozen=True)
class Rule:
    """What a parameter's value must satisfy: in the geometry file (``check``, which
    raises with the message), and at run time in the generated C (``runtime``:
    ``positive``, ``nonnegative`` or ``finite``). In the file a value lies in
    [``low``, ``high``] (or is 0, where ``zero``): the values the float build can hold,
    with the products it forms (above). ``text`` is the rule as docs/geometry.md
    says it."""

    name: str                         # also the key of the SymPy assumptions (derive/kinematics.py)
    what: str                         # "a length", in messages
    unit: str
    runtime: str
    low: float | None = None          # the file's range, [low, high]; None: finite only
    high: float | None = None
    zero: bool = False                # 0 accepted besides [low, high]
    span: str = ""                    # the range in words, "0.1 mm to 1 km"
    note: str = ""                    # what ``also`` checks, in words
    why: str = ""                     # why that range, in messages
    also: object = None               # a further check(key, value, source), or None

    @property
    def allowed(self) -> str:
        if self.low is None:
            return "finite"
        between = f"between {self.low:g} and {self.high:g} {self.unit}"
        return f"0 or {between}" if self.zero else between

    @property
    def text(self) -> str:
        return self.allowed + (f" ({self.span})" if self.span else "")

    def check(self, key: str, value, source: str) -> None:
        entries = value if isinstance(value, tuple) else (value,)
        for k, v in enumerate(entries):
            if self.low is None or (self.zero and v == 0) or self.low <= v <= self.high:
                continue
            sign = ("must not be negative: " if self.zero else "must be positive: ") if v <= 0 else "must be "
            raise GeometryError(f"{key}[{k}]" if len(entries) > 1 else key,
                                f"{self.what} {sign}{self.allowed}" + (f" ({self.span})" if self.span else "")
                                + f", got {v!r} {self.unit}" + (f": {self.why}" if self.why and v > 0 else ""),
                                source)
        if self.also is not None:
            self.also(key, value, source)


def _triangle(key: str, value, source: str) -> None:
    """Principal moments of a rigid body: each at most the sum of the other two."""
    for k in range(3):
        if value[k] > value[(k + 1) % 3] + value[(k + 2) % 3] * (1 + 1e-12):
            raise GeometryError(key, f"principal moments must satisfy the triangle inequality "
                                f"(each at most the sum of the other two), got {value!r}", source)


_FLOAT = "the float build could not hold the products it forms of it"
LENGTH = Rule("length", "a length", "m", "positive", 1e-4, 1e3, span="0.1 mm to 1 km",
              why=_FLOAT + " (up to length^6)")
MASS = Rule("mass", "a mass", "kg", "nonnegative", 1e-6, 1e4, zero=True, span="1 mg to 10 t",
            why=_FLOAT + " (a mass times two moments of the task inertia, kg^3 m^4); a lighter part is 0")
OFFSET = Rule("offset", "an offset", "m", "finite")
INERTIA = Rule("inertia", "a moment of inertia", "kg m^2", "nonnegative", 1e-14, 1e11, zero=True,
               why=_FLOAT + " (two moments times a mass, kg^3 m^4); a smaller one is 0")
PRINCIPAL = Rule("principal inertia", "a principal moment of inertia", "kg m^2", "nonnegative", 1e-14, 1e11,
                 zero=True, why=INERTIA.why, note="the triangle inequality", also=_triangle)
GRAVITY = Rule("gravity", "gravity (it acts along -z)", "m/s^2", "finite", 1e-6, 1e3, zero=True,
               span="microgravity to about 100 g",
               why="the range the float build is tested over (its products m g L stay far inside a float)")


@dataclass(frozen=True)
class Relation:
    """A bound of one parameter by others (checked after every value's own rule):
    ``bounds(values)`` is (low, high) for the parameter's value (each entry of a
    list), compared with a relative slack of 1e-12 (a value typed at the bound, as
    0.1 * (l1 + l2), holds despite the rounding of the bound); ``text`` says it in the
    docs' terms, ``why`` the reason."""

    text: str
    bounds: object
    why: str

    def check(self, key: str, values: dict, unit: str, source: str) -> None:
        value = values[key]
        lo, hi = self.bounds(values)
        entries = value if isinstance(value, tuple) else (value,)
        for k, v in enumerate(entries):
            if not lo - 1e-12 * abs(lo) <= v <= hi + 1e-12 * abs(hi):
                raise GeometryError(f"{key}[{k}]" if len(entries) > 1 else key,
                                    f"must be {self.text}, here {lo:.6g} to {hi:.6g} {unit}, got {v!r} {unit}: "
                                    f"{self.why}", source)


def _pair(v: dict) -> float:
    return v["l1"] + v["l2"]


#: The leg's proportions: what keeps the mechanism, and its verification, meaningful
#: (docs/geometry.md, "Proportions").
_LINK = Relation("at least (l1 + l2) / 5", lambda v: (0.2 * _pair(v), math.inf),
                 "the shorter link at least a quarter of the longer: the workspace of a shorter one is a thin "
                 "shell (29 % of the task box at 1/4, 9 % at 1/9), whose assembly modes crowd together (with "
                 "l2 = (l1 + l2) / 10 a pose 0.005 rad from the forward kinematics' guess has another within "
                 "0.02 rad)")
_BASE = Relation("at most l1 + l2", lambda v: (0.0, _pair(v)),
                 "the actuator circle in proportion to the links (the float build forms r_i = rho_i - b, "
                 "a small difference of two radii)")
_PLATFORM = Relation("between (l1 + l2) / 100 and (l1 + l2) / 3", lambda v: (0.01 * _pair(v), _pair(v) / 3),
                     "the platform's joints tilt it: with a smaller circle cond(J) exceeds 1e3 over a quarter "
                     "of the workspace; with a larger one the parasitic motion folds the foot map, so that a foot "
                     "point has task points the leg cannot reach beside the one it can, which the exact foot "
                     "inverse may find first (at (l1 + l2) / 2 it did for 4 of 10,000 reachable points)")
_LEG = Relation("between (l1 + l2) / 10 and 5 (l1 + l2)", lambda v: (0.1 * _pair(v), 5 * _pair(v)),
                "the leg link turns the platform's tilt into the foot's sideways travel (shorter, that "
                "travel comes mostly from the platform's small parasitic motion; longer, the tilt's sweep "
                "dwarfs the mechanism's own stroke, and the exact foot inverse's guesses miss the feet of large "
                "tilts: at 10 (l1 + l2), 109 of 10,000)")
_D1 = Relation("between -l1 and 2 l1", lambda v: (-v["l1"], 2 * v["l1"]),
               "the lower link's centre of mass on or near the link: behind its joint by at most its length "
               "(a counterweight), beyond the elbow by at most its length")
_D2 = Relation("between -l2 and 2 l2", lambda v: (-v["l2"], 2 * v["l2"]),
               "the upper link's centre of mass on or near the link: behind the elbow by at most its length, "
               "beyond its spherical joint by at most its length")
_DP = Relation("between -(leg + p) and leg + p", lambda v: (-(v["leg"] + v["p"]), v["leg"] + v["p"]),
               "the platform body's centre of mass within its reach from O7: the leg link below, "
               "the platform's radius")


def _gyration(mass: str, size: str, extent) -> Relation:
    return Relation(f"at most {mass} {size}^2", lambda v: (0.0, v[mass] * extent(v) ** 2),
                    f"a body's radius of gyration about its centre of mass at most its own size {size} "
                    f"(a slender rod's is 0.29 of its length); a body without mass has no inertia "
                    f"(0 when {mass} is 0)")


_I1 = _gyration("m1", "l1", lambda v: v["l1"])
_I2 = _gyration("m2", "l2", lambda v: v["l2"])
_IP = _gyration("mp", "(leg + p)", lambda v: v["leg"] + v["p"])


@dataclass(frozen=True)
class Parameter:
    """One runtime parameter of the leg: TOML key and C struct field ``key``,
    ``size`` numbers (1, or 3 for a C array), the names of its entries in the
    runtime vector (the CasADi ``geometry`` input, and the SymPy symbols, ``symbols``)."""

    key: str
    meaning: str
    unit: str
    rule: Rule
    default: float | tuple
    entries: tuple[str, ...] = ()     # runtime-vector names (default: the key)
    symbols: tuple[str, ...] = ()     # SymPy symbol names (default: the entries)
    relation: Relation | None = None  # its bound by the others (the leg's proportions)

    @property
    def size(self) -> int:
        return len(self.names)

    @property
    def names(self) -> tuple[str, ...]:
        return self.entries or (self.key,)

    @property
    def symbol_names(self) -> tuple[str, ...]:
        return self.symbols or self.names

    @property
    def fields(self) -> tuple[str, ...]:
        """C expressions of its entries, relative to the struct (``b``, ``ip[0]``)."""
        return (self.key,) if self.size == 1 else tuple(f"{self.key}[{k}]" for k in range(self.size))


#: The runtime parameters, in the order of the C struct and of the runtime vector.
PARAMETERS = (
    Parameter("b", "radius of the actuator circle: O_0i = b e_i", "m", LENGTH, 0.06, relation=_BASE),
    Parameter("p", "radius of the platform's spherical-joint circle", "m", LENGTH, 0.04, relation=_PLATFORM),
    Parameter("l1", "lower link (servo arm), O_0i to O_ij", "m", LENGTH, 0.15, relation=_LINK),
    Parameter("l2", "upper link, O_ij to S_i", "m", LENGTH, 0.25, relation=_LINK),
    Parameter("leg", "rigid leg link, platform centre O7 to foot centre", "m", LENGTH, 0.20, relation=_LEG),
    Parameter("m1", "lower link mass", "kg", MASS, 0.10),
    Parameter("m2", "upper link mass", "kg", MASS, 0.12),
    Parameter("mp", "platform body mass (platform + leg link + foot)", "kg", MASS, 0.35),
    Parameter("d1", "lower-link COM along the link from O_0i", "m", OFFSET, 0.075, relation=_D1),
    Parameter("d2", "upper-link COM along the link from O_ij", "m", OFFSET, 0.125, relation=_D2),
    Parameter("dp", "platform-body COM along w from O7 (negative below)", "m", OFFSET, -0.08, relation=_DP),
    Parameter("i1", "lower-link inertia about its COM, axis parallel to the joint axes", "kg m^2", INERTIA,
              1.875e-4, relation=_I1),
    Parameter("i2", "upper-link inertia about its COM, axis parallel to the joint axes", "kg m^2", INERTIA,
              6.25e-4, relation=_I2),
    Parameter("ip", "platform-body principal inertia about its COM in the body axes (u, v, w)", "kg m^2",
              PRINCIPAL, (2.2e-3, 2.2e-3, 3.0e-4), entries=("ip_xx", "ip_yy", "ip_zz"), relation=_IP),
    # the SymPy symbol is `gravity`: `g` is the struct pointer in the C
    Parameter("g", "gravity, acting along -z", "m/s^2", GRAVITY, 9.81, symbols=("gravity",)),
)

#: Keys of the geometry file, in the order of the C struct ``pmleg_geometry``
#: (the two structural angle lists come first in the file but are not in the struct).
STRUCT_KEYS = tuple(prm.key for prm in PARAMETERS)
ANGLE_KEYS = ("limb_angles_deg", "platform_angles_deg")
UNITS = {prm.key: prm.unit for prm in PARAMETERS}
#: Names of the runtime parameter vector (CasADi "geometry" input), struct order.
PARAM_NAMES = tuple(name for prm in PARAMETERS for name in prm.names)

#: The structural keys: baked into the generated code (regenerate to change them).
STRUCTURAL = (("limb_angles_deg", "limb plane angles alpha_i", (0.0, 120.0, 240.0)),
              ("platform_angles_deg", "platform joint angles beta_i", (0.0, 120.0, 240.0)))

def rule_text(p: Parameter) -> str:
    """A parameter's rule as docs/geometry.md says it: its range, its proportion."""
    text = ("3 numbers, each " if p.size == 3 else "") + p.rule.text
    text += f"; {p.relation.text}" if p.relation is not None else ""
    return text + (f"; {p.rule.note}" if p.rule.note else "")


def parameter_table() -> str:
    """The table of docs/geometry.md: every key of the file, from the declarations."""
    def fmt(v):
        return ", ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}"
    rows = ["| key | meaning | unit | rule | default |", "|---|---|---|---|---|"]
    angles = (f"3 numbers, each between {-ANGLE_LIMIT:g} and {ANGLE_LIMIT:g}, at least {ANGLE_SEPARATION:g} "
              "degrees apart (mod 360); **structural**")
    rows += [f"| `{key}` | {meaning} | deg | {angles} | {fmt(default)} |" for key, meaning, default in STRUCTURAL]
    rows += [f"| `{p.key}` | {p.meaning} | {p.unit} | {rule_text(p)} | {fmt(p.default)} |" for p in PARAMETERS]
    return "\n".join(rows)


# Two structural angles closer than this (degrees, modulo 360) count as one: their limbs
# (platform joints) act as one, and J is ill-conditioned everywhere (median cond(J) 600
# at 5 degrees, 3000 at 1 degree, against 45 for the default layout).
ANGLE_SEPARATION = 5.0
# The platform is held when |sum_i w_i exp(j (beta_i - alpha_i))| exceeds this
# fraction of sum_i |w_i| (see _check_layout).
_HOLD_TOL = 1e-6


class GeometryError(ValueError):
    """A geometry file breaks a rule. ``key`` names the key, ``rule`` the rule."""

    def __init__(self, key: str, rule: str, source: str = "geometry"):
        self.key, self.rule, self.source = key, rule, source
        super().__init__(f"{source}: {key}: {rule}")


def _params(self) -> tuple[float, ...]:
    """Runtime parameter vector in struct order (see PARAM_NAMES)."""
    out: list[float] = []
    for prm in PARAMETERS:
        value = getattr(self, prm.key)
        out.extend(value if isinstance(value, tuple) else (value,))
    return tuple(out)


def _replace(self, **changes):
    """A copy with some values changed, validated again."""
    data = {f.name: getattr(self, f.name) for f in fields(self)}
    data.update(changes)
    source, sha = data.pop("source"), data.pop("sha256")
    return from_mapping(data, source=source, sha256=sha)


#: A validated leg geometry: structural angles (degrees) and metric values (SI),
#: one field per key of the file (STRUCTURAL, then PARAMETERS), plus where it came from.
Geometry = make_dataclass(
    "Geometry",
    [(key, tuple) for key, _, _ in STRUCTURAL] + [(prm.key, tuple if prm.size > 1 else float) for prm in PARAMETERS]
    + [("source", str, field(default="<memory>")),     # how the file was named, for banners and messages
       ("sha256", str, field(default=""))],            # of the file's bytes, for banners
    frozen=True, namespace={"params": _params, "replace": _replace, "__module__": __name__})


def shown(value, width: int = 60) -> str:
    """A file's value as a message quotes it: its repr, shortened to about ``width``
    characters (an integer of many digits by its number of digits)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        try:
            return f"an integer of {len(str(abs(value)))} digits"
        except ValueError:              # beyond Python's limit of a conversion to text
            return "an integer of more than 4300 digits"
    text = repr(value)
    return text if len(text) <= width else text[:width] + " ..."


def _number(key: str, value, source: str, error=None) -> float:
    error = error or GeometryError
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(key, f"must be a number, got {type(value).__name__} {shown(value)}", source)
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        beyond = " (beyond a double)" if isinstance(value, int) else ""
        raise error(key, f"must be finite, got {shown(value)}{beyond}", source)
    return number + 0.0             # no negative zero


def _triple(key: str, value, source: str, error=None) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise (error or GeometryError)(key, f"must be a list of 3 numbers, got {shown(value)}", source)
    return tuple(_number(f"{key}[{k}]", v, source, error) for k, v in enumerate(value))  # type: ignore[return-value]


#: The structural angles lie within one turn either way [deg]: beyond it a double's
#: spacing grows (at 1e20 degrees it is 16384 degrees, so the angle means nothing).
ANGLE_LIMIT = 360.0


def _check_angles(key: str, angles: tuple[float, ...], source: str) -> None:
    for k, a in enumerate(angles):
        if not -ANGLE_LIMIT <= a <= ANGLE_LIMIT:
            raise GeometryError(f"{key}[{k}]", f"a structural angle must be within one turn, between "
                                f"{-ANGLE_LIMIT:g} and {ANGLE_LIMIT:g} degrees, got {a!r}", source)
    for a in range(3):
        for c in range(a + 1, 3):
            diff = (angles[a] - angles[c]) % 360.0
            apart = min(diff, 360.0 - diff)
            if apart < ANGLE_SEPARATION:
                raise GeometryError(
                    key, f"must be 3 distinct angles, at least {ANGLE_SEPARATION:g} degrees apart (modulo 360 "
                    f"degrees); entries {a} and {c} ({angles[a]!r}, {angles[c]!r}) are {apart:.6g} degrees apart: "
                    "closer, the two act as one and J is ill-conditioned everywhere", source)


def _check_layout(limb: tuple[float, ...], plat: tuple[float, ...], source: str) -> None:
    """The three limb planes must fix the platform's in-plane motion (O7x, O7y, psi_z).

    Eliminating O7x, O7y from the three plane constraints n_i . S_i = 0 leaves
    sum_i w_i sin(beta_i + psi_z - alpha_i) = 0 at zero tilt, with
    w_i = sin(alpha_k - alpha_j) for (i, j, k) cyclic. If the complex amplitude
    sum_i w_i exp(j (beta_i - alpha_i)) vanishes, every psi_z satisfies it: the
    platform could spin freely and the layout cannot hold it.
    """
    al = [math.radians(a) for a in limb]
    be = [math.radians(a) for a in plat]
    w = [math.sin(al[(i + 2) % 3] - al[(i + 1) % 3]) for i in range(3)]
    re = sum(w[i] * math.cos(be[i] - al[i]) for i in range(3))
    im = sum(w[i] * math.sin(be[i] - al[i]) for i in range(3))
    if math.hypot(re, im) <= _HOLD_TOL * sum(abs(v) for v in w):
        raise GeometryError(
            "platform_angles_deg",
            f"this layout cannot hold the platform: with limb_angles_deg {list(limb)!r} and these "
            f"platform angles {list(plat)!r} the three limb planes leave the platform free to rotate "
            "about z", source)


def known_keys(data: dict, keys, source: str, where: str = "", error=GeometryError) -> None:
    """Every key of ``data`` one of ``keys`` and every one of them there (``where``:
    the keys' prefix in messages; ``error``: GeometryError or a subclass)."""
    for key in data:
        if key not in keys:
            raise error(f"{where}{key}", "unknown key (known keys: " + ", ".join(keys) + ")", source)
    for key in keys:
        if key not in data:
            raise error(f"{where}{key}", "missing key", source)


def toml_of(text: str, source: str, error=GeometryError) -> dict:
    """The mapping of a file's TOML text."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error("(file)", f"not valid TOML: {exc}", source) from None
    except ValueError:                 # an integer Python will not convert (more than 4300 digits)
        raise error(_long_integer_key(text), "must be a number, got an integer of more than 4300 digits",
                    source) from None


def _long_integer_key(text: str) -> str:
    """The key (with its table, ``mounts.fl.position``) of the first line holding an
    integer of more than 4300 digits, which tomllib cannot convert."""
    table = ""
    for line in text.splitlines():
        head = line.strip()
        if head.startswith("[") and not head.startswith("[["):
            table = head.strip("[] ") + "."
        elif re.search(r"\d{4301}", line):
            return table + line.split("=")[0].strip() if "=" in line else "(file)"
    return "(file)"


def read_text(path: Path, error=GeometryError) -> tuple[str, str]:
    """(the UTF-8 text of a file, its display_name)."""
    name = display_name(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error("(file)", f"cannot read: {exc.strerror}", name) from None
    try:
        return raw.decode("utf-8"), name
    except UnicodeDecodeError:
        raise error("(file)", "not UTF-8 text", name) from None


def from_mapping(data: dict, source: str = "<memory>", sha256: str = ""):
    """Validate a parsed geometry mapping; raise GeometryError naming key and rule."""
    known_keys(data, ANGLE_KEYS + STRUCT_KEYS, source)

    values: dict = {}
    for key in ANGLE_KEYS:
        values[key] = _triple(key, data[key], source)
        _check_angles(key, values[key], source)
    for prm in PARAMETERS:
        values[prm.key] = _triple(prm.key, data[prm.key], source) if prm.size == 3 \
            else _number(prm.key, data[prm.key], source)
    for prm in PARAMETERS:
        prm.rule.check(prm.key, values[prm.key], source)
    for prm in PARAMETERS:
        if prm.relation is not None:
            prm.relation.check(prm.key, values, prm.unit, source)
    _check_layout(values["limb_angles_deg"], values["platform_angles_deg"], source)
    return Geometry(source=source, sha256=sha256, **values)


def parse(text: str, source: str = "<memory>") -> Geometry:
    """Parse and validate the text of a geometry file."""
    return from_mapping(toml_of(text, source), source=source, sha256=hashlib.sha256(text.encode()).hexdigest())


def display_name(path: Path) -> str:
    """How a geometry file is named in banners: relative to the working folder if
    it lies below it, else its bare file name (no machine paths in the output)."""
    try:
        return path.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return path.name


def load(path: str | Path) -> Geometry:
    """Read, parse and validate a geometry file."""
    text, name = read_text(Path(path))
    return parse(text, source=name)
