/*
 * hand_kinematics.c - hand-written C99 kinematics of the 3-RRS leg (default
 * layout: alpha_i = beta_i = 0, 120, 240 degrees), a benchmark baseline for
 * the generated code.  Typed from the report's closed forms, corrected to the
 * frames of docs/conventions.md.
 *
 * Equations (conventions.md names):
 *
 *   parasitic motion (default layout, from n_i . S_i = 0):
 *     psi_z = atan(-sin psi_x sin psi_y / (cos psi_x + cos psi_y))
 *     R = Rx(psi_x) Ry(psi_y) Rz(psi_z),  u, v = first two columns of R
 *     O7x = p (u_x - v_y) / 2,  O7y = -p u_y,  O7z = z
 *   spherical joints:  S_i = O7 + p (cos beta_i u + sin beta_i v)
 *   limb terms: r_i = e_i . S_i - b,  z_i = S_i . z,
 *     A_i = -2 l1 r_i,  B_i = 2 l1 z_i,  C_i = r_i^2 + z_i^2 + l1^2 - l2^2,
 *     Delta_i = A_i^2 + B_i^2 - C_i^2
 *   loop equation: f_i = A_i cos theta_i + B_i sin theta_i + C_i = 0
 *   IK, half-angle t = tan(theta_i / 2):  (C - A) t^2 + 2 B t + (C + A) = 0,
 *     elbow-out root  t = (-B - sqrt(Delta)) / (C - A)
 *                       = (C + A) / (-B + sqrt(Delta))
 *     (identical to atan2(B, A) + atan2(sqrt(Delta), -C); for z_i < 0 it puts
 *     the elbow on the far side of the line O_0i S_i from the central axis)
 *   phi_i = atan2((-z_i - l1 sin theta_i) / l2, (r_i - l1 cos theta_i) / l2)
 *
 * No allocation, no global state, no recursion.
 */
#include "hand_kinematics.h"

#include <math.h>
#include <stddef.h>

#define HK_PI 3.14159265358979323846
#define HK_HALF_PI 1.57079632679489661923
#define HK_SQRT3_2 0.86602540378443864676 /* sin 120 deg = -sin 240 deg */

#define HK_FK_MAX_ITER 20
#define HK_FK_TOL 1e-12

/* cos and sin of alpha_i = beta_i = 0, 120, 240 degrees. */
#define HK_CA(i) ((i) == 0 ? 1.0 : -0.5)
#define HK_SA(i) ((i) == 0 ? 0.0 : ((i) == 1 ? HK_SQRT3_2 : -HK_SQRT3_2))

/* Wrap an angle to (-pi, pi]. */
static double hk_wrap(double a)
{
    while (a > HK_PI) {
        a -= 2.0 * HK_PI;
    }
    while (a <= -HK_PI) {
        a += 2.0 * HK_PI;
    }
    return a;
}

static int hk_geometry_ok(const hand_geometry *g)
{
    return g != NULL && isfinite(g->b) && isfinite(g->p) && isfinite(g->l1) &&
           isfinite(g->l2) && isfinite(g->leg) && g->l1 > 0.0 && g->l2 > 0.0;
}

