"""The geometry and robot files under random and extreme values (tests/file_fuzz.py):
every file accepted, or refused by a rule naming the file, the key and the rule, never
a traceback; accepted values print as literals both builds compile; a handful of
accepted extreme legs generated and verified by python -m derive generate (exit 0), the
values of issue 16's report refused with exit 2 and nothing written.

Bounded for make test: PMLEG_FILE_FUZZ_CASES random edits of each file (default 300),
PMLEG_FILE_FUZZ_SEED (default 16); `make fuzz-files` runs python -m tests.file_fuzz,
longer and with whole generations of random accepted geometries."""

import os

import pytest

from derive import geometry as geo
from tests import file_fuzz as ff
from tests import similar

CASES = int(os.environ.get("PMLEG_FILE_FUZZ_CASES", "300"))
SEED = int(os.environ.get("PMLEG_FILE_FUZZ_SEED", "16"))


def test_in_process():
    counts = ff.run_in_process(SEED, CASES, workspace_sample=8)
    # the fuzz reaches both outcomes of both files, and the rules of most keys
    assert counts["geometry accepted"] >= 20 and counts["geometry files"] - counts["geometry accepted"] >= 500, counts
    assert counts["robot accepted"] >= 10 and counts["robot files"] - counts["robot accepted"] >= 500, counts
    assert len(counts["refused by"]) >= len(ff.GEOMETRY_KEYS) - 1, counts


def _edits(**values):
    return ff.edited(ff.GEOMETRY, {("", k): v for k, v in values.items()})


_ROBOT = ff.edited(ff.ROBOT, {("", "leg_geometry"): '"leg.toml"'})
#: Accepted extreme legs, each with a robot file of its own legs (tests/similar.py): the
#: hobby-servo leg (0.05x: l1 = 7.5 mm, b = 3 mm), a leg 20 times the default (l2 = 5 m,
#: masses x8000), and a leg without mass on a horizontal stand (g = 0). The other legs of
#: the default layout (massless links, a heavy platform, ...) are verified with the
#: default folder's code by tests/test_every_leg.py.
ACCEPTED = {
    "0.05x": (similar.leg_text(0.05), similar.robot_text(0.05)),
    "20x": (similar.leg_text(20.0), similar.robot_text(20.0)),
    "no mass, g = 0": (_edits(m1="0.0", m2="0.0", mp="0.0", i1="0.0", i2="0.0", ip="[0.0, 0.0, 0.0]", g="0.0"),
                       _ROBOT),
}


@pytest.mark.parametrize("case", list(ACCEPTED))
def test_accepted_extreme_leg_is_generated_and_verified(tmp_path, case):
    text, robot = ACCEPTED[case]
    geo.parse(text)
    r = ff.generate(tmp_path, text, robot)
    ff.check_generation(r, tmp_path, accepted=True)
    assert (tmp_path / "out" / "mujoco" / "robot.xml").is_file()


#: Issue 16's report: each ended in a traceback, a compiler error or a verification failure.
REFUSED = {
    "l1 = 1e300": (_edits(l1="1e300"), None, "leg.toml: l1: a length must be between"),
    "ip = 1e308": (_edits(ip="[1e308, 1e308, 1e308]"), None, "leg.toml: ip[0]: a principal moment of inertia"),
    "limb angle 1e20": (_edits(limb_angles_deg="[0.0, 120.0, 1e20]"), None, "leg.toml: limb_angles_deg[2]: "),
    "d1 = 1e5": (_edits(d1="1e5"), None, "leg.toml: d1: must be between -l1 and 2 l1"),
    "mount at 1e300": (ff.GEOMETRY, ff.edited(_ROBOT, {("mounts.fl", "position"): "[1e300, 0.215, 0.0]"}),
                       "robot.toml: mounts.fl.position[0]: must be between -1000 and 1000 m"),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_reported_values_are_refused(tmp_path, case):
    text, robot, says = REFUSED[case]
    r = ff.generate(tmp_path, text, robot)
    ff.check_generation(r, tmp_path, accepted=False)
    assert r.stderr.startswith(f"error: {says}"), r.stderr
