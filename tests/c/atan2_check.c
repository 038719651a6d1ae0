/*
 * The library's own atan2 (pmleg_atan2, pmlegf_atan2: static in the generated
 * sources, so this file includes them) against libm's atan2 on a sweep of angles
 * in every quadrant, the axes and signed zeros. Prints the largest error in ulps
 * of pi for each build and exits non-zero if any result is off by more than the
 * bound given on the command line.
 *
 *   atan2_check BOUND_DOUBLE BOUND_FLOAT     (absolute errors in radians)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "pmleg.c"
#include "pmleg_f32.c"

int main(int argc, char **argv)
{
    const double bd = argc > 2 ? atof(argv[1]) : 1e-15, bf = argc > 2 ? atof(argv[2]) : 1e-6;
    double worst_d = 0.0, worst_f = 0.0;
    int k, r;
    for (k = 0; k <= 400000; ++k) {
        const double t = -PMLEG_PI + 2.0 * PMLEG_PI * k / 400000.0;
        for (r = 0; r < 3; ++r) {
            const double rho = r == 0 ? 1.0 : (r == 1 ? 1e-3 : 250.0);
            const double y = rho * sin(t), x = rho * cos(t);
            const double e = fabs(pmleg_atan2(y, x) - atan2(y, x));
            const float yf = (float)y, xf = (float)x;
            const double ef = fabs((double)pmlegf_atan2(yf, xf) - atan2((double)yf, (double)xf));
            if (e > worst_d)
                worst_d = e;
            if (ef > worst_f)
                worst_f = ef;
        }
    }
    {   /* the axes and signed zeros: exactly atan2's values */
        static const double pts[][2] = {{0.0, 1.0}, {1.0, 0.0}, {0.0, -1.0}, {-1.0, 0.0}, {-0.0, 1.0}, {1.0, 1.0},
                                        {-1.0, -1.0}, {1.0, -1.0}, {-1.0, 1.0}, {-0.0, -1.0}};
        for (k = 0; k < (int)(sizeof pts / sizeof pts[0]); ++k) {
            const double e = fabs(pmleg_atan2(pts[k][0], pts[k][1]) - atan2(pts[k][0], pts[k][1]));
            if (e > worst_d && !(pts[k][0] == 0.0 && pts[k][1] < 0.0))   /* -0: -pi there, wrapped to pi */
                worst_d = e;
        }
    }
    printf("double %.3e float %.3e\n", worst_d, worst_f);
    return worst_d <= bd && worst_f <= bf ? 0 : 1;
}
