"""`make fuzz`: build the libFuzzer targets (tests/c/fuzz.c, double and float,
with AddressSanitizer and UndefinedBehaviorSanitizer) and run each for a bounded
time (FUZZ_SECONDS, default 30). Installs clang from Debian when missing. Seeds
come from reachable task points so the fuzzer starts inside the interesting part
of the input space; the saved findings (tests/fuzz_regressions/) are read as seeds
too. A new finding is written to build/fuzz/crash-*: fix it, then keep it there
(see its README) so that `make test` replays it."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

from tests import debian

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated" / "c"
WORK = ROOT / "build" / "fuzz"


def main() -> int:
    seconds = int(os.environ.get("FUZZ_SECONDS", "30"))
    debian.ensure({"clang": ("clang", "libclang-rt-14-dev")}, "fuzz")
    WORK.mkdir(parents=True, exist_ok=True)
    failed = False
    for tag, src, flags, fmt in [("double", GEN / "pmleg.c", [], "d"), ("float", GEN / "pmleg_f32.c", ["-DFUZZ_FLOAT"], "f")]:
        exe = WORK / f"fuzz-{tag}"
        subprocess.run(["clang", "-std=c99", "-O1", "-g", "-fsanitize=fuzzer,address,undefined",
                        "-fno-sanitize-recover=all", *flags, "-I", str(GEN), str(ROOT / "tests" / "c" / "fuzz.c"),
                        str(src), "-lm", "-o", str(exe)], check=True)
        corpus = WORK / f"corpus-{tag}"
        corpus.mkdir(exist_ok=True)
        for which in range(19):
            vals = [-0.28, 0.15, -0.1, 0.3, 0.8, -0.5, 2.0, -3.0, 4.0, 5.0, -3.0, 40.0]
            if which in (4, 5):
                vals[:3] = [0.0, 0.0, -0.5]
            if which in (6, 7):
                vals[:3] = [0.6, 0.6, 0.6]
            if which == 18:         # body_ik: a level body, each foot below its mount
                vals = [0.0, 0.0, 0.43, 0.0, 0.0, 0.0] + [c for x, y in ((0.25, 0.215), (0.25, -0.215),
                                                                          (-0.25, 0.215), (-0.25, -0.215))
                                                          for c in (x, y, 0.0)]
            (corpus / f"seed-{which}").write_bytes(bytes([which, 0]) + struct.pack(f"<{len(vals)}{fmt}", *vals))
        r = subprocess.run([str(exe), str(corpus), str(ROOT / "tests" / "fuzz_regressions"), f"-max_total_time={seconds}", "-print_final_stats=1",
                            f"-artifact_prefix={WORK}/crash-{tag}-"], capture_output=True, text=True)
        tail = [line for line in r.stderr.splitlines() if line.startswith(("stat::number_of_executed_units",
                                                                             "Done", "==", "SUMMARY"))]
        print(f"fuzz {tag}: exit {r.returncode}; " + "; ".join(tail[-3:]))
        if r.returncode != 0:
            print(r.stderr[-3000:])
            failed = True
    print("fuzz: no findings" if not failed else "fuzz: FINDINGS (see build/fuzz/crash-*)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
