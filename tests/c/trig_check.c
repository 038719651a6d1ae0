/*
 * The library's own trigonometry (pmleg_sincos, pmleg_atan2 and the float twins:
 * static in the generated sources, so this file includes them) against libm:
 *   - sin and cos on a dense sweep of |a| <= 2 pi and a sparse one up to and past
 *     the reduction limit (where the fallback to libm takes over),
 *   - atan2 on a sweep of angles in every quadrant at three radii, the axes and
 *     signed zeros.
 * Prints the largest absolute errors and exits non-zero if any exceeds the bounds
 * given on the command line (radians, or units of the result for sin and cos).
 *
 *   trig_check SINCOS_DOUBLE SINCOS_FLOAT ATAN2_DOUBLE ATAN2_FLOAT
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "pmleg.c"
#include "pmleg_f32.c"

static double worse(double w, double e) { return e > w || e != e ? e : w; }

int main(int argc, char **argv)
{
    double bound[4] = {3e-16, 1.5e-7, 1e-15, 5e-7}, worst[4] = {0.0, 0.0, 0.0, 0.0};
    const char *what[4] = {"sincos double", "sincos float", "atan2 double", "atan2 float"};
    int k, r, bad = 0;
    for (k = 0; k < 4 && k + 1 < argc; ++k)
        bound[k] = atof(argv[k + 1]);
    for (k = -1000000; k <= 1000000; ++k) {
        const double sweep[2] = {k * (2.0 * PMLEG_PI / 1000000.0), k * 2.357};   /* to 2.4e6, past both limits */
        for (r = 0; r < 2; ++r) {
            const double a = sweep[r];
            const float af = (float)(r == 0 ? a : a * 2e-3);   /* to 4.7e3 */
            const pmleg_trig t = pmleg_sincos(a);
            const pmlegf_trig tf = pmlegf_sincos(af);
            worst[0] = worse(worst[0], fmax(fabs(t.sin - sin(a)), fabs(t.cos - cos(a))));
            worst[1] = worse(worst[1], fmax(fabs((double)tf.sin - sin((double)af)), fabs((double)tf.cos - cos((double)af))));
        }
    }
    for (k = 0; k <= 400000; ++k) {
        const double t = -PMLEG_PI + 2.0 * PMLEG_PI * k / 400000.0;
        for (r = 0; r < 3; ++r) {
            const double rho = r == 0 ? 1.0 : (r == 1 ? 1e-3 : 250.0);
            const double y = rho * sin(t), x = rho * cos(t);
            const float yf = (float)y, xf = (float)x;
            const double a = pmleg_atan2(y, x), af = (double)pmlegf_atan2(yf, xf);
            const double want = atan2(y, x), wantf = atan2((double)yf, (double)xf);
            /* as angles (modulo 2 pi): at the cut, where libm's result rounds to -pi, the
             * library returns +pi, its range being (-pi, pi] in the scalar's pi */
            worst[2] = worse(worst[2], fabs(remainder(a - want, 2.0 * PMLEG_PI)));
            worst[3] = worse(worst[3], fabs(remainder(af - wantf, 2.0 * PMLEG_PI)));
            if (!(a > -PMLEG_PI) || !(af > -(double)PMLEGF_PI))
                bad = 1, printf("atan2(%g, %g) = %.17g (float %.9g): not in (-pi, pi]\n", y, x, a, af);
        }
    }
    {   /* the axes and signed zeros: atan2's values, except -pi (the contract's range is (-pi, pi]) */
        static const double pts[][2] = {{0.0, 1.0}, {1.0, 0.0}, {0.0, -1.0}, {-1.0, 0.0}, {-0.0, 1.0}, {1.0, 1.0},
                                        {-1.0, -1.0}, {1.0, -1.0}, {-1.0, 1.0}, {-0.0, -1.0}, {-1e-17, -1.0},
                                        {-5e-324, -1e-300}};
        for (k = 0; k < (int)(sizeof pts / sizeof pts[0]); ++k) {
            const double a = pmleg_atan2(pts[k][0], pts[k][1]), want = atan2(pts[k][0], pts[k][1]);
            worst[2] = worse(worst[2], fabs(a - (want <= -PMLEG_PI ? PMLEG_PI : want)));
            if (!(a > -PMLEG_PI))
                bad = 1, printf("atan2(%g, %g) = %.17g: not in (-pi, pi]\n", pts[k][0], pts[k][1], a);
        }
        if (!isnan(pmleg_atan2(0.0, 0.0)) || !isnan(pmlegf_atan2(0.0f, 0.0f)) || !isnan(pmleg_atan2(NAN, 1.0)) ||
            !isnan(pmleg_atan2(1.0, NAN)) || !isnan(pmlegf_atan2(NAN, 1.0f)) || !isnan(pmlegf_sincos(NAN).sin))
            bad = 1, printf("origin or NaN: wrong\n");
    }
    for (k = 0; k < 4; ++k) {
        printf("%s: max error %.3e (bound %.1e)\n", what[k], worst[k], bound[k]);
        bad |= !(worst[k] <= bound[k]);
    }
    return bad;
}
