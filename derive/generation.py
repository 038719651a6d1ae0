"""make generate: the one place that runs every emitter (the C, the CasADi functions,
the manifest, the package files, the MuJoCo models, the report and the figures) on
one model, verifies what they wrote and moves it into place (derive/staging.py)."""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

from . import cache, derivation_report, manifest, mjcf, package
from . import kinematics as kin
from .c_source import render_c
from .casadi_builder import casadi_functions
from .forked import Forked
from .geometry import Geometry
from .model import KinematicModel, Model, build_model, c_functions, kinematic_model
from .staging import MARKER, Staging, check_replaceable, write


class VerificationError(RuntimeError):
    """The written files failed their verification; nothing was moved into place."""


def write_casadi(model: Model, folder: Path) -> None:
    """The CasADi functions (derive/casadi_builder.py) into ``folder`` as <name>.casadi:
    built and serialised, or their files as built before for the layout (derive/cache.py)."""
    layout = kin.Layout.of(model.geometry)
    folder.mkdir(exist_ok=True)
    files = cache.load("casadi", layout)
    if files is None:
        for name, f in sorted(casadi_functions(model).items()):
            f.save(str(folder / f"{name}.casadi"))
        cache.store("casadi", layout, {p.name: p.read_bytes() for p in sorted(folder.glob("*.casadi"))})
        return
    for name, data in files.items():
        (folder / name).write_bytes(data)


def _report(model: Model, folder: Path, figures: bool) -> dict:
    """DERIVATION.md into ``folder`` (``figures``: it shows them), its layout's text
    rendered or as rendered before (derive/cache.py); returns its seconds."""
    t = time.perf_counter()
    layout = kin.Layout.of(model.geometry)
    text = cache.load("report", layout, figures)
    if text is None:
        text = derivation_report.layout_text(model, figures)
        cache.store("report", layout, text, figures)
    write(folder, {"DERIVATION.md": derivation_report.with_banner(text, model.geometry)})
    return {"seconds": {"report": time.perf_counter() - t}}


def _derived(geometry: Geometry) -> tuple[KinematicModel, Model] | None:
    """(kinematic_model, build_model) of ``geometry`` from the derivation cache (the
    programs and plan of its layout, derived before), its workspace checked; None if
    its layout is not there."""
    hit = cache.load("model", kin.Layout.of(geometry))
    if hit is None:
        return None
    first, model = hit
    kin.check_workspace(geometry, first.kinematics)
    return replace(first, geometry=geometry), replace(model, geometry=geometry)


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
    part (``seconds``), and whether the layout's derivation came from the cache
    (``cached``: derive/cache.py).
    """
    out_dir = Path(out_dir)
    check_replaceable(out_dir)
    t0 = time.perf_counter()
    hit = _derived(geometry)         # derived before for this layout (derive/cache.py)
    first = hit[0] if hit else kinematic_model(geometry)
    stage = Staging(out_dir)
    tmp = stage.path
    drawing = writing = None
    try:
        if parallel and figures:
            drawing = Forked(_figures, first, tmp)
        model = hit[1] if hit else build_model(geometry, first)
        if not hit:
            cache.store("model", kin.Layout.of(geometry), (first, model))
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
        write_casadi(model, tmp / "casadi")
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
    return {"model": model, "functions": c_functions(model), "merit": merit, "seconds": seconds,
            "cached": hit is not None}
