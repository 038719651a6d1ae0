/*
 * Benchmark harness: calls one implementation of ik or fk over the points in a
 * binary input file, `reps` times, and prints ns per call (best of 5 runs).
 * Instructions per call are measured from outside with callgrind, as the
 * difference between two repetition counts (start-up cancels).
 *
 *   bench IMPL FUNC POINTS_FILE REPS     IMPL: gen | hand | casadi   FUNC: ik | fk
 *
 * The points file holds n rows of 9 doubles: x[3], theta[3], x0[3] (x0 = x plus a
 * control tick, the warm-start guess for fk).
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "pmleg.h"
#include "hand_kinematics.h"
#include "casadi_bench.h"

#define MAXN 4096

static double pts[MAXN][9];
static volatile double sink;

typedef int (*runner)(int k, double out[3]);
static pmleg_geometry G;
static hand_geometry H;

static int run_gen_ik(int k, double out[3]) { return pmleg_ik(&G, pts[k], out, NULL); }
static int run_gen_fk(int k, double out[3]) { return pmleg_fk(&G, pts[k] + 3, pts[k] + 6, out); }
static int run_hand_ik(int k, double out[3]) { double phi[3]; return hand_ik(&H, pts[k], out, phi); }
static int run_hand_fk(int k, double out[3]) { return hand_fk(&H, pts[k] + 3, pts[k] + 6, out); }

static double cas_w[CAS_W];
static casadi_int cas_iw[CAS_IW];
static int run_cas_ik(int k, double out[3])
{
    const double geo[17] = {G.b, G.p, G.l1, G.l2, G.leg, G.m1, G.m2, G.mp, G.d1, G.d2, G.dp,
                            G.i1, G.i2, G.ip[0], G.ip[1], G.ip[2], G.g};
    double phi[3];
    const double *arg[CAS_ARG] = {geo, pts[k]};
    double *res[CAS_RES] = {out, phi};
    return cas_ik(arg, res, cas_iw, cas_w, 0);
}
static int run_cas_fk(int k, double out[3])
{
    const double geo[17] = {G.b, G.p, G.l1, G.l2, G.leg, G.m1, G.m2, G.mp, G.d1, G.d2, G.dp,
                            G.i1, G.i2, G.ip[0], G.ip[1], G.ip[2], G.g};
    const double *arg[CAS_ARG] = {geo, pts[k] + 3, pts[k] + 6};
    double *res[CAS_RES] = {out, NULL};
    return cas_fk(arg, res, cas_iw, cas_w, 0);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    FILE *f;
    int n, reps, r, k, run;
    runner fn = NULL;
    double best = 1e30;
    if (argc != 5)
        return 2;
    G = pmleg_default_geometry;
    H.b = G.b; H.p = G.p; H.l1 = G.l1; H.l2 = G.l2; H.leg = G.leg;
    if (!strcmp(argv[1], "gen")) fn = !strcmp(argv[2], "ik") ? run_gen_ik : run_gen_fk;
    else if (!strcmp(argv[1], "hand")) fn = !strcmp(argv[2], "ik") ? run_hand_ik : run_hand_fk;
    else if (!strcmp(argv[1], "casadi")) fn = !strcmp(argv[2], "ik") ? run_cas_ik : run_cas_fk;
    if (fn == NULL)
        return 2;
    f = fopen(argv[3], "rb");
    if (f == NULL)
        return 2;
    n = (int)fread(pts, sizeof(double[9]), MAXN, f);
    fclose(f);
    reps = atoi(argv[4]);
    for (run = 0; run < (reps > 0 ? 5 : 0); ++run) {
        double t0 = now(), t1;
        for (r = 0; r < reps; ++r)
            for (k = 0; k < n; ++k) {
                double out[3];
                if (fn(k, out) != 0)
                    return 3;
                sink = out[0];
            }
        t1 = now();
        if (t1 - t0 < best)
            best = t1 - t0;
    }
    if (reps > 0)
        printf("%.3f\n", 1e9 * best / ((double)reps * (double)n));
    return 0;
}
