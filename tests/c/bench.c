/*
 * Benchmark harness: calls one implementation of a function over the points in a
 * binary input file, `reps` times, and prints ns per call (best of 5 runs).
 * Instructions per call are measured from outside with callgrind, as the
 * difference between two repetition counts (start-up cancels).
 *
 *   bench IMPL FUNC POINTS_FILE REPS
 *   bench IMPL FUNC POINTS_FILE dump OUT_FILE
 *     IMPL: gen | f32 | hand | casadi | symforce (ik only)
 *     FUNC: ik | fk | jacobian | joint_rates | inverse_dynamics | forward_dynamics (gen, f32, casadi)
 *     (and gen | f32 with FUNC leg: ik without phi, jacobian and inverse dynamics in one
 *     tick, or leg_update: the same as one call)
 *   dump writes, per point, the status and the 9 output slots as doubles (ik: theta,
 *   phi; fk: x; jacobian: J row-major; joint_rates: thetad, thetadd; inverse dynamics:
 *   tau; forward dynamics: xdd; unused slots 0), so that the bench can check that every implementation it
 *   times computes the same numbers.
 *
 * "casadi" is CasADi's C code generation of tests/reference/casadi_*.py (the
 * kinematics and the Lagrangian written directly in CasADi); "symforce" is
 * SymForce's C++ code generation of tests/symforce_ik.py behind tests/c/symforce_shim.cc.
 *
 * The points file holds n rows of 21 doubles: x[3], theta[3], x0[3] (x0 = x plus a
 * control tick, the warm-start guess for fk), xd[3], xdd[3], f_foot[3], tau[3].
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "pmleg.h"
#include "pmleg_f32.h"
#include "hand_kinematics.h"
#include "hand_velocity.h"
#include "hand_dynamics.h"
#include "casadi_bench.h"
#include "symforce_shim.h"

#define MAXN 4096
#define ROW 21

static double pts[MAXN][ROW];
static volatile double sink;

typedef int (*runner)(int k, double out[9]);
static pmleg_geometry G;
static hand_geometry H;
static hand_masses HM;

/* ik computes theta and phi in every implementation (the same work) */
static int run_gen_ik(int k, double out[9]) { return pmleg_ik(&G, pts[k], out, out + 3); }
static int run_gen_fk(int k, double out[9]) { return pmleg_fk(&G, pts[k] + 3, pts[k] + 6, out); }
static int run_hand_ik(int k, double out[9]) { return hand_ik(&H, pts[k], out, out + 3); }
static int run_hand_fk(int k, double out[9]) { return hand_fk(&H, pts[k] + 3, pts[k] + 6, out); }
static int run_gen_jac(int k, double out[9]) { return pmleg_jacobian(&G, pts[k], out); }
static int run_hand_jac(int k, double out[9]) { return hand_jacobian(&H, pts[k], out); }
static int run_gen_rates(int k, double out[9]) { return pmleg_joint_rates(&G, pts[k], pts[k] + 9, pts[k] + 12, out, out + 3); }
static int run_hand_rates(int k, double out[9]) { return hand_joint_rates(&H, pts[k], pts[k] + 9, pts[k] + 12, out, out + 3); }
static pmlegf_geometry GF;
static float ptsf[MAXN][ROW];
static float fout[9];   /* the float runners' outputs, for dump */
static int run_f32_ik(int k, double out[9]) { int s = pmlegf_ik(&GF, ptsf[k], fout, fout + 3); out[0] = fout[0]; return s; }
static int run_f32_fk(int k, double out[9]) { int s = pmlegf_fk(&GF, ptsf[k] + 3, ptsf[k] + 6, fout); out[0] = fout[0]; return s; }
static int run_f32_jac(int k, double out[9]) { int s = pmlegf_jacobian(&GF, ptsf[k], fout); out[0] = fout[0]; return s; }
static int run_f32_rates(int k, double out[9]) { int s = pmlegf_joint_rates(&GF, ptsf[k], ptsf[k] + 9, ptsf[k] + 12, fout, fout + 3); out[0] = fout[0]; return s; }
static int run_f32_id(int k, double out[9]) { int s = pmlegf_inverse_dynamics(&GF, ptsf[k], ptsf[k] + 9, ptsf[k] + 12, ptsf[k] + 15, fout); out[0] = fout[0]; return s; }
static int run_gen_id(int k, double out[9]) { return pmleg_inverse_dynamics(&G, pts[k], pts[k] + 9, pts[k] + 12, pts[k] + 15, out); }
static int run_gen_fd(int k, double out[9]) { return pmleg_forward_dynamics(&G, pts[k], pts[k] + 9, pts[k] + 18, pts[k] + 15, out); }
static int run_f32_fd(int k, double out[9]) { int s = pmlegf_forward_dynamics(&GF, ptsf[k], ptsf[k] + 9, ptsf[k] + 18, ptsf[k] + 15, fout); out[0] = fout[0]; return s; }
/* One leg's control tick: ik (theta only, as firmware calls it), jacobian, inverse dynamics. */
static int run_gen_leg(int k, double out[9])
{
    double th[3], J[9];
    int s = pmleg_ik(&G, pts[k], th, NULL);
    s |= pmleg_jacobian(&G, pts[k], J);
    s |= pmleg_inverse_dynamics(&G, pts[k], pts[k] + 9, pts[k] + 12, pts[k] + 15, out);
    out[0] += th[0] + J[0];
    return s;
}
static int run_f32_leg(int k, double out[9])
{
    float th[3], J[9], tau[3];
    int s = pmlegf_ik(&GF, ptsf[k], th, NULL);
    s |= pmlegf_jacobian(&GF, ptsf[k], J);
    s |= pmlegf_inverse_dynamics(&GF, ptsf[k], ptsf[k] + 9, ptsf[k] + 12, ptsf[k] + 15, tau);
    out[0] = (double)(th[0] + J[0] + tau[0]);
    return s;
}
static int run_gen_leg_update(int k, double out[9])
{
    double th[3], J[9];
    const int s = pmleg_leg_update(&G, pts[k], pts[k] + 9, pts[k] + 12, pts[k] + 15, th, J, out);
    out[0] += th[0] + J[0];
    return s;
}
static int run_f32_leg_update(int k, double out[9])
{
    float th[3], J[9], tau[3];
    const int s = pmlegf_leg_update(&GF, ptsf[k], ptsf[k] + 9, ptsf[k] + 12, ptsf[k] + 15, th, J, tau);
    out[0] = (double)(th[0] + J[0] + tau[0]);
    return s;
}
static int run_hand_id(int k, double out[9]) { return hand_inverse_dynamics(&H, &HM, pts[k], pts[k] + 9, pts[k] + 12, pts[k] + 15, out); }

