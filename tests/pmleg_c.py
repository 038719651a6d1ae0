"""Build generated C with the strict flags and call it through ctypes.

Used by the tests, the verification summary of `make generate` and the benchmark.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build"
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion", "-Werror"]
STRUCT_FIELDS = ["b", "p", "l1", "l2", "leg", "m1", "m2", "mp", "d1", "d2", "dp", "i1", "i2"]

OK, E_INPUT, E_UNREACHABLE, E_SINGULAR, E_NOCONVERGE = 0, -1, -2, -3, -4


class Geometry(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in STRUCT_FIELDS] + [("ip", ctypes.c_double * 3), ("g", ctypes.c_double)]


class GeometryF32(ctypes.Structure):
    _fields_ = [(n, ctypes.c_float) for n in STRUCT_FIELDS] + [("ip", ctypes.c_float * 3), ("g", ctypes.c_float)]


def compile_shared(sources, name: str, extra=()) -> Path:
    """Compile C sources into a shared library (cached by content and flags)."""
    sources = [Path(s) for s in sources]
    h = hashlib.sha256()
    for s in sources:
        h.update(s.read_bytes())
        for hdr in s.parent.glob("*.h"):
            h.update(hdr.read_bytes())
    flags = STRICT + ["-fPIC", "-shared"] + list(extra)
    h.update(" ".join(flags).encode())
    BUILD.mkdir(exist_ok=True)
    out = BUILD / f"{name}-{h.hexdigest()[:16]}.so"
    if not out.exists():
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        subprocess.run(["gcc", *flags, "-o", str(tmp), *map(str, sources), "-lm"], check=True,
                       capture_output=True, text=True)
        tmp.replace(out)
    return out


D3 = ctypes.POINTER(ctypes.c_double)
F3 = ctypes.POINTER(ctypes.c_float)


def _arr(a, dtype=np.float64):
    return np.ascontiguousarray(a, dtype=dtype)


def _ptr(a):
    return None if a is None else a.ctypes.data_as(D3)


class PmlegC:
    """The generated API of one output folder; ``scalar="float"`` loads the
    single-precision build (pmlegf_ names; names given as pmleg_... are mapped)."""

    def __init__(self, gen_dir: Path, scalar: str = "double"):
        gen_dir = Path(gen_dir)
        self.scalar = scalar
        f32 = scalar == "float"
        src = gen_dir / "c" / ("pmleg_f32.c" if f32 else "pmleg.c")
        extra = ["-Wdouble-promotion", "-Wfloat-conversion", "-Wvla"] if f32 else []
        self.path = compile_shared([src], f"pmleg{'f' if f32 else ''}-{gen_dir.name}", extra)
        self.lib = ctypes.CDLL(str(self.path))
        self.dtype = np.float32 if f32 else np.float64
        self.ptr = F3 if f32 else D3
        self.prefix = "pmlegf_" if f32 else "pmleg_"
        Struct = GeometryF32 if f32 else Geometry
        self.Struct = Struct
        G = ctypes.POINTER(Struct)
        for name, nargs in [("pmleg_platform", 2), ("pmleg_ik", 3), ("pmleg_foot", 2), ("pmleg_foot_ik", 2),
                            ("pmleg_foot_ik_approx", 2), ("pmleg_fk", 3), ("pmleg_jacobian", 2),
                            ("pmleg_foot_jacobian", 2), ("pmleg_joint_rates", 5), ("pmleg_singularity", 2),
                            ("pmleg_inverse_dynamics", 5), ("pmleg_inverse_dynamics_multipliers", 6),
                            ("pmleg_foot_force", 5), ("pmleg_leg_update", 7)]:
            fn = getattr(self.lib, name.replace("pmleg_", self.prefix))
            fn.restype = ctypes.c_int
            fn.argtypes = [G] + [self.ptr] * nargs
        self.default = Struct.in_dll(self.lib, self.prefix + "default_geometry")

    def fn(self, name):
        return getattr(self.lib, name.replace("pmleg_", self.prefix))

    def geometry(self, **values):
        g = self.Struct()
        ctypes.pointer(g)[0] = self.default
        for k, v in values.items():
            if k == "ip":
                g.ip[:] = v
            else:
                setattr(g, k, v)
        return g

    def call(self, name, g, *arrays):
        """Call ``name`` on each row; arrays are (N, k) inputs followed by (N, k) outputs
        (pre-filled by the caller, so untouched rows can be checked). Returns statuses."""
        fn = self.fn(name)
        gp = ctypes.byref(g) if g is not None else None
        n = arrays[0].shape[0]
        status = np.empty(n, dtype=int)
        for k in range(n):
            status[k] = fn(gp, *[None if a is None else a[k].ctypes.data_as(self.ptr) for a in arrays])
        return status

    # convenience wrappers returning fresh arrays (outputs NaN-filled)
    def run(self, name, g, inputs, out_widths, fill=np.nan):
        inputs = [None if a is None else _arr(np.atleast_2d(a), self.dtype) for a in inputs]
        n = inputs[0].shape[0]
        outs = [np.full((n, w), fill, dtype=self.dtype) for w in out_widths]
        status = self.call(name, g, *inputs, *outs)
        return status, [o.astype(np.float64) for o in outs]
