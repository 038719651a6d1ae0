"""`make bench`: instructions and ns per call of the generated functions against what
a user would pick instead.

Implementations, all built with gcc/g++ -O2 and measured in the same run:

- generated: pmleg's C (generated/c), double and float;
- hand-written: tests/c/hand_*.c, written from the report's equations;
- CasADi (own formulation): CasADi's C code generation of the leg written directly
  in CasADi (tests/reference/casadi_kinematics.py, casadi_dynamics.py): the closed-form
  kinematics, every derivative by CasADi's AD, the inverse dynamics by Lagrange's
  equations of the reduced-coordinate Lagrangian, fk as Newton unrolled for a fixed
  number of steps (CasADi generates no code for its rootfinder). Nothing of derive/
  or generated/ goes into it;
- SymForce (ik): SymForce's C++ code generation of the same closed form
  (tests/symforce_ik.py, run in the bench-only environment build/bench-venv made by
  `make bench` from tests/bench-requirements.lock; its output goes to build/bench/,
  compiled with g++ -O2 behind tests/c/symforce_shim.cc).

Before timing, every implementation's outputs are checked against the generated C's
on every point. Instructions per call come from callgrind, as the difference between
two repetition counts so that start-up cancels; they are repeatable. Times are
best-of-5 and noisy on a shared machine: read the instruction ratios.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np

from tests import debian, workspace
from tests.reference import casadi_dynamics as cdyn
from tests.reference import casadi_kinematics as ckin
from tests.reference import kinematics as ref

ROOT = Path(__file__).resolve().parent.parent
WORK = ROOT / "build" / "bench"                       # build products of the bench, rewritten each run
BENCH_VENV = ROOT / "build" / "bench-venv"            # SymForce's environment (Makefile: make bench)
EIGEN = Path("/usr/include/eigen3")                   # SymForce's C++ includes <Eigen/Core>
FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion", "-Werror"]
FK_UNROLL = ckin.FK_UNROLL
FUNCS = ("ik", "fk", "jacobian", "joint_rates", "inverse_dynamics", "forward_dynamics")
IMPLS = {f: ("gen", "f32") + (("hand",) if f != "forward_dynamics" else ()) + ("casadi",)
         + (("symforce",) if f == "ik" else ()) for f in FUNCS}
WIDTH = {"ik": 6, "fk": 3, "jacobian": 9, "joint_rates": 6, "inverse_dynamics": 3, "forward_dynamics": 3}   # output slots

# Goals of issues 5, 11 (section 5) and 12 (section 1). Never loosened; HELD lists those met when this was
# committed: a held goal that regresses fails the bench; one not held is reported.
HAND_GOAL = 1.0       # every generated function at or below the hand-written C (instructions)
IK_GOAL = 1.3         # pmleg_ik: at least 1.3x fewer instructions than the better of CasADi's and SymForce's
ID_GOAL = 5.0         # pmleg_inverse_dynamics: at least 5x fewer than CasADi's Lagrangian by AD
LEG_GOAL = 3000       # one leg update under 3,000 instructions, double and float
GEN_GOAL = 10.0       # make generate (derivation, emission, verification, figures) within 10 s wall, best of GEN_RUNS
GEN_RUNS = 5          # the machine is shared: the best of five runs measures the code, not its neighbours
GEN_COLD_RUNS = 3     # and of three with nothing cached (each derives everything; the slower machine state of a shared host is what the minimum removes)
FD_GOAL = 1.3         # pmleg_forward_dynamics: at most 1.3x the instructions of pmleg_inverse_dynamics
HELD = {"hand", "ik", "inverse_dynamics", "leg", "forward_dynamics"}
# Ceilings: the generated C's instructions per call as committed; more fails the bench.
CEILINGS = {"ik": 957, "jacobian": 1065, "joint_rates": 1287, "inverse_dynamics": 2524, "leg_update": 2874,
            "forward_dynamics": 2973}

TOL = {"double": 1e-9, "float": 1e-3}   # agreement with the generated C, relative to the point's largest output

CASADI_OPS: dict = {}   # CasADi's elementary operations per function (its SX instructions), set by build
LABEL = {"gen": "generated", "f32": "generated f32", "hand": "hand-written", "casadi": "casadi (own)",
         "symforce": "symforce"}


def tools() -> str | None:
    """valgrind (instruction counts), Eigen's headers (SymForce's C++) and g++, installed
    when missing (tests/debian.py); the bench environment must exist. Returns an error
    message or None."""
    try:
        debian.ensure({"valgrind": "valgrind", str(EIGEN / "Eigen" / "Core"): "libeigen3-dev", "g++": "g++"}, "bench")
    except RuntimeError as e:
        return str(e)
    if not (BENCH_VENV / "bin" / "python").exists():
        return f"the bench environment {BENCH_VENV} is missing: run `make bench`, which makes it"
    return None


def layout(gen: Path) -> ckin.Layout:
    m = workspace.manifest(gen)["geometry"]
    return ckin.Layout(m["limb_angles_deg"], m["platform_angles_deg"])


def casadi_sources(lay: ckin.Layout, work: Path) -> None:
    """CasADi's C code of the own formulation, with a small header of workspace sizes."""
    funcs = (ckin.ik_function(lay, "cas_ik"), ckin.fk_function(lay, "cas_fk"),
             ckin.jacobian_function(lay, "cas_jacobian"), ckin.joint_rates_function(lay, "cas_joint_rates"),
             cdyn.inverse_dynamics_function(lay, "cas_inverse_dynamics"),
             cdyn.forward_dynamics_function(lay, "cas_forward_dynamics"))
    CASADI_OPS.update({f.name()[4:]: _elementary_ops(f) for f in funcs})
    cg = ca.CodeGenerator("casadi_gen.c", {"with_header": True})
    for f in funcs:
        cg.add(f)
    cg.generate(str(work) + "/")
    sizes = [f.sz_arg() for f in funcs], [f.sz_res() for f in funcs], \
        [f.sz_iw() for f in funcs], [f.sz_w() for f in funcs]
    (work / "casadi_bench.h").write_text(
        '#include "casadi_gen.h"\n'
        f"#define CAS_ARG {max(sizes[0])}\n#define CAS_RES {max(max(sizes[1]), 2)}\n"
        f"#define CAS_IW {max(max(sizes[2]), 1)}\n#define CAS_W {max(sizes[3])}\n")


