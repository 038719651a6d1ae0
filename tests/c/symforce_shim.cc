/*
 * extern "C" entry to SymForce's generated IK (build/bench/symforce/pmleg_sf_ik.h,
 * written by tests/symforce_ik.py at bench time, never committed), so that the C
 * bench can call it like the other implementations. The geometry vector is in
 * pmleg_geometry's order (b, p, l1, l2, ...); theta and phi are written in place
 * (SymForce's Eigen::Map outputs).
 */
#include "pmleg_sf_ik.h"
#include "symforce_shim.h"

extern "C" int sf_ik(const double geo[17], const double x[3], double theta[3], double phi[3])
{
    const Eigen::Matrix<double, 3, 1> xv(x[0], x[1], x[2]);
    sym::PmlegSfIk<double>(geo[0], geo[1], geo[2], geo[3], xv, Eigen::Map<Eigen::Matrix<double, 3, 1>>(theta),
                           Eigen::Map<Eigen::Matrix<double, 3, 1>>(phi));
    return 0;
}
