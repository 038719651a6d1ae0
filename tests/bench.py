"""`make bench`: ns and instructions per call of the generated functions.

Three implementations of each, built with the same flags and measured in the
same run: the generated C, the hand-written C (tests/c/hand_kinematics.c) and
CasADi's own C code generation of the same function (for fk: Newton unrolled
for a fixed number of iterations, since CasADi cannot generate code for its
rootfinder). Instructions per call come from callgrind, as the difference between
two repetition counts so that start-up cancels; they are repeatable. Times are
best-of-5 and noisy on a shared machine: read the ratios.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from tests import workspace
from tests.reference import kinematics as ref

ROOT = Path(__file__).resolve().parent.parent
FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion", "-Werror"]
FK_UNROLL = 4        # CasADi fk: Newton iterations unrolled (warm start: 3-4 suffice)


def casadi_sources(gen: Path, work: Path) -> None:
    """CasADi codegen of ik and of an unrolled-Newton fk, with a small header."""
    ik = ca.Function.load(str(gen / "casadi" / "ik.casadi"))
    loop = ca.Function.load(str(gen / "casadi" / "loop_equations.casadi"))
    geo, x = ca.SX.sym("geometry", 17), ca.SX.sym("x", 3)
    th, ph = ik(geo, x)
    cas_ik = ca.Function("cas_ik", [geo, x], [th, ph])
    theta, x0 = ca.SX.sym("theta", 3), ca.SX.sym("x0", 3)
    cth, sth = ca.SX.sym("c", 3), ca.SX.sym("s", 3)
    fx = loop(geo, x, cth, sth)
    step = ca.Function("step", [geo, x, cth, sth], [ca.solve(ca.jacobian(fx, x), fx)])
    xk = x0
    for _ in range(FK_UNROLL):
        xk = xk - step(geo, xk, ca.cos(theta), ca.sin(theta))
    cas_fk = ca.Function("cas_fk", [geo, theta, x0], [xk])
    jac = ca.Function.load(str(gen / "casadi" / "jacobian.casadi"))
    rates = ca.Function.load(str(gen / "casadi" / "joint_rates.casadi"))
    xd, xdd = ca.SX.sym("xd", 3), ca.SX.sym("xdd", 3)
    cas_jac = ca.Function("cas_jacobian", [geo, x], [jac(geo, x)])
    cas_rates = ca.Function("cas_joint_rates", [geo, x, xd, xdd], list(rates(geo, x, xd, xdd)))
    idyn = ca.Function.load(str(gen / "casadi" / "inverse_dynamics.casadi"))
    ff = ca.SX.sym("f", 3)
    # tau only, as pmleg_inverse_dynamics
    cas_id = ca.Function("cas_inverse_dynamics", [geo, x, xd, xdd, ff], [idyn(geo, x, xd, xdd, ff)])
    funcs = (cas_ik, cas_fk, cas_jac, cas_rates, cas_id)
    CASADI_OPS.update({"ik": _elementary_ops(cas_ik), "inverse_dynamics": _elementary_ops(cas_id)})
    cg = ca.CodeGenerator("casadi_gen.c", {"with_header": True})
    for f in funcs:
        cg.add(f)
    cg.generate(str(work) + "/")
    sizes = [f.sz_arg() for f in funcs], [f.sz_res() for f in funcs], \
        [f.sz_iw() for f in funcs], [f.sz_w() for f in funcs]
    (work / "casadi_bench.h").write_text(
        '#include "casadi_gen.h"\n'
        f"#define CAS_ARG {max(sizes[0])}\n#define CAS_RES {max(sizes[1])}\n"
        f"#define CAS_IW {max(max(sizes[2]), 1)}\n#define CAS_W {max(sizes[3])}\n")


def _elementary_ops(f) -> int:
    """A CasADi function's arithmetic operations: its SX instructions less the reads
    of inputs, the writes of outputs and the constants."""
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST}
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in skip)


def build(gen: Path, work: Path) -> Path:
    casadi_sources(gen, work)
    c = ROOT / "tests" / "c"
    objs = []
    for src, flags in [(gen / "c" / "pmleg.c", FLAGS), (gen / "c" / "pmleg_f32.c", FLAGS), (c / "hand_kinematics.c", FLAGS),
                       (c / "hand_velocity.c", FLAGS), (c / "hand_dynamics.c", FLAGS),
                       (work / "casadi_gen.c", ["-std=c99", "-O2"]), (c / "bench.c", ["-std=c99", "-O2"])]:
        obj = work / (src.stem + ".o")
        subprocess.run(["gcc", *flags, "-I", str(gen / "c"), "-I", str(c), "-I", str(work), "-c", str(src),
                        "-o", str(obj)], check=True)
        objs.append(str(obj))
    exe = work / "bench"
    subprocess.run(["gcc", "-o", str(exe), *objs, "-lm"], check=True)
    return exe


def points(gen: Path, path: Path, n: int = 1000) -> None:
    G = workspace.reference_geometry(gen)
    x = workspace.reachable(G, n, seed=99, tilt=0.5)
    th, _, _ = ref.ik(G, x)
    rng = np.random.default_rng(100)
    x0 = x + rng.uniform(-1, 1, x.shape) * np.array([1e-3, 5e-3, 5e-3])
    xd = rng.uniform(-1, 1, x.shape) * np.array([0.5, 2.0, 2.0])
    xdd = rng.uniform(-1, 1, x.shape) * np.array([5.0, 20.0, 20.0])
    f = rng.uniform(-1, 1, x.shape) * np.array([50.0, 50.0, 300.0])
    np.ascontiguousarray(np.hstack([x, th, x0, xd, xdd, f]), dtype=np.float64).tofile(path)
    return x, xd, xdd, f, th, x0


def instructions(exe: Path, impl: str, func: str, pts: Path, reps: int) -> int:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "cg.out"
        r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), impl, func,
                            str(pts), str(reps)], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(r.stderr[-2000:])
        text = out.read_text()
        m = re.search(r"^summary:\s*(\d+)", text, re.M) or re.search(r"^totals:\s*(\d+)", text, re.M)
        return int(m.group(1))


def _best_ns(fn, n: int) -> float:
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return 1e9 * best / n


def numpy_reference_ns(gen: Path, state) -> dict:
    """ns per point of the numpy references, vectorised over all points, where the
    reference has the function (jacobian and joint rates it differentiates numerically)."""
    from tests.reference import dynamics as rdyn
    m = workspace.manifest(gen)["geometry"]["params"]
    G = workspace.reference_geometry(gen)
    M = rdyn.Masses.from_values(m["m1"], m["m2"], m["mp"], m["d1"], m["d2"], m["dp"], m["i1"], m["i2"],
                                [m["ip_xx"], m["ip_yy"], m["ip_zz"]], m["g"])
    x, xd, xdd, f, th, x0 = state
    n = len(x)
    return {"ik": _best_ns(lambda: ref.ik(G, x), n), "fk": _best_ns(lambda: ref.fk(G, th, x0), n),
            "inverse_dynamics": _best_ns(lambda: rdyn.inverse_dynamics(G, M, x, xd, xdd, f), n)}


CASADI_OPS: dict = {}   # CasADi's elementary operations per function (its SX instructions), set by build
CASADI_GOAL = 1.5     # issue 5: at least 1.5x fewer instructions than CasADi's code (ik, inverse dynamics)
LEG_GOAL = 3000       # issue 5: one leg update under 3,000 instructions


def goal_lines(rows, leg: dict) -> list[str]:
    """The benchmark goals of issue 5, measured, each marked met or NOT MET."""
    res = dict(rows)

    def mark(ok: bool) -> str:
        return "met" if ok else "NOT MET"
    worst = max(r["gen"][0] / r["hand"][0] for _, r in rows)
    out = [f"- every generated function at or below the hand-written C in instructions: worst {worst:.2f}x, "
           f"{mark(worst <= 1.0)}"]
    for func in ("ik", "inverse_dynamics"):
        ratio = res[func]["casadi"][0] / res[func]["gen"][0]
        out.append(f"- `pmleg_{func}` at least {CASADI_GOAL}x fewer instructions than CasADi's code: "
                   f"{ratio:.2f}x, {mark(ratio >= CASADI_GOAL)}")
    worst_leg = max(leg["gen_fused"], leg["f32_fused"])
    out.append(f"- one leg update under {LEG_GOAL:,} instructions: {leg['gen_fused']:,.0f} as `pmleg_leg_update` "
               f"(float {leg['f32_fused']:,.0f}; {leg['gen']:,.0f} as three calls), {mark(worst_leg < LEG_GOAL)}")
    return out


def write_readme(rows, ref_ns, gen: Path, leg: dict, goals: list[str]) -> None:
    """The benchmark table in README.md, between the bench markers."""
    ops = {f["c"]: f["ops"] for f in workspace.manifest(gen)["functions"] if f["c"]}
    lines = ["| function | ops | instr/call | ns/call | f32 instr | f32 ns | hand-written instr | "
             "generated / hand | CasADi codegen instr | CasADi / generated | numpy ns | numpy / generated (ns) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for func, res in rows:
        g, f, h, c = res["gen"], res["f32"], res["hand"], res["casadi"]
        npy = (f"{ref_ns[func]:.0f} | {ref_ns[func] / g[1]:.0f}x") if func in ref_ns else "- | -"
        lines.append(f"| `pmleg_{func}` | {ops.get('pmleg_' + func, '')} | {g[0]:.0f} | {g[1]:.0f} | {f[0]:.0f} | "
                     f"{f[1]:.0f} | {h[0]:.0f} | {g[0] / h[0]:.2f}x | {c[0]:.0f} | {c[0] / g[0]:.2f}x | {npy} |")
    def ratio(func):
        return dict(rows)[func]["casadi"][0] / dict(rows)[func]["gen"][0]
    text = "\n".join(lines) + (
        "\n\nnumpy ns: the references of tests/reference/, vectorised over all points, per point; the jacobian "
        "and the joint rates have none of their own (the tests differentiate the reference IK numerically). "
        "One leg's control tick "
        f"(pmleg_ik without phi, pmleg_jacobian, pmleg_inverse_dynamics): {leg['gen']:.0f} instructions "
        f"(double), {leg['f32']:.0f} (float); the same as one `pmleg_leg_update`: {leg['gen_fused']:.0f} "
        f"(double), {leg['f32_fused']:.0f} (float). `pmleg_ik` above computes theta and phi, as the hand-written "
        "and CasADi versions do. Instructions from callgrind "
        "(repeatable); times best of 5 on a shared machine (noisy); x86-64, gcc -O2; fk warm-started one "
        f"control tick away, CasADi's fk {FK_UNROLL} unrolled Newton steps. Written by `make bench`."
        "\n\nGoals (issue 5), as measured in this run:\n\n" + "\n".join(goals) +
        "\n\nCasADi's code here is generated from pmleg's own CasADi export, which evaluates the same derived "
        "expressions as the C (one source for each equation): every improvement of the derivation reaches both. "
        "The ratio therefore measures emission alone (CSE, the shared levels, the own sin/cos/atan2 against "
        "libm's). For `pmleg_ik`, where trigonometry is half the work, that is worth "
        f"{ratio('ik'):.2f}x. The inverse dynamics is arithmetic: CasADi's function has "
        f"{CASADI_OPS.get('inverse_dynamics', 0):,} elementary operations to the C's "
        f"{ops.get('pmleg_inverse_dynamics', 0):,} plus a 3x3 solve, and needs "
        f"{dict(rows)['inverse_dynamics']['casadi'][0]:,.0f} instructions to the C's "
        f"{dict(rows)['inverse_dynamics']['gen'][0]:,.0f} (input checks included): {ratio('inverse_dynamics'):.2f}x. "
        + ("A 1.5x ratio would need a formulation that the C evaluates and the CasADi export does not, which the "
           "one-source rule excludes." if ratio("inverse_dynamics") < CASADI_GOAL else ""))
    readme = ROOT / "README.md"
    body = readme.read_text()
    start, end = "<!-- bench:start -->", "<!-- bench:end -->"
    if start in body and end in body:
        head, rest = body.split(start, 1)
        _, tail = rest.split(end, 1)
        readme.write_text(head + start + "\n" + text + "\n" + end + tail)


def main() -> int:
    if shutil.which("valgrind") is None:
        print("bench: installing valgrind (instruction counts)")
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        try:
            subprocess.run(["apt-get", "update", "-q"], check=True, stdout=subprocess.DEVNULL, env=env)
            subprocess.run(["apt-get", "install", "-y", "-q", "valgrind"], check=True, stdout=subprocess.DEVNULL,
                           env=env)
        except (OSError, subprocess.CalledProcessError) as e:
            print(f"bench: valgrind is needed for instruction counts and could not be installed ({e}); "
                  "install it (Debian: apt-get install valgrind)", file=sys.stderr)
            return 2
    gen = ROOT / "generated"
    n = 1000
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        exe = build(gen, work)
        pts = work / "points.bin"
        state = points(gen, pts, n)
        rows = []
        for func in ("ik", "fk", "jacobian", "joint_rates", "inverse_dynamics"):
            res = {}
            for impl in ("gen", "f32", "hand", "casadi"):
                i1 = instructions(exe, impl, func, pts, 0)
                i2 = instructions(exe, impl, func, pts, 1)
                # reps=1 runs the loop 5 times (best-of-5 timing)
                ipc = (i2 - i1) / (5 * n)
                ns = float(subprocess.run([str(exe), impl, func, str(pts), "50" if func == "fk" else "200"],
                                          capture_output=True, text=True, check=True).stdout)
                res[impl] = (ipc, ns)
            rows.append((func, res))
        leg = {}
        for impl in ("gen", "f32"):
            for func, key in (("leg", impl), ("leg_update", impl + "_fused")):
                i1 = instructions(exe, impl, func, pts, 0)
                i2 = instructions(exe, impl, func, pts, 1)
                leg[key] = (i2 - i1) / (5 * n)
        ref_ns = numpy_reference_ns(gen, state)
    print(f"pmleg bench: {n} reachable task points (|psi| <= 0.5), gcc {' '.join(FLAGS[:2])}; "
          f"fk warm-started one control tick away; CasADi fk = {FK_UNROLL} unrolled Newton steps")
    print(f"{'function':<24}{'implementation':<16}{'instr/call':>12}{'ns/call':>10}{'instr vs hand':>15}{'ns vs hand':>12}")
    for func, res in rows:
        hi, hn = res["hand"]
        for impl, label in (("gen", "generated"), ("f32", "generated f32"), ("hand", "hand-written"),
                            ("casadi", "casadi codegen")):
            ipc, ns = res[impl]
            print(f"pmleg_{func:<18}{label:<16}{ipc:>12.0f}{ns:>10.1f}{ipc / hi:>14.2f}x{ns / hn:>11.2f}x")
    for func, ns in ref_ns.items():
        gen_ns = dict(rows)[func]["gen"][1]
        print(f"pmleg_{func:<18}{'numpy reference':<16}{'':>12}{ns:>10.0f}   ({ns / gen_ns:.0f}x the generated C's ns)")
    print(f"one leg's tick (pmleg_ik without phi, pmleg_jacobian, pmleg_inverse_dynamics): "
          f"{leg['gen']:.0f} instructions (double), {leg['f32']:.0f} (float); as one pmleg_leg_update: "
          f"{leg['gen_fused']:.0f} (double), {leg['f32_fused']:.0f} (float)")
    goals = goal_lines(rows, leg)
    for line in goals:
        print("goal: " + line[2:])
    write_readme(rows, ref_ns, gen, leg, goals)
    # the goals reached are held: a regression fails the bench
    failed = False
    res = dict(rows)
    for func, r in rows:
        ratio = r["gen"][0] / r["hand"][0]
        if ratio > 1.0:
            print(f"bench: FAIL: generated pmleg_{func} uses {ratio:.2f}x the hand-written instructions "
                  "(goal <= 1.0x)")
            failed = True
    ik = res["ik"]["casadi"][0] / res["ik"]["gen"][0]
    if ik < CASADI_GOAL:
        print(f"bench: FAIL: pmleg_ik needs {ik:.2f}x fewer instructions than CasADi's code (goal >= {CASADI_GOAL}x)")
        failed = True
    for key in ("gen_fused", "f32_fused"):
        if leg[key] >= LEG_GOAL:
            print(f"bench: FAIL: pmleg{'f' if key.startswith('f32') else ''}_leg_update takes {leg[key]:,.0f} "
                  f"instructions (goal < {LEG_GOAL:,})")
            failed = True
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
