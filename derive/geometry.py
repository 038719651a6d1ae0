"""Load and validate a leg geometry file (TOML, see docs/geometry.md).

The geometry's parameters are declared once, in :data:`PARAMETERS` (TOML key,
struct field, unit, default, rule, meaning); the validation below, the C struct
and its default initializer, the CasADi argument order, the tests' ctypes struct
(through the manifest) and the table of docs/geometry.md all come from it.

One validated, immutable object comes out: :class:`Geometry`. Every rejected file
raises :class:`GeometryError` whose message names the offending key and the rule it
breaks. Nothing here touches SymPy: the checks that need the kinematics (an empty
workspace) live in :mod:`derive.kinematics` and are run by the generator before
anything is written.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field, fields, make_dataclass
from pathlib import Path


@dataclass(frozen=True)
class Rule:
    """What a parameter's value must satisfy: in the geometry file (``check``, which
    raises with the message), and at run time in the generated C (``runtime``:
    ``positive``, ``nonnegative`` or ``finite``; a massless link is a valid leg, at
    run time and in a file). ``text`` is the rule as docs/geometry.md says it."""

    name: str
    text: str
    runtime: str
    minimum: float | None = None      # the file's bound
    strict: bool = False              # value > minimum (else >= minimum)
    message: str = ""                 # "{value!r}" is the offending value
    also: object = None               # a further check(key, value, source), or None

    def check(self, key: str, value, source: str) -> None:
        low = min(value) if isinstance(value, tuple) else value
        if self.minimum is not None and (low < self.minimum or (self.strict and low == self.minimum)):
            raise GeometryError(key, self.message.format(value=value), source)
        if self.also is not None:
            self.also(key, value, source)


def _triangle(key: str, value, source: str) -> None:
    """Principal moments of a rigid body: each at most the sum of the other two."""
    for k in range(3):
        if value[k] > value[(k + 1) % 3] + value[(k + 2) % 3] * (1 + 1e-12):
            raise GeometryError(key, f"principal moments must satisfy the triangle inequality "
                                f"(each at most the sum of the other two), got {value!r}", source)


LENGTH = Rule("length", "finite, > 0", "positive", 0.0, True, "length must be positive, got {value!r} m")
MASS = Rule("mass", "finite, >= 0", "nonnegative", 0.0, False, "mass must not be negative, got {value!r} kg")
OFFSET = Rule("offset", "finite", "finite")
INERTIA = Rule("inertia", "finite, >= 0", "nonnegative", 0.0, False,
               "moment of inertia must not be negative, got {value!r}")
PRINCIPAL = Rule("principal inertia", "3 finite numbers >= 0, triangle inequality", "nonnegative", 0.0, False,
                 "principal moments of inertia must not be negative, got {value!r}", _triangle)
GRAVITY = Rule("gravity", "finite, >= 0", "finite", 0.0, False,
               "gravity must not be negative (it acts along -z), got {value!r}")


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
    Parameter("b", "radius of the actuator circle: O_0i = b e_i", "m", LENGTH, 0.06),
    Parameter("p", "radius of the platform's spherical-joint circle", "m", LENGTH, 0.04),
    Parameter("l1", "lower link (servo arm), O_0i to O_ij", "m", LENGTH, 0.15),
    Parameter("l2", "upper link, O_ij to S_i", "m", LENGTH, 0.25),
    Parameter("leg", "rigid leg link, platform centre O7 to foot centre", "m", LENGTH, 0.20),
    Parameter("m1", "lower link mass", "kg", MASS, 0.10),
    Parameter("m2", "upper link mass", "kg", MASS, 0.12),
    Parameter("mp", "platform body mass (platform + leg link + foot)", "kg", MASS, 0.35),
    Parameter("d1", "lower-link COM along the link from O_0i", "m", OFFSET, 0.075),
    Parameter("d2", "upper-link COM along the link from O_ij", "m", OFFSET, 0.125),
    Parameter("dp", "platform-body COM along w from O7 (negative below)", "m", OFFSET, -0.08),
    Parameter("i1", "lower-link inertia about its COM, axis parallel to the joint axes", "kg m^2", INERTIA,
              1.875e-4),
    Parameter("i2", "upper-link inertia about its COM, axis parallel to the joint axes", "kg m^2", INERTIA,
              6.25e-4),
    Parameter("ip", "platform-body principal inertia about its COM in the body axes (u, v, w)", "kg m^2",
              PRINCIPAL, (2.2e-3, 2.2e-3, 3.0e-4), entries=("ip_xx", "ip_yy", "ip_zz")),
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

def parameter_table() -> str:
    """The table of docs/geometry.md: every key of the file, from the declarations."""
    def fmt(v):
        return ", ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}"
    rows = ["| key | meaning | unit | rule | default |", "|---|---|---|---|---|"]
    rows += [f"| `{key}` | {meaning} | deg | 3 distinct numbers (mod 360); **structural** | {fmt(default)} |"
             for key, meaning, default in STRUCTURAL]
    rows += [f"| `{p.key}` | {p.meaning} | {p.unit} | {p.rule.text} | {fmt(p.default)} |" for p in PARAMETERS]
    return "\n".join(rows)


# Two structural angles closer than this (degrees, modulo 360) count as equal.
_ANGLE_TOL_DEG = 1e-9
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


def _number(key: str, value, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GeometryError(key, f"must be a number, got {type(value).__name__} {value!r}", source)
    value = float(value)
    if not math.isfinite(value):
        raise GeometryError(key, f"must be finite, got {value!r}", source)
    return value


def _triple(key: str, value, source: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise GeometryError(key, f"must be a list of 3 numbers, got {value!r}", source)
    return tuple(_number(f"{key}[{k}]", v, source) for k, v in enumerate(value))  # type: ignore[return-value]


def _check_angles(key: str, angles: tuple[float, ...], source: str) -> None:
    for a in range(3):
        for c in range(a + 1, 3):
            diff = (angles[a] - angles[c]) % 360.0
            if min(diff, 360.0 - diff) < _ANGLE_TOL_DEG:
                raise GeometryError(
                    key, f"must be 3 distinct angles (modulo 360 degrees); entries {a} and {c} "
                    f"coincide ({angles[a]!r}, {angles[c]!r})", source)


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
            "this layout cannot hold the platform: with these limb and platform angles the "
            "three limb planes leave the platform free to rotate about z", source)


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
