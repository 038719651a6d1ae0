/*
 * hand_velocity.h - hand-written C99 first- and second-order kinematics of the
 * 3-RRS leg (joint rates from task rates), a benchmark baseline for the
 * generated code.  DEFAULT LAYOUT ONLY (alpha_i = beta_i = 0, 120, 240 deg),
 * elbow-out branch, names and frames of docs/conventions.md.
 *
 * Not part of the product; no allocation, no global state.
 */
#ifndef HAND_VELOCITY_H
#define HAND_VELOCITY_H

#include "hand_kinematics.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Status code for a singular limb (same value as PMLEG_E_SINGULAR). */
enum { HAND_E_SINGULAR = -3 };

/*
 * thetadot = J xdot, J row-major: J[3*i + k] = d theta_i / d x_k,
 * x = (z, psi_x, psi_y).  Returns HAND_OK (0), HAND_E_INPUT (-1) for NULL
 * g/x/J or non-finite input, HAND_E_UNREACHABLE (-2) if some Delta_i < 0,
 * HAND_E_SINGULAR (-3) if some |E_i| <= 1e-4 sqrt(A_i^2 + B_i^2), with
 * E_i = df_i/dtheta_i = -A_i sin theta_i + B_i cos theta_i.  J is left
 * untouched on any error.
 */
int hand_jacobian(const hand_geometry *g, const double x[3], double J[9]);

/*
 * thetad = J xd, thetadd = J xdd + Jdot xd (Jdot = dJ/dt along x(t) with
 * x'(0) = xd).  Same statuses as hand_jacobian (HAND_E_INPUT also for NULL or
 * non-finite xd/xdd, NULL thetad/thetadd).  Outputs untouched on any error.
 */
int hand_joint_rates(const hand_geometry *g, const double x[3], const double xd[3],
                     const double xdd[3], double thetad[3], double thetadd[3]);

/*
 * Internal, shared with hand_dynamics.c (not a benchmark entry point).
 * One pass of hand_limbs_eval along xd plus the first- and second-order
 * rates: fills *L (as hand_limbs_eval with xd), E[i] = df_i/dtheta_i,
 * J[i][k] = d theta_i / d x_k (as hand_jacobian), thetad = J xd and
 * thetadd = J xdd + Jdot xd (as hand_joint_rates, bit for bit).  Same statuses
 * as hand_joint_rates; J is not checked for finiteness.  Outputs are
 * unspecified on error.
 */
int hand_limbs_rates(const hand_geometry *g, const double x[3], const double xd[3],
                     const double xdd[3], hand_limbs *L, double E[3], double J[3][3],
                     double thetad[3], double thetadd[3]);

#ifdef __cplusplus
}
#endif

#endif /* HAND_VELOCITY_H */
