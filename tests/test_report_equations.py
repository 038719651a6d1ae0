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
