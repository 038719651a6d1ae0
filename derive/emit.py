"""The declarations of the emission, each said once and read by the emitters; nothing
here computes.

* The builds (SCALARS: double and float, their names, files and tolerances) and the
  settings the C and the CasADi functions share (NEWTON, TYPE1_TOL; the type-2
  threshold is each build's dyn_tol).
* How the C is laid out: the levels of the shared kinematics (LEVELS) and how the
  functions use them (LEVEL_RUNS, ENTRIES, BY_POINTER, SEGMENTS, SHARED,
  INLINE_CHECKS, FLATTEN). derive/model.py plans the C from them, derive/c_source.py
  prints it.
* UnsupportedError: an expression an emitter has no counterpart for.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import dynamics as dyn


class UnsupportedError(TypeError):
    """An expression with no counterpart in the emitted code (C or CasADi): raised at
    generation time instead of printing ``// Not supported``."""


# --- the builds ------------------------------------------------------------------------
#: The two builds, one setting each: scalar type, name prefix, macro prefix, libm
#: suffix, files, and the tolerances that depend on the precision: Newton's step
#: (float steps cannot shrink below the rounding of x, ~1e-7) and the type-2 measure
#: of the dynamics (float carries ~1e-7 rounding in it).
SCALARS = {
    "double": {"S": "double", "pfx": "pmleg", "PFX": "PMLEG", "SFX": "", "header": "pmleg.h", "source": "pmleg.c",
               "newton_tol": 1e-12, "dyn_tol": 1e-10},
    "float": {"S": "float", "pfx": "pmlegf", "PFX": "PMLEGF", "SFX": "f", "header": "pmleg_f32.h",
              "source": "pmleg_f32.c", "newton_tol": 1e-5, "dyn_tol": 1e-5},
}
#: Newton's method of fk and foot_ik: at most maxit steps, each at most maxstep (rad,
#: or that fraction of l1 + l2 in z); the tolerance on the step is the build's.
NEWTON = {"maxit": 40, "maxstep": 0.1}
#: Type-1 threshold: |E_i| <= TYPE1_TOL sqrt(A_i^2 + B_i^2), i.e. sin(delta_i) <= TYPE1_TOL
#: with delta_i the angle at the actuator between the lower link and the line to S_i.
#: Type 2 (PMLEG_E_SINGULAR in the inverse dynamics): the unit-free measure
#: |det(J_x D)| / prod_i |row_i(J_x D)| (docs/velocity.md) at or below the build's dyn_tol.
TYPE1_TOL = 1e-4


# --- the layout of the C ---------------------------------------------------------------
@dataclass(frozen=True)


class Level:
    """A level of the shared kinematics: one static C function filling the struct
    with the steps its blocks compute (the blocks declare their level where the
    derivation builds them: Program.block(..., level=NAME)). ``store_early``: the
    level writes each field right after its statement instead of at its end."""

    name: str
    doc: str
    store_early: bool = False


#: The levels, in the order they run; a level reads only the levels before it.
#: store_early measured (callgrind, gcc -O2, x86-64): in dpose, terms and rates the
#: fields are computed among many intermediates, and storing them at once frees
#: their registers (per call: rates -20, dpose -22, terms -16 instructions); in pose,
#: angles and lagrange the stores at the end, which the compiler pairs, were cheaper
#: (+10, +5, +18).
LEVELS = (Level("pose", "Platform pose from the task coordinates: the plane constraints solved for psi_z, O7x, O7y"),
          Level("dpose", "Derivatives of the platform pose (u, v, O7x, O7y) in x", True),
          Level("foot", "The foot centre F and dF/dx"),
          Level("terms", "Limb terms at the pose: the loop equation coefficients A_i, B_i, C_i and Delta_i", True),
          Level("angles", "Cosines and sines of the joint angles (elbow-out) and E_i, after the limb terms"),
          Level("jacobian", "J_x = df/dx at the angles in the struct (theta held), after the terms level"),
          Level("rates", "cos(theta_i - phi_i), then the rates and accelerations of the generalised coordinates "
                         "along (xd, xdd)", True),
          Level("lagrange", "The Lagrange terms L_n at (q, qdot, qddot)"))
LEVEL_NAMES = tuple(lv.name for lv in LEVELS)
#: Functions whose own kernel runs in a helper that gets the struct by pointer (its
#: frame then does not add to the core levels' frames: the stack bound).
BY_POINTER = {"dynamics", "forward_dynamics"}
#: Static entry functions of the template: the input checks of their arguments (by the
#: declarations' names), the parameter checks and the core levels of the function they
#: are named after. A straight-line function with the same levels and parameters
#: enters through it instead of repeating them (a smaller library).
ENTRIES = {"dynamics": ("dynamics_prepare", ("x", "xd", "xdd", "f_foot"))}
#: Runs of core levels that one static function calls in order, pmleg_levels_<name>:
#: the entry of every function outside INLINE_CHECKS that calls all of them (and
#: sets no core field itself; the first run that fits), which then calls its other
#: levels after it (a smaller library: the calls are written once).
LEVEL_RUNS = {"jacobian": ("pose", "dpose", "terms", "angles", "jacobian"), "foot": ("pose", "dpose", "foot")}
#: Kernels evaluated by more than one C function: the blocks from each title on
#: (a prefix) are CSE'd apart from the ones before (the multipliers are a function
#: of their own, so that the torques' frame does not hold their temporaries).
SEGMENTS = {"dynamics": (("dynamics_lambda", dyn.MULTIPLIERS_ONLY),)}
#: Blocks that several functions compute alike (their title prefix): one static C
#: function each, which writes the steps that the callers read afterwards to an array
#: (the task-space inertia of pmleg_mass_matrix and pmleg_forward_dynamics).
SHARED = {"inertia": dyn.INERTIA}
#: Fields every caller of ``angles`` reads directly (the type-1 check).
LIMB_FIELDS = [f"{v}_{k}" for v in ("E", "R2") for k in (1, 2, 3)]
#: Fields the templates read besides the kernels (platform, singularity, dynamics, fk, foot).
TEMPLATE_FIELDS = ["O7x", "O7y"] + [f"{v}_{k}" for v in ("Delta", "L") for k in (1, 2, 3)] + \
    [f"F_{a}" for a in "xyz"]
#: Functions built for speed with their calls inlined where not -Os (the inverse
#: kinematics, the function called most often, takes its atan2 calls inline).
FLATTEN = {"ik"}
#: Functions that check the geometry fields they read inline (those of the control
#: tick, whose instruction counts `make bench` holds); the others call one checker,
#: pmleg_geometry_ok, with a mask of their fields (the inline check, twelve times
#: over, was a tenth of the library's size).
INLINE_CHECKS = {"ik", "jacobian", "joint_rates", "dynamics"}
