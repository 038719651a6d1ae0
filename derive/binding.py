"""The generated C library from Python: numpy arrays in and out (docs/python.md).

The bindings come from the output folder's manifest.json (the declarations of
derive/api.py and geometry.PARAMETERS): the struct's fields, every function's
arguments. The library is compiled from the folder's C with a batch shim written
from the same declarations, one batch function per C function that calls it on
every row of its arrays, so that a call over 10,000 points costs milliseconds,
not a Python loop. The shared libraries are cached by content (the sources, the
shim, the flags) in a build folder: the repository's ``build/`` unless the
caller gives one (``cache``); nothing is ever written into the generated folder.

Two layers:

- :class:`Library`, for users: ``lib = Library("generated")``, then
  ``status, (theta, phi) = lib.ik(x)`` with x of shape (3,) or (N, 3) (or any
  leading shape), one status per point, the statuses by name (``lib.Status``),
  ``lib.geometry(l1=0.16)`` for other runtime values, ``scalar="float"`` for the
  single-precision build;
- :class:`PmlegC`, the low-level binding the applications (derive/motion.py) and
  the tests use: ``run`` / ``call`` / ``bound`` by C function name over (N, k)
  arrays.

Needs gcc (and numpy); no SymPy.
"""

from __future__ import annotations

import ctypes
import difflib
import enum
import hashlib
import inspect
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
def _read(source, load, kind: type, what: str, expected: str):
    """``source`` read by ``load`` if it is a file's path; a TypeError unless it is a ``kind``
    then (``what`` names the argument in the message, ``expected`` what it takes)."""
    if isinstance(source, (str, os.PathLike)):
        source = load(source)
    if not isinstance(source, kind):
        raise TypeError(f"{what}: source must be {expected}, got {type(source).__name__}")
    return source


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


# --- the users' API ----------------------------------------------------------------------------
def point_shape(decl: dict, arg: dict) -> tuple:
    """The shape of one point's argument: a 3x3 matrix (row-major) for 9 numbers, one
    row per leg (fl, fr, rl, rr) for a robot function's 12, else its size."""
    if arg["size"] == 9:
        return (3, 3)
    if decl.get("on") == "robot" and arg["size"] == 12:
        return (4, 3)
    return (arg["size"],)


def _shape_text(shape: tuple) -> str:
    return "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"


