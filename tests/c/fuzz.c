/*
 * libFuzzer target for every entry point of the generated library (double, or
 * float with -DFUZZ_FLOAT). The first byte picks the function, the second whether
 * to overwrite geometry fields with fuzz data; the rest are the real inputs.
 * Aborts (a fuzzer finding) when a status is not one of the contract's, when an
 * output is NaN or infinite under OK, when an angle under OK is outside (-pi, pi],
 * or when an error changed an output.
 *
 *   clang -fsanitize=fuzzer,address,undefined -I generated/c tests/c/fuzz.c generated/c/pmleg.c -lm
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifdef FUZZ_FLOAT
#include "pmleg_f32.h"
typedef float real;
typedef pmlegf_geometry geometry;
#define P(name) pmlegf_##name
typedef pmlegf_robot robot;
#ifdef PMLEGF_DEFAULT_ROBOT
#define DEFAULT_ROBOT PMLEGF_DEFAULT_ROBOT
#endif
#else
#include "pmleg.h"
typedef double real;
typedef pmleg_geometry geometry;
#define P(name) pmleg_##name
typedef pmleg_robot robot;
#ifdef PMLEG_DEFAULT_ROBOT
#define DEFAULT_ROBOT PMLEG_DEFAULT_ROBOT
#endif
#endif

#define NIN 18
#define NOUT 12
#define SENTINEL ((real)-12345.5)

static void check(int status, const real *out, int n)
{
    int k;
    if (status != 0 && status != -1 && status != -2 && status != -3 && status != -4)
        abort();
    for (k = 0; k < n; ++k) {
        if (status == 0 && !isfinite(out[k]))
            abort();
        if (status != 0 && memcmp(&out[k], &(real){SENTINEL}, sizeof(real)) != 0)
            abort();
    }
}

/* Angles under OK are in (-pi, pi], pi rounded to the scalar type (the contract). */
static void check_angles(int status, const real *a, int n)
{
    const real pi = (real)3.14159265358979323846;
    int k;
    for (k = 0; status == 0 && k < n; ++k)
        if (!(a[k] > -pi && a[k] <= pi))
            abort();
}

/* pmleg_body_ik on four legs of the (possibly hostile) geometry: each leg's status is
 * the contract's, a failing leg's x and theta untouched, an OK leg's finite (theta in
 * (-pi, pi]), the return value the first failing leg's status. */
static void body_ik(const geometry *g, const real in[18])
{
#ifdef DEFAULT_ROBOT
    robot r = DEFAULT_ROBOT;
#else
    robot r;
    memset(&r, 0, sizeof r);
#endif
    real x[12], th[12];
    int st[4], k, s, first = 0;
    for (k = 0; k < 4; ++k)
        r.leg[k] = *g;
    for (k = 0; k < 12; ++k)
        x[k] = th[k] = SENTINEL;
    s = P(body_ik)(&r, in, in + 6, x, th, st);
    for (k = 0; k < 4; ++k) {
        check(st[k], x + 3 * k, 3);
        check(st[k], th + 3 * k, 3);
        check_angles(st[k], th + 3 * k, 3);
        if (first == 0)
            first = st[k];
    }
    if (s != first)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    real in[NIN] = {0}, a[NOUT], b[NOUT];
    geometry g = P(default_geometry);
    int which, k, s;
    if (size < 2)
        return 0;
    which = data[0] % 19;
    if (data[1] & 1) {           /* hostile geometry: fuzz bytes over the struct's first fields */
        size_t n = size - 2 < sizeof g ? size - 2 : sizeof g;
        memcpy(&g, data + 2, (data[1] >> 1) % 2 ? n : n / 2);
    }
    memcpy(in, data + 2, size - 2 < sizeof in ? size - 2 : sizeof in);
    for (k = 0; k < NOUT; ++k)
        a[k] = b[k] = SENTINEL;
    switch (which) {
    case 0: s = P(platform)(&g, in, a); check(s, a, 6); check_angles(s, a + 5, 1); break;
    case 1: s = P(ik)(&g, in, a, b); check(s, a, 3); check(s, b, 3); check_angles(s, a, 3); check_angles(s, b, 3); break;
    case 2: s = P(ik)(&g, in, a, NULL); check(s, a, 3); check_angles(s, a, 3); break;
    case 3: s = P(foot)(&g, in, a); check(s, a, 3); break;
    case 4: s = P(foot_ik)(&g, in, a); check(s, a, 3); break;
    case 5: s = P(foot_ik_approx)(&g, in, a); check(s, a, 3); break;
    case 6: s = P(fk)(&g, in, in + 3, a); check(s, a, 3); break;
    case 7: s = P(fk)(&g, in, NULL, a); check(s, a, 3); break;
    case 8: s = P(jacobian)(&g, in, a); check(s, a, 9); break;
    case 9: s = P(foot_jacobian)(&g, in, a); check(s, a, 9); break;
    case 10: s = P(joint_rates)(&g, in, in + 3, in + 6, a, b); check(s, a, 3); check(s, b, 3); break;
    case 11: s = P(singularity)(&g, in, a); check(s, a, 4); break;
    case 12: s = P(inverse_dynamics_multipliers)(&g, in, in + 3, in + 6, in + 9, a, b + 3); check(s, a, 3);
             check(s, b + 3, 9); break;
    case 13: s = P(foot_force)(&g, in, in + 3, in + 6, in + 9, a); check(s, a, 3); break;
    case 15: s = P(mass_matrix)(&g, in, a); check(s, a, 9); break;
    case 16: s = P(forward_dynamics)(&g, in, in + 3, in + 6, in + 9, a); check(s, a, 3); break;
    case 17: s = P(foot_stiffness)(&g, in, in + 3, a); check(s, a, 9); break;
    case 18: body_ik(&g, in); break;
    default: s = P(leg_update)(&g, in, in + 3, in + 6, in + 9, a, b, a + 3); check(s, a, 6); check(s, b, 9);
             check_angles(s, a, 3); break;
    }
    return 0;
}
