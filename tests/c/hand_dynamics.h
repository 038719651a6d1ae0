/*
 * hand_dynamics.h - hand-written C99 inverse dynamics of the 3-RRS leg, a
 * benchmark baseline for the generated code.  DEFAULT LAYOUT ONLY
 * (alpha_i = beta_i = 0, 120, 240 deg), elbow-out branch, names and frames of
 * docs/conventions.md.
 *
 * Model (base frame z up, gravity g along -z, potential m g z_COM):
 *   lower link i: mass m1, COM at O_0i + d1 (cos theta_i e_i - sin theta_i z),
 *     inertia i1 about its COM about the joint axis, angular speed thetadot_i;
 *   upper link i: mass m2, COM at O_ij + d2 (cos phi_i e_i - sin phi_i z),
 *     inertia i2, angular speed phidot_i;
 *   platform: mass mp, COM at O7 + R (0, 0, dp), principal inertia diag(ip)
 *     about its COM in the body axes (columns of R), body angular velocity w_b
 *     from R^T Rdot = [w_b]x.
 *   f_foot: force the environment exerts on the foot centre
 *     F = O7 + R (0, 0, -leg).  tau_i: torque about joint i, positive
 *     increasing theta_i.
 *
 * tau solves the virtual-power balance J^T tau + Jf^T f_foot = Q_x with
 * J = d theta / dx, Jf = dF/dx and Q_x the generalised inertia-plus-gravity
 * force in the task coordinates x = (z, psi_x, psi_y).
 *
 * Not part of the product; no allocation, no global state.
 */
#ifndef HAND_DYNAMICS_H
#define HAND_DYNAMICS_H

#include "hand_kinematics.h"
#include "hand_velocity.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double m1, m2, mp; /* kg */
    double d1, d2, dp; /* m */
    double i1, i2;     /* kg m^2, about the COM, about the joint axis */
    double ip[3];      /* kg m^2, platform principal inertia in body axes */
    double g;          /* m/s^2 */
} hand_masses;

/*
 * Joint torques tau for the motion (x, xd, xdd) against the foot force
 * f_foot.  Returns HAND_OK (0); HAND_E_INPUT (-1) for a NULL pointer or a
 * non-finite input (geometry as hand_ik; any field of *m); HAND_E_UNREACHABLE
 * (-2) if some Delta_i < 0; HAND_E_SINGULAR (-3) at a type-1 singularity
 * (same rule as hand_jacobian), if det J == 0 or if a result is not finite.
 * tau is left untouched on any error.
 */
int hand_inverse_dynamics(const hand_geometry *g, const hand_masses *m, const double x[3],
                          const double xd[3], const double xdd[3], const double f_foot[3],
                          double tau[3]);

#ifdef __cplusplus
}
#endif

#endif /* HAND_DYNAMICS_H */
