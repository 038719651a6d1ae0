"""Fuzz of the geometry and robot files (tests/test_file_fuzz.py; `make fuzz-files` for a
longer run): random and extreme values in every key, one or a few keys at a time.

What must hold for every file: it is accepted, or refused with a GeometryError (a
RobotError for the robot file) that names the file, a key of the file (the edited key,
or one whose rule names it: l1 = 0.001 refuses d1 = 0.075 as "between -l1 and 2 l1"),
and the rule; never another exception. An accepted geometry's every runtime value must
print as a C literal of both builds (the float build's printer refuses what a float
cannot hold), and the printed initializers must compile. The few accepted files that
the tests take through `python -m derive generate` must be generated and verified
(exit 0), the refused ones exit 2 with nothing written.

The in-process checks are the parse and validation of derive.geometry and
derive.robot (microseconds each) and, for a sample of the accepted geometries, the
kinematics' empty-workspace check (0.1 s each).
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from derive import geometry as geo
from derive import robot as rob
from tests import similar

ROOT = Path(__file__).resolve().parent.parent
GEOMETRY = (ROOT / "geometry" / "default.toml").read_text()
ROBOT = (ROOT / "geometry" / "robot.toml").read_text()

#: Values spelled as TOML allows: zeros, signs, the extremes of a double and a float,
#: TOML's nan and inf, a float literal beyond a double (1e400, which tomllib reads as
#: inf), integers beyond a double and beyond Python's conversion (4300 digits), and
#: what is not a number (strings, booleans, dates, tables, lists of the wrong length).
HOSTILE = [
    "0", "0.0", "-0.0", "-1", "-0.15", "1", "2.5", "1e-300", "-1e-300", "5e-324", "1e300", "-1e300",
    "1.7976931348623157e308", "1e38", "3.4e38", "3.5e38", "1e-38", "1e-46", "1e-5", "1e5", "1e20", "-1e20",
    "nan", "+nan", "-nan", "inf", "+inf", "-inf", "1e400", "-1e400",
    "9" * 30, "9" * 400, "-" + "9" * 400, "9" * 5000, "0x7fffffffffffffff", "1_000", "360.0", "-360.0", "720.0",
    '"0.15"', '""', '"' + "x" * 300 + '"', "true", "false", "1979-05-27", "07:32:00", "1979-05-27T07:32:00Z",
    "[]", "[1.0]", "[1.0, 2.0]", "[0.0, 120.0, 240.0]", "[1.0, 2.0, 3.0, 4.0]", "[[1.0], 2.0, 3.0]",
    '["a", "b", "c"]', "[nan, 0.0, 1.0]", "[1e300, 1e300, 1e300]", "[0.0, 0.0, 0.0]", "[-1.0, 1.0, 1.0]",
    "[1e-300, 1e-300, 1e-300]", "[0.25, 0.215, 1e20]", "{ x = 1 }", "{}",
]
#: Values of the robot file's leg_geometry (relative to the robot file's folder).
LEG_FILES = ['"default.toml"', '"nowhere.toml"', '"."', '"robot.toml"', '"../geometry/default.toml"', '""',
             '"default.toml\\u0000"', '"' + "x" * 300 + '.toml"']

#: The keys of each file: (table, key), "" for the top level.
GEOMETRY_KEYS = [("", k) for k in geo.ANGLE_KEYS + geo.STRUCT_KEYS]
ROBOT_KEYS = [("", k.key) for k in rob.KEYS] + [(f"mounts.{leg}", k.key) for leg in rob.LEGS for k in rob.MOUNT_KEYS]


def name(table: str, key: str) -> str:
    return f"{table}.{key}" if table else key


def edited(text: str, edits: dict) -> str:
    """A file's text with the value of (table, key) replaced for each of ``edits``."""
    out, table, left = [], "", dict(edits)
    for line in text.splitlines():
        head = line.strip()
        if head.startswith("["):
            table = head.strip("[] ")
        elif "=" in line and not head.startswith("#"):
            key = line.split("=")[0].strip()
            if (table, key) in left:
                line = f"{key} = {left.pop((table, key))}"
        out.append(line)
    assert not left, left
    return "\n".join(out) + "\n"


