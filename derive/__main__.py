"""Command line: python -m derive generate --geometry FILE --out DIR."""

from __future__ import annotations

import argparse
import os
import sys
import time


def _pin_hash_seed() -> None:
    # SymPy's CSE and set iteration depend on string hashing; a fixed seed makes
    # the output byte-identical across runs (see docs/development.md).
    if os.environ.get("PYTHONHASHSEED") != "0":
        os.environ["PYTHONHASHSEED"] = "0"
        os.execv(sys.executable, [sys.executable, "-m", "derive"] + sys.argv[1:])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m derive", description="pmleg derivation and code generation")
    sub = parser.add_subparsers(dest="command", required=True)
    gen = sub.add_parser("generate", help="derive and write C and CasADi code")
    gen.add_argument("--geometry", required=True, help="geometry file (TOML)")
    gen.add_argument("--out", required=True, help="output folder (replaced atomically)")
    gen.add_argument("--robot", default=None,
                     help="robot file (TOML) for mujoco/robot.xml, written when its leg_geometry is the geometry "
                          "being generated (default: geometry/robot.toml of this repository)")
    gen.add_argument("--no-robot", action="store_true", help="write no mujoco/robot.xml")
    gen.add_argument("--quiet", action="store_true")
    gen.add_argument("--no-figures", action="store_true",
                     help="skip generated/figures (workspace and singularity maps, figures of merit)")
    gen.add_argument("--no-verify", action="store_true",
                     help="skip the verification of what is written (tests/verification.py)")
    doc = sub.add_parser("docs", help="rewrite the tables of docs/ that come from the declarations")
    doc.add_argument("--check", action="store_true", help="only check that they are current (exit 1 if not)")
    lst = sub.add_parser("list", help="list every named quantity of the derivation")
    lst.add_argument("--geometry", default="geometry/default.toml")
    show = sub.add_parser("show", help="show one named quantity")
    show.add_argument("name")
    show.add_argument("--geometry", default="geometry/default.toml")
    fmt = show.add_mutually_exclusive_group()
    fmt.add_argument("--latex", action="store_true")
    fmt.add_argument("--c", action="store_true", help="the C statements that compute it (CSE'd)")
    fmt.add_argument("--pretty", action="store_true")
    gait = sub.add_parser("gait", help="plan a trot of the robot and carry it to every joint through the generated C "
                                       "(DIR/gait.csv, gait.json, gait.png; docs/gait.md)")
    _motion_arguments(gait)
    from . import gait as gt
    from .motion import reference_units
    d, ref = gt.Options(), reference_units()
    gait.add_argument("--speed", type=float, default=None,
                      help=f"forward speed [m/s] (default {gt.SPEED / ref.speed:.4f} sqrt(g L), L the hips' height at "
                           f"the stand, g the legs' (9.81 where it is 0): {gt.SPEED:g} for the report's robot)")
    gait.add_argument("--period", type=float, default=None,
                      help=f"stride period [s] (default {gt.PERIOD / ref.time:.4f} sqrt(L / g): {gt.PERIOD:g} for the "
                           "report's robot)")
    gait.add_argument("--duty", type=float, default=d.duty,
                      help=f"duty factor, the fraction of a stride a foot stands, in (0.5, 1) (default {d.duty})")
    gait.add_argument("--step-height", type=float, default=None,
                      help=f"swing foot's rise [m] (default {gt.STEP_HEIGHT / ref.stroke:.4f} S, S the legs' untilted "
                           f"stroke, at most half the room above the stand: {gt.STEP_HEIGHT:g} for the report's robot)")
    gait.add_argument("--body-height", type=float, default=None,
                      help="body frame origin above the ground [m] (default: the robot file's stand_height)")
    gait.add_argument("--cycles", type=int, default=d.cycles, help=f"strides, the ramp included (default {d.cycles})")
    gait.add_argument("--rate", type=float, default=d.rate, help=f"samples per second [Hz] (default {d.rate:g})")
    gait.add_argument("--ramp-cycles", type=float, default=d.ramp_cycles,
                      help=f"strides over which the speed rises from 0 (default {d.ramp_cycles:g})")
    jump = sub.add_parser("jump", help="plan a vertical push-off of the robot from a squat to take-off and carry it "
                                       "to every joint through the generated C (DIR/jump.csv, jump.json, jump.png; "
                                       "docs/motor-sizing.md)")
    _motion_arguments(jump)
    from . import jump as jp
    j = jp.Options()
    jump.add_argument("--mass", type=float, default=None, help="the whole robot's mass [kg] (default: the robot file's)")
    jump.add_argument("--squat", type=float, default=None,
                      help=f"squat depth: the body's rise from the squat to take-off [m] (default "
                           f"{jp.SQUAT / ref.stroke:.4f} S, S the legs' untilted stroke: {jp.SQUAT:g} for the report's "
                           "robot)")
    jump.add_argument("--height", type=float, default=None,
                      help=f"jump height: the centre of mass's rise in flight above take-off [m] (default "
                           f"{jp.HEIGHT / ref.stroke:.4f} S: {jp.HEIGHT:g} for the report's robot)")
    jump.add_argument("--takeoff-height", type=float, default=None,
                      help="body frame origin above the ground at take-off [m] (default: the push centred in the "
                           "legs' untilted stroke)")
    jump.add_argument("--profile", choices=jp.PROFILES, default=j.profile,
                      help=f"ground force over the push: smooth (rises from the weight, falls to 0 at take-off) or "
                           f"constant (the report's m g (h + s) / s) (default {j.profile})")
    jump.add_argument("--ramp", type=float, default=j.ramp,
                      help=f"smooth profile: the fraction of the push each ramp takes, in (0, 0.5] (default {j.ramp:g})")
    jump.add_argument("--rate", type=float, default=j.rate, help=f"samples per second [Hz] (default {j.rate:g})")
    jump.add_argument("--massless", action="store_true",
                      help="legs of zero masses and inertias (the check against the report's estimate)")
    args = parser.parse_args(argv)
    if args.command == "gait":             # the applications run the generated C: no SymPy
        return gait_command(args)
    if args.command == "jump":
        return jump_command(args)

    if args.command in ("list", "show"):
        return inspect(args)
    if args.command == "docs":
        return docs(args.check)
    return generate_command(args)


