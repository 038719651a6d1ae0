"""make generate: the one place that runs every emitter (the C, the CasADi functions,
the manifest, the package files, the MuJoCo models, the report and the figures) on
one model, verifies what they wrote and moves it into place (derive/staging.py)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from . import derivation_report, manifest, mjcf, package
from .c_source import render_c
from .casadi_builder import casadi_functions
from .forked import Forked
from .geometry import Geometry
from .model import KinematicModel, Model, build_model, c_functions, kinematic_model
from .staging import MARKER, Staging, check_replaceable, write


class VerificationError(RuntimeError):
    """The written files failed their verification; nothing was moved into place."""


def _report(model: Model, folder: Path, figures: bool) -> dict:
    """DERIVATION.md into ``folder`` (``figures``: it shows them); returns its seconds."""
    t = time.perf_counter()
    write(folder, {"DERIVATION.md": derivation_report.render(model, figures)})
    return {"seconds": {"report": time.perf_counter() - t}}


def _figures(model: Model | KinematicModel, folder: Path) -> dict:
    """The figures of merit and the figures (derive/plots.py) into ``folder``; returns
    the figures of merit and their seconds."""
    from . import plots          # matplotlib: imported in the process that draws
    t = time.perf_counter()
    merit = plots.figures(model, folder / "figures")
    write(folder, {"figures/summary.json": json.dumps(merit, indent=2) + "\n"})
    return {"merit": merit, "seconds": {"figures": time.perf_counter() - t}}


def generate(geometry: Geometry, out_dir: str | Path, figures: bool = True, verify=None, parallel: bool = True,
             robot=None) -> dict:
    """Derive, render and write everything for ``geometry`` into ``out_dir``.

    All files are first written to a fresh folder beside ``out_dir`` and, if
    ``verify`` is given, checked there (``verify(folder)`` returns whether every
    check passed); only when everything succeeded is the folder moved into place,
    so a failed generation or verification leaves ``out_dir`` exactly as it was.
    An existing ``out_dir`` must be empty or a previous output (it holds
    manifest.json): nothing else is ever replaced. With ``parallel``, the figures
    are drawn in a second process from the kinematics (kinematic_model) while the
    rest is derived, and the report is written in another while the C and CasADi
    are written and verified. The MuJoCo models (derive/mjcf.py): mujoco/leg.xml,
    and mujoco/robot.xml for ``robot`` (a derive.robot.Robot whose legs are
    ``geometry``); a geometry or robot they reject raises, and nothing is written.
    Returns the model, the functions, the figures of merit and the seconds of each
    part (``seconds``).
    """
    out_dir = Path(out_dir)
    check_replaceable(out_dir)
    t0 = time.perf_counter()
    first = kinematic_model(geometry)
    stage = Staging(out_dir)
    tmp = stage.path
    drawing = writing = None
    try:
        if parallel and figures:
            drawing = Forked(_figures, first, tmp)
        model = build_model(geometry, first)
        seconds = {"derivation": time.perf_counter() - t0}
        t = time.perf_counter()
        mujoco_files = mjcf.render(model, robot)
        seconds["mujoco"] = time.perf_counter() - t
        if parallel:
            writing = Forked(_report, model, tmp, figures)
        t = time.perf_counter()
        files = render_c(model, robot)
        files |= package.render(geometry)          # c/CMakeLists.txt, c/library.json
        files[MARKER] = manifest.render(model, robot)
        files |= mujoco_files
        write(tmp, files)
        if hasattr(verify, "prepare"):           # e.g. compile what it will check, meanwhile
            verify.prepare(tmp)
        cas = casadi_functions(model)
        (tmp / "casadi").mkdir(exist_ok=True)
        for name, f in sorted(cas.items()):
            f.save(str(tmp / "casadi" / f"{name}.casadi"))
        seconds["emission"] = time.perf_counter() - t
        if verify is not None:
            t = time.perf_counter()
            ok = verify(tmp)
            seconds["verification"] = time.perf_counter() - t
            if not ok:
                raise VerificationError("the generated code failed its verification (the FAILED lines above)")
        t = time.perf_counter()
        done = writing.wait() if writing else _report(model, tmp, figures)
        writing = None
        drawn = {"merit": None, "seconds": {}}
        if figures:
            drawn = drawing.wait() if drawing else _figures(model, tmp)
        drawing = None
        seconds |= done["seconds"] | drawn["seconds"]
        seconds["waited for report and figures" if parallel else "report and figures"] = time.perf_counter() - t
        merit = drawn["merit"]
        stage.commit()
    except BaseException:
        for second in (drawing, writing):         # they write into tmp: end them first
            if second is not None:
                second.stop()
        stage.discard()
        raise
    return {"model": model, "functions": c_functions(model), "merit": merit, "seconds": seconds}
