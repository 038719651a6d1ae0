"""A leg's own units, and the numbers chosen for the default leg given in them.

Every leg has a length, a mass and a time of its own (:class:`LegUnits`), with the
definitions of the verification's units (tests/workspace.py ``Units``; derive/ does
not import tests/, so they are stated here again and a test holds the two alike):

* length: l1 + l2, the limb's reach;
* mass: the moving mass 3 (m1 + m2) + mp; without link and platform masses, the mass
  whose inertia at the leg's length is the leg's largest inertia, and without any
  mass or inertia 1 kg;
* time: sqrt(length / g); without gravity (g = 0, a leg on a horizontal test stand)
  under standard gravity, STANDARD_GRAVITY.

A number chosen for the default leg (geometry/default.toml, the defaults of
geometry.PARAMETERS) that is a length, a mass, a time or a product of their powers is
given to another leg in that leg's units (:func:`in_units`): times the ratio of the
two legs' units to those powers, so that similar legs (lengths times s, masses s^3,
inertias s^5) get similar numbers, and the default leg exactly the number chosen
(the ratios are exactly 1 there), as derive/gait.py's defaults do in the robot's
units.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

#: Standard gravity [m/s^2]: the time unit of a leg without gravity is that of the same leg under it.
STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class LegUnits:
    length: float       # [m]
    mass: float         # [kg]
    time: float         # [s]

    @classmethod
    def of(cls, leg) -> "LegUnits":
        """The units of a leg (a derive.geometry.Geometry, or anything with its values)."""
        length = leg.l1 + leg.l2
        mass = 3 * (leg.m1 + leg.m2) + leg.mp
        if not mass > 0:
            inertia = max(leg.i1, leg.i2, *leg.ip)
            mass = inertia / length ** 2 if inertia > 0 else 1.0
        g = leg.g if leg.g > 0 else STANDARD_GRAVITY
        return cls(length, mass, math.sqrt(length / g))


@functools.lru_cache(maxsize=1)
def reference() -> LegUnits:
    """The default leg's units (geometry.PARAMETERS' defaults, geometry/default.toml):
    0.4 m, 1.01 kg, sqrt(0.4 / 9.81) s."""
    from .geometry import PARAMETERS, STRUCTURAL, from_mapping
    leg = from_mapping({k: list(v) for k, _, v in STRUCTURAL} | {p.key: list(p.default) if p.size > 1 else p.default
                                                                  for p in PARAMETERS})
    return LegUnits.of(leg)


def in_units(leg, value: float, length: float = 0, mass: float = 0, time: float = 0) -> float:
    """``value``, a number of the default leg in units of length^length mass^mass
    time^time (e.g. a torque per radian: length=2, mass=1, time=-2), for ``leg``:
    times (its length / the default's)^length (its mass / the default's)^mass (its
    time / the default's)^time; exactly ``value`` for the default leg."""
    u, ref = LegUnits.of(leg), reference()
    return value * (u.length / ref.length) ** length * (u.mass / ref.mass) ** mass * (u.time / ref.time) ** time
