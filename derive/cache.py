"""What make generate derives from the structural layout alone, kept between runs.

The programs, the plan of the C, the CasADi functions and the report's derivation
depend on the leg's structural layout (limb and platform angles) and on nothing else
of its geometry file: every metric value is a runtime value. Regenerating after a
change of lengths, masses or inertias, as users do, then derives nothing again.

An entry is found by a digest of everything that could change it: the layout, the
text of every derive/*.py and templates/* file, and the versions of Python, SymPy,
CasADi, mpmath, numpy and Jinja2. A change of any of them misses the cache, and the entry is derived and
stored anew; entries are written atomically (a fresh file renamed into place), so a
killed run leaves no half-written entry. Nothing here is needed for correctness:
``PMLEG_NO_CACHE=1`` in the environment turns it off, a folder that cannot be
written (a read-only checkout) only costs the time, and an entry that cannot be
read is derived again. tests/test_cache.py holds a cached generation byte-identical
to an uncached one.

Entries are pickles, written and read only by this module, from this folder
(build/derivation-cache, beside the compiled libraries of build/; not committed).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import platform
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FOLDER = ROOT / "build" / "derivation-cache"
#: bump when what an entry holds changes shape without a change of the sources
FORMAT = 1
#: entries kept (the newest; about 1.5 MB per layout): older ones are removed as new ones are stored
KEEP = 48


def enabled() -> bool:
    return os.environ.get("PMLEG_NO_CACHE", "") in ("", "0")


@functools.lru_cache(maxsize=1)
def _sources() -> str:
    """The digest of the sources and versions every entry depends on."""
    import casadi
    import jinja2
    import mpmath
    import numpy
    import sympy
    versions = " ".join(m.__version__ for m in (sympy, casadi, mpmath, numpy, jinja2))    # all that an entry's bytes follow
    h = hashlib.sha256(f"{FORMAT} {platform.python_version()} {versions}".encode())
    for folder, pattern in ((ROOT / "derive", "*.py"), (ROOT / "templates", "*")):
        for path in sorted(folder.glob(pattern)):
            h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def key(kind: str, layout, *more) -> str:
    """The entry's file name: ``kind`` and a digest of the layout (a derive.kinematics
    Layout), ``more`` (reprs of further inputs) and the sources."""
    text = repr((kind, tuple(map(float, layout.limb_angles_deg)), tuple(map(float, layout.platform_angles_deg)),
                 more, _sources()))
    return f"{kind}-{hashlib.sha256(text.encode()).hexdigest()[:24]}.pickle"


def load(kind: str, layout, *more):
    """The stored entry, or None (none stored, the cache off, or unreadable)."""
    if not enabled():
        return None
    path = FOLDER / key(kind, layout, *more)
    try:
        with open(path, "rb") as fh:
            value = pickle.load(fh)
    except Exception:           # missing, or written by another version of a library: derive it again
        return None
    try:
        os.utime(path)          # recently used: kept longest
    except OSError:
        pass
    return value


def store(kind: str, layout, value, *more) -> None:
    """Keep ``value`` for the next run, if the folder can be written."""
    if not enabled():
        return
    try:
        FOLDER.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".entry-", dir=FOLDER)
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, FOLDER / key(kind, layout, *more))
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        entries = sorted(FOLDER.glob("*.pickle"), key=lambda p: p.stat().st_mtime, reverse=True)
        for old in entries[KEEP:]:
            old.unlink(missing_ok=True)
    except (OSError, pickle.PicklingError):
        return
