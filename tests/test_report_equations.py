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


@pytest.fixture(scope="module")
def audit():
    return {e.label: e for e in rq.audit()}


def test_verdicts(audit):
    assert {k: v.verdict for k, v in audit.items()} == EXPECTED


def test_differences_are_large_not_rounding(audit):
    for label in ("u_x = u_y (after 3.5)", "J_O7x (velocity section)"):
        assert "largest difference" in audit[label].detail
        size = float(audit[label].detail.split("largest difference ")[1].split()[0])
        assert size > 1e-3


def test_documented(audit):
    from pathlib import Path
    text = (Path(__file__).resolve().parent.parent / "docs" / "velocity.md").read_text()
    for label, verdict in EXPECTED.items():
        assert label.split(" (")[0] in text and verdict in text
