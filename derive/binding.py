"""The generated C library from Python: numpy arrays in and out.

The bindings come from the output folder's manifest.json (the declarations of
derive/api.py and geometry.PARAMETERS): the struct's fields, every function's
arguments. The library is compiled from the folder's C with a batch shim written
from the same declarations, one batch function per C function that calls it on
every row of its arrays, so that a call over 10,000 points costs milliseconds,
not a Python loop. The shared libraries are cached by content (the sources, the
shim, the flags) in a build folder: the repository's ``build/`` unless the
caller gives one (``cache``); nothing is ever written into the generated folder.

:class:`PmlegC` is the low-level binding the applications (derive/motion.py)
and the tests use: ``run`` / ``call`` / ``bound`` by C function name over (N, k)
arrays.

Needs gcc (and numpy); no SymPy.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np

from . import api

ROOT = Path(__file__).resolve().parent.parent
#: where the compiled libraries are cached unless the caller gives a folder: the repository's build/
BUILD = ROOT / "build"
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion", "-Werror"]
F32_EXTRA = ["-Wdouble-promotion", "-Wfloat-conversion", "-Wvla"]
SCALARS = ("double", "float")

#: the contract's statuses (derive/api.py STATUSES)
STATUS = {name: value for name, value, _ in api.STATUSES}
OK, E_INPUT, E_UNREACHABLE, E_SINGULAR, E_NOCONVERGE = (STATUS[k] for k in ("OK", "E_INPUT", "E_UNREACHABLE",
                                                                            "E_SINGULAR", "E_NOCONVERGE"))


def manifest(gen_dir) -> dict:
    path = Path(gen_dir) / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"{gen_dir} holds no generated library (no manifest.json): run make generate "
                                f"(or python -m derive generate --geometry FILE --out {gen_dir}) first")
    return json.loads(path.read_text())


# --- compilation -------------------------------------------------------------------------------
def compile_shared(sources, name: str, extra=(), texts=None, cache=None) -> Path:
    """Compile C sources (and generated ``texts``: file name -> text, written beside
    the library) into a shared library, cached by content and flags in ``cache``
    (default BUILD)."""
    out, proc = start_compile(sources, name, extra, texts, cache)
    return finish_compile(out, proc, name)


def start_compile(sources, name: str, extra=(), texts=None, cache=None):
    """Start compiling (see compile_shared) without waiting: (library path, the gcc
    process or None when the library is cached); finish_compile waits for it."""
    sources = [Path(s) for s in sources]
    texts = texts or {}
    h = hashlib.sha256()
    for s in sources:
        h.update(s.read_bytes())
        for hdr in s.parent.glob("*.h"):
            h.update(hdr.read_bytes())
    for n, t in sorted(texts.items()):
        h.update(n.encode() + t.encode())
    flags = STRICT + ["-fPIC", "-shared"] + list(extra)
    h.update(" ".join(flags).encode())
    build = Path(cache) if cache is not None else BUILD
    build.mkdir(parents=True, exist_ok=True)
    out = build / f"{name}-{h.hexdigest()[:16]}.so"
    if out.exists():
        return out, None
    srcs = [str(s) for s in sources]
    incs = sorted({f"-I{s.parent}" for s in sources})
    for n, t in texts.items():
        path = build / f"{out.stem}-{n}"
        path.write_text(t)
        srcs.append(str(path))
    tmp = out.with_suffix(f".{os.getpid()}.tmp")
    try:
        proc = subprocess.Popen(["gcc", *flags, *incs, "-o", str(tmp), *srcs, "-lm"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    except FileNotFoundError:
        raise RuntimeError("the binding compiles the generated C with gcc, which is not on PATH") from None
    proc.tmp = tmp
    return out, proc


def finish_compile(out: Path, proc, name: str) -> Path:
    if proc is not None:
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"gcc failed for {name}:\n{err[-4000:]}")
        proc.tmp.replace(out)
    return out


def _scalar(scalar: str) -> bool:
    """Whether ``scalar`` names the float build (ValueError unless "double" or "float")."""
    if scalar not in SCALARS:
        raise ValueError(f"scalar must be 'double' or 'float' (the two builds), got {scalar!r}")
    return scalar == "float"


def start_library(gen_dir, scalar: str = "double", source: Path | None = None, cache=None):
    """Start building the library of a generated folder (its C and the batch shim),
    for PmlegC(..., build=...)."""
    gen_dir = Path(gen_dir)
    f32 = _scalar(scalar)
    if Path(cache if cache is not None else BUILD).resolve().is_relative_to(gen_dir.resolve()):
        raise ValueError(f"the build folder {cache if cache is not None else BUILD} lies inside the generated folder "
                         f"{gen_dir}: give a cache folder elsewhere (nothing is written into the generated folder)")
    src = source or gen_dir / "c" / ("pmleg_f32.c" if f32 else "pmleg.c")
    name = f"pmleg{'f' if f32 else ''}-{gen_dir.name}"
    return start_compile([src], name, F32_EXTRA if f32 else [], {"batch.c": batch_source(manifest(gen_dir), scalar)},
                         cache) + (name,)


D3 = ctypes.POINTER(ctypes.c_double)
F3 = ctypes.POINTER(ctypes.c_float)


def struct_class(fields: list, ctype) -> type:
    """The ctypes twin of the geometry struct, from the manifest's declaration."""
    return type("Geometry", (ctypes.Structure,),
                {"_fields_": [(f["field"], ctype * f["size"] if f["size"] > 1 else ctype) for f in fields]})


