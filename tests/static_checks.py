"""`make static`: static analysis of the generated C.

* cppcheck (Debian; installed when missing) with warning, style, performance and
  portability checks: no findings allowed;
* no dynamic memory (malloc, calloc, realloc, free, alloca) and no VLA (-Wvla);
* no recursion: the call graph from gcc -fcallgraph-info has no cycle.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

from tests import debian

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated" / "c"
SOURCES = [GEN / "pmleg.c", GEN / "pmleg_f32.c"]


def code_lines(path: Path):
    """Source lines outside comments (a comment here is a line starting with /* or *)."""
    for line in path.read_text().splitlines():
        if not line.lstrip().startswith(("/*", "*")):
            yield line


def cycles(edges: dict) -> list:
    seen, stack, found = set(), [], []

    def visit(node):
        if node in stack:
            found.append(stack[stack.index(node):] + [node])
            return
        if node in seen:
            return
        seen.add(node)
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            visit(nxt)
        stack.pop()
    for node in sorted(edges):
        visit(node)
    return found


def main() -> int:
    failures = []
    debian.ensure({"cppcheck": "cppcheck"}, "static")
    for src in SOURCES:
        r = subprocess.run(["cppcheck", "--enable=warning,style,performance,portability", "--std=c99",
                            "--error-exitcode=1", "--quiet", "-I", str(GEN), str(src)], capture_output=True, text=True)
        findings = [line for line in r.stderr.splitlines() if re.match(r"^\S+:\d+:\d+:", line)]
        print(f"cppcheck {src.name}: {len(findings)} findings")
        if r.returncode != 0 or findings:
            failures.append(f"cppcheck {src.name}: " + "; ".join(findings[:5]))
        for line in code_lines(src):
            if re.search(r"\b(malloc|calloc|realloc|free|alloca)\s*\(", line):
                failures.append(f"{src.name}: dynamic memory: {line.strip()}")
        with tempfile.TemporaryDirectory() as d:
            r = subprocess.run(["gcc", "-std=c99", "-O2", "-Wvla", "-Werror", "-fcallgraph-info", "-c", str(src),
                                "-o", str(Path(d) / "x.o")], capture_output=True, text=True, cwd=d)
            if r.returncode != 0:
                failures.append(f"{src.name}: {r.stderr.strip()[:300]}")
                continue
            ci = (Path(d) / "x.ci").read_text()
            edges = {}
            for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', ci):
                edges.setdefault(m.group(1), set()).add(m.group(2))
            rec = cycles(edges)
            print(f"call graph {src.name}: {len(edges)} callers, {'no recursion' if not rec else rec}")
            if rec:
                failures.append(f"{src.name}: recursion {rec}")
    print("static: all checks passed" if not failures else "static: FAILED\n" + "\n".join(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
