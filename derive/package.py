"""The package files of generated/c, so that C users can consume the library as it is:
CMakeLists.txt (a library target for add_subdirectory, and an install with a package
config for find_package) and library.json (PlatformIO's library manifest).

Rendered by derive/generation.py with the C files, from templates/CMakeLists.txt.jinja and
templates/library.json.jinja. The version is the project's (pyproject.toml), read here
and nowhere else.
"""

from __future__ import annotations

import json
import tomllib

from . import templating
from .emit import SCALARS
from .geometry import Geometry


def version() -> str:
    return tomllib.loads((templating.ROOT / "pyproject.toml").read_text())["project"]["version"]


def render(geometry: Geometry) -> dict[str, str]:
    """c/CMakeLists.txt and c/library.json for the C files of ``geometry``."""
    v = version()
    major, minor = (int(part) for part in v.split(".")[:2])
    # Before 1.0 a minor version may change the API: the shared library's soname and
    # find_package's version check follow the minor version then, the major after.
    ctx = dict(geometry=templating.geometry_context(geometry), version=v,
               soversion=f"{major}.{minor}" if major == 0 else str(major),
               compatibility="SameMinorVersion" if major == 0 else "SameMajorVersion",
               sources=[SCALARS[s]["source"] for s in ("double", "float")],
               headers=[SCALARS[s]["header"] for s in ("double", "float")])
    files = {"c/CMakeLists.txt": templating.render("CMakeLists.txt.jinja", **ctx),
             "c/library.json": templating.render("library.json.jinja", **ctx)}
    json.loads(files["c/library.json"])          # a broken manifest fails here, not in a user's build
    return files