class Function:
    """One function of a :class:`Library`: ``status, outputs = f(*inputs, geometry=g)``
    (``robot=r`` for the robot's functions). Each input is one point (its shape,
    e.g. (3,)) or a batch (a leading shape, e.g. (N, 3)); inputs of one point and
    batches broadcast against each other. Returns the status of every point (an int
    for one point, else an int array of the batch's shape) and the outputs (one
    array, or a tuple of them in the declared order) in the build's precision; where
    a point's status is not OK its outputs are NaN (the C leaves them as they were;
    pmleg_body_ik writes the legs that succeed)."""

    def __init__(self, library: "Library", decl: dict):
        self.library, self.decl = library, decl
        self.name, self.c_name = decl["name"], decl["c"]
        self.on = decl.get("on") or "geometry"
        self.inputs, self.outputs = decl["inputs"], decl["outputs"]
        P = inspect.Parameter
        params = [P(a["name"], P.POSITIONAL_OR_KEYWORD, default=None if a.get("optional") else P.empty)
                  for a in self.inputs]
        params.append(P(self.on, P.KEYWORD_ONLY, default=None))
        self.__signature__ = inspect.Signature(params)
        outs = ", ".join(a["name"] for a in self.outputs)
        lines = [f"{self.name}{self.__signature__} -> status, {outs if len(self.outputs) == 1 else f'({outs})'}",
                 "", f"{self.c_name} of {library.folder} ({library.scalar}) over a point or a batch of points.", ""]
        for a in self.inputs:
            lines.append(f"  {a['name']} {_shape_text(point_shape(decl, a))}{', optional (None: NULL)' if a.get('optional') else ''}: "
                         f"{a['doc']}")
        lines.append(f"  {self.on}: the {'robot (Library.robot)' if self.on == 'robot' else 'leg geometry (Library.geometry)'}; "
                     f"None: the library's default")
        for a in self.outputs:
            lines.append(f"  -> {a['name']} {_shape_text(point_shape(decl, a))}: {a['doc']}")
        self.__doc__ = "\n".join(lines)

    def __repr__(self) -> str:
        return f"<{self.library.scalar} {self.c_name}{self.__signature__}>"

    def __call__(self, *args, **kwargs):
        try:
            bound = self.__signature__.bind(*args, **kwargs)
        except TypeError as exc:
            raise TypeError(f"{self.name}{self.__signature__}: {exc}") from None
        lib = self.library
        struct = bound.arguments.get(self.on)
        want = lib.c.Robot if self.on == "robot" else lib.c.Struct
        if struct is None:
            struct = lib.default_robot if self.on == "robot" else lib.default
            if struct is None:
                raise ValueError(f"{self.name}: {lib.folder} was generated without a robot: pass robot=lib.robot(...)")
        elif not isinstance(struct, want):
            raise TypeError(f"{self.name}: {self.on} must be a {self.on} of this library (lib.{self.on}(...), "
                            f"{lib.scalar} build), got {type(struct).__name__}")
        arrays, leads = [], []
        for a in self.inputs:
            v = bound.arguments.get(a["name"])
            if v is None:
                if not a.get("optional"):
                    raise TypeError(f"{self.name}: {a['name']} must be an array, got None")
                arrays.append(None)
                continue
            try:
                arr = np.asarray(v, dtype=np.float64)
            except (TypeError, ValueError):
                raise TypeError(f"{self.name}: {a['name']} must be an array of numbers, got {v!r}") from None
            shape, size = point_shape(self.decl, a), a["size"]
            k = len(shape)
            if arr.shape[arr.ndim - k:] == shape and arr.ndim >= k:
                lead = arr.shape[:arr.ndim - k]
            elif arr.ndim >= 1 and arr.shape[-1] == size:
                lead = arr.shape[:-1]
            else:
                alt = f" or {_shape_text((size,))}" if shape != (size,) else ""
                raise ValueError(f"{self.name}: {a['name']} must have the shape {_shape_text(shape)}{alt} (one point) "
                                 f"or a batch of them, e.g. {_shape_text(('N',) + shape)}; got {_shape_text(arr.shape)}")
            arrays.append(arr.reshape(lead + (size,)))
            leads.append((a["name"], lead))
        try:
            batch = np.broadcast_shapes(*(lead for _, lead in leads))
        except ValueError:
            raise ValueError(f"{self.name}: the inputs' batches do not broadcast: "
                             + ", ".join(f"{n} {_shape_text(lead)}" for n, lead in leads)) from None
        n = math.prod(batch)
        ins = [None if arr is None else
               np.ascontiguousarray(np.broadcast_to(arr, batch + arr.shape[-1:]).reshape(n, arr.shape[-1]), lib.dtype)
               for arr in arrays]
        outs = [np.full((n, a["size"]), E_INPUT if a.get("type") == "int" else np.nan, dtype=lib.dtype)
                for a in self.outputs]        # int outputs (pmleg_body_ik's per-leg statuses) are always written
        status = lib.c.call(self.c_name, struct, *ins, *outs)
        result = []
        for a, o in zip(self.outputs, outs):
            o = o.astype(int) if a.get("type") == "int" else o
            result.append(o.reshape(batch + point_shape(self.decl, a)))
        status = status.reshape(batch)
        return (int(status) if batch == () else status), (result[0] if len(result) == 1 else tuple(result))


