"""The layout of derive/: its modules import each other in one direction (no cycle,
also not through imports inside functions), generation.py at the top, and none
imports another's private names (README.md, "How the code is organised")."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "derive"


def imports(path: Path) -> set[str]:
    """The derive modules that the module at ``path`` imports, anywhere in it (at
    module level or in a function), by their names in derive/ (``emit``, ``api``)."""
    modules = {p.stem for p in PACKAGE.glob("*.py")}
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1 or node.module == "derive":
                base = node.module if node.level == 1 else None
            elif node.module and node.module.startswith("derive."):
                base = node.module.removeprefix("derive.")
            else:
                continue
            if base:                                     # from .x import a, b
                out.add(base.split(".")[0])
            else:                                        # from . import x, y
                out |= {a.name for a in node.names if a.name in modules}
        elif isinstance(node, ast.Import):
            out |= {a.name.split(".")[1] for a in node.names if a.name.startswith("derive.")}
    return out & modules


def graph() -> dict[str, set[str]]:
    return {p.stem: imports(p) - {p.stem} for p in sorted(PACKAGE.glob("*.py"))}


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The modules that import each other in a circle: the strongly connected
    components of more than one module (Tarjan), each sorted."""
    index, low, stack, comps = {}, {}, [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = stack[stack.index(v):]
            del stack[stack.index(v):]
            if len(comp) > 1:
                comps.append(sorted(comp))
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return comps


def test_derive_imports_have_no_cycle():
    edges = graph()
    found = [", ".join(f"{a} -> {b}" for a in comp for b in sorted(edges[a]) if b in comp) for comp in cycles(edges)]
    assert not found, "modules of derive/ that import each other in a circle: " + "; ".join(found)


def test_generation_is_the_top():
    """derive/generation.py runs the emitters that write files of their own (MuJoCo,
    package, figures), the writing (staging) and the derivation cache (cache: the
    derivation itself reads and writes no file); only the command line imports it, or
    them (mjcf.same_leg, to choose the robot file); the applications' writer
    (motion.write) stages its files too."""
    edges = graph()
    top = {"mjcf", "package", "plots", "staging", "forked", "cache"}
    assert {m for m, deps in edges.items() if deps & top} <= {"generation", "__main__", "motion"}
    assert {m for m, deps in edges.items() if deps & (top - {"staging"})} <= {"generation", "__main__"}
    assert {m for m, deps in edges.items() if "generation" in deps} == {"__main__"}


def test_the_cycle_finder_finds_cycles():
    """What the test above relies on: a circle of any length is found, a chain is none."""
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == []


def test_function_level_imports_are_edges(tmp_path):
    """imports() reads the imports inside functions as well as those at the top."""
    text = "import json\nfrom .geometry import Geometry\n\n\ndef f():\n    from . import api, kinematics as kin\n" \
        "    import derive.robot\n    from derive.program import Program\n"
    (tmp_path / "m.py").write_text(text)
    assert imports(tmp_path / "m.py") == {"geometry", "api", "kinematics", "robot", "program"}


def test_no_private_names_across_modules():
    """A helper one module uses from another is public: no ``from .x import _name``."""
    bad = []
    for path in sorted(PACKAGE.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("derive")):
                bad += [f"{path.name}: from {'.' * node.level}{node.module or ''} import {a.name}"
                        for a in node.names if a.name.startswith("_")]
    assert not bad, bad
