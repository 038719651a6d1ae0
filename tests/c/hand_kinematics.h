/*
 * hand_kinematics.h - hand-written C99 kinematics of the 3-RRS leg, used as
 * a benchmark baseline for the generated code.  DEFAULT LAYOUT ONLY: limb
 * angles alpha_i and platform angles beta_i are 0, 120, 240 degrees.
 *
 * Frames, signs and names follow docs/conventions.md:
 *   x = (z, psi_x, psi_y) task coordinates, R = Rx(psi_x) Ry(psi_y) Rz(psi_z),
 *   theta_i lower link angle, phi_i upper link angle (0 radially outward and
 *   horizontal, positive downward), elbow-out branch.  Angles in (-pi, pi].
 *
 * Not part of the product; no allocation, no global state.
 */
#ifndef HAND_KINEMATICS_H
#define HAND_KINEMATICS_H

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double b, p, l1, l2, leg; /* metres */
} hand_geometry;

/* Status codes (same values as PMLEG_*). */
enum {
    HAND_OK = 0,
    HAND_E_INPUT = -1,
    HAND_E_UNREACHABLE = -2,
    HAND_E_NOCONVERGE = -4
};

/*
 * Inverse kinematics x -> theta (and phi), elbow-out branch.
 * Returns HAND_OK, HAND_E_UNREACHABLE if any Delta_i < 0, HAND_E_INPUT for
 * NULL g/x/theta or non-finite input.  phi may be NULL.  Outputs are left
 * untouched on any error.
 */
int hand_ik(const hand_geometry *g, const double x[3], double theta[3], double phi[3]);

/*
 * Forward kinematics theta -> x by Newton on the loop equations
 * f_i(theta, x) = 0 with the analytic Jacobian df/dx.  x0 is the initial
 * guess; NULL means home (z_home, 0, 0).  Returns HAND_OK, HAND_E_INPUT for
 * NULL g/theta/x or non-finite input, HAND_E_NOCONVERGE if Newton does not
 * converge in 20 iterations, meets det(df/dx) == 0 or a non-finite value, or
 * ends with |psi_x| or |psi_y| >= pi/2.  x is left untouched on any error.
 */
int hand_fk(const hand_geometry *g, const double theta[3], const double x0[3], double x[3]);

/*
 * Internal, shared with hand_velocity.c (not a benchmark entry point).
 * Per limb i at task point x: elbow-out theta_i (as hand_ik) and its cos/sin,
 * plane coordinates r_i, z_i, gradients dr_i/dx_k, dz_i/dx_k, second
 * directional derivatives d^2 r_i/dt^2, d^2 z_i/dt^2 along x(t) = x + xd t
 * (0 if xd == NULL), df_i/dr_i, df_i/dz_i and fx[i][k] = df_i/dx_k at fixed
 * theta (the Jacobian hand_fk uses).
 */
typedef struct {
    double theta[3], ct[3], st[3];
    double r[3], z[3];
    double dr[3][3], dz[3][3];
    double ddr[3], ddz[3];
    double fr[3], fz[3];
    double fx[3][3];
} hand_limbs;

/*
 * Fills *L.  Returns HAND_OK, HAND_E_INPUT (NULL g/x/L or non-finite x, xd),
 * HAND_E_UNREACHABLE (some Delta_i < 0).  *L is unspecified on error.
 */
int hand_limbs_eval(const hand_geometry *g, const double x[3], const double xd[3],
                    hand_limbs *L);

#ifdef __cplusplus
}
#endif

#endif /* HAND_KINEMATICS_H */
