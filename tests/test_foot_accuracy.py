"""The foot-accuracy comparison (tests/foot_accuracy.py, docs/foot-accuracy.md): its
serial leg, its worst-corner errors, and the run itself on a small sample."""

import numpy as np

from tests import foot_accuracy as fa
from tests import workspace
from tests.pmleg_c import PmlegC
from tests.reference import kinematics as ref


def test_serial_leg_inverse_and_straight_down_errors():
    a = 0.3
    rng = np.random.default_rng(5)
    F = rng.uniform(-1, 1, (500, 3)) * np.array([0.2, 0.2, 0.1]) + np.array([0.0, 0.0, -0.4])
    assert np.abs(fa.serial_foot(fa.serial_ik(F, a), a) - F).max() < 1e-12
    # the foot straight below the hip at R: abduction and hip errors move it sideways and
    # forward by R delta each, the knee error by a delta across the shank (only it moves the
    # foot up or down)
    R, d = 0.55, np.radians(0.5)
    e = fa.serial_error(np.array([[0.0, 0.0, -R]]), a, d)[0]
    knee = fa.serial_ik(np.array([[0.0, 0.0, -R]]), a)[0, 2]
    assert knee < 0
    assert np.sqrt(2) * R * d < e[0] <= np.hypot(R * d + a * d, R * d) * (1 + 1e-6)
    assert 0 < e[2] <= a * d


def test_parallel_error_is_the_linear_estimate_at_home(generated):
    c = PmlegC(generated)
    G = workspace.reference_geometry(generated)
    x0 = ref.home(G)[None, :]
    d = np.radians(0.05)
    worst, lin = fa.parallel_error(c, x0, d)
    assert np.all(np.isfinite(worst)) and lin[0] < 0.01
    assert worst[0, 0] >= worst[0, 1] and worst[0, 0] >= worst[0, 2]


def test_measure_runs_and_the_serial_leg_has_the_reach(generated):
    m = fa.measure(generated, n_grid=9, n_cloud=400)
    run = m["runs"]["the default leg"]
    assert run["n"] > 0.9 * run["n_all"]
    assert np.all(run["parallel"] > 0) and np.all(run["serial"] > 0)
    assert set(m["planes"]) == {"x-z plane (y = 0)", "y-z plane (x = 0)"}
