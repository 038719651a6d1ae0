"""The applications (python -m derive gait and jump) in the robot's own units: the
singularity measure free of units, the defaults from the robot file, similar
robots of other sizes planned with the defaults alone, and stands or plans outside
the legs' stroke refused."""

from __future__ import annotations

import numpy as np
import pytest

from derive import motion as mo
from derive.binding import PmlegC
from derive.robot import load as load_robot
from tests import similar

SCALES = (0.3, 0.5, 1.0, 3.0)


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """The robots similar to the default at SCALES (1.0: a copy of the default)."""
    base = tmp_path_factory.mktemp("similar")
    return {s: load_robot(similar.write(base / f"s{s:g}", s)) for s in SCALES}


@pytest.fixture(scope="module")
def lib(generated):
    return PmlegC(generated)


def test_similar_robots_are_similar(robots):
    r1 = robots[1.0]
    for s, r in robots.items():
        assert r.leg.l2 == pytest.approx(s * r1.leg.l2, rel=1e-15) and r.leg.ip[0] == pytest.approx(s ** 5 * r1.leg.ip[0])
        assert r.stand_height == pytest.approx(s * r1.stand_height) and r.mass == pytest.approx(s ** 3 * r1.mass)
        assert r.leg_mass == pytest.approx(s ** 3 * r1.leg_mass, rel=1e-12)


def test_the_singularity_measure_is_free_of_units(lib, robots):
    """1/cond(J D) at similar task points of similar legs is the same at every scale
    (J's z column in rad/m, scaled by l1 + l2; dividing by it instead made the half-size
    robot's trot "near a singularity" and the 0.3 one's everywhere)."""
    rng = np.random.default_rng(7)
    x1 = np.column_stack([rng.uniform(-0.38, -0.12, 300), rng.uniform(-0.5, 0.5, 300), rng.uniform(-0.5, 0.5, 300)])
    base = mo.inverse_condition(lib, mo.leg_struct(lib, robots[1.0].leg), x1)
    assert np.all(base > 0) and base.max() > 10 * mo.NEAR_SINGULAR
    for s, r in robots.items():
        x = x1 * [s, 1.0, 1.0]
        got = mo.inverse_condition(lib, mo.leg_struct(lib, r.leg), x)
        assert np.abs(got - base).max() <= 1e-9 * base.max(), s
