"""Generation: byte-identical, atomic, refuses to clobber (the verification of
other layouts: tests/test_verification.py)."""

import filecmp
import subprocess
import sys
from pathlib import Path

import pytest


ROOT = Path(__file__).resolve().parent.parent
DEFAULT = (ROOT / "geometry" / "default.toml").read_text()


def generate(geometry: Path, out: Path, env_seed=None, figures=True):
    env = None
    if env_seed is not None:
        import os
        env = dict(os.environ, PYTHONHASHSEED=str(env_seed))
    return subprocess.run([sys.executable, "-m", "derive", "generate", "--geometry", str(geometry),
                           "--out", str(out), "--quiet"] + ([] if figures else ["--no-figures"]), cwd=ROOT, capture_output=True, text=True, env=env)


def same_tree(a: Path, b: Path) -> bool:
    cmp = filecmp.dircmp(a, b, ignore=["firmware-report.md"])
    if cmp.left_only or cmp.right_only or cmp.diff_files or cmp.funny_files:
        return False
    for name in cmp.common_files:
        if (a / name).read_bytes() != (b / name).read_bytes():
            return False
    return all(same_tree(a / d, b / d) for d in cmp.common_dirs)


def test_byte_identical_across_runs_and_hash_seeds(tmp_path):
    geo = ROOT / "geometry" / "default.toml"
    r1 = generate(geo, tmp_path / "a", env_seed=1)
    r2 = generate(geo, tmp_path / "b", env_seed=12345)
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    assert same_tree(tmp_path / "a", tmp_path / "b")
    assert same_tree(tmp_path / "a", ROOT / "generated"), "generated/ is stale: run make generate"


def test_no_timestamps_or_paths(generated):
    text = (generated / "c" / "pmleg.c").read_text() + (generated / "c" / "pmleg.h").read_text()
    assert "Do NOT modify by hand" in text and "templates/pmleg.c.jinja" in text
    assert "geometry/default.toml" in text
    assert str(ROOT) not in text and "/tmp" not in text
    import re
    assert not re.search(r"20\d\d-\d\d-\d\d", text)


def test_refuses_foreign_folder(tmp_path):
    out = tmp_path / "precious"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    r = generate(ROOT / "geometry" / "default.toml", out)
    assert r.returncode == 2 and "refusing" in r.stderr
    assert (out / "notes.txt").read_text() == "mine" and len(list(out.iterdir())) == 1


def test_failed_generation_leaves_folder_as_it_was(tmp_path, monkeypatch):
    """A failure after derivation started (here: in rendering) changes nothing."""
    from derive import emit, geometry
    out = tmp_path / "out"
    assert generate(ROOT / "geometry" / "default.toml", out).returncode == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def broken(model):
        raise RuntimeError("template exploded")
    monkeypatch.setattr(emit, "casadi_functions", broken)
    with pytest.raises(RuntimeError):
        emit.generate(geometry.load(ROOT / "geometry" / "default.toml"), out)
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]      # no temporary left behind