def defaults(text: str) -> dict:
    """(table, key) -> the value's TOML text, of a file whose every value is on its line."""
    out, table = {}, ""
    for line in text.splitlines():
        head = line.strip()
        if head.startswith("["):
            table = head.strip("[] ")
        elif "=" in line and not head.startswith("#"):
            key, value = line.split("=", 1)
            out[(table, key.strip())] = value.split("#")[0].strip()
    return out


def toml_number(v: float) -> str:
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


def random_number(rng) -> str:
    """A number of any magnitude (10^-320 to 10^320, either sign), or an integer."""
    kind = rng.integers(4)
    if kind == 0:
        return toml_number(float(rng.choice([-1, 1]) * 10.0 ** rng.uniform(-320, 308)))
    if kind == 1:
        return str(int(rng.integers(-10 ** 6, 10 ** 6)))
    if kind == 2:
        return str(int(rng.choice([-1, 1])) * 10 ** int(rng.integers(15, 400)))
    return toml_number(float(rng.normal(0.0, 10.0)))


def near(rng, text: str) -> str:
    """A default value's text (a number or a list of them) scaled by 10^U(-4, 4) per entry,
    sometimes with its sign flipped: values near a rule's edges."""
    def one(t):
        v = float(t) * 10.0 ** rng.uniform(-4, 4) * (-1 if rng.random() < 0.1 else 1)
        return toml_number(v)
    if text.startswith("["):
        return "[" + ", ".join(one(t) for t in text.strip("[]").split(",")) + "]"
    return one(text)


def random_value(rng, default: str, table_key) -> str:
    if table_key[1] == "leg_geometry":
        return str(rng.choice(LEG_FILES + HOSTILE[:8]))
    pick = rng.random()
    if pick < 0.3:
        return str(rng.choice(HOSTILE))
    if pick < 0.5:
        return random_number(rng)
    if pick < 0.6:
        return "[" + ", ".join(random_number(rng) for _ in range(3)) + "]"
    try:
        return near(rng, default)
    except ValueError:              # a string default (leg_geometry)
        return str(rng.choice(HOSTILE))


def _words(key: str) -> list[str]:
    """The names a rule may call an edited key by: its own (without a list index)."""
    return [key.split(".")[-1]]


def check_refusal(e: geo.GeometryError, edited_names: list[str], keys: list[str], source: str) -> None:
    """A refusal names the file, a key of the file (the edited one, or one whose rule names
    an edited key) and the rule, on one line."""
    text = str(e)
    assert "\n" not in text and len(text) < 800, text
    assert isinstance(e.rule, str) and e.rule, text
    if e.source != source:                      # a robot file's leg geometry: its own errors, its own name
        assert any(n == "leg_geometry" for n in edited_names), text
        return
    named = [part.split("[")[0].strip() for part in e.key.split(",")]
    assert all(n in keys for n in named), (named, text)
    if set(named) & set(edited_names):
        return
    if e.key == "l1, l2, b, p" and "empty workspace" in e.rule:        # the kinematics' check: lengths, angles
        return
    if all(n.endswith(".position") for n in named) and any(n.endswith(".position") for n in edited_names):
        return                                  # two mounts overlap: the other one is named
    for n in edited_names:
        for w in _words(n):
            if re.search(rf"(?<![\w.]){re.escape(w)}(?![\w])", e.rule):
                return
    raise AssertionError(f"the refusal names neither an edited key {edited_names} nor one whose rule names it: "
                         f"{text}")


class Outcome:
    def __init__(self):
        self.accepted, self.refused = [], 0
        self.rules: dict[str, int] = {}


