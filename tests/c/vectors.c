/*
 * Test-vector harness: runs IK, Jacobian, inverse dynamics and FK of the float
 * build (default) or, with -DVECTORS_DOUBLE, the double build, over a file of
 * inputs. Used on the host (also under -fsanitize=address,undefined) and on ARM
 * under qemu-arm.
 *
 *   vectors IN OUT     IN: n records of 12 reals (x[3], xd[3], xdd[3], f_foot[3])
 *                      OUT: n records of 4 status ints then 18 reals
 *                           (theta[3], J[9], tau[3], x_fk[3])
 * Outputs that a call leaves untouched stay at the sentinel -12345. The harness
 * exits 4 if an output is NaN or infinite under OK, or changed on error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#ifdef VECTORS_DOUBLE
#include "pmleg.h"
typedef double real;
#define P(name) pmleg_##name
#define OK PMLEG_OK
#else
#include "pmleg_f32.h"
typedef float real;
#define P(name) pmlegf_##name
#define OK PMLEGF_OK
#endif

static int check(int status, const real *v, int n)
{
    int k;
    for (k = 0; k < n; ++k) {
        if (status == OK && !isfinite(v[k]))
            return 0;
        if (status != OK && v[k] != (real)-12345)
            return 0;
    }
    return 1;
}

int main(int argc, char **argv)
{
    FILE *in, *out;
    real rec[12];
    long count = 0;
    if (argc != 3)
        return 2;
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (in == NULL || out == NULL)
        return 2;
    while (fread(rec, sizeof rec, 1, in) == 1) {
        real res[18];
        int st[4], k;
        for (k = 0; k < 18; ++k)
            res[k] = (real)-12345;
        st[0] = P(ik)(&P(default_geometry), rec, res, NULL);
        st[1] = P(jacobian)(&P(default_geometry), rec, res + 3);
        st[2] = P(inverse_dynamics)(&P(default_geometry), rec, rec + 3, rec + 6, rec + 9, res + 12);
        st[3] = st[0] == OK ? P(fk)(&P(default_geometry), res, rec, res + 15) : st[0];
        if (!check(st[0], res, 3) || !check(st[1], res + 3, 9) || !check(st[2], res + 12, 3) ||
            !check(st[3], res + 15, 3)) {
            fprintf(stderr, "vector %ld: bad output\n", count);
            return 4;
        }
        if (fwrite(st, sizeof st, 1, out) != 1 || fwrite(res, sizeof res, 1, out) != 1)
            return 3;
        ++count;
    }
    fclose(in);
    fclose(out);
    printf("%ld vectors\n", count);
    return 0;
}
