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
    args = parser.parse_args(argv)

    from .emit import generate
    from .geometry import GeometryError, load

    start = time.perf_counter()
    try:
        geometry = load(args.geometry)
        result = generate(geometry, args.out)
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
    return 0


if __name__ == "__main__":
    _pin_hash_seed()
    sys.exit(main())
