"""generated/DERIVATION.md: the derivation as LaTeX from the same expressions as the
code (derive/quantities.py), with the audit of the report's printed equations
(derive/report_equations.py)."""

from __future__ import annotations

import sympy as sp

from . import dynamics as dyn
from . import kinematics as kin
from . import quantities as qmod
from . import report_equations as rq
from . import templating
from .emit import NEWTON, SCALARS
from .model import Model


#: What the report's banner says of the geometry file, in a rendering for its layout
#: (layout_text): with_banner puts the file's own name and digest in their place.
_SOURCE, _SHA = "\x00geometry-source\x00", "\x00geometry-sha\x00" + "0" * 48


def layout_text(model: Model, figures: bool = True) -> str:
    """DERIVATION.md but for its banner's geometry file name and digest: the rest
    follows from the model's layout alone (derive/cache.py keeps it)."""
    return _render(model, figures, templating.geometry_context(model.geometry) | {"source": _SOURCE, "sha256": _SHA})


def with_banner(text: str, geometry) -> str:
    """layout_text's ``text`` naming the geometry file ``geometry`` came from."""
    return text.replace(_SOURCE, geometry.source).replace(_SHA[:16], geometry.sha256[:16])


def _render(model: Model, figures: bool, geometry: dict) -> str:
    groups = {key: [] for key, _ in qmod.SECTIONS}
    for q in qmod.quantities(model):
        small = isinstance(q.expr, sp.MatrixBase) or q.ops <= 240      # larger scalars: by structure
        q.latex = qmod.latex(q) if small else ""
        q.name_latex = sp.latex(sp.Symbol(q.name))
        free = sorted({str(s) for s in (q.expr.free_symbols if hasattr(q.expr, "free_symbols") else [])})
        q.built_from = ", ".join(f"`{s}`" for s in free[:14]) + (" ..." if len(free) > 14 else "")
        groups[q.section].append(q)
    audit = [e for which in ("kinematics", "velocity", "mass centres", "dynamics") for e in rq.audit(which=which)]
    G = dyn.constraints(kin.Kinematics(kin.Layout.of(model.geometry))).jacobian(dyn.Q)
    return templating.render("DERIVATION.md.jinja", geometry=geometry,
                             audit=audit, sections=qmod.SECTIONS, groups=groups, figures=figures,
                             newton=NEWTON | {"tol": SCALARS["double"]["newton_tol"]},
                             g_nonzero=sum(1 for v in G if not v.is_number),
                             mq_nonzero=sum(1 for v in dyn.generalised_inertia(
                                 qmod.energies(kin.Layout.of(model.geometry))) if v != 0))
