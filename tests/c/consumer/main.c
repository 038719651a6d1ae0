/* A user's program: calls both APIs of pmleg through the CMake target pmleg::pmleg
 * (tests/test_c_package.py builds it with add_subdirectory and with find_package).
 *
 *   consumer [z psi_x psi_y]      (default: -0.30 0.10 -0.05)
 *
 * Prints one line per API, "<function> <status> <theta_1> <theta_2> <theta_3>",
 * theta in radians at round-trip precision (0 where the call failed), and exits 0
 * only when both calls return OK. */
#include <stdio.h>
#include <stdlib.h>

#include "pmleg.h"
#include "pmleg_f32.h"

int main(int argc, char **argv)
{
    double x[3] = {-0.30, 0.10, -0.05};
    float xf[3];
    double theta[3] = {0.0, 0.0, 0.0};
    float thetaf[3] = {0.0f, 0.0f, 0.0f};
    int i, status, statusf;

    if (argc != 1 && argc != 4) {
        fprintf(stderr, "usage: %s [z psi_x psi_y]\n", argv[0]);
        return 2;
    }
    for (i = 0; i < 3; i++) {
        if (argc == 4)
            x[i] = strtod(argv[i + 1], NULL);
        xf[i] = (float)x[i];
    }
    status = pmleg_ik(&pmleg_default_geometry, x, theta, NULL);
    statusf = pmlegf_ik(&pmlegf_default_geometry, xf, thetaf, NULL);
    printf("pmleg_ik %d %.17g %.17g %.17g\n", status, theta[0], theta[1], theta[2]);
    printf("pmlegf_ik %d %.9g %.9g %.9g\n", statusf, (double)thetaf[0], (double)thetaf[1], (double)thetaf[2]);
    return status == PMLEG_OK && statusf == PMLEGF_OK ? 0 : 1;
}