def symforce_sources(gen: Path, work: Path) -> float:
    """SymForce's C++ of the IK, by tests/symforce_ik.py in the bench environment; seconds taken."""
    m = workspace.manifest(gen)["geometry"]
    t = time.perf_counter()
    r = subprocess.run([str(BENCH_VENV / "bin" / "python"), "-I", str(ROOT / "tests" / "symforce_ik.py"),
                        str(work / "symforce"), *map(str, m["limb_angles_deg"]), *map(str, m["platform_angles_deg"])],
                       capture_output=True, text=True, cwd=str(work))
    if r.returncode != 0:
        raise RuntimeError(f"tests/symforce_ik.py failed:\n{r.stderr[-3000:]}")
    return time.perf_counter() - t


def _elementary_ops(f) -> int:
    """A CasADi function's arithmetic operations: its SX instructions less the reads
    of inputs, the writes of outputs and the constants."""
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST}
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in skip)


def build(gen: Path, work: Path) -> Path:
    t = time.perf_counter()
    casadi_sources(layout(gen), work)
    t_cas = time.perf_counter() - t
    t_sf = symforce_sources(gen, work)
    c = ROOT / "tests" / "c"
    inc = ["-I", str(gen / "c"), "-I", str(c), "-I", str(work)]
    jobs = [["gcc", *f, *inc, "-c", str(src), "-o", str(work / (src.stem + ".o"))] for src, f in
            [(gen / "c" / "pmleg.c", FLAGS), (gen / "c" / "pmleg_f32.c", FLAGS), (c / "hand_kinematics.c", FLAGS),
             (c / "hand_velocity.c", FLAGS), (c / "hand_dynamics.c", FLAGS),
             (work / "casadi_gen.c", ["-std=c99", "-O2"]), (c / "bench.c", ["-std=c99", "-O2"])]]
    jobs.append(["g++", "-std=c++17", "-O2", "-Wall", "-Wextra", "-Werror", "-isystem", str(EIGEN), *inc,
                 "-I", str(work / "symforce"), "-c", str(c / "symforce_shim.cc"), "-o", str(work / "symforce_shim.o")])
    with ThreadPoolExecutor(2) as pool:
        for r in pool.map(lambda cmd: subprocess.run(cmd, capture_output=True, text=True), jobs):
            if r.returncode != 0:
                raise RuntimeError(f"{' '.join(r.args)}\n{r.stderr[-3000:]}")
    exe = work / "bench"
    subprocess.run(["g++", "-o", str(exe), *(cmd[-1] for cmd in jobs), "-lm"], check=True)
    print(f"bench: built in {time.perf_counter() - t:.0f} s (CasADi's functions and code {t_cas:.1f} s, "
          f"SymForce's code generation {t_sf:.1f} s)")
    return exe