def robot_class(fields: list, geometry: type, ctype) -> type:
    """The ctypes twin of the robot struct (the manifest's robot_struct)."""
    def ctype_of(f):
        t = geometry if f["type"] == "geometry" else ctype
        for d in reversed(f["dims"]):
            t = t * d
        return t
    return type("Robot", (ctypes.Structure,), {"_fields_": [(f["field"], ctype_of(f)) for f in fields]})


def batch_source(man: dict, scalar: str) -> str:
    """C of one batch function per declared C function: calls it on row k of each
    argument array for k < n (a NULL array is passed as NULL), statuses in st. The
    arrays are all of the build's scalar: an int argument (the per-leg statuses) goes
    through a local int array, copied in before the call and back after it, so that
    entries the function leaves alone stay as they were."""
    S, pfx = ("float", "pmlegf") if scalar == "float" else ("double", "pmleg")
    lines = [f'#include "{"pmleg_f32.h" if scalar == "float" else "pmleg.h"}"', "#include <stddef.h>", ""]
    for f in man["functions"]:
        if not f["c"]:
            continue
        args = f["inputs"] + f["outputs"]
        name = f"{pfx}_{f['name']}"
        first = f"const {pfx}_{'robot' if f.get('on') == 'robot' else 'geometry'} *g"
        ints = [(j, a) for j, a in enumerate(args) if a.get("type") == "int"]
        lines.append(f"void {name}_batch({first}, long n, {S} *const *a, int *st);")
        lines.append(f"void {name}_batch({first}, long n, {S} *const *a, int *st)")
        lines.append("{")
        lines.append("    long k;")
        lines.append("    for (k = 0; k < n; ++k) {")
        for j, a in ints:
            lines.append(f"        int i{j}[{a['size']}], m;")
            lines.append(f"        for (m = 0; m < {a['size']}; ++m)")
            lines.append(f"            i{j}[m] = a[{j}] ? (int)a[{j}][{a['size']} * k + m] : 0;")
        call = ", ".join((f"a[{j}] ? i{j} : NULL" if a.get("type") == "int" else
                          f"a[{j}] ? a[{j}] + {a['size']} * k : NULL") for j, a in enumerate(args))
        lines.append(f"        st[k] = {name}(g, {call});")
        for j, a in ints:
            lines.append(f"        for (m = 0; a[{j}] && m < {a['size']}; ++m)")
            lines.append(f"            a[{j}][{a['size']} * k + m] = ({S})i{j}[m];")
        lines.append("    }")
        lines.append("}")
        lines.append("")
    return "\n".join(lines)


