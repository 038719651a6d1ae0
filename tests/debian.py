"""Install the Debian packages of the tools a check needs, when they are missing.

`ensure({"cppcheck": "cppcheck"}, "static")` installs cppcheck with apt-get unless
cppcheck is on PATH. A probe (the key) is a command looked up on PATH, an absolute
path that must exist, or a tuple of those of which one must be present; its value
is the package, or the packages, that provide it. CI runs as root on Debian; on
another machine the error names the packages to install by hand.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

Probe = str | tuple[str, ...]
# apt-get's own environment: no virtual environment or user tools on PATH.
APT_ENV = {"DEBIAN_FRONTEND": "noninteractive", "PATH": "/usr/sbin:/usr/bin:/sbin:/bin"}


def _present(probe: Probe) -> bool:
    if isinstance(probe, tuple):
        return any(_present(p) for p in probe)
    return Path(probe).exists() if os.path.isabs(probe) else shutil.which(probe) is not None


def missing(needs: Mapping[Probe, str | Sequence[str]]) -> list[str]:
    """The packages of the probes that are absent, each once, in order."""
    out: list[str] = []
    for probe, packages in needs.items():
        if not _present(probe):
            out += [p for p in ([packages] if isinstance(packages, str) else packages) if p not in out]
    return out


def ensure(needs: Mapping[Probe, str | Sequence[str]], who: str) -> None:
    """Install the packages of the absent probes (one apt-get at a time on this machine:
    parallel test workers wait for each other, then look again)."""
    if not missing(needs):
        return
    with open(Path(tempfile.gettempdir()) / "pmleg-apt.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        need = missing(needs)
        if not need:
            return
        print(f"{who}: installing {' '.join(need)}", flush=True)
        try:
            subprocess.run(["apt-get", "update", "-q"], check=True, stdout=subprocess.DEVNULL, env=APT_ENV)
            subprocess.run(["apt-get", "install", "-y", "-q", *need], check=True, stdout=subprocess.DEVNULL,
                           env=APT_ENV)
        except (OSError, subprocess.CalledProcessError) as e:
            raise RuntimeError(f"{who}: could not install {' '.join(need)} ({e}); "
                               f"install them (Debian: apt-get install {' '.join(need)})") from e