def points(gen: Path, path: Path, n: int = 1000):
    G = workspace.reference_geometry(gen)
    x = workspace.reachable(G, n, seed=99, tilt=0.5)
    th, _, _ = ref.ik(G, x)
    rng = np.random.default_rng(100)
    x0 = x + rng.uniform(-1, 1, x.shape) * np.array([1e-3, 5e-3, 5e-3])
    xd = rng.uniform(-1, 1, x.shape) * np.array([0.5, 2.0, 2.0])
    xdd = rng.uniform(-1, 1, x.shape) * np.array([5.0, 20.0, 20.0])
    f = rng.uniform(-1, 1, x.shape) * np.array([50.0, 50.0, 300.0])
    tau = rng.uniform(-1, 1, x.shape) * 5.0          # the forward dynamics' torques [N m]
    np.ascontiguousarray(np.hstack([x, th, x0, xd, xdd, f, tau]), dtype=np.float64).tofile(path)
    return x, xd, xdd, f, th, x0


def dump(exe: Path, impl: str, func: str, pts: Path, work: Path) -> np.ndarray:
    """(status, outputs) of every point, (n, 10)."""
    out = work / f"out_{impl}_{func}.bin"
    subprocess.run([str(exe), impl, func, str(pts), "dump", str(out)], check=True)
    return np.fromfile(out, dtype=np.float64).reshape(-1, 10)


def agreement(exe: Path, pts: Path, work: Path) -> tuple[dict, list[str]]:
    """Worst disagreement of each implementation with the generated C (relative to the
    point's largest output), and the failures: a non-OK status or an error over TOL."""
    worst, bad = {}, []
    for func in FUNCS:
        ref_rows = dump(exe, "gen", func, pts, work)
        w = WIDTH[func]
        scale = np.maximum(1.0, np.abs(ref_rows[:, 1:1 + w]).max(axis=1))
        for impl in IMPLS[func]:
            rows = ref_rows if impl == "gen" else dump(exe, impl, func, pts, work)
            if np.any(rows[:, 0] != 0):
                bad.append(f"{impl} {func}: status {int(rows[rows[:, 0] != 0][0, 0])} "
                           f"at {np.count_nonzero(rows[:, 0])} points")
                continue
            err = np.abs(rows[:, 1:1 + w] - ref_rows[:, 1:1 + w]).max(axis=1) / scale
            worst[(impl, func)] = float(err.max()) if np.all(np.isfinite(err)) else float("inf")
            tol = TOL["float" if impl == "f32" else "double"]
            if not worst[(impl, func)] <= tol:
                bad.append(f"{impl} {func}: differs from the generated C by {worst[(impl, func)]:.2e} "
                           f"(relative; tolerance {tol:g})")
    return worst, bad


