"""Load and validate a leg geometry file (TOML, see docs/geometry.md).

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
from dataclasses import dataclass, fields
from pathlib import Path

#: Keys of the geometry file, in the order of the C struct ``pmleg_geometry``
#: (the two structural angle lists come first in the file but are not in the struct).
STRUCT_KEYS = ("b", "p", "l1", "l2", "leg", "m1", "m2", "mp", "d1", "d2", "dp",
               "i1", "i2", "ip", "g")
ANGLE_KEYS = ("limb_angles_deg", "platform_angles_deg")
LENGTH_KEYS = ("b", "p", "l1", "l2", "leg")
MASS_KEYS = ("m1", "m2", "mp")
OFFSET_KEYS = ("d1", "d2", "dp")
INERTIA_KEYS = ("i1", "i2")

UNITS = {"b": "m", "p": "m", "l1": "m", "l2": "m", "leg": "m", "m1": "kg", "m2": "kg",
         "mp": "kg", "d1": "m", "d2": "m", "dp": "m", "i1": "kg m^2", "i2": "kg m^2",
         "ip": "kg m^2", "g": "m/s^2"}

#: Names of the runtime parameter vector (CasADi "geometry" input), struct order.
PARAM_NAMES = ("b", "p", "l1", "l2", "leg", "m1", "m2", "mp", "d1", "d2", "dp",
               "i1", "i2", "ip_xx", "ip_yy", "ip_zz", "g")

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


@dataclass(frozen=True)
class Geometry:
    """A validated leg geometry: structural angles (degrees) and metric values (SI)."""

    limb_angles_deg: tuple[float, float, float]
    platform_angles_deg: tuple[float, float, float]
    b: float
    p: float
    l1: float
    l2: float
    leg: float
    m1: float
    m2: float
    mp: float
    d1: float
    d2: float
    dp: float
    i1: float
    i2: float
    ip: tuple[float, float, float]
    g: float
    source: str = "<memory>"      # how the file was named, for banners and messages
    sha256: str = ""              # of the file's bytes, for banners

    def params(self) -> tuple[float, ...]:
        """Runtime parameter vector in struct order (see PARAM_NAMES)."""
        out: list[float] = []
        for key in STRUCT_KEYS:
            value = getattr(self, key)
            out.extend(value if isinstance(value, tuple) else (value,))
        return tuple(out)

    def replace(self, **changes) -> "Geometry":
        """A copy with some values changed, validated again."""
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data.update(changes)
        source, sha = data.pop("source"), data.pop("sha256")
        return from_mapping(data, source=source, sha256=sha)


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


def from_mapping(data: dict, source: str = "<memory>", sha256: str = "") -> Geometry:
    """Validate a parsed geometry mapping; raise GeometryError naming key and rule."""
    known = set(ANGLE_KEYS) | set(STRUCT_KEYS)
    for key in data:
        if key not in known:
            raise GeometryError(key, "unknown key (known keys: " + ", ".join(ANGLE_KEYS + STRUCT_KEYS) + ")", source)
    for key in ANGLE_KEYS + STRUCT_KEYS:
        if key not in data:
            raise GeometryError(key, "missing key", source)

    values: dict = {}
    for key in ANGLE_KEYS:
        values[key] = _triple(key, data[key], source)
        _check_angles(key, values[key], source)
    for key in STRUCT_KEYS:
        values[key] = _triple(key, data[key], source) if key == "ip" else _number(key, data[key], source)

    for key in LENGTH_KEYS:
        if values[key] <= 0.0:
            raise GeometryError(key, f"length must be positive, got {values[key]!r} m", source)
    for key in MASS_KEYS:
        if values[key] <= 0.0:
            raise GeometryError(key, f"mass must be positive, got {values[key]!r} kg", source)
    for key in INERTIA_KEYS:
        if values[key] < 0.0:
            raise GeometryError(key, f"moment of inertia must not be negative, got {values[key]!r}", source)
    ip = values["ip"]
    if min(ip) < 0.0:
        raise GeometryError("ip", f"principal moments of inertia must not be negative, got {ip!r}", source)
    for k in range(3):
        if ip[k] > ip[(k + 1) % 3] + ip[(k + 2) % 3] * (1 + 1e-12):
            raise GeometryError("ip", f"principal moments must satisfy the triangle inequality "
                                f"(each at most the sum of the other two), got {ip!r}", source)
    if values["g"] < 0.0:
        raise GeometryError("g", f"gravity must not be negative (it acts along -z), got {values['g']!r}", source)
    _check_layout(values["limb_angles_deg"], values["platform_angles_deg"], source)
    return Geometry(source=source, sha256=sha256, **values)


def parse(text: str, source: str = "<memory>") -> Geometry:
    """Parse and validate the text of a geometry file."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise GeometryError("(file)", f"not valid TOML: {exc}", source) from None
    return from_mapping(data, source=source, sha256=hashlib.sha256(text.encode()).hexdigest())


def display_name(path: Path) -> str:
    """How a geometry file is named in banners: relative to the working folder if
    it lies below it, else its bare file name (no machine paths in the output)."""
    try:
        return path.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return path.name


def load(path: str | Path) -> Geometry:
    """Read, parse and validate a geometry file."""
    path = Path(path)
    name = display_name(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise GeometryError("(file)", f"cannot read: {exc.strerror}", name) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise GeometryError("(file)", "not UTF-8 text", name) from None
    return parse(text, source=name)
