/* Hand-written C baseline: the classical RK4 on the compact equations of the seed's
 * geometry (vertical fixed axis, joint axes at 90 degrees), written from the
 * Lagrangian by hand, not generated.
 *
 * With q = (theta, phi) the kinetic energy is T = (A(phi) theta_dot^2
 * + 2 B(phi) theta_dot phi_dot + C phi_dot^2) / 2 and V = -G cos(phi) with
 *
 *     A(phi) = A0 - D cos^2(phi),   B(phi) = E cos(phi),   C constant,
 *     A0 = J_G1 + M1 xi1^2 + M2 L1^2 + J_y2 + M2 xi2^2,
 *     D  = J_y2 + M2 xi2^2 - J_x2,   E = M2 L1 xi2,   C = J_z2 + M2 xi2^2,
 *     G  = g M2 xi2,
 *
 * so A'(phi) = 2 D sin cos, B'(phi) = -E sin, and Lagrange's equations read
 * M(phi) q'' = f with M = [[A, B], [B, C]] and
 *
 *     f0 = -A' theta_dot phi_dot - B' phi_dot^2,
 *     f1 = A' theta_dot^2 / 2 - G sin(phi).
 *
 * One sin and one cos per evaluation (gcc merges them into one sincos call); the
 * constants are formed once from the parameter vector. theta is cyclic: it does not
 * enter.
 *
 * Usage: rk4_compact N_STEPS H OUT_EVERY Y0 Y1 Y2 Y3 P0 ... P13 (the package's
 * parameter vector, in the order of spatial_pendulum.model._equations.PARAMETERS;
 * the cosines and sines of the geometry, P10 .. P13, must be those of tilt 0 and
 * axis angle 90 degrees: checked to 1e-15).
 * Prints one JSON object as rk4.c does: steps, h, loop_s, loop_cpu_s, ns_per_step,
 * n_out, y (final state, %.17g).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define NPARAM 14

static double clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct {
    double A0, D, E, C, G;
} compact;

static inline void rhs(const compact *k, const double *y, double *out)
{
    const double s = sin(y[1]), c = cos(y[1]);
    const double thd = y[2], phd = y[3];
    const double A = k->A0 - k->D * c * c;
    const double B = k->E * c;
    const double dA = 2.0 * k->D * s * c;
    const double dB = -k->E * s;
    const double f0 = -dA * thd * phd - dB * phd * phd;
    const double f1 = 0.5 * dA * thd * thd - k->G * s;
    const double det = A * k->C - B * B;
    out[0] = thd;
    out[1] = phd;
    out[2] = (k->C * f0 - B * f1) / det;
    out[3] = (A * f1 - B * f0) / det;
}

int main(int argc, char **argv)
{
    if (argc != 8 + NPARAM) {
        fprintf(stderr, "usage: %s N_STEPS H OUT_EVERY Y0 Y1 Y2 Y3 P0 ... P%d\n", argv[0],
                NPARAM - 1);
        return 2;
    }
    const long n_steps = strtol(argv[1], NULL, 10);
    const double h = strtod(argv[2], NULL);
    const long out_every = strtol(argv[3], NULL, 10);
    if (n_steps < 1 || out_every < 1 || !(h > 0.0)) {
        fprintf(stderr, "N_STEPS, OUT_EVERY must be >= 1 and H > 0\n");
        return 2;
    }
    double y[4], p[NPARAM];
    for (int j = 0; j < 4; j++) y[j] = strtod(argv[4 + j], NULL);
    for (int j = 0; j < NPARAM; j++) p[j] = strtod(argv[8 + j], NULL);
    /* p: M1 L1 xi1 J_G1 M2 xi2 J_x2 J_y2 J_z2 g cos_tau sin_tau cos_alpha sin_alpha */
    if (fabs(p[10] - 1.0) > 1e-15 || fabs(p[11]) > 1e-15 || fabs(p[12]) > 1e-15
            || fabs(p[13] - 1.0) > 1e-15) {
        fprintf(stderr, "the compact equations hold for tilt 0 and axis angle 90 degrees\n");
        return 2;
    }
    const double M1 = p[0], L1 = p[1], xi1 = p[2], J_G1 = p[3], M2 = p[4], xi2 = p[5];
    const double J_x2 = p[6], J_y2 = p[7], J_z2 = p[8], g = p[9];
    compact k;
    k.C = J_z2 + M2 * xi2 * xi2;
    k.D = J_y2 + M2 * xi2 * xi2 - J_x2;
    k.A0 = J_G1 + M1 * xi1 * xi1 + M2 * L1 * L1 + J_y2 + M2 * xi2 * xi2;
    k.E = M2 * L1 * xi2;
    k.G = g * M2 * xi2;

    const long n_out = n_steps / out_every + 1;
    double *y_out = malloc(sizeof(double) * 4 * (size_t)n_out);
    if (!y_out) return 1;
    for (int j = 0; j < 4; j++) y_out[j] = y[j];
    long n_saved = 1;

    double k1[4], k2[4], k3[4], k4[4], tmp[4];
    long until_out = out_every; /* a countdown: no integer division per step */
    const double t0 = clock_s(CLOCK_MONOTONIC), c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID);
    for (long i = 0; i < n_steps; i++) {
        rhs(&k, y, k1);
        for (int j = 0; j < 4; j++) tmp[j] = y[j] + 0.5 * h * k1[j];
        rhs(&k, tmp, k2);
        for (int j = 0; j < 4; j++) tmp[j] = y[j] + 0.5 * h * k2[j];
        rhs(&k, tmp, k3);
        for (int j = 0; j < 4; j++) tmp[j] = y[j] + h * k3[j];
        rhs(&k, tmp, k4);
        for (int j = 0; j < 4; j++)
            y[j] += h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
        if (--until_out == 0) {
            for (int j = 0; j < 4; j++) y_out[4 * n_saved + j] = y[j];
            n_saved++;
            until_out = out_every;
        }
    }
    const double loop_s = clock_s(CLOCK_MONOTONIC) - t0;
    const double loop_cpu_s = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0;

    printf("{\"steps\": %ld, \"h\": %.17g, \"loop_s\": %.9g, \"loop_cpu_s\": %.9g, "
           "\"ns_per_step\": %.6g, \"n_out\": %ld, \"y\": [%.17g, %.17g, %.17g, %.17g]}\n",
           n_steps, h, loop_s, loop_cpu_s, 1e9 * loop_s / (double)n_steps, n_saved, y[0],
           y[1], y[2], y[3]);
    free(y_out);
    return 0;
}
