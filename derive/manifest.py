"""generated/manifest.json: the geometry, the struct's declaration
(geometry.PARAMETERS) and every function's signature (derive/api.py) with its cost,
so that a consumer (the tests' bindings, the firmware checks, the benchmark) needs
nothing else."""

from __future__ import annotations

import json
import math

import sympy as sp

from . import api
from .emit import NEWTON, SCALARS
from .geometry import PARAM_NAMES, PARAMETERS, UNITS
from .model import Model, c_functions


def render(model: Model, robot=None) -> str:
    """The text of manifest.json for ``model`` (and ``robot``, the robot file's, or None)."""
    import casadi
    g = model.geometry
    costs = {f.decl.name: f for f in c_functions(model)}

    def arg(a: api.Arg) -> dict:
        return {"name": a.name, "size": a.size, "optional": a.optional, "doc": a.doc, "type": a.type}

    def function(decl: api.Function) -> dict:
        f = costs.get(decl.name)
        return {"name": decl.name, "c": api.c_name(decl) if decl.c else None, "on": decl.on,
                "casadi": f"casadi/{decl.casadi}.casadi" if decl.casadi else None, "kind": decl.kind,
                "inputs": [arg(a) for a in decl.inputs], "outputs": [arg(a) for a in decl.outputs],
                "ops": f.ops if f else None, "per": ("iteration" if "iteration" in f.cost else "call") if f else None,
                "cost": f.cost if f else None, "derivation": decl.implements}

    data = {
        "generator": "pmleg",
        "geometry": {"source": g.source, "sha256": g.sha256,
                     "limb_angles_deg": list(g.limb_angles_deg),
                     "platform_angles_deg": list(g.platform_angles_deg),
                     "params": dict(zip(PARAM_NAMES, g.params())),
                     "units": UNITS},
        "struct": [{"field": prm.key, "size": prm.size, "entries": list(prm.names), "unit": prm.unit,
                    "runtime_rule": prm.rule.runtime} for prm in PARAMETERS],
        "robot_struct": [{"field": f, "type": t, "dims": list(d), "doc": doc} for f, t, d, doc in api.ROBOT_FIELDS],
        "robot": None if robot is None else {
            "source": robot.source, "legs": [m.name for m in robot.mounts],
            "mount": [list(m.position) for m in robot.mounts],
            "yaw": [math.radians(m.yaw_deg) for m in robot.mounts]},
        "statuses": {name: value for name, value, _ in api.STATUSES},
        "versions": {"sympy": sp.__version__, "casadi": casadi.__version__},
        "newton": NEWTON | {"tol": SCALARS["double"]["newton_tol"], "tol_float": SCALARS["float"]["newton_tol"]},
        "functions": [function(decl) for decl in api.FUNCTIONS],
    }
    return json.dumps(data, indent=2, sort_keys=False) + "\n"
