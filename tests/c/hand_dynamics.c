/*
 * hand_dynamics.c - hand-written C99 inverse dynamics of the 3-RRS leg
 * (default layout), a benchmark baseline for the generated code.
 *
 * Method: reduced coordinates x = (z, psi_x, psi_y), Kane's equations with
 * analytic partial velocities.  For every body the generalised force in x is
 *   Q_x,k = m (a_G + g z) . dG/dx_k + (rotational term),
 * with a_G = sum_k dG/dx_k xdd_k + G'' (G'' the second directional derivative
 * of G along xd), and tau solves J^T tau = Q_x - Jf^T f_foot by Cramer's rule.
 * Everything comes from one hand_limbs_rates pass (theta_i, r_i, z_i, their
 * gradients and second directional derivatives, J, thetad, thetadd).
 *
 * Limbs, in the plane coordinates (radial rho, vertical z) of limb i, with
 * c = cos theta_i, s = sin theta_i, t = (-s, -c) = d/dtheta (c, -s):
 *   lower link: G = (b + d1 c, -d1 s), a pendulum about a fixed axis, so
 *     its Kane force along theta_i is q = (m1 d1^2 + i1) thdd - m1 g d1 c.
 *   upper link: S_i - O_ij = (r_i - l1 c, z_i + l1 s) = l2 (cphi, -sphi)
 *     gives cphi, sphi without trig; with tphi = (-sphi, -cphi),
 *       phid  = tphi . (r' + l1 s thd, z' + l1 c thd) / l2,
 *       phidd = tphi . (r'' + l1 (c thd^2 + s thdd), z'' + l1 (c thdd - s thd^2)) / l2,
 *       dphi/dx_k = tphi . (dr_k + l1 s J_ik, dz_k + l1 c J_ik) / l2,
 *     (r' = dr . xd, r'' = dr . xdd + ddr, same for z), and
 *       G = O_ij + d2 (cphi, -sphi),  dG/dx_k = l1 t J_ik + d2 tphi dphi/dx_k,
 *       a_G = l1 (thdd t - thd^2 (c, -s)) + d2 (phidd tphi - phid^2 (cphi, -sphi)).
 *   e_i is constant, so the dot products are taken in the plane.
 *
 * Platform: R = Rx(psi_x) Ry(psi_y) Rz(psi_z), third column
 *   w3 = R (0,0,1) = (sy, -sx cy, cx cy)  (independent of psi_z);
 *   O7 = (S_1 + S_2 + S_3) / 3 and, since n_i . S_i = 0, S_i = (b + r_i) e_i + z_i z,
 *   so dO7/dx_k = sum_i (dr_ik e_i + dz_ik z) / 3 and O7'' = sum_i (ddr_i e_i + ddz_i z) / 3
 *   (sum_i e_i = 0);  G = O7 + dp w3,  F = O7 - leg w3.
 *   psi_z = atan(N / D), N = -sx sy, D = cx + cy (as hand_kinematics.c), so
 *   cos psi_z = |D| / sqrt(N^2 + D^2), sin psi_z = sgn(D) N / sqrt(N^2 + D^2).
 *   Body angular velocity of the XYZ Euler angles (a, b, c) = (psi_x, psi_y, psi_z):
 *     w_b = a' p1 + b' p2 + c' e3,  p1 = (cb cc, -cb sc, sb),  p2 = (sc, cc, 0),
 *   c' = dpsi_z/dx . xd, so the partial angular velocities are
 *     dw_b/dxd = (0,  p1 + dpsi_z/dpsi_x e3,  p2 + dpsi_z/dpsi_y e3),
 *   and alpha_b = a'' p1 + b'' p2 + c'' e3 + a' p1' + b' p2',
 *     p1' = (-sb cc b' - cb sc c', sb sc b' - cb cc c', cb b'),  p2' = (cc c', -sc c', 0),
 *   c'' = dpsi_z/dx . xdd + (second directional derivative of psi_z along xd).
 *   Rotational Kane term: (I alpha_b + w_b x I w_b) . dw_b/dxd_k.
 *
 * Elementary functions: hand_limbs_eval's 16 (sin/cos psi_x, psi_y; atan,
 * sin, cos psi_z; 3 atan, 3 sin, 3 cos theta_i) and 3 sqrt, the type-1 test's
 * 3 sqrt, plus here sin/cos psi_x, psi_y (4) and 1 sqrt: 20 trig, 7 sqrt per
 * call (gcc -O2 fuses the sin/cos pairs: 8 sincos + 4 atan libm calls, sqrt
 * inline).  psi_x, psi_y and psi_z trig is recomputed here rather than shared
 * with hk_joints, to leave hand_kinematics.c untouched.
 *
 * No allocation, no global state, no recursion.
 */
#include "hand_dynamics.h"

#include <math.h>
#include <stddef.h>

#define HD_SQRT3_2 0.86602540378443864676 /* sin 120 deg = -sin 240 deg */

