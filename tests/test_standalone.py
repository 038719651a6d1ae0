"""The product stands without tests/: derive/ imports tests/ only where make generate
verifies what it writes (derive/__main__.py generate_command), and python -m derive
gait and jump run in a copy of the repository that has no tests/."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def imports_of_tests(source: str) -> list[tuple[str, int]]:
    """(the enclosing function, line) of every import of tests or tests.* in a module's
    source, and of every import_module / __import__ of a name that starts with tests."""
    found = []

    def visit(node, where):
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else where
            names = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and not child.level:
                names = [child.module or ""]
            elif isinstance(child, ast.Call) and getattr(child.func, "attr", getattr(child.func, "id", "")) in (
                    "import_module", "__import__") and child.args and isinstance(child.args[0], ast.Constant):
                names = [str(child.args[0].value)]
            if any(n == "tests" or n.startswith("tests.") for n in names):
                found.append((where, child.lineno))
            visit(child, inner)
    visit(ast.parse(source), "<module>")
    return found


def test_derive_imports_tests_only_to_verify_what_generate_writes():
    found = {}
    for path in sorted((ROOT / "derive").rglob("*.py")):
        for where, line in imports_of_tests(path.read_text()):
            found.setdefault(path.relative_to(ROOT).as_posix(), []).append(where)
    assert found == {"derive/__main__.py": ["generate_command", "generate_command"]}, found
    # the scan sees each kind of import (so that it can fail)
    probe = ("import tests\nfrom tests.pmleg_c import OK\ndef f():\n    import tests.simulate as s\n"
             "    importlib.import_module('tests.verification')\nfrom .binding import OK\nimport testsuite\n")
    assert imports_of_tests(probe) == [("<module>", 1), ("<module>", 2), ("f", 4), ("f", 5)]


def repository_without_tests(dest: Path) -> Path:
    """The repository's files (git's, tracked or not ignored) less tests/, plus generated/."""
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split("\0")
    for name in files:
        if not name or name.startswith("tests/") or not (ROOT / name).is_file():
            continue
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, dest / name)
    shutil.rmtree(dest / "generated", ignore_errors=True)
    shutil.copytree(ROOT / "generated", dest / "generated")
    assert not (dest / "tests").exists() and (dest / "derive" / "binding.py").is_file()
    return dest


def test_gait_and_jump_run_without_tests(tmp_path):
    copy = repository_without_tests(tmp_path / "pmleg")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"PYTHONHASHSEED": "0"}
    before = sorted(p.relative_to(copy).as_posix() for p in (copy / "generated").rglob("*"))
    for what in ("gait", "jump"):
        out = tmp_path / what
        r = subprocess.run([sys.executable, "-m", "derive", what, "--robot", "geometry/robot.toml", "--out", str(out)],
                           cwd=copy, env=env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert sorted(p.name for p in out.iterdir()) == [f"{what}.csv", f"{what}.json", f"{what}.png"]
    # the library was compiled into the copy's build/, nothing into its generated/
    assert list((copy / "build").glob("pmleg-generated-*.so"))
    assert sorted(p.relative_to(copy).as_posix() for p in (copy / "generated").rglob("*")) == before
    # and python cannot find tests there: the check above ran the product alone
    r = subprocess.run([sys.executable, "-c", "import tests.pmleg_c"], cwd=copy, env=env, capture_output=True,
                       text=True)
    assert r.returncode != 0 and "No module named 'tests" in r.stderr
