"""Sampling of task points, the leg's own units and the reference geometry for a
generated folder.

Only the hand-written reference (tests/reference) is used here: which points are
reachable is decided by it, not by the code under test. Every state drawn here is
written in the units of the leg (Units): a leg scaled by s in every length (masses
by s^3, inertias by s^5) gets the same points and states in those units.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from derive.units import LegUnits
from tests.reference import kinematics as ref


def manifest(gen_dir) -> dict:
    return json.loads((Path(gen_dir) / "manifest.json").read_text())


def reference_geometry(gen_dir) -> ref.Geometry:
    m = manifest(gen_dir)["geometry"]
    prm = m["params"]
    return ref.Geometry.from_values(prm["b"], prm["p"], prm["l1"], prm["l2"], prm["leg"],
                                    m["limb_angles_deg"], m["platform_angles_deg"])


@dataclass(frozen=True)
class Units(LegUnits):
    """The leg's own units (derive/units.py LegUnits: a length l1 + l2, a mass, the moving
    mass 3 (m1 + m2) + mp, and a time sqrt(length / g), with their fallbacks for legs
    without gravity or mass), in which every state, step and bound of the verification
    is written, so that similar legs (lengths times s, masses times s^3, inertias times
    s^5) get the same points and the same figures; and the units of the quantities the
    verification draws in them."""

    @classmethod
    def of(cls, prm: dict) -> "Units":
        """The units of a leg from its runtime values (manifest.json geometry.params)."""
        u = LegUnits.of(SimpleNamespace(**prm, ip=(prm["ip_xx"], prm["ip_yy"], prm["ip_zz"])))
        return cls(u.length, u.mass, u.time)

    @property
    def task(self) -> np.ndarray:
        """The unit of each task coordinate x = (z, psi_x, psi_y): (length, 1, 1)."""
        return np.array([self.length, 1.0, 1.0])

    @property
    def rate(self) -> np.ndarray:
        return self.task / self.time

    @property
    def acceleration(self) -> np.ndarray:
        return self.task / self.time ** 2

    @property
    def force(self) -> float:
        return self.mass * self.length / self.time ** 2

    @property
    def torque(self) -> float:
        return self.force * self.length

    @property
    def energy(self) -> float:
        return self.torque


def units(gen_dir) -> Units:
    return Units.of(manifest(gen_dir)["geometry"]["params"])


def box(G: ref.Geometry, n: int, rng, tilt: float):
    """Uniform points in z in [-(l1 + l2 + |b - p|), 0), |psi| <= tilt."""
    depth = G.l1 + G.l2 + abs(G.b - G.p)
    return np.column_stack([rng.uniform(-depth, 0.0, n), rng.uniform(-tilt, tilt, n),
                            rng.uniform(-tilt, tilt, n)])


def reachable(G: ref.Geometry, n: int, seed: int, tilt: float = 0.9, margin: float = 0.0):
    """n seeded random task points that the reference IK can reach, with every
    platform joint below the base (z_i < 0, where elbow-out is the geometric
    rule). ``margin`` keeps Delta_i / (A_i^2 + B_i^2) above it (distance from the
    type-1 boundary)."""
    rng = np.random.default_rng(seed)
    out = []
    count = 0
    while count < n:
        x = box(G, 4 * n, rng, tilt)
        A, B, C, D = ref.limb_terms(G, x)
        S = ref.spherical_joints(G, ref.platform(G, x))
        keep = np.all(D / (A * A + B * B) > margin, axis=1) & np.all(S[:, :, 2] < 0, axis=1)
        keep &= np.all(D >= 0, axis=1)
        out.append(x[keep])
        count += keep.sum()
    return np.concatenate(out)[:n]


def unreachable(G: ref.Geometry, n: int, seed: int, tilt: float = 0.9, margin: float = 1e-6):
    """n seeded task points where some Delta_i < 0 (clearly: by a relative margin)."""
    rng = np.random.default_rng(seed)
    out, count = [], 0
    while count < n:
        x = box(G, 4 * n, rng, tilt)
        A, B, C, D = ref.limb_terms(G, x)
        keep = np.any(D / (A * A + B * B) < -margin, axis=1)
        out.append(x[keep])
        count += keep.sum()
    return np.concatenate(out)[:n]


#: the scales of a running leg's motion and load in the leg's units (docs/dynamics.md):
#: each entry of xd [Units.rate], xdd [Units.acceleration] and f_foot [Units.force: the
#: moving mass times g] uniform within +- these
RUNNING = (np.array([0.5, 1.0, 1.0]), np.array([3.0, 4.0, 4.0]), np.array([5.0, 5.0, 30.0]))


def running(x, rng, u: Units) -> tuple:
    """(xd, xdd, f_foot) of a running leg at the points x, drawn from rng in that order."""
    scales = (RUNNING[0] * u.rate, RUNNING[1] * u.acceleration, RUNNING[2] * u.force)
    return tuple(rng.uniform(-1, 1, np.shape(x)) * s for s in scales)


def type2_measure(G: ref.Geometry, x, h: float = 1e-6):
    """|det(df/dx D)| / prod_i |row_i|, D = diag(l1 + l2, 1, 1), at theta = ik(x), in
    [0, 1]: 0 at a type-2 (forward-kinematic) singularity. Central differences of the
    reference, the step h in the leg's units (h (l1 + l2) in z)."""
    th, _, _ = ref.ik(G, x)
    J = np.empty((len(x), 3, 3))
    span = G.l1 + G.l2
    for k in range(3):
        d = np.zeros(3)
        d[k] = h * (span if k == 0 else 1.0)
        J[:, :, k] = (ref.loop_equations(G, th, x + d) - ref.loop_equations(G, th, x - d)) / (2 * h)
    return np.abs(np.linalg.det(J)) / np.prod(np.linalg.norm(J, axis=2), axis=1)


def special_points(G):
    """Exactly singular poses: the type-1 boundary found by bisection to the last
    bit at 60 tilts, the task-domain edge |psi| -> pi/2, the untilted stroke ends."""
    rng = np.random.default_rng(111)
    pts = []
    for _ in range(60):
        px, py = rng.uniform(-0.8, 0.8, 2)
        lo, hi = ref.home(G)[0], -(G.l1 + G.l2 + abs(G.b - G.p))
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ref.ik(G, np.array([mid, px, py]))[2][0] else (lo, mid)
        pts += [[lo, px, py], [hi, px, py]]
    edge = np.nextafter(np.pi / 2, 0)
    pts += [[-0.25, edge, 0.0], [-0.25, -edge, edge], [-0.25, np.pi / 2, 0.0], [-0.3995, 0, 0], [-0.09798, 0, 0]]
    return np.array(pts)
