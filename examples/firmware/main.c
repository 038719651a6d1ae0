/*
 * Example firmware main loop: four calibrated legs updated every control tick
 * with the single-precision pmleg library (generated/c/pmleg_f32.{h,c}).
 *
 * Build (part of `make firmware`):
 *   arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2 \
 *       -I generated/c examples/firmware/main.c generated/c/pmleg_f32.c -lm -specs=nosys.specs
 *
 * Each leg has its own calibrated geometry (lengths, masses, inertias are runtime
 * values); the structural layout is the one the library was generated for.
 */
#include <stddef.h>

#include "pmleg_f32.h"

#define NLEGS 4

/* Provided by the board support package in a real build; stubs here. */
static float target_z(int leg, unsigned tick) { return -0.26f + 0.02f * (float)((tick + (unsigned)leg * 250u) % 1000u) / 1000.0f; }
static void command_servos(int leg, const float theta[3], const float thetad[3], const float tau[3])
{
    (void)leg; (void)theta; (void)thetad; (void)tau;
}
static void report_fault(int leg, int status) { (void)leg; (void)status; }

static pmlegf_geometry legs[NLEGS];

static void calibrate(void)
{
    int k;
    for (k = 0; k < NLEGS; ++k) {
        legs[k] = pmlegf_default_geometry;
        legs[k].l1 += 0.0005f * (float)k;          /* measured arm length of this leg */
    }
}

/* One control tick for one leg: IK, Jacobian (joint velocity feed-forward) and
 * inverse dynamics (torque feed-forward with the expected foot force), in one call
 * that computes the kinematics they share once. The same values as
 * pmlegf_ik(x, theta, NULL), pmlegf_jacobian(x, J) and pmlegf_inverse_dynamics(...)
 * called one after the other (bit for bit without floating-point contraction, as
 * with -std=c99), at about 70% of their cost. */
static int update_leg(int leg, unsigned tick)
{
    const float x[PMLEGF_NX] = {target_z(leg, tick), 0.05f, -0.02f};
    const float xd[PMLEGF_NX] = {0.02f, 0.0f, 0.0f};
    const float xdd[PMLEGF_NX] = {0.0f, 0.0f, 0.0f};
    const float f_foot[3] = {0.0f, 0.0f, 25.0f};     /* a quarter of the body weight */
    float theta[PMLEGF_NJOINT], J[9], thetad[3], tau[3];
    int s, i;
    s = pmlegf_leg_update(&legs[leg], x, xd, xdd, f_foot, theta, J, tau);
    if (s != PMLEGF_OK)
        return s;                                    /* nothing was written */
    for (i = 0; i < 3; ++i)
        thetad[i] = J[3 * i] * xd[0] + J[3 * i + 1] * xd[1] + J[3 * i + 2] * xd[2];
    command_servos(leg, theta, thetad, tau);
    return PMLEGF_OK;
}

int main(void)
{
    unsigned tick;
    calibrate();
    for (tick = 0;; ++tick) {              /* 1 kHz in a real build: wait for the timer here */
        int leg;
        for (leg = 0; leg < NLEGS; ++leg) {
            const int s = update_leg(leg, tick);
            if (s != PMLEGF_OK)
                report_fault(leg, s);
        }
    }
}