def judge_geometry(text: str, edited_names: list[str], outcome: Outcome, source: str = "fuzz.toml"):
    """Parse one geometry file's text: accepted (appended to ``outcome.accepted``) or
    refused by a rule (checked); any other exception propagates."""
    keys = [k for _, k in GEOMETRY_KEYS]
    try:
        g = geo.parse(text, source=source)
    except geo.GeometryError as e:
        check_refusal(e, edited_names, keys, source)
        outcome.refused += 1
        outcome.rules[e.key.split("[")[0]] = outcome.rules.get(e.key.split("[")[0], 0) + 1
        return None
    outcome.accepted.append((g, edited_names))
    return g


def judge_robot(text: str, edited_names: list[str], outcome: Outcome, source: str = "fuzz_robot.toml"):
    keys = [name(t, k) for t, k in ROBOT_KEYS] + ["mounts"]
    try:
        r = rob.parse(text, ROOT / "geometry", source)
    except geo.GeometryError as e:
        check_refusal(e, edited_names, keys + [k for _, k in GEOMETRY_KEYS] + ["(file)"], source)
        outcome.refused += 1
        return None
    outcome.accepted.append((r, edited_names))
    return r


def cases(keys, default_text: str, rng, random_cases: int):
    """(edits, edited names): every hostile value in every key, then random values in
    one to four keys at a time."""
    base = defaults(default_text)
    for tk in keys:
        values = LEG_FILES + HOSTILE[:8] if tk[1] == "leg_geometry" else HOSTILE
        for v in values:
            yield {tk: v}, [name(*tk)]
    for _ in range(random_cases):
        n = int(rng.integers(1, 5))
        chosen = [keys[int(k)] for k in rng.choice(len(keys), size=n, replace=False)]
        edits = {tk: random_value(rng, base[tk], tk) for tk in chosen}
        yield edits, [name(*tk) for tk in chosen]


def check_printable(geometries) -> None:
    """Every runtime value of each accepted geometry prints as a literal of both builds,
    and the initializers of the float and the double struct compile (-Werror)."""
    from derive.c_printer import CPrinter
    from derive.c_source import designated
    gen = ROOT / "generated" / "c"
    builds = (("float", "pmleg_f32.h", "pmlegf_geometry"), ("double", "pmleg.h", "pmleg_geometry"))
    for scalar, header, struct in builds:
        printer = CPrinter(scalar)
        lines = [f'#include "{header}"']
        for k, g in enumerate(geometries):
            lines.append(f"const {struct} fuzz_{k} = {{{', '.join(designated(g, printer))}}};")
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp) / "fuzz.c"
            src.write_text("\n".join(lines) + "\n")
            r = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", f"-I{gen}", "-c",
                                str(src), "-o", str(Path(tmp) / "fuzz.o")], capture_output=True, text=True)
            assert r.returncode == 0, r.stderr[-3000:]


def run_in_process(seed: int, random_cases: int, workspace_sample: int) -> dict:
    """The in-process fuzz of both files; returns counts (and raises at the first breach)."""
    from derive.kinematics import check_workspace
    rng = np.random.default_rng(seed)
    geometry, robot = Outcome(), Outcome()
    for edits, names in cases(GEOMETRY_KEYS, GEOMETRY, rng, random_cases):
        judge_geometry(edited(GEOMETRY, edits), names, geometry)
    for edits, names in cases(ROBOT_KEYS, ROBOT, rng, random_cases):
        judge_robot(edited(ROBOT, edits), names, robot)
    accepted = [g for g, _ in geometry.accepted]
    check_printable(accepted)
    from derive.c_printer import CPrinter
    f = CPrinter("float")
    for r, _ in robot.accepted:                 # what PMLEGF_DEFAULT_ROBOT prints of the robot file
        for m in r.mounts:
            for v in (*m.position, math.radians(m.yaw_deg)):
                f.literal(v)
    sample = [accepted[int(k)] for k in rng.choice(len(accepted), size=min(workspace_sample, len(accepted)),
                                                     replace=False)] if accepted else []
    empty = 0
    for g in sample:
        try:
            check_workspace(g)
        except geo.GeometryError as e:
            assert e.key == "l1, l2, b, p" and "empty workspace" in e.rule, str(e)
            empty += 1
    return {"geometry files": geometry.refused + len(geometry.accepted), "geometry accepted": len(geometry.accepted),
            "robot files": robot.refused + len(robot.accepted), "robot accepted": len(robot.accepted),
            "workspace checked": len(sample), "empty workspace": empty, "refused by": geometry.rules}