def _callgrind_split(text: str) -> tuple[int, int]:
    """(all instructions, those in libm) of a callgrind output: the self costs, each in the
    object (ob=) it was spent in; the line after calls= is a call's inclusive cost, skipped."""
    names, ob, total, libm, skip = {}, "", 0, 0, False
    for line in text.splitlines():
        if skip:
            skip = False
            continue
        m = re.match(r"(c?)ob=\((\d+)\)(?: (.*))?$", line)
        if m:
            if m.group(3):
                names[m.group(2)] = m.group(3)
            if not m.group(1):
                ob = names[m.group(2)]
        elif line.startswith("calls="):
            skip = True
        elif line and (line[0].isdigit() or line[0] in "+-*"):
            cost = int(line.split()[-1])
            total += cost
            libm += cost if "/libm" in ob else 0
    summary = re.search(r"^(?:summary|totals):\s*(\d+)", text, re.M)
    if summary is None or int(summary.group(1)) != total:
        raise RuntimeError("callgrind output not understood: its self costs do not add up to its summary")
    return total, libm


def instructions(exe: Path, impl: str, func: str, pts: Path, reps: int) -> tuple[int, int]:
    """(instructions, of which in libm) of one run under callgrind."""
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "cg.out"
        r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), impl, func,
                            str(pts), str(reps)], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(r.stderr[-2000:])
        return _callgrind_split(out.read_text())


def per_call(exe: Path, impl: str, func: str, pts: Path, n: int) -> tuple[float, float]:
    """(instructions, of which in libm) per call: reps=1 runs the loop 5 times (best-of-5
    timing), reps=0 not at all."""
    (a1, m1), (a0, m0) = instructions(exe, impl, func, pts, 1), instructions(exe, impl, func, pts, 0)
    return (a1 - a0) / (5 * n), (m1 - m0) / (5 * n)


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


# --------------------------------------------------------------------------
# goals

def measures(rows, leg: dict) -> dict:
    """The goals' figures and whether each is met."""
    res = dict(rows)
    hand = max(r["gen"][0] / r["hand"][0] for _, r in rows if "hand" in r)
    best_ik = min(("casadi", "symforce"), key=lambda k: res["ik"][k][0])
    ik = res["ik"][best_ik][0] / res["ik"]["gen"][0]
    idyn = res["inverse_dynamics"]["casadi"][0] / res["inverse_dynamics"]["gen"][0]
    worst_leg = max(leg["gen_fused"], leg["f32_fused"])
    fd = res["forward_dynamics"]["gen"][0] / res["inverse_dynamics"]["gen"][0]
    return {"hand": (hand, hand <= HAND_GOAL), "ik": (ik, ik >= IK_GOAL, best_ik),
            "inverse_dynamics": (idyn, idyn >= ID_GOAL), "leg": (worst_leg, worst_leg < LEG_GOAL),
            "forward_dynamics": (fd, fd <= FD_GOAL)}


