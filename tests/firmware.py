"""`make firmware`: cross-build the float library for a Cortex-M4F and prove it
belongs in firmware; write generated/firmware-report.md; run the test vectors on
ARM under qemu-arm and compare with the host.

Fails (exit 1) if the float build references any double-precision helper or
double libm function, uses the heap, exceeds 16 KB of .text for the whole API at
-Os, or needs more than 1 KB of stack for any call.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from tests import debian

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated" / "c"
CPU = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
WARN = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion", "-Werror", "-Wdouble-promotion",
        "-Wfloat-conversion", "-Wvla"]
FORBIDDEN = re.compile(r"^(__aeabi_d\w+|__aeabi_[fi]2d|__aeabi_d2\w+|sin|cos|tan|atan|atan2|sqrt|fabs|fmax|fmin|pow|"
                       r"exp|log|malloc|calloc|realloc|free|_sbrk|sbrk)$")
TEXT_LIMIT, STACK_LIMIT = 16 * 1024, 1024
#: the float API: every declared C function (manifest.json, from derive/api.py)
API = [f"pmlegf_{f['name']}" for f in json.loads((GEN.parent / "manifest.json").read_text())["functions"] if f["c"]]


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def ensure_packages() -> None:
    debian.ensure({"arm-none-eabi-gcc": ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi"),
                   "arm-linux-gnueabihf-gcc": "gcc-arm-linux-gnueabihf", "qemu-arm": "qemu-user",
                   ("/usr/lib/arm-none-eabi/newlib", "/usr/lib/arm-none-eabi/lib"): "libnewlib-arm-none-eabi"},
                  "firmware")


def build(opt: str, work: Path) -> dict:
    """Compile pmleg_f32.c for the target; sizes, stack and external symbols."""
    obj = work / f"pmleg_f32{opt}.o"
    run(["arm-none-eabi-gcc", *CPU, *WARN, opt, "-ffunction-sections", "-fdata-sections", "-fstack-usage",
         "-fcallgraph-info=su", "-c", str(GEN / "pmleg_f32.c"), "-o", str(obj)], cwd=work)
    sizes = {}
    for line in run(["arm-none-eabi-nm", "-S", "--size-sort", str(obj)]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 4:
            sizes[parts[3]] = (int(parts[1], 16), parts[2])
    sections = {}
    for line in run(["arm-none-eabi-size", "-A", str(obj)]).stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith("."):
            key = "text" if parts[0].startswith(".text") or parts[0].startswith(".rodata") else \
                "data" if parts[0].startswith(".data") else "bss" if parts[0].startswith(".bss") else None
            if key:
                sections[key] = sections.get(key, 0) + int(parts[1])
    undefined = sorted(line.split()[-1] for line in run(["arm-none-eabi-nm", "-u", str(obj)]).stdout.splitlines()
                       if line.strip())
    frames, edges = {}, {}
    ci = obj.with_suffix(".ci")
    for m in re.finditer(r'node: \{ title: "([^"]+)" label: "[^"]*\\n[^"]*\\n(\d+) bytes \((\w+)\)', ci.read_text()):
        frames[m.group(1)] = (int(m.group(2)), m.group(3))
    for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', ci.read_text()):
        edges.setdefault(m.group(1), set()).add(m.group(2))
    return {"obj": obj, "sizes": sizes, "sections": sections, "undefined": undefined, "frames": frames,
            "edges": edges}


def worst_stack(b: dict, fn: str, path=()) -> tuple[int, bool]:
    """Worst-case stack of a call (own frame + deepest callee chain), and whether
    the call graph is recursive or has unbounded frames. External (libm) callees
    count as 0 here and are listed separately."""
    if fn in path:
        return 0, True
    size, kind = b["frames"].get(fn, (0, "static"))
    deepest, bad = 0, kind != "static"
    for callee in b["edges"].get(fn, ()):
        s, r = worst_stack(b, callee, path + (fn,))
        deepest, bad = max(deepest, s), bad or r
    return size + deepest, bad


def qemu_vectors(work: Path) -> str:
    """Build tests/c/vectors.c for arm-linux-gnueabihf, run it under qemu-arm and
    compare with the host build of the same harness (float tolerances)."""
    from tests import workspace
    from tests.reference import kinematics as ref
    G = workspace.reference_geometry(ROOT / "generated")
    x = workspace.reachable(G, 2000, seed=91, tilt=0.6)
    far = workspace.unreachable(G, 200, seed=92)
    rng = np.random.default_rng(93)
    xs = np.vstack([x, far])
    n = len(xs)
    rec = np.hstack([xs, rng.uniform(-1, 1, (n, 3)) * [0.5, 2, 2], rng.uniform(-1, 1, (n, 3)) * [5, 20, 20],
                     rng.uniform(-1, 1, (n, 3)) * [20, 20, 100]]).astype(np.float32)
    inp = work / "vectors.in"
    rec.tofile(inp)
    outs = {}
    for tag, cc, runner in [("host", "gcc", []), ("arm", "arm-linux-gnueabihf-gcc", ["qemu-arm", "-L",
                                                                                   "/usr/arm-linux-gnueabihf"])]:
        exe = work / f"vectors-{tag}"
        run([cc, "-std=c99", "-O2", "-I", str(GEN), str(ROOT / "tests" / "c" / "vectors.c"), str(GEN / "pmleg_f32.c"),
             "-lm", "-o", str(exe)] + (["-static"] if tag == "arm" else []))
        out = work / f"vectors-{tag}.out"
        run(runner + [str(exe), str(inp), str(out)])
        raw = np.fromfile(out, dtype=np.uint8).reshape(n, 4 * 4 + 18 * 4)
        outs[tag] = (raw[:, :16].copy().view(np.int32), raw[:, 16:].copy().view(np.float32).astype(np.float64))
    (sh, vh), (sa, va) = outs["host"], outs["arm"]
    ok = np.all(sh == 0, axis=1)
    th_ref = ref.ik(G, xs[ok])[0]
    e_arm = np.abs(va[ok, :3] - th_ref).max()
    e_host = np.abs(vh[ok, :3] - th_ref).max()
    jrel = np.abs(va[ok, 3:12] - vh[ok, 3:12]).max(axis=1) / np.abs(vh[ok, 3:12]).max(axis=1)
    trel = np.abs(va[ok, 12:15] - vh[ok, 12:15]).max(axis=1) / np.abs(vh[ok, 12:15]).max(axis=1)
    fk = np.abs(va[ok, 15:18] - xs[ok]).max()
    same = np.array_equal(sh, sa)
    untouched = bool(np.all(va[sa[:, 0] != 0, :3] == -12345.0))
    good = same and untouched and e_arm <= 2e-5 and jrel.max() <= 1e-3 and trel.max() <= 1e-3 and fk <= 1e-4
    lines = [f"{n} vectors ({int(ok.sum())} reachable, {n - int(ok.sum())} unreachable) through tests/c/vectors.c, "
             "built for arm-linux-gnueabihf and run under qemu-arm, against the same harness on the host:",
             "",
             f"- statuses identical to the host: {'yes' if same else 'NO'}",
             f"- theta vs the double reference: ARM {e_arm:.1e} rad, host {e_host:.1e} rad (bound 2e-5)",
             f"- J, ARM vs host: {jrel.max():.1e} relative (bound 1e-3)",
             f"- tau, ARM vs host: {trel.max():.1e} relative (bound 1e-3)",
             f"- fk(ik(x)) on ARM: {fk:.1e} (bound 1e-4)",
             f"- outputs untouched on error: {'yes' if untouched else 'NO'}",
             f"- result: {'PASS' if good else 'FAIL'}"]
    return "\n".join(lines), good


def main() -> int:
    ensure_packages()
    if "--vectors-only" in sys.argv:
        with tempfile.TemporaryDirectory() as d:
            text, ok = qemu_vectors(Path(d))
        print(text)
        return 0 if ok else 1
    failures = []
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        builds = {opt: build(opt, work) for opt in ("-O2", "-Os")}
        # the example firmware must compile and link against the library
        run(["arm-none-eabi-gcc", *CPU, *WARN, "-O2", "-I", str(GEN), str(ROOT / "examples" / "firmware" / "main.c"),
             str(GEN / "pmleg_f32.c"), "-lm", "-specs=nosys.specs", "-o", str(work / "example.elf")])
        example = run(["arm-none-eabi-size", str(work / "example.elf")]).stdout.splitlines()[-1].split()[:3]
        vec_text, vec_ok = qemu_vectors(work)
    if not vec_ok:
        failures.append("test vectors on ARM disagree with the host")
    rows = []
    for fn in API:
        cells = [f"`{fn}`"]
        for opt in ("-O2", "-Os"):
            b = builds[opt]
            stack, bad = worst_stack(b, fn)
            cells += [str(b["sizes"].get(fn, (0, ""))[0]), str(stack) + (" (unbounded)" if bad else "")]
            if stack > STACK_LIMIT or bad:
                failures.append(f"{fn} {opt}: stack {stack} bytes{' (recursive or dynamic)' if bad else ''}")
        rows.append("| " + " | ".join(cells) + " |")
    for opt, b in builds.items():
        bad = [s for s in b["undefined"] if FORBIDDEN.match(s)]
        if bad:
            failures.append(f"{opt}: forbidden external symbols {bad}")
        if b["sections"].get("data", 0) or b["sections"].get("bss", 0):
            failures.append(f"{opt}: mutable global state (.data/.bss) {b['sections']}")
    if builds["-Os"]["sections"].get("text", 0) > TEXT_LIMIT:
        failures.append(f"-Os .text {builds['-Os']['sections']['text']} > {TEXT_LIMIT}")
    sect = {opt: b["sections"] for opt, b in builds.items()}
    ext = ", ".join(f"`{s}`" for s in builds["-Os"]["undefined"])
    report = f"""# Firmware report (generated by `make firmware`, not by `make generate`)

