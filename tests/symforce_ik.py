"""SymForce's C++ code generation of the leg's closed-form IK: a baseline of `make bench`.

Run by tests/bench.py in the bench-only environment (build/bench-venv, from
tests/bench-requirements.lock), never in pmleg's pinned .venv:

    build/bench-venv/bin/python tests/symforce_ik.py OUT_DIR LIMB_DEG(3) PLATFORM_DEG(3)

writes OUT_DIR/sym/pmleg_sf_ik.h, the function template sym::PmlegSfIk<Scalar>(b, p,
l1, l2, x, theta*, phi*): the runtime lengths as arguments, the structural angles baked
in as numbers. The formulation is the same closed form as
tests/reference/casadi_kinematics.py, typed from docs/conventions.md in SymForce's
symbolic API (nothing of derive/ or generated/):

    (cos psi_z, sin psi_z) = sigma (Q, -P) / |(P, Q)|, O7x, O7y by the layout's pseudo-inverse,
    theta_i = atan2(B_i, A_i) + atan2(sqrt(Delta_i), -C_i) (elbow-out), wrapped to (-pi, pi],
    phi_i = atan2(-z_i - l1 sin theta_i, r_i - l1 cos theta_i).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import symforce

symforce.set_symbolic_api("symengine")
import symforce.symbolic as sf  # noqa: E402
from symforce import logic  # noqa: E402
from symforce.codegen import Codegen, CppConfig  # noqa: E402
from symforce.codegen.codegen_config import ZeroEpsilonBehavior  # noqa: E402


def layout(limb_deg, platform_deg):
    a, b = np.deg2rad(np.asarray(limb_deg, float)), np.deg2rad(np.asarray(platform_deg, float))
    e = np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)
    n = np.stack([-np.sin(a), np.cos(a), np.zeros(3)], axis=1)
    c = np.stack([np.cos(b), np.sin(b), np.zeros(3)], axis=1)
    w = np.array([np.sin(a[2] - a[1]), np.sin(a[0] - a[2]), np.sin(a[1] - a[0])])
    q0 = float(np.sum(w * np.cos(a - b)))
    if q0 == 0.0:
        raise ValueError("degenerate layout: Q(psi_x = psi_y = 0) = 0")
    return e, n, c, w, (1.0 if q0 > 0 else -1.0), np.linalg.pinv(n[:, :2])


def make_ik(limb_deg, platform_deg):
    e, n, c, w, sigma, pinv = layout(limb_deg, platform_deg)
    num = [[float(v) for v in row] for row in (*e, *n, *c)]
    E, N, Cc = [sf.V3(num[i]) for i in range(3)], [sf.V3(num[3 + i]) for i in range(3)], \
        [sf.V3(num[6 + i]) for i in range(3)]
    W, PINV = [float(v) for v in w], [[float(v) for v in row] for row in pinv]

    def pmleg_sf_ik(b: sf.Scalar, p: sf.Scalar, l1: sf.Scalar, l2: sf.Scalar, x: sf.V3):
        cx, sx, cy, sy = sf.cos(x[1]), sf.sin(x[1]), sf.cos(x[2]), sf.sin(x[2])
        rxy = sf.M33([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]) * sf.M33([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        Pn, Qn = [], []
        for i in range(3):
            a = rxy.T * N[i]
            Pn.append(a[0] * Cc[i][0] + a[1] * Cc[i][1])
            Qn.append(-a[0] * Cc[i][1] + a[1] * Cc[i][0])
        P = sum(W[i] * Pn[i] for i in range(3))
        Q = sum(W[i] * Qn[i] for i in range(3))
        h = sf.sqrt(P * P + Q * Q)
        cz, sz = sigma * Q / h, -sigma * P / h
        R = rxy * sf.M33([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        rhs = [-p * (Pn[i] * cz + Qn[i] * sz) for i in range(3)]
        O7 = sf.V3(sum(PINV[0][i] * rhs[i] for i in range(3)), sum(PINV[1][i] * rhs[i] for i in range(3)), x[0])
        theta, phi = [], []
        for i in range(3):
            S = O7 + p * (R * Cc[i])
            r = E[i].dot(S) - b
            zi = S[2]
            A, B, C = -2 * l1 * r, 2 * l1 * zi, r * r + zi * zi + l1 ** 2 - l2 ** 2
            t = sf.atan2(B, A, epsilon=0) + sf.atan2(sf.sqrt(A * A + B * B - C * C), -C, epsilon=0)
            phi.append(sf.atan2(-zi - l1 * sf.sin(t), r - l1 * sf.cos(t), epsilon=0))
            theta.append(t - 2 * sf.pi * logic.is_positive(t - sf.pi))     # (-pi, 2 pi] -> (-pi, pi]
        return sf.V3(theta), sf.V3(phi)

    return pmleg_sf_ik


def main(argv) -> int:
    out = Path(argv[1])
    limb, plat = [float(v) for v in argv[2:5]], [float(v) for v in argv[5:8]]
    config = CppConfig(zero_epsilon_behavior=ZeroEpsilonBehavior.ALLOW, use_maps_for_outputs=True)
    config.render_template_config.autoformat = False
    cg = Codegen.function(make_ik(limb, plat), config=config, name="pmleg_sf_ik", output_names=["theta", "phi"])
    paths = cg.generate_function(output_dir=out, skip_directory_nesting=True, namespace="sym")
    print(paths.generated_files[0] if paths.generated_files else out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