def layout_problem(man: dict, geometry) -> str | None:
    """Why a leg geometry (derive.geometry.Geometry) is not of the library's limb
    layout (its structural angles are baked into the C), or None if it is."""
    g = man["geometry"]
    have = (tuple(g["limb_angles_deg"]), tuple(g["platform_angles_deg"]))
    want = (tuple(geometry.limb_angles_deg), tuple(geometry.platform_angles_deg))
    if all(math.isclose(a, b, abs_tol=1e-12) for h, w in zip(have, want) for a, b in zip(h, w)):
        return None
    return (f"the library is for limb angles {have[0]} and platform angles {have[1]}, the geometry "
            f"{geometry.source} has {want[0]} and {want[1]}: generate for it first (python -m derive generate "
            f"--geometry {geometry.source} --out DIR)")


def runtime_values(geometry) -> dict:
    """The runtime values (struct fields) of a leg geometry (derive.geometry.Geometry)."""
    from .geometry import PARAMETERS
    return {prm.key: (list(getattr(geometry, prm.key)) if prm.size > 1 else getattr(geometry, prm.key))
            for prm in PARAMETERS}


class PmlegC:
    """The generated API of one output folder, low level: C functions by name over
    (N, k) arrays; ``scalar="float"`` loads the single-precision build (pmlegf_
    names; names given as pmleg_... are mapped); ``cache``: the build folder."""

    def __init__(self, gen_dir: Path, scalar: str = "double", source: Path | None = None, build=None, cache=None):
        gen_dir = Path(gen_dir)
        f32 = _scalar(scalar)
        self.scalar = scalar
        self.folder = gen_dir
        self.manifest = manifest(gen_dir)
        self.path = finish_compile(*(build or start_library(gen_dir, scalar, source, cache)))
        self.lib = ctypes.CDLL(str(self.path))
        self.dtype = np.float32 if f32 else np.float64
        self.ctype = ctypes.c_float if f32 else ctypes.c_double
        self.ptr = F3 if f32 else D3
        self.prefix = "pmlegf_" if f32 else "pmleg_"
        self.Struct = struct_class(self.manifest["struct"], self.ctype)
        self.Robot = robot_class(self.manifest["robot_struct"], self.Struct, self.ctype)
        G = ctypes.POINTER(self.Struct)
        #: declared C functions by their double-precision name (pmleg_ik ...)
        self.functions = {f["c"]: f for f in self.manifest["functions"] if f["c"]}
        for name, f in self.functions.items():
            fn = self.fn(name)
            first = ctypes.POINTER(self.Robot) if f.get("on") == "robot" else G
            fn.restype = ctypes.c_int
            fn.argtypes = [first] + [ctypes.POINTER(ctypes.c_int) if a.get("type") == "int" else self.ptr
                                     for a in f["inputs"] + f["outputs"]]
            b = getattr(self.lib, name.replace("pmleg_", self.prefix) + "_batch")
            b.restype = None
            b.argtypes = [first, ctypes.c_long, ctypes.POINTER(self.ptr), ctypes.POINTER(ctypes.c_int)]
        self.default = self.Struct.in_dll(self.lib, self.prefix + "default_geometry")
        #: the robot of the robot file the folder was generated with (PMLEG_DEFAULT_ROBOT), if any
        rob = self.manifest.get("robot")
        self.default_robot = None
        if rob:
            self.default_robot = self.robot(mount=rob["mount"], yaw=rob["yaw"])

    @property
    def scalar_fields(self) -> list[str]:
        return [f["field"] for f in self.manifest["struct"] if f["size"] == 1]

    def fn(self, name):
        return getattr(self.lib, name.replace("pmleg_", self.prefix))

    def geometry(self, **values):
        g = self.Struct()
        ctypes.pointer(g)[0] = self.default
        for k, v in values.items():
            if isinstance(getattr(g, k), ctypes.Array):
                getattr(g, k)[:] = v
            else:
                setattr(g, k, v)
        return g

    def robot(self, legs=None, mount=None, yaw=None):
        """A robot struct: ``legs`` four geometry structs (default: the default
        geometry), ``mount`` (4, 3) [m] and ``yaw`` (4,) [rad] (default: the default
        robot's, else zeros)."""
        r = self.Robot()
        base = getattr(self, "default_robot", None)
        for k in range(4):
            r.leg[k] = legs[k] if legs is not None else self.default
            for i in range(3):
                r.mount[k][i] = mount[k][i] if mount is not None else (base.mount[k][i] if base else 0.0)
            r.yaw[k] = yaw[k] if yaw is not None else (base.yaw[k] if base else 0.0)
        return r

    def call(self, name, g, *arrays):
        """Call ``name`` on each row; arrays are (N, k) inputs followed by (N, k) outputs
        (pre-filled by the caller, so untouched rows can be checked), or None for a
        NULL argument. Returns the statuses. Arrays of another dtype or layout are
        converted and the outputs copied back."""
        f = self.functions[name]
        sizes = [a["size"] for a in f["inputs"] + f["outputs"]]
        if len(arrays) != len(sizes):
            raise TypeError(f"{name} takes {len(sizes)} arrays, got {len(arrays)}")
        n = next(a.shape[0] for a in arrays if a is not None)
        work = []
        for a, size in zip(arrays, sizes):
            if a is None:
                work.append(None)
                continue
            if a.shape != (n, size):
                raise ValueError(f"{name}: expected ({n}, {size}), got {a.shape}")
            work.append(a if a.dtype == self.dtype and a.flags.c_contiguous else np.ascontiguousarray(a, self.dtype))
        status = np.empty(n, dtype=np.int32)
        ptrs = (self.ptr * len(work))(*[None if a is None else a.ctypes.data_as(self.ptr) for a in work])
        batch = getattr(self.lib, name.replace("pmleg_", self.prefix) + "_batch")
        batch(ctypes.byref(g) if g is not None else None, n, ptrs, status.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        for a, w in zip(arrays, work):
            if a is not None and w is not a:
                a[...] = w
        return status.astype(int)

    def bound(self, name, g, n: int):
        """A repeated call of ``name`` on n rows with its buffers allocated once (for
        integrators, whose steps call it thousands of times): returns (the input
        arrays, the output arrays, the statuses, a function that runs the call);
        fill the inputs in place, run, read the outputs."""
        f = self.functions[name]
        ins = [np.zeros((n, a["size"]), self.dtype) for a in f["inputs"]]
        outs = [np.zeros((n, a["size"]), self.dtype) for a in f["outputs"]]
        status = np.zeros(n, dtype=np.int32)
        ptrs = (self.ptr * (len(ins) + len(outs)))(*[a.ctypes.data_as(self.ptr) for a in ins + outs])
        batch = getattr(self.lib, name.replace("pmleg_", self.prefix) + "_batch")
        gref, sref = ctypes.byref(g), status.ctypes.data_as(ctypes.POINTER(ctypes.c_int))
        return ins, outs, status, lambda: batch(gref, n, ptrs, sref)

    def run(self, name, g, inputs, out_widths, fill=np.nan):
        """Fresh outputs (filled with ``fill``) for (N, k) inputs; returns statuses and
        the outputs as float64."""
        inputs = [None if a is None else np.ascontiguousarray(np.atleast_2d(a), self.dtype) for a in inputs]
        n = next(a.shape[0] for a in inputs if a is not None)
        outs = [np.full((n, w), fill, dtype=self.dtype) for w in out_widths]
        status = self.call(name, g, *inputs, *outs)
        return status, [o.astype(np.float64) for o in outs]

