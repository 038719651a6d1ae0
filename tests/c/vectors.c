/*
 * Test-vector harness for the float build, run on the host (optionally under
 * sanitizers) and on ARM under qemu-arm.
 *
 *   vectors IN OUT     IN: n records of 12 floats (x[3], xd[3], xdd[3], f_foot[3])
 *                      OUT: n records of 4 status ints then 18 floats
 *                           (theta[3], J[9], tau[3], x_fk[3])
 * Outputs that a call leaves untouched stay at the sentinel -12345.
 */
#include <stdio.h>
#include <stdlib.h>

#include "pmleg_f32.h"

int main(int argc, char **argv)
{
    FILE *in, *out;
    float rec[12];
    long count = 0;
    if (argc != 3)
        return 2;
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (in == NULL || out == NULL)
        return 2;
    while (fread(rec, sizeof rec, 1, in) == 1) {
        float res[18];
        int st[4], k;
        for (k = 0; k < 18; ++k)
            res[k] = -12345.0f;
        st[0] = pmlegf_ik(&pmlegf_default_geometry, rec, res, NULL);
        st[1] = pmlegf_jacobian(&pmlegf_default_geometry, rec, res + 3);
        st[2] = pmlegf_inverse_dynamics(&pmlegf_default_geometry, rec, rec + 3, rec + 6, rec + 9, res + 12);
        st[3] = st[0] == PMLEGF_OK ? pmlegf_fk(&pmlegf_default_geometry, res, rec, res + 15) : st[0];
        if (fwrite(st, sizeof st, 1, out) != 1 || fwrite(res, sizeof res, 1, out) != 1)
            return 3;
        ++count;
    }
    fclose(in);
    fclose(out);
    printf("%ld vectors\n", count);
    return 0;
}
