"""The atomic writing of an output folder: every file is written into a staging
folder beside it (``.<name>.new-*``), which replaces the output folder in one rename
once everything in it succeeded; a failure removes the staging folder and leaves the
output folder as it was.

A writer killed part-way (``kill -9``) cannot clean up: its staging folder stays
beside the output folder, and so does the previous output (``.<name>.old-*``) if it
died while swapping them. The next writer of that output folder clears them, and
only them, since other writers may be at work beside it at the same time:

* each writer holds an exclusive lock (flock) on its staging folder for as long as it
  writes there; the processes it forks hold it too (they write there), and the
  kernel drops it when the last of them ends, however it ends. A staging folder whose
  lock is free is stale.
* the writers beside one another take their turns, by a lock on the parent folder
  itself, to clear stale folders and create their own (so that no fresh folder is seen
  before it is locked), and to swap their output into place (so that an old output is
  never seen while its writer is alive). An old output seen then is stale: it is
  removed, or, if the output folder is missing (its writer died between the two
  renames), moved back into place.

On a filesystem without flock nothing is cleared (nothing can be told stale).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import glob
import os
import shutil
import tempfile
from pathlib import Path

MARKER = "manifest.json"          # present in every folder that generate() wrote
# Written into the output folder by other tools (make firmware), kept across generations.
PRESERVED = ("firmware-report.md",)
#: flock's errors on a filesystem that does not support it
_NO_FLOCK = {errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EINVAL}


def write(folder: Path, files: dict) -> None:
    """``files`` (path relative to ``folder`` -> text) into ``folder``."""
    for rel, text in files.items():
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def check_replaceable(out_dir: Path) -> None:
    """Raise FileExistsError unless ``out_dir`` is missing, empty or a previous output
    (it holds MARKER): nothing else is ever replaced."""
    if out_dir.exists() and any(out_dir.iterdir()) and not (out_dir / MARKER).is_file():
        raise FileExistsError(f"{out_dir} is not empty and holds no {MARKER}: refusing to replace it")


def _lock(folder: Path, wait: bool) -> int | None:
    """A descriptor of ``folder`` (a real folder, not a link) holding an exclusive
    flock on it, or None where another process holds it (``wait``: until it is free).
    Raises OSError where the filesystem has no flock (errno in _NO_FLOCK)."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
    except BlockingIOError:
        os.close(fd)
        return None
    except BaseException:
        os.close(fd)
        raise
    return fd


@contextlib.contextmanager
def _turn(parent: Path):
    """The writers' turn in ``parent`` (its lock held); yields False, holding nothing,
    on a filesystem without flock."""
    try:
        fd = _lock(parent, wait=True)
    except OSError as exc:
        if exc.errno not in _NO_FLOCK:
            raise
        yield False
        return
    try:
        yield True
    finally:
        os.close(fd)


def _stale(out_dir: Path) -> list[Path]:
    """The staging folders and old outputs beside ``out_dir`` whose writers are gone
    (with the parent's turn held: see the module's docstring)."""
    pattern = glob.escape(f".{out_dir.name}")
    out = []
    for path in sorted(out_dir.parent.glob(pattern + ".new-*")):
        try:
            fd = _lock(path, wait=False)
        except (FileNotFoundError, NotADirectoryError):
            continue              # gone meanwhile, or not a folder (a link: O_NOFOLLOW, ELOOP below)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                continue
            raise
        if fd is not None:        # no process holds it: its writer and whatever it forked are gone
            os.close(fd)
            out.append(path)
    return out + [p for p in sorted(out_dir.parent.glob(pattern + ".old-*")) if p.is_dir() and not p.is_symlink()]


def _clear_stale(out_dir: Path) -> list[Path]:
    """Remove what _stale() finds beside ``out_dir``, moving an old output back into
    place where ``out_dir`` is missing (with the parent's turn held); returns the
    folders removed or moved back."""
    found = _stale(out_dir)
    for path in found:
        if path.name.startswith(f".{out_dir.name}.old-") and not out_dir.exists() and (path / MARKER).is_file():
            path.rename(out_dir)
        else:
            shutil.rmtree(path)
    return found


class Staging:
    """A fresh staging folder ``path`` beside ``out_dir``, locked for this process (and
    those it forks) until ``commit()`` moves it into place (keeping PRESERVED files of
    the previous output) or ``discard()`` removes it. Creating one first clears the
    stale folders of earlier writers of ``out_dir``."""

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        parent, name = self.out_dir.parent, self.out_dir.name
        parent.mkdir(parents=True, exist_ok=True)
        self._fd = None
        with _turn(parent) as locking:
            if locking:
                _clear_stale(self.out_dir)
            self.path = Path(tempfile.mkdtemp(prefix=f".{name}.new-", dir=parent))
            if locking:
                self._fd = _lock(self.path, wait=False)

    def commit(self) -> None:
        out_dir = self.out_dir
        for name in PRESERVED:
            if (out_dir / name).is_file():
                shutil.copy2(out_dir / name, self.path / name)
        with _turn(out_dir.parent):
            old = None
            if out_dir.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
                out_dir.rename(old)            # onto the empty folder
            try:
                self.path.rename(out_dir)
            except BaseException:
                if old is not None:
                    old.rename(out_dir)
                raise
            self._release()
            if old is not None:
                shutil.rmtree(old)

    def discard(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
        self._release()

    def _release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