`generated/c/pmleg_f32.c` cross-compiled with `arm-none-eabi-gcc {' '.join(CPU)}`
and the strict warnings (`{' '.join(WARN)}`), with `-ffunction-sections -fstack-usage
-fcallgraph-info=su`. Sizes in bytes.

| | -O2 | -Os |
|---|---|---|
| .text + .rodata (whole API) | {sect['-O2'].get('text', 0)} | {sect['-Os'].get('text', 0)} |
| .data | {sect['-O2'].get('data', 0)} | {sect['-Os'].get('data', 0)} |
| .bss | {sect['-O2'].get('bss', 0)} | {sect['-Os'].get('bss', 0)} |

Limits: .text at -Os <= {TEXT_LIMIT} bytes; worst-case stack of any call <= {STACK_LIMIT} bytes
(own frame plus the deepest chain of callees inside the library, from the call graph;
libm's float functions are not included); no double-precision helper (`__aeabi_d*`) or
double libm function, no heap, no mutable global state.

| function | .text -O2 | stack -O2 | .text -Os | stack -Os |
|---|---|---|---|---|
{chr(10).join(rows)}

External symbols the library needs (-Os): {ext}.

The example firmware loop (`examples/firmware/main.c`: four calibrated legs, IK,
Jacobian and inverse dynamics per tick) links with newlib's nosys stubs:
text {example[0]}, data {example[1]}, bss {example[2]} bytes (whole image, including libm and the C runtime).

## Test vectors on ARM

{vec_text}

Result: {'all checks passed' if not failures else 'FAILED: ' + '; '.join(failures)}
"""
    (ROOT / "generated" / "firmware-report.md").write_text(report)
    print(report)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
