"""Robots similar to the default one (geometry/robot.toml and its legs,
geometry/default.toml) at a scale s: every length of the leg times s, its masses
times s^3 and inertias times s^5 (g as it is); the robot file's body size, mounts,
stand height and foot radius times s, its mass times s^3, the motors' stall torque
times s^4 (a torque goes as m g L), their no-load speed times s^-1/2 (a time as
sqrt(L / g)), the servos' gains kp times s^4 and kv times s^4.5 (the same torque
per angle and per angular speed: a torque s^4 per an angular speed s^-1/2)."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LENGTHS, MASSES, INERTIAS = ("b", "p", "l1", "l2", "leg", "d1", "d2", "dp"), ("m1", "m2", "mp"), ("i1", "i2", "ip")
ROBOT_SCALES = {"body_size": 1, "stand_height": 1, "foot_radius": 1, "mass": 3, "stall_torque": 4,
                "no_load_speed": -0.5, "servo_kp": 4, "servo_kv": 4.5, "friction": 0}


def power(key: str) -> int:
    """How a geometry file's key (or a runtime value, ip_xx ...) scales with the leg's size."""
    key = "ip" if key.startswith("ip_") else key
    return 1 if key in LENGTHS else 3 if key in MASSES else 5 if key in INERTIAS else 0


def values(params: dict, s: float) -> dict:
    """Runtime values (manifest.json geometry.params) of the leg s times the size."""
    return {k: v * s ** power(k) for k, v in params.items()}


def _times(v, k):
    return [x * k for x in v] if isinstance(v, list) else v * k


def _toml(value) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return f'"{value}"' if isinstance(value, str) else repr(float(value))


def leg(s: float) -> dict:
    d = tomllib.loads((ROOT / "geometry" / "default.toml").read_text())
    for keys, power in ((LENGTHS, 1), (MASSES, 3), (INERTIAS, 5)):
        for k in keys:
            d[k] = _times(d[k], s ** power)
    return d


def robot(s: float, scales: dict = ROBOT_SCALES) -> dict:
    """The robot file at scale s, each key of ``scales`` times s to its power."""
    d = tomllib.loads((ROOT / "geometry" / "robot.toml").read_text())
    d["leg_geometry"] = "leg.toml"
    for k, power in scales.items():
        d[k] = _times(d[k], s ** power)
    for m in d["mounts"].values():
        m["position"] = _times(m["position"], s)
    return d


def leg_text(s: float, **values) -> str:
    """The geometry file of the default leg at scale s (with some ``values`` then set)."""
    return "".join(f"{k} = {_toml(v)}\n" for k, v in (leg(s) | values).items())


def robot_text(s: float, scales: dict = ROBOT_SCALES) -> str:
    """The robot file at scale s (its keys scaled by ``scales``), its legs leg.toml."""
    r = robot(s, scales)
    mounts = r.pop("mounts")
    text = "".join(f"{k} = {_toml(v)}\n" for k, v in r.items())
    for name, m in mounts.items():
        text += f"\n[mounts.{name}]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in m.items())
    return text


def write(folder: Path, s: float, scales: dict = ROBOT_SCALES) -> Path:
    """folder/leg.toml and folder/robot.toml of the robot similar at scale s (the robot
    file's keys scaled by ``scales``); the robot file's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "leg.toml").write_text(leg_text(s))
    (folder / "robot.toml").write_text(robot_text(s, scales))
    return folder / "robot.toml"