# --- whole generations ------------------------------------------------------------------
def generate(folder: Path, geometry_text: str, robot_text: str | None = None, timeout: float = 300.0,
             verify: bool = True):
    """python -m derive generate --no-figures of the texts in ``folder`` (leg.toml,
    robot.toml) into folder/out (``verify``: with the verification): the completed process."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "leg.toml").write_text(geometry_text)
    args = [sys.executable, "-m", "derive", "generate", "--geometry", str(folder / "leg.toml"),
            "--out", str(folder / "out"), "--no-figures", "--quiet"] + ([] if verify else ["--no-verify"])
    if robot_text is None:
        args.append("--no-robot")
    else:
        (folder / "robot.toml").write_text(robot_text)
        args += ["--robot", str(folder / "robot.toml")]
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def check_generation(r, folder: Path, accepted: bool) -> None:
    """No traceback, no compiler error; exit 0 with the folder written for an accepted
    file, exit 2 naming a key with nothing written for a refused one."""
    compiler = [line for line in r.stderr.splitlines() if "error:" in line and not line.startswith("error: ")]
    assert "Traceback" not in r.stderr and not compiler, r.stderr[-4000:]
    if accepted:
        failed = [line.strip() for line in (r.stdout + r.stderr).splitlines()
                  if line.startswith("FAILED") or (line.lstrip().startswith("mujoco/") and line.endswith(" FAIL"))]
        assert r.returncode == 0, f"exit {r.returncode}:\n" + "\n".join(failed or r.stderr.splitlines()[-20:])
        assert (folder / "out" / "c" / "pmleg_f32.c").is_file()
    else:
        assert r.returncode == 2 and "nothing was written" in r.stderr, r.stderr[-2000:]
        assert re.match(r"error: (leg|robot)\.toml: [\w.\[\], ]+: ", r.stderr), r.stderr[-2000:]
        assert not (folder / "out").exists()


def random_accepted_geometry(rng) -> str:
    """A geometry drawn inside the rules (each value within its range and proportion),
    for the long run's whole generations."""
    s = 10.0 ** rng.uniform(-2.5, 3.0)                      # l1 + l2 from about 1 mm to 400 m
    frac = rng.uniform(0.2, 0.8)
    l1, l2 = frac * s, (1 - frac) * s
    b, p = rng.uniform(0.01, 1.0) * s, rng.uniform(0.01, 1 / 3) * s         # derive/geometry.py's proportions
    leg = 10.0 ** rng.uniform(-1, np.log10(5.0)) * s
    mass = 10.0 ** rng.uniform(-6, 4, 3) * (rng.random(3) > 0.15)
    d1, d2 = rng.uniform(-1, 2) * l1, rng.uniform(-1, 2) * l2
    dp = rng.uniform(-1, 1) * (leg + p)
    i1, i2 = mass[0] * l1 * l1 * rng.uniform(0, 1), mass[1] * l2 * l2 * rng.uniform(0, 1)
    ip = mass[2] * (leg + p) ** 2 * rng.uniform(0.1, 1) * np.array([1.0, 1.0, rng.uniform(0.05, 1.0)])
    values = [max(v, 1e-4) for v in (b, p, l1, l2, leg)]
    edits = dict(zip(("b", "p", "l1", "l2", "leg"), map(repr, values)))
    edits |= {k: repr(float(v)) if v == 0 or v >= 1e-6 else "0.0" for k, v in zip(("m1", "m2", "mp"), mass)}
    edits |= {"d1": repr(d1), "d2": repr(d2), "dp": repr(dp)}
    edits |= {k: repr(float(v)) if v >= 1e-14 else "0.0" for k, v in (("i1", i1), ("i2", i2))}
    edits["ip"] = "[" + ", ".join(repr(float(v)) if v >= 1e-14 else "0.0" for v in ip) + "]"
    edits["g"] = repr(float(rng.choice([0.0, 9.81, 10.0 ** rng.uniform(-6, 3)])))
    return edited(GEOMETRY, {("", k): v for k, v in edits.items()})


