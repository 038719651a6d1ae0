"""Property suite (hypothesis): 1,000 examples of 100 inputs each (100,000 inputs)
over every entry point, mixing ordinary workspace points with exactly singular
poses, the workspace boundary, the task-domain edge, huge, tiny and subnormal
values and non-finite ones. Every call returns a contract status; under PMLEG_OK
no output is NaN or infinite; on any error the outputs are untouched."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests import workspace
from tests.pmleg_c import PmlegC

SENTINEL = -12345.5
STATUSES = {0, -1, -2, -3, -4}
# name: (number of 3-vector inputs, output widths)
FUNCS = [("pmleg_platform", 1, [6]), ("pmleg_ik", 1, [3, 3]), ("pmleg_foot", 1, [3]), ("pmleg_foot_ik", 1, [3]),
         ("pmleg_foot_ik_approx", 1, [3]), ("pmleg_fk", 2, [3]), ("pmleg_jacobian", 1, [9]),
         ("pmleg_foot_jacobian", 1, [9]), ("pmleg_joint_rates", 3, [3, 3]), ("pmleg_singularity", 1, [4]),
         ("pmleg_inverse_dynamics", 4, [3]), ("pmleg_inverse_dynamics_multipliers", 4, [3, 9]),
         ("pmleg_foot_force", 4, [3]), ("pmleg_leg_update", 4, [3, 9, 3]), ("pmleg_mass_matrix", 1, [9]),
         ("pmleg_forward_dynamics", 4, [3]), ("pmleg_foot_stiffness", 2, [9])]


@pytest.fixture(scope="module")
def lib(generated):
    c = PmlegC(generated)
    G = workspace.reference_geometry(generated)
    return c, workspace.reachable(G, 2000, seed=112), workspace.special_points(G)


ODD = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, 1e300, -1e300, 1.7976931348623157e308,
       float("nan"), float("inf"), float("-inf"), np.pi, -np.pi, 1e-8, 40.0, -300.0]


@settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True,
          database=None)
@given(data=st.data())
def test_contract_properties(lib, data):
    c, good, special = lib
    name, nin, widths = data.draw(st.sampled_from(FUNCS))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    mode = data.draw(st.sampled_from(["workspace", "special", "odd", "mixed"]))
    n = 100
    base = {"workspace": good, "special": special}.get(mode, good)
    rows = [base[rng.integers(0, len(base), n)] if k == 0 else rng.normal(size=(n, 3)) * [1, 5, 5]
            for k in range(nin)]
    if mode in ("odd", "mixed"):
        for arr in rows:
            mask = rng.uniform(size=arr.shape) < (1.0 if mode == "odd" else 0.2)
            arr[mask] = rng.choice(ODD, size=mask.sum())
    if name == "pmleg_fk":             # joint angles: spread the task-like values over the angle range
        with np.errstate(over="ignore"):
            rows[0] = np.where(np.isfinite(rows[0]), rows[0] * 3.0, rows[0])
    statuses, outs = c.run(name, c.default, rows, widths, fill=SENTINEL)
    assert set(np.unique(statuses)) <= STATUSES
    for o in outs:
        assert np.all(np.isfinite(o[statuses == 0]))
        assert np.all(o[statuses != 0] == SENTINEL)
