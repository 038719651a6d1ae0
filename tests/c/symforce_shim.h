/*
 * SymForce's generated IK behind a C entry (tests/c/symforce_shim.cc): theta and phi
 * of x for the geometry vector geo (pmleg_geometry's order). Always returns 0.
 */
#ifndef SYMFORCE_SHIM_H
#define SYMFORCE_SHIM_H

#ifdef __cplusplus
extern "C" {
#endif

int sf_ik(const double geo[17], const double x[3], double theta[3], double phi[3]);

#ifdef __cplusplus
}
#endif

#endif