/* cos and sin of alpha_i = 0, 120, 240 degrees. */
#define HD_CA(i) ((i) == 0 ? 1.0 : -0.5)
#define HD_SA(i) ((i) == 0 ? 0.0 : ((i) == 1 ? HD_SQRT3_2 : -HD_SQRT3_2))

static int hd_finite3(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

static int hd_masses_ok(const hand_masses *m)
{
    return m != NULL && isfinite(m->m1) && isfinite(m->m2) && isfinite(m->mp) &&
           isfinite(m->d1) && isfinite(m->d2) && isfinite(m->dp) && isfinite(m->i1) &&
           isfinite(m->i2) && hd_finite3(m->ip) && isfinite(m->g);
}

static double hd_dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Determinant of the 3x3 matrix with columns c0, c1, c2. */
static double hd_det_cols(const double c0[3], const double c1[3], const double c2[3])
{
    return c0[0] * (c1[1] * c2[2] - c1[2] * c2[1]) - c1[0] * (c0[1] * c2[2] - c0[2] * c2[1]) +
           c2[0] * (c0[1] * c1[2] - c0[2] * c1[1]);
}

int hand_inverse_dynamics(const hand_geometry *g, const hand_masses *m, const double x[3],
                          const double xd[3], const double xdd[3], const double f_foot[3],
                          double tau[3])
{
    hand_limbs L;
    double E[3], J[3][3], thd[3], thdd[3];
    double Q[3] = {0.0, 0.0, 0.0};
    double dO7[3][3], ddO7[3];
    double tout[3];
    int i, k, c, st;

    if (g == NULL || !hd_masses_ok(m) || x == NULL || xd == NULL || xdd == NULL ||
        f_foot == NULL || tau == NULL || !hd_finite3(f_foot)) {
        return HAND_E_INPUT;
    }
    st = hand_limbs_rates(g, x, xd, xdd, &L, E, J, thd, thdd); /* checks g, x, xd, xdd */
    if (st != HAND_OK) {
        return st;
    }

    /* ---- Limbs ------------------------------------------------------------ */
    for (i = 0; i < 3; ++i) {
        const double l1 = g->l1, l2 = g->l2;
        const double cs = L.ct[i], sn = L.st[i];
        const double cp = (L.r[i] - l1 * cs) / l2;
        const double sp = -(L.z[i] + l1 * sn) / l2;
        const double w = thd[i], wd = thdd[i];
        double rd = 0.0, zd = 0.0, rdd = L.ddr[i], zdd = L.ddz[i];
        double phid, phidd, ar, az, q_th, q_ph, dphi[3];

        for (k = 0; k < 3; ++k) {
            rd += L.dr[i][k] * xd[k];
            zd += L.dz[i][k] * xd[k];
            rdd += L.dr[i][k] * xdd[k];
            zdd += L.dz[i][k] * xdd[k];
            dphi[k] = (-sp * (L.dr[i][k] + l1 * sn * J[i][k]) -
                       cp * (L.dz[i][k] + l1 * cs * J[i][k])) / l2;
        }
        phid = (-sp * (rd + l1 * sn * w) - cp * (zd + l1 * cs * w)) / l2;
        phidd = (-sp * (rdd + l1 * (cs * w * w + sn * wd)) -
                 cp * (zdd + l1 * (cs * wd - sn * w * w))) / l2;

        /* Upper-link COM acceleration plus g z, in plane coordinates. */
        ar = l1 * (-sn * wd - cs * w * w) + m->d2 * (-sp * phidd - cp * phid * phid);
        az = l1 * (-cs * wd + sn * w * w) + m->d2 * (-cp * phidd + sp * phid * phid) + m->g;

        /* Kane forces along theta_i (lower link + upper link via the elbow) and phi_i. */
        q_th = (m->m1 * m->d1 * m->d1 + m->i1) * wd - m->m1 * m->g * m->d1 * cs +
               m->m2 * l1 * (-sn * ar - cs * az);
        q_ph = m->m2 * m->d2 * (-sp * ar - cp * az) + m->i2 * phidd;

        for (k = 0; k < 3; ++k) {
            Q[k] += q_th * J[i][k] + q_ph * dphi[k];
        }
    }

    /* ---- Platform centre O7 from the limb plane coordinates ---------------- */
    for (c = 0; c < 3; ++c) {
        ddO7[c] = 0.0;
        for (k = 0; k < 3; ++k) {
            dO7[k][c] = 0.0;
        }
    }
    for (i = 0; i < 3; ++i) {
        const double ca = HD_CA(i), sa = HD_SA(i);
        for (k = 0; k < 3; ++k) {
            dO7[k][0] += ca * L.dr[i][k];
            dO7[k][1] += sa * L.dr[i][k];
            dO7[k][2] += L.dz[i][k];
        }
        ddO7[0] += ca * L.ddr[i];
        ddO7[1] += sa * L.ddr[i];
        ddO7[2] += L.ddz[i];
    }
    for (c = 0; c < 3; ++c) {
        ddO7[c] /= 3.0;
        for (k = 0; k < 3; ++k) {
            dO7[k][c] /= 3.0;
        }
    }

    /* ---- Platform orientation ------------------------------------------------ */
    {
        const double sx = sin(x[1]), cx = cos(x[1]);
        const double sy = sin(x[2]), cy = cos(x[2]);
        const double wx = xd[1], wy = xd[2];
        const double wxx = wx * wx, wyy = wy * wy, wxy = wx * wy;

        /* psi_z = atan(N / D) and its derivatives (as hk_joints). */
        const double Nz = -sx * sy, Dz = cx + cy;
        const double den = Nz * Nz + Dz * Dz;
        const double hyp = sqrt(den);
        const double cz = fabs(Dz) / hyp;
        const double sz = (Dz >= 0.0 ? Nz : -Nz) / hyp;
        const double pz1 = (-cx * sy * Dz + Nz * sx) / den; /* dpsi_z/dpsi_x */
        const double pz2 = (-sx * cy * Dz + Nz * sy) / den; /* dpsi_z/dpsi_y */
        const double Nd = -cx * sy * wx - sx * cy * wy;
        const double Dd = -sx * wx - sy * wy;
        const double Ndd = sx * sy * (wxx + wyy) - 2.0 * cx * cy * wxy;
        const double Ddd = -cx * wxx - cy * wyy;
        const double pzd = pz1 * wx + pz2 * wy;
        const double pzdd = pz1 * xdd[1] + pz2 * xdd[2] +
                            ((Ndd * Dz - Nz * Ddd) - pzd * (2.0 * Nz * Nd + 2.0 * Dz * Dd)) / den;

        /* Gradient (k = 1, 2; d/dz = 0) and second directional derivative of
         * w3 = R e3 = (sy, -sx cy, cx cy); w3 itself is not needed. */
        const double dw3[3][3] = {{0.0, 0.0, 0.0}, {0.0, -cx * cy, -sx * cy}, {cy, sx * sy, -cx * sy}};
        const double ddw3[3] = {-sy * wyy, sx * cy * (wxx + wyy) + 2.0 * cx * sy * wxy,
                                -cx * cy * (wxx + wyy) + 2.0 * sx * sy * wxy};

        /* Body angular velocity, its partials and the angular acceleration. */
        const double p1[3] = {cy * cz, -cy * sz, sy};
        const double p2[3] = {sz, cz, 0.0};
        const double P[3][3] = {{0.0, 0.0, 0.0}, {p1[0], p1[1], p1[2] + pz1}, {p2[0], p2[1], pz2}};
        double wb[3], ab[3], Iw[3], M[3], dG[3][3], aG[3], Jf[3][3];

        for (c = 0; c < 3; ++c) {
            wb[c] = wx * p1[c] + wy * p2[c];
            ab[c] = xdd[1] * p1[c] + xdd[2] * p2[c];
        }
        wb[2] += pzd;
        ab[0] += wx * (-sy * cz * wy - cy * sz * pzd) + wy * cz * pzd;
        ab[1] += wx * (sy * sz * wy - cy * cz * pzd) - wy * sz * pzd;
        ab[2] += wx * cy * wy + pzdd;

        for (c = 0; c < 3; ++c) {
            Iw[c] = m->ip[c] * wb[c];
        }
        M[0] = m->ip[0] * ab[0] + wb[1] * Iw[2] - wb[2] * Iw[1];
        M[1] = m->ip[1] * ab[1] + wb[2] * Iw[0] - wb[0] * Iw[2];
        M[2] = m->ip[2] * ab[2] + wb[0] * Iw[1] - wb[1] * Iw[0];

        /* Platform COM G = O7 + dp w3 and foot F = O7 - leg w3. */
        for (c = 0; c < 3; ++c) {
            aG[c] = ddO7[c] + m->dp * ddw3[c];
            for (k = 0; k < 3; ++k) {
                dG[k][c] = dO7[k][c] + m->dp * dw3[k][c];
                Jf[k][c] = dO7[k][c] - g->leg * dw3[k][c];
            }
        }
        for (c = 0; c < 3; ++c) {
            for (k = 0; k < 3; ++k) {
                aG[c] += dG[k][c] * xdd[k];
            }
        }
        aG[2] += m->g;

        for (k = 0; k < 3; ++k) {
            Q[k] += m->mp * hd_dot3(aG, dG[k]) + hd_dot3(M, P[k]) - hd_dot3(f_foot, Jf[k]);
        }
    }

    /* ---- J^T tau = Q - Jf^T f by Cramer's rule (columns of J^T = rows of J) -- */
    {
        const double det = hd_det_cols(J[0], J[1], J[2]);
        if (!isfinite(det) || !(fabs(det) > 0.0)) {
            return HAND_E_SINGULAR;
        }
        tout[0] = hd_det_cols(Q, J[1], J[2]) / det;
        tout[1] = hd_det_cols(J[0], Q, J[2]) / det;
        tout[2] = hd_det_cols(J[0], J[1], Q) / det;
    }
    if (!hd_finite3(tout)) {
        return HAND_E_SINGULAR;
    }
    for (i = 0; i < 3; ++i) {
        tau[i] = tout[i];
    }
    return HAND_OK;
}
