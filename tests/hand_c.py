"""The hand-written C (tests/c/hand_*.c, default layout) through ctypes."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from tests.pmleg_c import D3, compile_shared

ROOT = Path(__file__).resolve().parent.parent


class HandGeometry(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("b", "p", "l1", "l2", "leg")]


class HandMasses(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("m1", "m2", "mp", "d1", "d2", "dp", "i1", "i2")] + \
        [("ip", ctypes.c_double * 3), ("g", ctypes.c_double)]


class HandC:
    def __init__(self):
        c = ROOT / "tests" / "c"
        self.lib = ctypes.CDLL(str(compile_shared([c / "hand_kinematics.c", c / "hand_velocity.c",
                                                   c / "hand_dynamics.c"], "hand")))

    def inverse_dynamics(self, g, x, xd, xdd, f):
        """g: a pmleg_geometry (ctypes) whose values are used."""
        hg = HandGeometry(g.b, g.p, g.l1, g.l2, g.leg)
        hm = HandMasses(g.m1, g.m2, g.mp, g.d1, g.d2, g.dp, g.i1, g.i2, (ctypes.c_double * 3)(*g.ip), g.g)
        arrs = [np.ascontiguousarray(a, dtype=float) for a in (x, xd, xdd, f)]
        tau = np.full((len(x), 3), np.nan)
        st = np.empty(len(x), dtype=int)
        for k in range(len(x)):
            st[k] = self.lib.hand_inverse_dynamics(ctypes.byref(hg), ctypes.byref(hm),
                                                   *[a[k].ctypes.data_as(D3) for a in arrs],
                                                   tau[k].ctypes.data_as(D3))
        return st, tau