class Library:
    """The generated library of an output folder for Python (docs/python.md).

    ``Library(folder="generated", scalar="double", cache=None)``: compiles (once,
    cached by content in ``cache``, default the repository's build/) and loads the
    folder's C; ``scalar="float"`` the single-precision build. Every C function of
    the manifest is a method without its prefix (``lib.ik``, ``lib.inverse_dynamics``,
    ``lib.body_ik``; see :class:`Function`), ``lib.functions`` lists them;
    ``lib.geometry(...)`` and ``lib.robot(...)`` make the runtime values they take;
    ``lib.Status`` names the statuses (an IntEnum: ``lib.Status.OK == 0``), and
    ``lib.status_name(status)`` names a status or an array of them. ``lib.c`` is the
    low-level binding (:class:`PmlegC`)."""

    def __init__(self, folder="generated", scalar: str = "double", cache=None):
        self.folder = Path(folder)
        self.scalar = scalar
        self.c = PmlegC(self.folder, scalar, cache=cache)
        self.manifest = self.c.manifest
        self.dtype = self.c.dtype
        self.Status = enum.IntEnum("Status", self.manifest["statuses"])
        self.default = self.c.default
        self.default_robot = self.c.default_robot
        self.functions = {}
        for decl in self.manifest["functions"]:
            if decl["c"]:
                if hasattr(type(self), decl["name"]):
                    raise RuntimeError(f"function {decl['name']} of the manifest hides Library.{decl['name']}")
                self.functions[decl["name"]] = f = Function(self, decl)
                setattr(self, decl["name"], f)
        self._fields = {f["field"]: f for f in self.manifest["struct"]}

    def __repr__(self) -> str:
        return f"Library({str(self.folder)!r}, scalar={self.scalar!r}): {', '.join(self.functions)}"

    def __getattr__(self, name):
        if name.startswith("_") or "functions" not in self.__dict__:
            raise AttributeError(name)
        close = difflib.get_close_matches(name.removeprefix("pmleg_"), list(self.functions), n=3)
        raise AttributeError(f"the library of {self.folder} has no function {name!r}; "
                             + (f"did you mean {', '.join(close)}?" if close else
                                f"its functions: {', '.join(self.functions)}"))

    def call(self, name: str, *args, **kwargs):
        """The function ``name`` (``ik`` or ``pmleg_ik``) called with these arguments."""
        short = name.removeprefix("pmlegf_").removeprefix("pmleg_")
        if short not in self.functions:
            getattr(self, short)                  # AttributeError with the closest names
        return self.functions[short](*args, **kwargs)

    def status_name(self, status):
        """The name of a status (``"E_UNREACHABLE"``), or an array of names for an array."""
        if np.ndim(status) == 0:
            return self.Status(int(status)).name
        return np.vectorize(lambda s: self.Status(int(s)).name, otypes=[object])(status)

    # --- runtime values ---------------------------------------------------------------------
    def geometry(self, source=None, /, **values):
        """A leg geometry (the C struct): the library's default (the geometry it was
        generated from), or ``source`` (a geometry file's path, a
        derive.geometry.Geometry, or another geometry struct of this library), with
        the fields given as keywords changed: ``lib.geometry(l1=0.16, ip=[...])``.
        The fields are the geometry file's runtime keys (``lib.values(g)`` lists them);
        the structural angles are the library's: a geometry of other angles is an
        error. The C checks the values at every call (PMLEG_E_INPUT where a rule is
        broken)."""
        g = self.c.Struct()
        ctypes.pointer(g)[0] = self.default
        if isinstance(source, self.c.Struct):
            ctypes.pointer(g)[0] = source
        elif source is not None:
            from . import geometry as geo
            source = _read(source, geo.load, geo.Geometry, "geometry", "a geometry file, a "
                           "derive.geometry.Geometry or a geometry of this library")
            why = layout_problem(self.manifest, source)
            if why:
                raise ValueError(f"geometry: {why}")
            values = runtime_values(source) | values
        for key, v in values.items():
            f = self._fields.get(key)
            if f is None:
                close = difflib.get_close_matches(key, list(self._fields), n=2)
                raise TypeError(f"geometry: unknown field {key!r}" + (f" (did you mean {', '.join(close)}?)" if close
                                                                       else "") + f"; the fields: {', '.join(self._fields)}")
            arr = np.asarray(v)
            if arr.dtype.kind not in "iuf" or arr.shape != ((f["size"],) if f["size"] > 1 else ()):
                raise ValueError(f"geometry: {key} must be " + (f"{f['size']} numbers" if f["size"] > 1 else "a number")
                                 + f" [{f['unit']}], got {v!r}")
            if f["size"] > 1:
                getattr(g, key)[:] = [float(x) for x in arr]
            else:
                setattr(g, key, float(arr))
        return g

    def values(self, struct=None) -> dict:
        """The fields of a geometry struct (default: the library's default) as a dict."""
        g = self.default if struct is None else struct
        return {k: (list(getattr(g, k)) if f["size"] > 1 else getattr(g, k)) for k, f in self._fields.items()}

    def robot(self, source=None, /, legs=None, mount=None, yaw=None):
        """A robot (the C struct pmleg_robot): from ``source`` (a robot file's path or a
        derive.robot.Robot: its legs' geometry, mounts and yaws), else the library's
        default robot; ``legs`` one geometry struct or four, ``mount`` (4, 3) [m],
        ``yaw`` (4,) [rad] replace those."""
        if source is not None:
            from . import robot as rob
            source = _read(source, rob.load, rob.Robot, "robot", "a robot file or a derive.robot.Robot")
            legs = self.geometry(source.leg) if legs is None else legs
            mount = [m.position for m in source.mounts] if mount is None else mount
            yaw = [math.radians(m.yaw_deg) for m in source.mounts] if yaw is None else yaw
        if isinstance(legs, self.c.Struct):
            legs = [legs] * 4
        if legs is not None and (len(legs) != 4 or not all(isinstance(g, self.c.Struct) for g in legs)):
            raise TypeError("robot: legs must be a geometry of this library (lib.geometry(...)) or four of them")
        for name, v, shape in (("mount", mount, (4, 3)), ("yaw", yaw, (4,))):
            if v is not None and np.shape(v) != shape:
                raise ValueError(f"robot: {name} must have the shape {_shape_text(shape)} (legs fl, fr, rl, rr), "
                                 f"got {_shape_text(np.shape(v))}")
        if self.default_robot is None and source is None and (mount is None or yaw is None):
            raise ValueError(f"robot: {self.folder} was generated without a robot file: give mount and yaw (or a "
                             "robot file)")
        return self.c.robot(legs, mount, yaw)