/* The geometry vector of the CasADi functions (struct order), built once in main
 * so that the timed calls do not rebuild it. */
static double GEO[17];
static double cas_w[CAS_W];
static casadi_int cas_iw[CAS_IW];
static int run_cas_ik(int k, double out[9])
{
    const double *arg[CAS_ARG] = {GEO, pts[k]};
    double *res[CAS_RES] = {out, out + 3};
    return cas_ik(arg, res, cas_iw, cas_w, 0);
}
static int run_cas_fk(int k, double out[9])
{
    const double *arg[CAS_ARG] = {GEO, pts[k] + 3, pts[k] + 6};
    double *res[CAS_RES] = {out, NULL};
    return cas_fk(arg, res, cas_iw, cas_w, 0);
}

static int run_cas_jac(int k, double out[9])
{
    const double *arg[CAS_ARG] = {GEO, pts[k]};
    double *res[CAS_RES] = {out};
    return cas_jacobian(arg, res, cas_iw, cas_w, 0);
}
static int run_cas_rates(int k, double out[9])
{
    const double *arg[CAS_ARG] = {GEO, pts[k], pts[k] + 9, pts[k] + 12};
    double *res[CAS_RES] = {out, out + 3};
    return cas_joint_rates(arg, res, cas_iw, cas_w, 0);
}

static int run_cas_id(int k, double out[9])
{
    const double *arg[CAS_ARG] = {GEO, pts[k], pts[k] + 9, pts[k] + 12, pts[k] + 15};
    double *res[CAS_RES] = {out, NULL};
    return cas_inverse_dynamics(arg, res, cas_iw, cas_w, 0);
}

static int run_cas_fd(int k, double out[9])
{
    const double *arg[CAS_ARG] = {GEO, pts[k], pts[k] + 9, pts[k] + 18, pts[k] + 15};
    double *res[CAS_RES] = {out, NULL};
    return cas_forward_dynamics(arg, res, cas_iw, cas_w, 0);
}