def _default_edited(**values) -> str:
    return edited(GEOMETRY, {("", k): v for k, v in values.items()})


#: The default leg at each proportion's edge and at the corners of the ranges (the long
#: run generates each: every one is accepted, so each must be verified).
EDGE_FILES = {
    "leg = (l1 + l2) / 10": _default_edited(leg="0.04"),
    "leg = 5 (l1 + l2)": _default_edited(leg="2.0"),
    "p = (l1 + l2) / 100": _default_edited(p="0.004"),
    "p = (l1 + l2) / 3": _default_edited(p="0.13333333333333333"),
    "b = l1 + l2": _default_edited(b="0.4"),
    "l1 = (l1 + l2) / 5": _default_edited(l1="0.0625", d1="0.03", i1="1e-5"),
    "l2 = (l1 + l2) / 5": _default_edited(l2="0.0375", d2="0.02", i2="1e-5"),
    "centres of mass at -l": _default_edited(d1="-0.15", d2="-0.25", dp="-0.24"),
    "centres of mass at 2 l": _default_edited(d1="0.3", d2="0.5", dp="0.24"),
    "inertias at m l^2": _default_edited(i1="0.00225", i2="0.0075", ip="[0.02016, 0.02016, 0.02016]"),
    "angles 5 degrees apart": _default_edited(limb_angles_deg="[0.0, 5.0, 240.0]",
                                              platform_angles_deg="[0.0, 5.0, 240.0]"),
    "smallest lengths, lightest": similar.leg_text(0.0025, m1=1e-6, m2=1e-6, mp=1e-6, i1=0.0, i2=0.0,
                                                   ip=[0.0, 0.0, 0.0]),
    "largest lengths, heaviest": similar.leg_text(4000.0, m1=1e4, m2=1e4, mp=1e4, i1=0.0, i2=0.0, ip=[9e9, 9e9, 9e9]),
    "g = 1e-6": _default_edited(g="1e-6"),
    "g = 1000": _default_edited(g="1000.0"),
}


def main(argv=None) -> int:
    """python -m tests.file_fuzz [--cases N] [--full N] [--seed S] [--no-edges]: the long run."""
    import argparse
    import time
    ap = argparse.ArgumentParser(prog="python -m tests.file_fuzz")
    ap.add_argument("--cases", type=int, default=5000, help="random edits of each file (default 5000)")
    ap.add_argument("--full", type=int, default=10,
                    help="random accepted geometries through python -m derive generate (default 10)")
    ap.add_argument("--seed", type=int, default=int(time.time()))
    ap.add_argument("--no-edges", action="store_true", help="skip the generations of EDGE_FILES")
    a = ap.parse_args(argv)
    start = time.perf_counter()
    print(f"file fuzz, seed {a.seed}: {run_in_process(a.seed, a.cases, max(20, a.cases // 50))} "
          f"in {time.perf_counter() - start:.1f} s")
    rng, failures = np.random.default_rng(a.seed + 1), 0
    files = [] if a.no_edges else list(EDGE_FILES.items())
    files += [(f"random {k}", random_accepted_geometry(rng)) for k in range(a.full)]
    with tempfile.TemporaryDirectory() as tmp:
        for k, (what, text) in enumerate(files):
            try:
                geo.parse(text)
            except geo.GeometryError as e:
                print(f"  {what}: drawn outside the rules ({e}); skipped")
                continue
            folder = Path(tmp) / str(k)
            r = generate(folder, text)
            try:
                check_generation(r, folder, r.returncode != 2)      # 2: refused late (its home pose), by a rule
                print(f"  {what}: exit {r.returncode}" + (f" ({r.stderr.splitlines()[0]})" if r.returncode else ""))
            except AssertionError as e:
                failures += 1
                print(f"  {what}: FAILED\n" + (text if what.startswith("random") else "") + f"{e}")
    print(f"file fuzz: {failures} of {len(files)} generations failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
