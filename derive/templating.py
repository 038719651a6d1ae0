"""The templates' environment: one strict Jinja2 environment for every file that
comes from templates/ (the C, the package files, the MuJoCo models, DERIVATION.md),
its filters and globals, and what every banner says about the geometry."""

from __future__ import annotations

import functools
from pathlib import Path

from jinja2 import Environment, FileSystemLoader, StrictUndefined, pass_context

from .geometry import Geometry

ROOT = Path(__file__).resolve().parent.parent
TEMPLATES = ROOT / "templates"


def _via_pointer(blocks: list) -> list:
    """Blocks (c_printer.CBlock) that read the shared steps of a local struct, reading
    them through a pointer ``core`` instead."""
    return [b.via(b.fields, "core->") for b in blocks]


def _checked_by(blocks: list, kernel) -> list:
    """Blocks without the guards that ``kernel`` (run before them) checks already."""
    done = {b.guard for b in kernel.blocks if b.guard is not None}
    return [b for b in blocks if b.guard is None or b.guard not in done]


@pass_context
def _offsetof(context, fld: str) -> str:
    return f"offsetof({context['pfx']}_geometry, {fld})"


def signature(head: str, args: list, width: int = 110) -> str:
    """``head(arg, arg, ...)`` wrapped after ``width`` columns, continued under the first argument."""
    lines, line = [], head + "("
    for k, a in enumerate(args):
        piece = a + (", " if k + 1 < len(args) else ")")
        if len(line) + len(piece.rstrip()) > width and not line.endswith("("):
            lines.append(line.rstrip())
            line = " " * (len(head) + 1)
        line += piece
    return "\n".join(lines + [line])


@functools.lru_cache(maxsize=None)
def environment() -> Environment:
    """The templates' environment (strict: an undefined name is an error), one per
    process so that each template is compiled once for both builds."""
    env = Environment(loader=FileSystemLoader(str(TEMPLATES)), undefined=StrictUndefined,
                      trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters["via_pointer"] = _via_pointer
    env.filters["checked_by"] = _checked_by
    env.filters["dim"] = lambda d: f"[{d}]"
    env.filters["offsetof"] = _offsetof
    env.globals["signature"] = signature
    return env


def render(template: str, **ctx) -> str:
    """Render one template; no trailing blanks."""
    text = environment().get_template(template).render(**ctx)
    return "\n".join(line.rstrip() for line in text.split("\n"))


def _fmt_angles(a) -> str:
    return ", ".join(repr(float(v)).removesuffix(".0") if float(v).is_integer() else repr(float(v)) for v in a)


def geometry_context(g: Geometry) -> dict:
    """What the banners and headers say about the geometry."""
    return {"source": g.source, "sha256": g.sha256, "limb_angles": _fmt_angles(g.limb_angles_deg),
            "platform_angles": _fmt_angles(g.platform_angles_deg)}