def generate_command(args) -> int:
    """python -m derive generate: derive, write and verify (the one place derive/
    imports tests/: the verification of what is written, tests/verification.py and
    tests/simulate.py; --no-verify runs without them)."""
    from .generation import VerificationError, generate
    from .geometry import GeometryError, load

    start = time.perf_counter()
    verify = None
    if not args.no_verify:
        from tests.simulate import WithModels
        from tests.verification import Verifier
        verify = WithModels(Verifier(quiet=args.quiet, label=args.out), quiet=args.quiet)
    try:
        geometry = load(args.geometry)
        robot = None if args.no_robot else _robot_for(geometry, args.robot, args.quiet)
        result = generate(geometry, args.out, figures=not args.no_figures, verify=verify, robot=robot)
    except GeometryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        print("nothing was written", file=sys.stderr)
        return 2
    except FileExistsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except VerificationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        print(f"nothing was written: {args.out} is as it was", file=sys.stderr)
        return 1
    if not args.quiet:
        total, sec = time.perf_counter() - start, result["seconds"]
        main_path = ", ".join(f"{k} {sec[k]:.1f} s" + (" (the layout's, cached)" if k == "derivation" and
                                                         result.get("cached") else "")
                              for k in ("derivation", "mujoco", "emission", "verification") if k in sec)
        side = ", ".join(f"{k} {sec[k]:.1f} s" for k in ("figures", "report") if k in sec)
        waited = sec.get("waited for report and figures")
        print(f"generated {args.out} from {geometry.source} in {total:.1f} s: {main_path}"
              + (f"; meanwhile in other processes: {side}; then waited {waited:.1f} s" if waited is not None
                 else f", {side}"))
        for f in result["functions"]:
            print(f"  {f.name:<22} {f.cost}")
        m = result["merit"]
        if m:
            t3 = m["type3_search"]
            print("figures of merit (figures/summary.json):")
            print(f"  vertical stroke            {1e3 * m['vertical_stroke_m']:.1f} mm (untilted, between type-1 singularities)")
            print(f"  foot workspace volume      {1e3 * m['foot_workspace_volume_m3']:.1f} litres (|psi| <= 1 rad)")
            print(f"  usable tilt at mid-stroke  {m['max_tilt_at_mid_stroke_rad']['all_directions']:.3f} rad in every "
                  f"direction, {m['max_tilt_at_mid_stroke_rad']['best_direction']:.3f} rad at best")
            print(f"  min 1/cond(J), working box {m['working_box']['min_inverse_condition_of_J']:.4f}")
            for k, v in t3.items():
                print(f"  type-3 search, |psi|<={k.split('_')[3]}  min type-2 measure on the type-1 surface "
                      f"{v['min_type2_on_type1']:.2e}")
    return 0


