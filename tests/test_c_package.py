"""generated/c as a package users consume (README, "Use the C library").

CMake builds tests/c/consumer against pmleg::pmleg, once with add_subdirectory of
generated/c and once with find_package after `cmake --install` (static and shared);
the consumer's theta must be the library's, called through ctypes. library.json must
have PlatformIO's documented fields and name only files that exist. cmake is
installed from Debian when missing.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from derive import package
from tests import debian
from tests.pmleg_c import E_UNREACHABLE, OK, PmlegC

ROOT = Path(__file__).resolve().parent.parent
C = ROOT / "generated" / "c"
CONSUMER = ROOT / "tests" / "c" / "consumer"
POINTS = {"reachable": [-0.30, 0.10, -0.05], "unreachable": [-0.90, 0.0, 0.0]}


@pytest.fixture(scope="module")
def cmake() -> str:
    debian.ensure({"cmake": "cmake"}, "test_c_package")
    return shutil.which("cmake")


def run(*cmd, ok: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if ok:
        assert r.returncode == 0, f"{' '.join(map(str, cmd))}\n{r.stdout}\n{r.stderr}"
    return r


def configure_and_build(cmake: str, src: Path, build: Path, **cache) -> None:
    run(cmake, "-S", src, "-B", build, *[f"-D{k}={v}" for k, v in cache.items()])
    run(cmake, "--build", build, "-j2")


def check_consumer(exe: Path) -> None:
    """The consumer's statuses and theta at each point are the library's (ctypes)."""
    libs = {"pmleg_ik": PmlegC(ROOT / "generated"), "pmlegf_ik": PmlegC(ROOT / "generated", "float")}
    for name, x in POINTS.items():
        r = run(exe, *map(repr, x), ok=False)
        out = {f: (int(s), np.array([float(t) for t in th])) for f, s, *th in map(str.split, r.stdout.splitlines())}
        assert sorted(out) == sorted(libs), r.stdout + r.stderr
        for func, lib in libs.items():
            st, (theta, _) = lib.run("pmleg_ik", lib.default, [np.array(x)], [3, 3])
            status, got = out[func]
            assert status == st[0] == (OK if name == "reachable" else E_UNREACHABLE), (func, name, r.stdout)
            if status == OK:
                tol = 1e-12 if func == "pmleg_ik" else 1e-6
                assert np.abs(got - theta[0]).max() <= tol, (func, got, theta[0])
        assert r.returncode == (0 if name == "reachable" else 1), r.stdout + r.stderr


def test_add_subdirectory(cmake, tmp_path):
    before = sorted(p.name for p in C.iterdir())
    build = tmp_path / "build"
    configure_and_build(cmake, CONSUMER, build, PMLEG_SOURCE_DIR=C)
    assert "PMLEG_INSTALL:BOOL=OFF" in (build / "CMakeCache.txt").read_text()      # no install rules in a user's tree
    check_consumer(build / "consumer")
    assert sorted(p.name for p in C.iterdir()) == before                           # nothing written into generated/c


@pytest.mark.parametrize("shared", ["OFF", "ON"])
def test_find_package_after_install(cmake, tmp_path, shared):
    prefix = tmp_path / "prefix"
    configure_and_build(cmake, C, tmp_path / "lib", BUILD_SHARED_LIBS=shared)
    run(cmake, "--install", tmp_path / "lib", "--prefix", prefix)
    assert (prefix / "include" / "pmleg.h").is_file() and (prefix / "include" / "pmleg_f32.h").is_file()
    config = sorted(prefix.glob("lib*/cmake/pmleg/pmlegConfig*.cmake"))
    assert [p.name for p in config] == ["pmlegConfig.cmake", "pmlegConfigVersion.cmake"]
    assert sorted(prefix.glob("lib*/libpmleg.so*" if shared == "ON" else "lib*/libpmleg.a"))

    major, minor, _ = package.version().split(".")
    build = tmp_path / "consumer"
    configure_and_build(cmake, CONSUMER, build, CMAKE_PREFIX_PATH=prefix, PMLEG_VERSION=f"{major}.{minor}")
    check_consumer(build / "consumer")

    # the version file refuses an incompatible request
    r = run(cmake, "-S", CONSUMER, "-B", tmp_path / "newer", f"-DCMAKE_PREFIX_PATH={prefix}",
            f"-DPMLEG_VERSION={major}.{int(minor) + 1}", ok=False)
    said = " ".join(r.stderr.split())                     # CMake wraps its messages
    assert r.returncode != 0 and f'compatible with requested version "{major}.{int(minor) + 1}"' in said, r.stderr
    assert f"pmlegConfig.cmake, version: {package.version()}" in said, r.stderr


def test_cmake_lists_names_the_sources_and_the_version():
    text = (C / "CMakeLists.txt").read_text()
    assert re.search(r"^project\(pmleg VERSION (\S+)$", text, re.M).group(1) == package.version()
    sources = re.search(r"^add_library\(pmleg ([^)]*)\)$", text, re.M).group(1).split()
    assert sorted(sources) == sorted(p.name for p in C.glob("*.c"))
    assert "target_compile_options" not in text and "CMAKE_C_FLAGS" not in text    # the user's flags only


def test_library_json():
    """PlatformIO's documented manifest fields (docs.platformio.org, manifests/library-json)."""
    m = json.loads((C / "library.json").read_text())
    assert m["name"] == "pmleg" and re.fullmatch(r"[^:;/,@<>]{1,100}", m["name"])
    assert m["version"] == package.version() and re.fullmatch(r"\d+\.\d+\.\d+", m["version"])
    assert 0 < len(m["description"]) <= 255
    assert m["keywords"] and all(re.fullmatch(r"[a-z\d\-_+. ]{1,50}", k) for k in m["keywords"])
    assert m["frameworks"] == "*" and m["platforms"] == "*"
    assert "do not modify by hand" in m["generated"].lower() and "templates/library.json.jinja" in m["generated"]
    has_license = any((ROOT / n).exists() for n in ("LICENSE", "LICENSE.md", "LICENSE.txt", "COPYING"))
    assert ("license" in m) == has_license                 # none in the repository: none invented
    assert set(m) <= {"name", "version", "description", "keywords", "generated", "license", "frameworks",
                      "platforms", "headers", "build", "export"}

    assert sorted(m["headers"]) == sorted(p.name for p in C.glob("*.h"))
    build = m["build"]
    assert set(build) == {"srcDir", "includeDir", "srcFilter"}
    assert (C / build["srcDir"]).is_dir() and (C / build["includeDir"]).is_dir()
    filtered = [re.fullmatch(r"\+<(.+)>", f).group(1) for f in build["srcFilter"]]
    assert sorted(filtered) == sorted(p.name for p in (C / build["srcDir"]).glob("*.c"))
    assert set(m["export"]) == {"include"}
    assert sorted(m["export"]["include"]) == sorted(p.name for p in C.iterdir())