static int hk_finite3(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

/*
 * Spherical joint positions S[i] = S_i at task point x = (z, psi_x, psi_y)
 * and, if dS != NULL, their derivatives dS[i][k] = dS_i / dx_k.
 *
 * With a1, a2 the first two columns of Rx Ry,
 *   a1 = (cos psi_y, sin psi_x sin psi_y, -cos psi_x sin psi_y),
 *   a2 = (0, cos psi_x, sin psi_x),
 * the columns of R = (Rx Ry) Rz are
 *   u =  cos psi_z a1 + sin psi_z a2,   v = -sin psi_z a1 + cos psi_z a2,
 * so du/dpsi_z = v and dv/dpsi_z = -u.  With psi_z = atan(N / D),
 * N = -sin psi_x sin psi_y, D = cos psi_x + cos psi_y:
 *   dpsi_z/dpsi_k = (dN/dpsi_k D - N dD/dpsi_k) / (N^2 + D^2).
 *
 * If xd != NULL and ddS != NULL, also ddS[i] = d^2/dt^2 S_i(x + xd t) at t = 0,
 * the second directional derivative of S_i along xd (used by hand_velocity.c
 * for Jdot).  With w = (xd[1], xd[2]) and ' = d/dt along the line (z enters
 * S linearly, so only psi_x, psi_y contribute):
 *   a1'' = (-cy wy^2, -sx sy (wx^2 + wy^2) + 2 cx cy wx wy,
 *            cx sy (wx^2 + wy^2) + 2 sx cy wx wy),
 *   a2'' = (0, -cx wx^2, -sx wx^2),
 *   N''  = sx sy (wx^2 + wy^2) - 2 cx cy wx wy,  D'' = -cx wx^2 - cy wy^2,
 *   psi_z'' = ((N'' D - N D'') - psi_z' (2 N N' + 2 D D')) / (N^2 + D^2),
 *   u'' =  cz a1'' + sz a2'' + 2 psi_z' (-sz a1' + cz a2') - psi_z'^2 u + psi_z'' v,
 *   v'' = -sz a1'' + cz a2'' - 2 psi_z' ( cz a1' + sz a2') - psi_z'^2 v - psi_z'' u,
 *   O7'' = (p (u_x'' - v_y'') / 2, -p u_y'', 0),  S_i'' = O7'' + p (cos beta_i u'' + sin beta_i v'').
 */
static void hk_joints(const hand_geometry *g, const double x[3], double S[3][3],
                      double dS[3][3][3], const double xd[3], double ddS[3][3])
{
    const double sx = sin(x[1]), cx = cos(x[1]);
    const double sy = sin(x[2]), cy = cos(x[2]);

    /* psi_z, the parasitic rotation. */
    const double Nz = -sx * sy;
    const double Dz = cx + cy;
    const double psi_z = atan(Nz / Dz);
    const double sz = sin(psi_z), cz = cos(psi_z);

    const double a1[3] = {cy, sx * sy, -cx * sy};
    const double a2[3] = {0.0, cx, sx};
    double u[3], v[3], o7[3];
    int i, k, c;

    for (c = 0; c < 3; ++c) {
        u[c] = cz * a1[c] + sz * a2[c];
        v[c] = -sz * a1[c] + cz * a2[c];
    }

    /* Platform centre O7 = (p (u_x - v_y) / 2, -p u_y, z). */
    o7[0] = 0.5 * g->p * (u[0] - v[1]);
    o7[1] = -g->p * u[1];
    o7[2] = x[0];

    for (i = 0; i < 3; ++i) {
        for (c = 0; c < 3; ++c) {
            S[i][c] = o7[c] + g->p * (HK_CA(i) * u[c] + HK_SA(i) * v[c]);
        }
    }

    if (dS != NULL) {
        /* Derivatives of a1, a2 with respect to psi_x (k = 1), psi_y (k = 2). */
        const double da1[2][3] = {{0.0, cx * sy, sx * sy}, {-sy, sx * cy, -cx * cy}};
        const double da2[2][3] = {{0.0, -sx, cx}, {0.0, 0.0, 0.0}};
        const double dN[2] = {-cx * sy, -sx * cy};
        const double dD[2] = {-sx, -sy};
        const double den = Nz * Nz + Dz * Dz;

        for (i = 0; i < 3; ++i) {
            /* dS_i/dz = (0, 0, 1). */
            dS[i][0][0] = 0.0;
            dS[i][0][1] = 0.0;
            dS[i][0][2] = 1.0;
        }
        for (k = 0; k < 2; ++k) {
            const double dpsi_z = (dN[k] * Dz - Nz * dD[k]) / den;
            double du[3], dv[3], do7[3];
            for (c = 0; c < 3; ++c) {
                du[c] = cz * da1[k][c] + sz * da2[k][c] + dpsi_z * v[c];
                dv[c] = -sz * da1[k][c] + cz * da2[k][c] - dpsi_z * u[c];
            }
            do7[0] = 0.5 * g->p * (du[0] - dv[1]);
            do7[1] = -g->p * du[1];
            do7[2] = 0.0;
            for (i = 0; i < 3; ++i) {
                for (c = 0; c < 3; ++c) {
                    dS[i][k + 1][c] =
                        do7[c] + g->p * (HK_CA(i) * du[c] + HK_SA(i) * dv[c]);
                }
            }
        }
    }

    if (xd != NULL && ddS != NULL) {
        const double wx = xd[1], wy = xd[2];
        const double wxx = wx * wx, wyy = wy * wy, wxy = wx * wy;
        /* First and second directional derivatives of a1, a2, N, D. */
        const double a1d[3] = {-sy * wy, cx * sy * wx + sx * cy * wy, sx * sy * wx - cx * cy * wy};
        const double a2d[3] = {0.0, -sx * wx, cx * wx};
        const double a1dd[3] = {-cy * wyy, -sx * sy * (wxx + wyy) + 2.0 * cx * cy * wxy,
                                cx * sy * (wxx + wyy) + 2.0 * sx * cy * wxy};
        const double a2dd[3] = {0.0, -cx * wxx, -sx * wxx};
        const double Nd = -cx * sy * wx - sx * cy * wy;
        const double Dd = -sx * wx - sy * wy;
        const double Ndd = sx * sy * (wxx + wyy) - 2.0 * cx * cy * wxy;
        const double Ddd = -cx * wxx - cy * wyy;
        const double den = Nz * Nz + Dz * Dz;
        const double pzd = (Nd * Dz - Nz * Dd) / den;
        const double pzdd = ((Ndd * Dz - Nz * Ddd) - pzd * (2.0 * Nz * Nd + 2.0 * Dz * Dd)) / den;
        double udd[3], vdd[3], o7dd[3];

        for (c = 0; c < 3; ++c) {
            udd[c] = cz * a1dd[c] + sz * a2dd[c] + 2.0 * pzd * (-sz * a1d[c] + cz * a2d[c]) -
                     pzd * pzd * u[c] + pzdd * v[c];
            vdd[c] = -sz * a1dd[c] + cz * a2dd[c] - 2.0 * pzd * (cz * a1d[c] + sz * a2d[c]) -
                     pzd * pzd * v[c] - pzdd * u[c];
        }
        o7dd[0] = 0.5 * g->p * (udd[0] - vdd[1]);
        o7dd[1] = -g->p * udd[1];
        o7dd[2] = 0.0;
        for (i = 0; i < 3; ++i) {
            for (c = 0; c < 3; ++c) {
                ddS[i][c] = o7dd[c] + g->p * (HK_CA(i) * udd[c] + HK_SA(i) * vdd[c]);
            }
        }
    }
}

/*
 * Elbow-out angles of one limb from its plane coordinates (r_i, z_i):
 * th = theta_i and, if ph != NULL, *ph = phi_i.  HAND_E_UNREACHABLE if
 * Delta_i < 0 or a result is not finite (outputs then unspecified).
 */
static int hk_ik_limb(const hand_geometry *g, double r, double zi, double *th, double *ph)
{
    const double A = -2.0 * g->l1 * r;
    const double B = 2.0 * g->l1 * zi;
    const double C = r * r + zi * zi + g->l1 * g->l1 - g->l2 * g->l2;
    const double Delta = A * A + B * B - C * C;
    double sq, den1, den2, t;

    if (!(Delta >= 0.0)) {
        return HAND_E_UNREACHABLE;
    }
    sq = sqrt(Delta);

    /* Elbow-out root of (C - A) t^2 + 2 B t + (C + A) = 0, in whichever
     * of its two equivalent forms has the larger denominator. */
    den1 = C - A;
    den2 = -B + sq;
    if (fabs(den1) >= fabs(den2)) {
        t = (-B - sq) / den1;
    } else {
        t = (C + A) / den2;
    }
    *th = hk_wrap(2.0 * atan(t));
    if (!isfinite(*th)) {
        return HAND_E_UNREACHABLE;
    }
    if (ph != NULL) {
        *ph = hk_wrap(atan2((-zi - g->l1 * sin(*th)) / g->l2,
                            (r - g->l1 * cos(*th)) / g->l2));
        if (!isfinite(*ph)) {
            return HAND_E_UNREACHABLE;
        }
    }
    return HAND_OK;
}

/*
 * Limb plane coordinates at x: L->r[i], L->z[i], their gradients
 * L->dr[i][k], L->dz[i][k] and, if xd != NULL, their second directional
 * derivatives L->ddr[i], L->ddz[i] along xd (else 0).
 */
static void hk_coords(const hand_geometry *g, const double x[3], const double xd[3],
                      hand_limbs *L)
{
    double S[3][3];
    double dS[3][3][3];
    double ddS[3][3];
    int i, k;

    hk_joints(g, x, S, dS, xd, ddS);

    for (i = 0; i < 3; ++i) {
        L->r[i] = HK_CA(i) * S[i][0] + HK_SA(i) * S[i][1] - g->b;
        L->z[i] = S[i][2];
        for (k = 0; k < 3; ++k) {
            L->dr[i][k] = HK_CA(i) * dS[i][k][0] + HK_SA(i) * dS[i][k][1];
            L->dz[i][k] = dS[i][k][2];
        }
        if (xd != NULL) {
            L->ddr[i] = HK_CA(i) * ddS[i][0] + HK_SA(i) * ddS[i][1];
            L->ddz[i] = ddS[i][2];
        } else {
            L->ddr[i] = 0.0;
            L->ddz[i] = 0.0;
        }
    }
}

/*
 * df_i/dr_i, df_i/dz_i and the Jacobian fx[i][k] = df_i/dx_k at fixed theta
 * (L->ct, L->st), by the chain rule
 *   df_i/dx_k = df_i/dr_i dr_i/dx_k + df_i/dz_i dz_i/dx_k,
 *   df_i/dr_i = -2 l1 cos theta_i + 2 r_i,  df_i/dz_i = 2 l1 sin theta_i + 2 z_i.
 */
static void hk_fx(const hand_geometry *g, hand_limbs *L)
{
    int i, k;

    for (i = 0; i < 3; ++i) {
        L->fr[i] = -2.0 * g->l1 * L->ct[i] + 2.0 * L->r[i];
        L->fz[i] = 2.0 * g->l1 * L->st[i] + 2.0 * L->z[i];
        for (k = 0; k < 3; ++k) {
            L->fx[i][k] = L->fr[i] * L->dr[i][k] + L->fz[i] * L->dz[i][k];
        }
    }
}

int hand_limbs_eval(const hand_geometry *g, const double x[3], const double xd[3],
                    hand_limbs *L)
{
    int i;

    if (!hk_geometry_ok(g) || x == NULL || L == NULL || !hk_finite3(x) ||
        (xd != NULL && !hk_finite3(xd))) {
        return HAND_E_INPUT;
    }

    hk_coords(g, x, xd, L);
    for (i = 0; i < 3; ++i) {
        const int st = hk_ik_limb(g, L->r[i], L->z[i], &L->theta[i], NULL);
        if (st != HAND_OK) {
            return st;
        }
        L->ct[i] = cos(L->theta[i]);
        L->st[i] = sin(L->theta[i]);
    }
    hk_fx(g, L);
    return HAND_OK;
}

int hand_ik(const hand_geometry *g, const double x[3], double theta[3], double phi[3])
{
    double S[3][3];
    double th[3], ph[3];
    int i;

    if (!hk_geometry_ok(g) || x == NULL || theta == NULL || !hk_finite3(x)) {
        return HAND_E_INPUT;
    }

    hk_joints(g, x, S, NULL, NULL, NULL);

    for (i = 0; i < 3; ++i) {
        const double r = HK_CA(i) * S[i][0] + HK_SA(i) * S[i][1] - g->b;
        const int st = hk_ik_limb(g, r, S[i][2], &th[i], &ph[i]);
        if (st != HAND_OK) {
            return st;
        }
    }

    for (i = 0; i < 3; ++i) {
        theta[i] = th[i];
        if (phi != NULL) {
            phi[i] = ph[i];
        }
    }
    return HAND_OK;
}

/*
 * Loop equations f_i and Jacobian J[i][k] = df_i/dx_k at fixed theta
 * (chain rule in hk_fx; shared with hand_velocity.c via hand_limbs_eval).
 */
static void hk_loop(const hand_geometry *g, const double ct[3], const double st[3],
                    const double x[3], double f[3], double J[3][3])
{
    hand_limbs L;
    int i, k;

    hk_coords(g, x, NULL, &L);
    for (i = 0; i < 3; ++i) {
        L.ct[i] = ct[i];
        L.st[i] = st[i];
    }
    hk_fx(g, &L);

    for (i = 0; i < 3; ++i) {
        const double r = L.r[i];
        const double zi = L.z[i];
        const double A = -2.0 * g->l1 * r;
        const double B = 2.0 * g->l1 * zi;
        const double C = r * r + zi * zi + g->l1 * g->l1 - g->l2 * g->l2;

        f[i] = A * ct[i] + B * st[i] + C;
        for (k = 0; k < 3; ++k) {
            J[i][k] = L.fx[i][k];
        }
    }
}

/* Not const-qualified: C99 does not convert double (*)[3] to const double (*)[3]. */
static double hk_det3(double M[3][3])
{
    return M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
           M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
           M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
}

int hand_fk(const hand_geometry *g, const double theta[3], const double x0[3], double x[3])
{
    double ct[3], st[3], xk[3];
    int i, it, converged = 0;

    if (!hk_geometry_ok(g) || theta == NULL || x == NULL || !hk_finite3(theta) ||
        (x0 != NULL && !hk_finite3(x0))) {
        return HAND_E_INPUT;
    }

    for (i = 0; i < 3; ++i) {
        ct[i] = cos(theta[i]);
        st[i] = sin(theta[i]);
    }

    if (x0 != NULL) {
        for (i = 0; i < 3; ++i) {
            xk[i] = x0[i];
        }
    } else {
        /* Home: mid-stroke of the untilted platform,
         * z_home = -(sqrt((l1+l2)^2 - (b-p)^2) + sqrt(max(0, (l2-l1)^2 - (b-p)^2))) / 2. */
        const double d2 = (g->b - g->p) * (g->b - g->p);
        const double far2 = (g->l1 + g->l2) * (g->l1 + g->l2) - d2;
        const double near2 = (g->l2 - g->l1) * (g->l2 - g->l1) - d2;
        xk[0] = -0.5 * (sqrt(far2) + (near2 > 0.0 ? sqrt(near2) : 0.0));
        xk[1] = 0.0;
        xk[2] = 0.0;
    }

    for (it = 0; it < HK_FK_MAX_ITER; ++it) {
        double f[3], J[3][3], M[3][3], dx[3], det, step = 0.0;
        int k, c;

        hk_loop(g, ct, st, xk, f, J);
        det = hk_det3(J);
        if (!isfinite(det) || !(fabs(det) > 0.0) || !hk_finite3(f)) { /* det == 0 */
            return HAND_E_NOCONVERGE;
        }
        /* Cramer's rule: dx_k = det(J with column k replaced by f) / det. */
        for (k = 0; k < 3; ++k) {
            for (i = 0; i < 3; ++i) {
                for (c = 0; c < 3; ++c) {
                    M[i][c] = (c == k) ? f[i] : J[i][c];
                }
            }
            dx[k] = hk_det3(M) / det;
        }
        for (k = 0; k < 3; ++k) {
            xk[k] -= dx[k];
            if (fabs(dx[k]) > step) {
                step = fabs(dx[k]);
            }
        }
        if (!hk_finite3(xk) || !isfinite(step)) {
            return HAND_E_NOCONVERGE;
        }
        if (step <= HK_FK_TOL) {
            converged = 1;
            break;
        }
    }

    if (!converged || !(fabs(xk[1]) < HK_HALF_PI) || !(fabs(xk[2]) < HK_HALF_PI)) {
        return HAND_E_NOCONVERGE;
    }

    x[0] = xk[0];
    x[1] = hk_wrap(xk[1]);
    x[2] = hk_wrap(xk[2]);
    return HAND_OK;
}
