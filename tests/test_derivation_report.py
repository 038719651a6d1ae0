"""generated/DERIVATION.md and the inspection command line."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from derive import quantities as qmod

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def report(generated):
    return (generated / "DERIVATION.md").read_text()


def test_sections_in_order_with_every_quantity(report, generated):
    titles = [t for _, t in qmod.SECTIONS]
    positions = [report.index(f"## {t}") for t in titles]
    assert positions == sorted(positions)
    assert report.index("## The report's printed equations: audit") < report.index("## Conventions")
    header = (generated / "c" / "pmleg.h").read_text()
    for name in re.findall(r"^### `([^`]+)`", report, re.M):
        assert name
    for fn in set(re.findall(r"C: `(pmleg_\w+)`", report)):
        assert fn + "(" in header, fn
    for fig in re.findall(r"\]\((figures/[^)]+)\)", report):
        assert (generated / fig).is_file(), fig
    assert report.count("$$") % 2 == 0
    assert "Do NOT modify by hand" in report.splitlines()[0]


def test_latex_is_the_code_expression(report):
    # the IK step exactly as the code computes it
    assert r"\theta_{1} = \operatorname{atan}_{2}{\left(st_{1},ct_{1} \right)}" in report
    assert "Too large to read" in report          # the big ones are shown by structure


def run(*args):
    return subprocess.run([sys.executable, "-m", "derive", *args], cwd=ROOT, capture_output=True, text=True)


def run_here(capsys, *args):
    """The command line in this process (its derivation's caches warm after the first):
    (exit status, stdout, stderr)."""
    from derive.__main__ import main
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_list_and_show(capsys):
    r = run("list")                                 # the command line itself, once
    assert r.returncode == 0 and "theta_1" in r.stdout and "L_12" in r.stdout and "Inverse kinematics:" in r.stdout
    code, out, _ = run_here(capsys, "show", "Delta_1")
    assert code == 0 and "C: pmleg_ik" in out
    code, out, _ = run_here(capsys, "show", "Delta_1", "--latex")
    assert code == 0 and "C_{1}^{2}" in out
    code, out, _ = run_here(capsys, "show", "theta_1", "--c")
    assert code == 0 and "const double theta_1 = pmleg_atan2(st_1, ct_1);" in out
    code, out, _ = run_here(capsys, "show", "L_7", "--pretty")
    assert code == 0 and out.strip()
    code, out, _ = run_here(capsys, "show", "T_platform", "--c")
    assert code == 0 and "const double" in out


def test_cli_unknown_name_suggests(capsys):
    code, _, err = run_here(capsys, "show", "theta1")
    assert code == 2 and "did you mean" in err and "theta_1" in err


def test_cli_other_geometry(tmp_path):
    text = (ROOT / "geometry" / "default.toml").read_text().replace("[0.0, 120.0, 240.0]\nplatform", "[0.0, 90.0, 180.0]\nplatform")
    geo = tmp_path / "g.toml"
    geo.write_text(text.replace("limb_angles_deg     = [0.0, 120.0, 240.0]", "limb_angles_deg     = [0.0, 90.0, 180.0]"))
    r = run("show", "O7x", "--geometry", str(geo))
    assert r.returncode == 0 and "O7x" in r.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("b = 1\n")
    r = run("list", "--geometry", str(bad))
    assert r.returncode == 2 and "missing key" in r.stderr
