"""The atomic writing of an output folder: every file is written into a staging
folder beside it (``.<name>.new-*``), which replaces the output folder in one rename
once everything in it succeeded; a failure removes the staging folder and leaves the
output folder as it was."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

MARKER = "manifest.json"          # present in every folder that generate() wrote
# Written into the output folder by other tools (make firmware), kept across generations.
PRESERVED = ("firmware-report.md",)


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


class Staging:
    """A fresh staging folder ``path`` beside ``out_dir``: ``commit()`` moves it into
    place (keeping PRESERVED files of the previous output), ``discard()`` removes it."""

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        self.out_dir.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.out_dir.name}.new-", dir=self.out_dir.parent))

    def commit(self) -> None:
        out_dir = self.out_dir
        for name in PRESERVED:
            if (out_dir / name).is_file():
                shutil.copy2(out_dir / name, self.path / name)
        old = None
        if out_dir.exists():
            old = out_dir.parent / f".{out_dir.name}.old-{os.getpid()}"
            out_dir.rename(old)
        self.path.rename(out_dir)
        if old is not None:
            shutil.rmtree(old)

    def discard(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