def _motion_arguments(p) -> None:
    p.add_argument("--robot", required=True, help="robot file (TOML; geometry/robot.toml is the report's robot)")
    p.add_argument("--out", required=True, help="output folder (created; its files of this command replaced)")
    p.add_argument("--generated", default="generated",
                   help="the generated library to run (default generated/; its layout must be the robot's legs')")


def _motion_run(args, run, options, what: str) -> int:
    """Load the robot file and run an application: exit 0, 1 with problems (reported
    on stderr and in its JSON), 2 for bad input (nothing written)."""
    from .geometry import GeometryError
    from .motion import MotionError, describe
    from .robot import load as load_robot
    try:
        robot = load_robot(args.robot)
        code, info = run(robot, options, args.out, args.generated)
    except (GeometryError, MotionError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        print(f"nothing was written to {args.out}", file=sys.stderr)
        return 2
    for p in info["problems"]:
        print(f"{what}: {describe(p)}", file=sys.stderr)
    if code:
        print(f"{what}: {len(info['problems'])} problem(s): {args.out}/{what}.json lists them; no CSV written",
              file=sys.stderr)
        return code
    a = info["actuators"]
    print(f"{what}: wrote {args.out}/{what}.csv, {what}.json, {what}.png ({info['samples_per_leg']} samples per leg, "
          f"{info['duration_s']:.2f} s)")
    for i in ("1", "2", "3"):
        print(f"  actuator {i}: peak {a[i]['peak_torque_Nm']:.2f} N m, RMS {a[i]['rms_torque_Nm']:.2f} N m, "
              f"peak {a[i]['peak_speed_rpm']:.0f} rpm, peak {a[i]['peak_power_W']:.1f} W, "
              f"{'inside' if a[i]['inside_envelope'] else 'OUTSIDE'} the motor envelope (margin {a[i]['margin']:.2f})")
    return 0


def gait_command(args) -> int:
    from .gait import Options, run
    o = Options(speed=args.speed, period=args.period, duty=args.duty, step_height=args.step_height,
                body_height=args.body_height, cycles=args.cycles, rate=args.rate, ramp_cycles=args.ramp_cycles)
    return _motion_run(args, run, o, "gait")


def jump_command(args) -> int:
    from .jump import Options, run
    o = Options(mass=args.mass, squat=args.squat, height=args.height, takeoff_height=args.takeoff_height,
                profile=args.profile, ramp=args.ramp, rate=args.rate, massless=args.massless)
    return _motion_run(args, run, o, "jump")


def _robot_for(geometry, path, quiet: bool):
    """The robot file's Robot when its legs are ``geometry`` (robot.xml is written),
    else None, saying why unless ``quiet``. A rejected robot file raises (RobotError)."""
    from pathlib import Path

    from .mjcf import same_leg
    from .robot import load as load_robot
    given = path is not None
    path = Path(path) if given else Path(__file__).resolve().parent.parent / "geometry" / "robot.toml"
    robot = load_robot(path)
    if same_leg(robot, geometry):
        return robot
    if not quiet:
        print(f"note: mujoco/robot.xml not written: the robot file {robot.source} has legs of "
              f"{robot.leg.source}, not of {geometry.source} (point ROBOT=, or --robot, at a robot file whose "
              f"leg_geometry is {geometry.source})", file=sys.stderr)
    return None


#: docs/ files with a section written from the declarations: (file, marker, text of the section)
def _doc_sections():
    from .geometry import parameter_table
    from .robot import key_table
    return [("docs/geometry.md", "parameters", parameter_table()), ("docs/simulation.md", "robot-keys", key_table())]


def docs(check: bool) -> int:
    """Rewrite (or, with check, compare) the marked sections of docs/."""
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    stale = []
    for rel, marker, text in _doc_sections():
        path = root / rel
        old = path.read_text()
        pat = re.compile(rf"(<!-- {marker}:start[^\n]*-->\n).*?(\n<!-- {marker}:end -->)", re.S)
        if not pat.search(old):
            print(f"error: {rel} has no {marker} section", file=sys.stderr)
            return 2
        new = pat.sub(lambda m: m.group(1) + text + m.group(2), old)
        if new != old:
            stale.append(rel)
            if not check:
                path.write_text(new)
    if check and stale:
        print(f"docs: {', '.join(stale)} stale; run python -m derive docs", file=sys.stderr)
        return 1
    print("docs: " + (f"rewrote {', '.join(stale)}" if stale and not check else "up to date"))
    return 0


def inspect(args) -> int:
    import sympy as sp

    from . import quantities as qmod
    from .c_printer import CPrinter, c_kernel
    from .geometry import GeometryError, load
    from .model import build_model
    try:
        model = build_model(load(args.geometry))
    except GeometryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.command == "list":
        from . import api
        print("Functions (derive/api.py; C in generated/c, CasADi in generated/casadi):")
        for decl in api.FUNCTIONS:
            where = ", ".join(w for w in ((api.c_name(decl) if decl.c else ""),
                                          (f"{decl.casadi}.casadi" if decl.casadi else "")) if w)
            sig = f"({', '.join(f'{a.name}[{a.size}]' for a in decl.inputs)}) -> " \
                  f"({', '.join(f'{a.name}[{a.size}]' for a in decl.outputs)})"
            print(f"  {decl.name:<30} {sig:<44} {where}")
        current = None
        for q in qmod.quantities(model):
            if q.section != current:
                current = q.section
                print(dict(qmod.SECTIONS)[q.section] + ":")
            print(f"  {q.name:<22} {q.title}")
        return 0
    try:
        q = qmod.find(model, args.name)
    except KeyError as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return 2
    if args.latex:
        print(sp.latex(q.expr))
    elif args.pretty:
        print(sp.pretty(q.expr, use_unicode=True))
    elif args.c:
        if q.program:
            prog, _ = model.programs[q.program]
            kern = c_kernel(prog.pruned([prog.step(q.name)]))
            for blk in kern.blocks:
                print(f"/* {blk.title} ({blk.ops} ops) */")
                print("\n".join(line for line, _ in blk.statements(CPrinter())))
        else:
            exprs = list(q.expr) if isinstance(q.expr, sp.MatrixBase) else [q.expr]
            temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"))
            printer = CPrinter()
            for t, e in temps:
                print(f"const double {t} = {printer.doprint(e)};")
            for k, e in enumerate(reduced):
                print(f"const double {q.name}{'_' + str(k) if len(reduced) > 1 else ''} = {printer.doprint(e)};")
    else:
        print(f"{q.name}: {q.title}")
        print(f"  section: {dict(qmod.SECTIONS)[q.section]}; C: {q.c_function or '-'}; CasADi: "
              f"{('generated/casadi/' + q.casadi + '.casadi') if q.casadi else '-'}; {q.ops} ops")
        print(f"  = {q.expr}")
    return 0


if __name__ == "__main__":
    _pin_hash_seed()
    sys.exit(main())
