"""The audit of the report's printed velocity equations keeps its verdicts."""

import pytest

from derive import report_equations as rq

EXPECTED = {
    "psi_z (after 3.5)": "identical",
    "O7x (after 3.5)": "identical",
    "u_x = u_y (after 3.5)": "different",
    "J_psiz (velocity section)": "identical",
    "J_O7x (velocity section)": "different",
    "J_O7y (velocity section)": "transcription damage",
    "D_i (velocity section)": "identical",
    "E_i (velocity section)": "identical up to a factor",
    "J_S,phi (velocity section)": "identical",
    "J_theta,phi (velocity section)": "identical",
}


DYNAMICS = {
    "Lagrangian (6.3)": "different (the report's model)",
    "L_1 (6.3; L_2, L_3 alike)": "identical up to renaming",
    "L_4 (6.3; L_5, L_6 alike)": "transcription damage",
    "L_7 (6.3)": "identical",
    "L_8 (6.3)": "identical",
    "L_9 (6.3)": "identical up to transcription",
    "L_10 (6.3)": "different (the report's model)",
    "L_11 (6.3)": "different (the report's model)",
    "L_12 (6.3)": "different (the report's model)",
}


@pytest.fixture(scope="module")
def audit():
    return {e.label: e for e in rq.audit()}


@pytest.fixture(scope="module")
def audit_dynamics():
    return {e.label: e for e in rq.audit(which="dynamics")}


def test_dynamics_verdicts(audit_dynamics):
    assert {k: v.verdict for k, v in audit_dynamics.items()} == DYNAMICS
    assert "l2 -> l1" in audit_dynamics["L_1 (6.3; L_2, L_3 alike)"].detail


def test_verdicts(audit):
    assert {k: v.verdict for k, v in audit.items()} == EXPECTED


def test_differences_are_large_not_rounding(audit):
    for label in ("u_x = u_y (after 3.5)", "J_O7x (velocity section)"):
        assert "largest difference" in audit[label].detail
        size = float(audit[label].detail.split("largest difference ")[1].split()[0])
        assert size > 1e-3


def test_documented(audit):
    from pathlib import Path
    docs = Path(__file__).resolve().parent.parent / "docs"
    for name, table in (("velocity.md", EXPECTED), ("dynamics.md", DYNAMICS)):
        text = (docs / name).read_text()
        for label, verdict in table.items():
            assert label.split(" (")[0] in text and verdict in text, (name, label)


KINEMATICS = {"3.4": "identical", "3.5": "identical", "3.5 plane": "identical", "O7y (i)": "identical",
              "O7y (ii)": "identical", "O7y (iii)": "identical", "3.15 - 3.17": "identical",
              "3.18": "identical up to a factor", "3.19": "identical (the '-' root)",
              "type-1 polynomial (3.x)": "different",
              "phi_i (after 3.19)": "different"}
MASS_CENTRES = {"p_Gi (6.1)": "identical", "J_theta,Gi (6.1)": "identical", "Jdot_theta,Gi (6.1)": "identical",
                "p_Gj (6.1)": "identical", "J_theta,Gj (6.1)": "identical", "J_phi,Gj (6.1)": "identical",
                "Jdot_phi,Gj (6.1)": "different", "p_GP (6.1)": "identical", "J_psi,GP (6.1)": "identical",
                "KE_i (6.3)": "identical", "KE_j (6.3)": "identical",
                "KE_P (6.3)": "different (the report's model)", "PE_i (6.3)": "identical up to a factor",
                "PE_j (6.3)": "identical up to a factor", "PE_P (6.3)": "identical up to a factor"}


@pytest.mark.parametrize("which, expected", [("kinematics", KINEMATICS), ("mass centres", MASS_CENTRES)])
def test_more_verdicts(which, expected):
    got = {e.label: e.verdict for e in rq.audit(which=which)}
    assert got == expected


def test_summary_table_in_the_derivation_report(generated):
    text = (generated / "DERIVATION.md").read_text()
    for table in (EXPECTED, DYNAMICS, KINEMATICS, MASS_CENTRES):
        for label, verdict in table.items():
            assert f"| {label} |" in text and f"**{verdict}**" in text, label


def test_type1_polynomial_zero_set_differs(checker):
    """The printed type-1 polynomial is not the type-1 surface even up to a positive
    factor: at reachable points its sign differs from Delta_1's."""
    import numpy as np
    import sympy as sp
    from derive import kinematics as kin
    from tests.reference import kinematics as ref
    poly = sp.lambdify((kin.z, kin.psi_x, kin.psi_y, kin.b, kin.l1, kin.l2), rq._type1_polynomial(), "numpy")
    G = checker.G
    x = checker.x
    D = ref.limb_terms(G, x)[3][:, 0]
    P = poly(x[:, 0], x[:, 1], x[:, 2], G.b, G.l1, G.l2)
    assert np.mean(np.sign(P) != np.sign(D)) > 0.005


def test_evaluation_is_lambdify():
    """The audit evaluates expression trees in numpy itself (each subexpression once):
    the same values as SymPy's lambdify, to rounding, on every expression it compares."""
    import numpy as np
    import sympy as sp
    rng = np.random.default_rng(54)
    for make in (rq.equations, rq.kinematics_equations, rq.mass_centre_equations, rq.dynamics_equations):
        for eq in make():
            vals = eq.sampler(rng, 50) if eq.sampler else {v: rq._sample(v, rng, 50) for v in eq.variables}
            for e in [e for e in (eq.printed, eq.derived, eq.report_model) if e is not None] + \
                    [a[1] for a in eq.alternatives]:
                ours = rq._evaluate(e, vals, 50)
                with np.errstate(all="ignore"):
                    ref = np.array([np.broadcast_to(np.asarray(sp.lambdify(list(vals), x, "numpy")(*vals.values()),
                                                               dtype=float), (50,))
                                    for x in (list(e) if isinstance(e, sp.MatrixBase) else [e])])
                assert np.array_equal(np.isnan(ours), np.isnan(ref)), eq.label
                ok = np.isfinite(ref)
                assert np.all(np.abs(ours - ref)[ok] <= 1e-12 * np.maximum(np.abs(ref[ok]), 1.0)), eq.label


def test_report_model_angular_velocity():
    """The report model's spatial angular velocity (in its short form) is dynamics' R w_b."""
    import sympy as sp
    from derive import dynamics as dyn
    for a, b in zip(rq.spatial_angular_velocity(), dyn.spatial_angular_velocity()):
        assert sp.simplify(sp.expand(a - b)) == 0