def generation_seconds(runs: int = GEN_RUNS, cached: bool = True) -> tuple[float, str]:
    """Wall seconds of a whole generation of the default geometry as make generate runs
    it (derivation, emission, the full verification, the report and the figures), best
    of ``runs`` (the machine is shared); and the breakdown the generator printed for the
    best run. ``cached``: as after a change of the geometry's values (the layout's
    derivation from derive/cache.py, stored by the first run if it was not there),
    else as in a fresh clone (PMLEG_NO_CACHE=1: everything derived)."""
    best, breakdown = float("inf"), ""
    env = dict(os.environ, PYTHONHASHSEED="0") | ({} if cached else {"PMLEG_NO_CACHE": "1"})
    for k in range(runs):
        out = WORK / f"generation-{k}"
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "derive", "generate", "--geometry", "geometry/default.toml", "--out",
                            str(out)], cwd=ROOT, capture_output=True, text=True, env=env)
        sec = time.perf_counter() - t
        if r.returncode != 0:
            raise RuntimeError(f"generation failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
        if sec < best:
            best = sec
            breakdown = next((line.split(": ", 1)[1] for line in r.stdout.splitlines()
                              if line.startswith("generated ")), "")
        shutil.rmtree(out, ignore_errors=True)
    return best, breakdown


def goal_lines(rows, leg: dict, gen_s: tuple[float, float] | None = None) -> list[str]:
    """The benchmark goals, measured, each marked met or NOT MET."""
    m = measures(rows, leg)
    res = dict(rows)

    def mark(ok: bool) -> str:
        return "met" if ok else "NOT MET"
    ik, idyn = res["ik"], res["inverse_dynamics"]
    name = {"casadi": "CasADi's", "symforce": "SymForce's"}
    return [
        f"- every generated function at or below the hand-written C in instructions: worst {m['hand'][0]:.2f}x, "
        f"{mark(m['hand'][1])}",
        f"- `pmleg_ik` at least {IK_GOAL}x fewer instructions than the better of CasADi's ({ik['casadi'][0]:,.0f}) "
        f"and SymForce's ({ik['symforce'][0]:,.0f}) code, here {name[m['ik'][2]]}: {m['ik'][0]:.2f}x, "
        f"{mark(m['ik'][1])}",
        f"- `pmleg_inverse_dynamics` at least {ID_GOAL:g}x fewer instructions than CasADi's code of the "
        f"Lagrangian by AD ({idyn['casadi'][0]:,.0f}): {m['inverse_dynamics'][0]:.2f}x, "
        f"{mark(m['inverse_dynamics'][1])}",
        f"- one leg update under {LEG_GOAL:,} instructions: {leg['gen_fused']:,.0f} as `pmleg_leg_update` "
        f"(float {leg['f32_fused']:,.0f}; {leg['gen']:,.0f} as three calls), {mark(m['leg'][1])}",
        f"- `pmleg_forward_dynamics` at most {FD_GOAL}x the instructions of `pmleg_inverse_dynamics`: "
        f"{res['forward_dynamics']['gen'][0]:,.0f} against {idyn['gen'][0]:,.0f}, {m['forward_dynamics'][0]:.2f}x, "
        f"{mark(m['forward_dynamics'][1])}",
        "- the generated C at or below its instruction counts as committed (ik "
        + ", ".join(f"{k.replace('_', ' ')} {v:,}" if k != "ik" else f"{v:,}" for k, v in CEILINGS.items())
        + f"): {mark(not ceiling_failures(rows, leg))}",
    ] + ([f"- `make generate` (verification and figures included) within {GEN_GOAL:g} s wall on this machine: "
          f"{gen_s[0]:.1f} s after a change of the geometry's values (best of {GEN_RUNS}; the layout's derivation "
          f"from derive/cache.py), {gen_s[1]:.1f} s with nothing cached, as in a fresh clone (best of "
          f"{GEN_COLD_RUNS}), {mark(max(gen_s) <= GEN_GOAL)}"] if gen_s is not None else [])


def ceiling_failures(rows, leg: dict) -> list[str]:
    res = dict(rows)
    got = {f: res[f]["gen"][0] for f in CEILINGS if f in res}
    got["leg_update"] = leg["gen_fused"]
    return [f"generated pmleg_{f} takes {got[f]:,.1f} instructions (ceiling {c:,})"
            for f, c in CEILINGS.items() if round(got[f]) > c]


def failures(rows, leg: dict) -> list[str]:
    """Held goals that regressed and exceeded ceilings."""
    m = measures(rows, leg)
    out = []
    if "hand" in HELD and not m["hand"][1]:
        out += [f"generated pmleg_{f} uses {r['gen'][0] / r['hand'][0]:.2f}x the hand-written instructions "
                f"(goal <= {HAND_GOAL}x)" for f, r in rows if "hand" in r and r["gen"][0] / r["hand"][0] > HAND_GOAL]
    if "ik" in HELD and not m["ik"][1]:
        out.append(f"pmleg_ik needs {m['ik'][0]:.2f}x fewer instructions than {m['ik'][2]}'s code "
                   f"(goal >= {IK_GOAL}x)")
    if "inverse_dynamics" in HELD and not m["inverse_dynamics"][1]:
        out.append(f"pmleg_inverse_dynamics needs {m['inverse_dynamics'][0]:.2f}x fewer instructions than "
                   f"CasADi's code (goal >= {ID_GOAL:g}x)")
    if "forward_dynamics" in HELD and not m["forward_dynamics"][1]:
        out.append(f"pmleg_forward_dynamics takes {m['forward_dynamics'][0]:.2f}x the instructions of "
                   f"pmleg_inverse_dynamics (goal <= {FD_GOAL}x)")
    if "leg" in HELD:
        out += [f"pmleg{'f' if k.startswith('f32') else ''}_leg_update takes {leg[k]:,.0f} instructions "
                f"(goal < {LEG_GOAL:,})" for k in ("gen_fused", "f32_fused") if leg[k] >= LEG_GOAL]
    for goal in sorted({"hand", "ik", "inverse_dynamics", "leg", "forward_dynamics"} - HELD):
        if m[goal][1]:
            print(f"bench: goal '{goal}' is now met: add it to HELD in tests/bench.py to hold it")
    return out + ceiling_failures(rows, leg)


# --------------------------------------------------------------------------
# README

def write_readme(rows, ref_ns, gen: Path, leg: dict, goals: list[str], worst: dict) -> None:
    """The benchmark table in README.md, between the bench markers."""
    ops = {f["c"]: f["ops"] for f in workspace.manifest(gen)["functions"] if f["c"]}
    res = dict(rows)
    lines = ["| function | ops | instr/call | ns/call | f32 instr | f32 ns | hand-written instr | "
             "generated / hand | CasADi (own formulation) instr | CasADi / generated | SymForce instr | "
             "SymForce / generated | numpy ns | numpy / generated (ns) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for func, r in rows:
        g, f, c = r["gen"], r["f32"], r["casadi"]
        hand = f"{r['hand'][0]:.0f} | {g[0] / r['hand'][0]:.2f}x" if "hand" in r else "- | -"
        sf = f"{r['symforce'][0]:.0f} | {r['symforce'][0] / g[0]:.2f}x" if "symforce" in r else "- | -"
        npy = (f"{ref_ns[func]:.0f} | {ref_ns[func] / g[1]:.0f}x") if func in ref_ns else "- | -"
        lines.append(f"| `pmleg_{func}` | {ops.get('pmleg_' + func, '')} | {g[0]:.0f} | {g[1]:.0f} | {f[0]:.0f} | "
                     f"{f[1]:.0f} | {hand} | {c[0]:.0f} | {c[0] / g[0]:.2f}x | {sf} | "
                     f"{npy} |")
    def ins(func, impl, less_libm=False):
        return f"{res[func][impl][0] - (res[func][impl][2] if less_libm else 0):,.0f}"

    def lm(func, impl):
        return f"{res[func][impl][2]:,.0f}"
    dbl = max(v for (impl, _), v in worst.items() if impl != "f32")
    flt = max(v for (impl, _), v in worst.items() if impl == "f32")
    text = "\n".join(lines) + (
        "\n\nOne leg's control tick (pmleg_ik without phi, pmleg_jacobian, pmleg_inverse_dynamics): "
        f"{leg['gen']:.0f} instructions (double), {leg['f32']:.0f} (float); the same as one `pmleg_leg_update`: "
        f"{leg['gen_fused']:.0f} (double), {leg['f32_fused']:.0f} (float). `pmleg_ik` above computes theta and "
        "phi, as every other implementation does. Instructions from callgrind (repeatable); times best of 5 on a "
        "shared machine (noisy); x86-64, gcc/g++ -O2, 1,000 reachable task points (|psi| <= 0.5); fk "
        f"warm-started one control tick away, CasADi's fk {FK_UNROLL} unrolled Newton steps. Before timing, the "
        f"bench checks every implementation against the generated C on every point: worst {dbl:.0e} relative "
        f"(double), {flt:.0e} (float). numpy ns: the references of tests/reference/, vectorised over all points, "
        "per point. Written by `make bench`."
        "\n\nGoals (issues 5, 11 and 12), as measured in this run:\n\n" + "\n".join(goals) +
        "\n\nThe baselines are what a user would pick instead of pmleg, each formulated without pmleg's "
        "derivation:\n\n"
        "- **CasADi (own formulation)**: the leg written directly in CasADi SX "
        "(`tests/reference/casadi_kinematics.py`, `casadi_dynamics.py`, casadi and numpy only, typed from "
        "docs/conventions.md), CasADi's C code generation with its common-subexpression elimination on. The "
        "kinematics is the documented closed form (psi_z and O7 from the plane constraints, theta_i = "
        "atan2(B_i, A_i) + atan2(sqrt(Delta_i), -C_i), phi_i from the limb closure); the Jacobian and the joint "
        "rates are CasADi's AD of theta(x); fk is Newton on the loop equations with the Jacobian by AD, unrolled; "
        "the inverse dynamics is Lagrange's equations of the reduced-coordinate Lagrangian L(x, xd) = T - V, every "
        "derivative by AD (body velocities by the Jacobians of the positions, the platform's body angular "
        "velocity vee(R^T Rdot), d/dt dL/dxd by forward-mode directional derivatives: of the forms tried the "
        "one with the fewest operations), tau = J^-T (d/dt dL/dxd - dL/dx - Jf^T f) by `ca.solve`. CasADi's "
        f"functions have {CASADI_OPS.get('ik', 0):,} (ik), {CASADI_OPS.get('jacobian', 0):,} (jacobian), "
        f"{CASADI_OPS.get('joint_rates', 0):,} (joint rates) and {CASADI_OPS.get('inverse_dynamics', 0):,} "
        "(inverse dynamics) elementary operations (SX instructions less inputs, outputs and constants) to the "
        "ops column's figures for the C.\n"
        "- **SymForce** 0.12.0 (ik): the same closed form in SymForce's symbolic API (`tests/symforce_ik.py`), "
        "its C++ code generation with its default CSE, the lengths as arguments and the structural angles as "
        "numbers, as in pmleg. It is installed into `build/bench-venv` from `tests/bench-requirements.lock` by "
        "`make bench`, never into the pinned `.venv`, and its output is written to `build/bench/`, never "
        "committed.\n"
        "- **hand-written C** (`tests/c/hand_*.c`): the kinematics, rates and inverse dynamics (Kane's method in "
        "task coordinates) coded by hand in C99 from docs/conventions.md, default layout only, with input checks "
        "and statuses as pmleg's.\n\n"
        "Why this is fair: every baseline computes the same outputs from the same inputs (checked above, point "
        "by point), in double precision, with the same compiler and -O2, one call per point, and gets the "
        "structural angles baked in as pmleg does. CasADi's and SymForce's code check no inputs and return no "
        "status; pmleg's counts include its input checks and statuses. What differs is the formulation, which is what the "
        "comparison is for, and where the instructions go says how: "
        f"`pmleg_ik` spends {lm('ik', 'gen')} of its {ins('ik', 'gen')} instructions in libm (it has its own "
        f"sin/cos/atan2, and takes theta_i with one atan2 from its sine and cosine); CasADi's ik {lm('ik', 'casadi')} "
        f"of {ins('ik', 'casadi')} and SymForce's {lm('ik', 'symforce')} of {ins('ik', 'symforce')} (the closed "
        "form's nine atan2, the sines and cosines of the tilts and of theta_i, libm's), so the ik ratio is mostly "
        f"trigonometry: without libm CasADi's ik takes {ins('ik', 'casadi', True)} instructions. The inverse "
        f"dynamics' ratio is arithmetic: CasADi's spends {lm('inverse_dynamics', 'casadi')} of its "
        f"{ins('inverse_dynamics', 'casadi')} in libm, and its {CASADI_OPS.get('inverse_dynamics', 0):,} "
        f"elementary operations stand against the C's {ops.get('pmleg_inverse_dynamics', 0):,} in the projected "
        "Newton-Euler form of docs/dynamics.md.")
    readme = ROOT / "README.md"
    body = readme.read_text()
    start, end = "<!-- bench:start -->", "<!-- bench:end -->"
    if start in body and end in body:
        head, rest = body.split(start, 1)
        _, tail = rest.split(end, 1)
        readme.write_text(head + start + "\n" + text + "\n" + end + tail)


def main() -> int:
    t_start = time.perf_counter()
    err = tools()
    if err:
        print(f"bench: {err}", file=sys.stderr)
        return 2
    gen = ROOT / "generated"
    n = 1000
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    exe = build(gen, WORK)
    pts = WORK / "points.bin"
    state = points(gen, pts, n)
    worst, bad = agreement(exe, pts, WORK)
    if bad:
        for line in bad:
            print(f"bench: FAIL: {line}")
        return 1

    jobs = [(impl, func) for func in FUNCS for impl in IMPLS[func]] + \
        [(impl, func) for impl in ("gen", "f32") for func in ("leg", "leg_update")]
    with ThreadPoolExecutor(2) as pool:      # callgrind counts do not depend on the load
        ipc = dict(zip(jobs, pool.map(lambda j: per_call(exe, *j, pts, n), jobs)))
    rows = []
    for func in FUNCS:
        res = {}
        for impl in IMPLS[func]:
            ns = float(subprocess.run([str(exe), impl, func, str(pts), "50" if func == "fk" else "200"],
                                      capture_output=True, text=True, check=True).stdout)
            res[impl] = (ipc[(impl, func)][0], ns, ipc[(impl, func)][1])   # (instr, ns, instr in libm)
        rows.append((func, res))
    leg = {key: ipc[(impl, func)][0] for impl in ("gen", "f32")
           for func, key in (("leg", impl), ("leg_update", impl + "_fused"))}
    ref_ns = numpy_reference_ns(gen, state)

    print(f"pmleg bench: {n} reachable task points (|psi| <= 0.5), gcc {' '.join(FLAGS[:2])}; "
          f"fk warm-started one control tick away; CasADi fk = {FK_UNROLL} unrolled Newton steps")
    print(f"{'function':<24}{'implementation':<16}{'instr/call':>12}{'in libm':>9}{'ns/call':>10}{'instr / gen':>13}"
          f"{'instr vs hand':>15}{'agrees to':>11}")
    for func, res in rows:
        gi = res["gen"][0]
        for impl in IMPLS[func]:
            i, ns, lm = res[impl]
            vs_hand = f"{i / res['hand'][0]:>14.2f}x" if "hand" in res else f"{'-':>15}"
            print(f"pmleg_{func:<18}{LABEL[impl]:<16}{i:>12.0f}{lm:>9.0f}{ns:>10.1f}{i / gi:>12.2f}x{vs_hand}"
                  f"{worst[(impl, func)]:>11.0e}")
    for func, ns in ref_ns.items():
        gen_ns = dict(rows)[func]["gen"][1]
        print(f"pmleg_{func:<18}{'numpy reference':<16}{'':>21}{ns:>10.0f}   ({ns / gen_ns:.0f}x the generated C's ns)")
    print(f"one leg's tick (pmleg_ik without phi, pmleg_jacobian, pmleg_inverse_dynamics): "
          f"{leg['gen']:.0f} instructions (double), {leg['f32']:.0f} (float); as one pmleg_leg_update: "
          f"{leg['gen_fused']:.0f} (double), {leg['f32_fused']:.0f} (float)")
    cold_s, cold_breakdown = generation_seconds(GEN_COLD_RUNS, cached=False)
    print(f"make generate with nothing cached, best of {GEN_COLD_RUNS}: {cold_s:.1f} s ({cold_breakdown})")
    gen_s, breakdown = generation_seconds()
    print(f"make generate after a change of the geometry's values, best of {GEN_RUNS}: {gen_s:.1f} s ({breakdown})")
    gen_s = (gen_s, cold_s)
    goals = goal_lines(rows, leg, gen_s)
    for line in goals:
        print("goal: " + line[2:])
    write_readme(rows, ref_ns, gen, leg, goals, worst)
    fails = failures(rows, leg)
    if max(gen_s) > GEN_GOAL:
        fails.append(f"make generate took {gen_s[0]:.1f} s, {gen_s[1]:.1f} s with nothing cached "
                     f"(goal <= {GEN_GOAL:g} s)")
    for line in fails:
        print(f"bench: FAIL: {line}")
    print(f"bench: {time.perf_counter() - t_start:.0f} s")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