static int run_sf_ik(int k, double out[9]) { return sf_ik(GEO, pts[k], out, out + 3); }

static runner pick(const char *impl, const char *func)
{
    static const struct { const char *impl, *func; runner fn; } table[] = {
        {"gen", "ik", run_gen_ik}, {"hand", "ik", run_hand_ik}, {"casadi", "ik", run_cas_ik},
        {"symforce", "ik", run_sf_ik},
        {"gen", "fk", run_gen_fk}, {"hand", "fk", run_hand_fk}, {"casadi", "fk", run_cas_fk},
        {"gen", "jacobian", run_gen_jac}, {"hand", "jacobian", run_hand_jac}, {"casadi", "jacobian", run_cas_jac},
        {"gen", "joint_rates", run_gen_rates}, {"hand", "joint_rates", run_hand_rates},
        {"casadi", "joint_rates", run_cas_rates},
        {"f32", "ik", run_f32_ik}, {"f32", "fk", run_f32_fk}, {"f32", "jacobian", run_f32_jac},
        {"f32", "joint_rates", run_f32_rates}, {"f32", "inverse_dynamics", run_f32_id},
        {"gen", "inverse_dynamics", run_gen_id}, {"hand", "inverse_dynamics", run_hand_id},
        {"casadi", "inverse_dynamics", run_cas_id}, {"gen", "leg", run_gen_leg}, {"f32", "leg", run_f32_leg},
        {"gen", "leg_update", run_gen_leg_update}, {"f32", "leg_update", run_f32_leg_update},
        {"gen", "forward_dynamics", run_gen_fd}, {"f32", "forward_dynamics", run_f32_fd},
        {"casadi", "forward_dynamics", run_cas_fd},
    };
    size_t k;
    for (k = 0; k < sizeof table / sizeof table[0]; ++k)
        if (!strcmp(table[k].impl, impl) && !strcmp(table[k].func, func))
            return table[k].fn;
    return NULL;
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
    if (argc != 5 && !(argc == 6 && !strcmp(argv[4], "dump")))
        return 2;
    G = pmleg_default_geometry;
    {
        const double v[17] = {G.b, G.p, G.l1, G.l2, G.leg, G.m1, G.m2, G.mp, G.d1, G.d2, G.dp,
                              G.i1, G.i2, G.ip[0], G.ip[1], G.ip[2], G.g};
        memcpy(GEO, v, sizeof GEO);
    }
    H.b = G.b; H.p = G.p; H.l1 = G.l1; H.l2 = G.l2; H.leg = G.leg;
    HM.m1 = G.m1; HM.m2 = G.m2; HM.mp = G.mp; HM.d1 = G.d1; HM.d2 = G.d2; HM.dp = G.dp;
    HM.i1 = G.i1; HM.i2 = G.i2; HM.ip[0] = G.ip[0]; HM.ip[1] = G.ip[1]; HM.ip[2] = G.ip[2]; HM.g = G.g;
    fn = pick(argv[1], argv[2]);
    if (fn == NULL)
        return 2;
    f = fopen(argv[3], "rb");
    if (f == NULL)
        return 2;
    n = (int)fread(pts, sizeof(double[ROW]), MAXN, f);
    fclose(f);
    GF = pmlegf_default_geometry;
    for (k = 0; k < n; ++k)
        for (r = 0; r < ROW; ++r)
            ptsf[k][r] = (float)pts[k][r];
    if (argc == 6) {   /* dump: status and outputs of every point */
        FILE *o = fopen(argv[5], "wb");
        if (o == NULL)
            return 2;
        for (k = 0; k < n; ++k) {
            double row[10] = {0};
            memset(fout, 0, sizeof fout);
            row[0] = (double)fn(k, row + 1);
            if (!strcmp(argv[1], "f32"))
                for (r = 0; r < 9; ++r)
                    row[1 + r] = (double)fout[r];
            if (fwrite(row, sizeof row, 1, o) != 1)
                return 2;
        }
        return fclose(o) == 0 ? 0 : 2;
    }
    reps = atoi(argv[4]);
    for (run = 0; run < (reps > 0 ? 5 : 0); ++run) {
        double t0 = now(), t1;
        for (r = 0; r < reps; ++r)
            for (k = 0; k < n; ++k) {
                double out[9];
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
