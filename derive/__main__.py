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
    gen.add_argument("--quiet", action="store_true")
    gen.add_argument("--no-figures", action="store_true",
                     help="skip generated/figures (workspace and singularity maps, figures of merit)")
    lst = sub.add_parser("list", help="list every named quantity of the derivation")
    lst.add_argument("--geometry", default="geometry/default.toml")
    show = sub.add_parser("show", help="show one named quantity")
    show.add_argument("name")
    show.add_argument("--geometry", default="geometry/default.toml")
    fmt = show.add_mutually_exclusive_group()
    fmt.add_argument("--latex", action="store_true")
    fmt.add_argument("--c", action="store_true", help="the C statements that compute it (CSE'd)")
    fmt.add_argument("--pretty", action="store_true")
    args = parser.parse_args(argv)

    from .emit import generate
    from .geometry import GeometryError, load

    if args.command in ("list", "show"):
        return inspect(args)

    start = time.perf_counter()
    try:
        geometry = load(args.geometry)
        result = generate(geometry, args.out, figures=not args.no_figures)
    except GeometryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        print("nothing was written", file=sys.stderr)
        return 2
    except FileExistsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(f"generated {args.out} from {geometry.source} in {time.perf_counter() - start:.1f} s")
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


def inspect(args) -> int:
    import sympy as sp

    from . import quantities as qmod
    from .emit import CPrinter, build_model, c_kernel
    from .geometry import GeometryError, load
    try:
        model = build_model(load(args.geometry))
    except GeometryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.command == "list":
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
                print("\n".join(blk.lines))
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
