"""derive/cache.py: what is derived from the layout alone, kept between runs, changes
nothing of what make generate writes."""

from __future__ import annotations

from pathlib import Path

import pytest

from derive import cache, generation, geometry, model
from derive import kinematics as kin
ROOT = Path(__file__).resolve().parent.parent


def tree(folder) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.fixture
def own_cache(tmp_path, monkeypatch):
    """A cache folder of the test's own (empty), so that the first generation derives."""
    monkeypatch.setattr(cache, "FOLDER", tmp_path / "cache")
    monkeypatch.delenv("PMLEG_NO_CACHE", raising=False)
    return tmp_path / "cache"


def test_cached_generation_is_the_uncached_one(tmp_path, own_cache, monkeypatch):
    """A leg of another size and layout: generated without the cache, then into an
    empty cache (it derives and stores), then from it, the three folders are byte for
    byte the same; the second run derived nothing."""
    text = (ROOT / "geometry" / "default.toml").read_text()
    text = text.replace("limb_angles_deg     = [0.0, 120.0, 240.0]", "limb_angles_deg     = [5.0, 125.0, 250.0]")
    assert "5.0, 125.0" in text
    g = geometry.parse(text, "other.toml")
    monkeypatch.setenv("PMLEG_NO_CACHE", "1")
    plain = generation.generate(g, tmp_path / "plain", figures=False)
    assert not plain["cached"] and not own_cache.exists()
    monkeypatch.delenv("PMLEG_NO_CACHE")
    first = generation.generate(g, tmp_path / "first", figures=False)
    assert not first["cached"]
    assert sorted(p.name.split("-")[0] for p in own_cache.glob("*.pickle")) == ["casadi", "model", "report"]
    again = generation.generate(g.replace(l2=0.23), tmp_path / "again", figures=False)    # another leg, same layout
    assert again["cached"]
    other = generation.generate(g.replace(l2=0.23), tmp_path / "other", figures=False, parallel=False)
    monkeypatch.setenv("PMLEG_NO_CACHE", "1")
    fresh = generation.generate(g.replace(l2=0.23), tmp_path / "fresh", figures=False)
    assert not fresh["cached"]
    assert tree(tmp_path / "plain") == tree(tmp_path / "first")
    assert tree(tmp_path / "again") == tree(tmp_path / "fresh") == tree(tmp_path / "other")
    assert tree(tmp_path / "again") != tree(tmp_path / "plain")           # the geometry's values are its own


def test_entries_follow_the_sources_and_the_layout(own_cache, monkeypatch):
    layout = kin.Layout((0.0, 120.0, 240.0), (0.0, 120.0, 240.0))
    cache.store("probe", layout, {"value": 1})
    assert cache.load("probe", layout) == {"value": 1}
    assert cache.load("probe", kin.Layout((0.0, 120.0, 240.0), (0.0, 120.0, 241.0))) is None
    assert cache.load("probe", layout, "more") is None
    monkeypatch.setattr(cache, "_sources", lambda: "another derivation")
    assert cache.load("probe", layout) is None
    monkeypatch.undo()
    monkeypatch.setattr(cache, "FOLDER", own_cache)
    monkeypatch.setenv("PMLEG_NO_CACHE", "1")
    assert cache.load("probe", layout) is None


def test_unreadable_entry_is_derived_again(own_cache):
    g = geometry.load(ROOT / "geometry" / "default.toml")
    layout = kin.Layout.of(g)
    own_cache.mkdir()
    (own_cache / cache.key("model", layout)).write_bytes(b"not a pickle")
    assert generation._derived(g) is None


def test_cached_programs_refuse_to_be_differentiated(own_cache):
    """The rules of the derivation (closures) are not kept: a program from the cache can
    be evaluated, not differentiated further, and says so."""
    g = geometry.load(ROOT / "geometry" / "default.toml")
    first = model.kinematic_model(g)
    cache.store("model", kin.Layout.of(g), (first, model.build_model(g, first)))
    hit = generation._derived(g)
    assert hit is not None and hit[1].geometry is g
    prog, out = hit[1].programs["ik"]
    assert kin.numeric(prog, out["theta"])(g.params(), -0.3, 0.1, 0.0)
    with pytest.raises(RuntimeError, match="derivation cache"):
        prog.derivative(out["theta"], list(kin.X), "again")
