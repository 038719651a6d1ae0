/*
 * hand_velocity.c - hand-written C99 joint rates of the 3-RRS leg (default
 * layout), a benchmark baseline for the generated code.
 *
 * Loop equations (docs/conventions.md), in the limb-plane coordinates
 * r_i(x), z_i(x) of the spherical joint:
 *   f_i = A_i cos theta_i + B_i sin theta_i + C_i
 *       = -2 l1 r_i c_i + 2 l1 z_i s_i + r_i^2 + z_i^2 + l1^2 - l2^2 = 0,
 * c_i = cos theta_i, s_i = sin theta_i.  Partial derivatives:
 *   f_th  = E_i = -A_i s_i + B_i c_i = 2 l1 (r_i s_i + z_i c_i),
 *   f_r   = -2 l1 c_i + 2 r_i,          f_z  = 2 l1 s_i + 2 z_i,
 *   f_thth = 2 l1 (r_i c_i - z_i s_i),  f_thr = 2 l1 s_i,  f_thz = 2 l1 c_i,
 *   f_rr = f_zz = 2,  f_rz = 0.
 *
 * First order: d f_i/dt = E_i thetad_i + J_x,i . xd = 0, with
 * J_x,ik = df_i/dx_k = f_r dr_i/dx_k + f_z dz_i/dx_k (hand_fk's Jacobian,
 * shared through hand_limbs_eval), so J = -diag(E)^-1 J_x.
 *
 * Second order, fully analytic: d^2 f_i/dt^2 = 0 along x(t) with x' = xd,
 * x'' = xdd gives, with rd = r_i', zd = z_i', thd = thetad_i,
 *   E thdd + f_r r'' + f_z z''
 *     + f_thth thd^2 + 2 (f_thr rd + f_thz zd) thd + 2 rd^2 + 2 zd^2 = 0,
 * where r'' = dr_i/dx . xdd + ddr_i and z'' = dz_i/dx . xdd + ddz_i, ddr_i and
 * ddz_i being the second directional derivatives of r_i(x), z_i(x) along xd
 * (through psi_z(x), O7x(x), O7y(x); see hk_joints in hand_kinematics.c).
 * The xdd part is J xdd; the rest is
 *   (Jdot xd)_i = -(f_r ddr_i + f_z ddz_i + f_thth thd^2
 *                   + 2 (f_thr rd + f_thz zd) thd + 2 rd^2 + 2 zd^2) / E_i.
 *
 * No allocation, no global state, no recursion.
 */
#include "hand_velocity.h"

#include <math.h>
#include <stddef.h>

#define HV_SINGULAR_TOL 1e-4

static int hv_finite3(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

/*
 * Limb terms along xd (xd may be NULL) and E_i; HAND_E_SINGULAR if some
 * |E_i| <= 1e-4 sqrt(A_i^2 + B_i^2), with sqrt(A^2 + B^2) = 2 l1 sqrt(r^2 + z^2).
 */
static int hv_eval(const hand_geometry *g, const double x[3], const double xd[3],
                   hand_limbs *L, double E[3])
{
    int i;
    const int st = hand_limbs_eval(g, x, xd, L);

    if (st != HAND_OK) {
        return st;
    }
    for (i = 0; i < 3; ++i) {
        const double A = -2.0 * g->l1 * L->r[i];
        const double B = 2.0 * g->l1 * L->z[i];
        E[i] = -A * L->st[i] + B * L->ct[i];
        if (!(fabs(E[i]) > HV_SINGULAR_TOL * sqrt(A * A + B * B))) {
            return HAND_E_SINGULAR;
        }
    }
    return HAND_OK;
}

int hand_jacobian(const hand_geometry *g, const double x[3], double J[9])
{
    hand_limbs L;
    double E[3], Jt[9];
    int i, k, st;

    if (J == NULL) {
        return HAND_E_INPUT;
    }
    st = hv_eval(g, x, NULL, &L, E);
    if (st != HAND_OK) {
        return st;
    }
    for (i = 0; i < 3; ++i) {
        for (k = 0; k < 3; ++k) {
            Jt[3 * i + k] = -L.fx[i][k] / E[i];
        }
    }
    for (i = 0; i < 9; ++i) {
        if (!isfinite(Jt[i])) {
            return HAND_E_SINGULAR;
        }
    }
    for (i = 0; i < 9; ++i) {
        J[i] = Jt[i];
    }
    return HAND_OK;
}

int hand_limbs_rates(const hand_geometry *g, const double x[3], const double xd[3],
                     const double xdd[3], hand_limbs *L, double E[3], double J[3][3],
                     double thetad[3], double thetadd[3])
{
    int i, k, st;

    if (xd == NULL || xdd == NULL || L == NULL || E == NULL || J == NULL || thetad == NULL ||
        thetadd == NULL || !hv_finite3(xdd)) {
        return HAND_E_INPUT;
    }
    st = hv_eval(g, x, xd, L, E); /* checks g, x and xd */
    if (st != HAND_OK) {
        return st;
    }

    for (i = 0; i < 3; ++i) {
        const double l1 = g->l1;
        const double r = L->r[i], zi = L->z[i], c = L->ct[i], s = L->st[i];
        double rd = 0.0, zd = 0.0, jxd = 0.0, jxdd = 0.0, jdot_xd;

        for (k = 0; k < 3; ++k) {
            J[i][k] = -L->fx[i][k] / E[i];
            rd += L->dr[i][k] * xd[k];
            zd += L->dz[i][k] * xd[k];
            jxd += L->fx[i][k] * xd[k];
            jxdd += L->fx[i][k] * xdd[k];
        }
        thetad[i] = -jxd / E[i]; /* (J xd)_i */
        {
            const double f_thth = 2.0 * l1 * (r * c - zi * s);
            const double f_thr = 2.0 * l1 * s;
            const double f_thz = 2.0 * l1 * c;
            jdot_xd = -(L->fr[i] * L->ddr[i] + L->fz[i] * L->ddz[i] +
                        f_thth * thetad[i] * thetad[i] +
                        2.0 * (f_thr * rd + f_thz * zd) * thetad[i] + 2.0 * (rd * rd + zd * zd)) /
                      E[i];
        }
        thetadd[i] = -jxdd / E[i] + jdot_xd; /* (J xdd)_i + (Jdot xd)_i */
    }
    if (!hv_finite3(thetad) || !hv_finite3(thetadd)) {
        return HAND_E_SINGULAR;
    }
    return HAND_OK;
}

int hand_joint_rates(const hand_geometry *g, const double x[3], const double xd[3],
                     const double xdd[3], double thetad[3], double thetadd[3])
{
    hand_limbs L;
    double E[3], J[3][3], td[3], tdd[3];
    int i, st;

    if (thetad == NULL || thetadd == NULL) {
        return HAND_E_INPUT;
    }
    st = hand_limbs_rates(g, x, xd, xdd, &L, E, J, td, tdd);
    if (st != HAND_OK) {
        return st;
    }
    for (i = 0; i < 3; ++i) {
        thetad[i] = td[i];
        thetadd[i] = tdd[i];
    }
    return HAND_OK;
}
