/* C baseline of a batch of RK4 trajectories: the practical limit of this machine for
 * the package's simulate_batch(method="rk4") (issue 13).
 *
 * The same arithmetic as the package's RK4 (integrate/rk4.py, benchmarks/rk4.c) on the
 * right-hand side the package integrates the case with, for N trajectories at once:
 *
 *   - structure of arrays: component j of trajectory i at y[j * n + i], parameters
 *     either one vector shared by all (MODE shared) or one per trajectory, parameter j
 *     of trajectory i at P[j * n + i] (MODE per);
 *   - trajectories in blocks of BLOCK, each block stepped to the end while it stays in
 *     the L1/L2 cache; OpenMP hands the blocks to the threads (OMP_NUM_THREADS);
 *   - per stage, one loop over the block computes sin and cos of the angles with
 *     libm's scalar functions (gcc does not vectorise a loop that calls them under IEEE
 *     math; it merges each pair into one sincos call), and a second loop does the
 *     algebra of the right-hand side and the RK4 update: that loop has no call, so gcc
 *     vectorises it (-O3 -march=native).
 *
 * The algebra is build/batch_rhs_lane.h (sp_rhs_lane), which benchmarks/batch.py
 * translates from the package's generated Python right-hand side (Model.functions:
 * model/_equations.py, rhs_vertical for the seed), the same operations in the same
 * order with sin/cos of the angles as inputs; so the C program computes what the
 * package computes, and batch.py checks that its final states equal simulate's.
 *
 * Built by benchmarks/batch.py: gcc -O3 -march=native -std=c99 -ffp-contract=off
 * -fopenmp (IEEE: no FMA contraction, no -ffast-math; the results equal the package's
 * to rounding). With -ffast-math (a variant for information) gcc calls libmvec's vector
 * sin/cos and reassociates; with -DSP_LIBMVEC (and -fno-math-errno) the trig loop calls
 * libmvec's vector sin/cos under otherwise IEEE arithmetic (a diagnostic: the cost of
 * the scalar trig).
 *
 * Usage: batch_rk4 N_TRAJ N_STEPS H BLOCK MODE IN_FILE OUT_FILE REPEAT
 *   IN_FILE: float64, y0 as 4 x N (SoA), then p as 14 values (shared) or 14 x N (per);
 *   OUT_FILE: float64, the final states of the last repeat, 4 x N (SoA).
 * Prints one JSON object: threads, n_traj, steps, loop_s and loop_cpu_s (wall and
 * process CPU time of each repeat's stepping, each from the initial states).
 */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef SP_LIBMVEC
/* glibc's libmvec, declared as math-vector.h does under -ffast-math */
#pragma omp declare simd notinbranch
extern double sin(double);
#pragma omp declare simd notinbranch
extern double cos(double);
#define SP_TRIG_SIMD _Pragma("omp simd")
#else
#define SP_TRIG_SIMD
#endif

#include "batch_rhs_lane.h"

#define MAXB 1024

static double clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Work arrays of one block (one per thread). */
typedef struct {
    double y[4][MAXB], tmp[4][MAXB], k1[4][MAXB], k2[4][MAXB], k[4][MAXB];
    double sphi[MAXB], cphi[MAXB], sth[MAXB], cth[MAXB];
} work_t;

/* sin and cos of phi: in one loop, where gcc merges them into one scalar sincos call
 * (the IEEE build); in two loops with -DSP_SPLIT_TRIG, which gcc vectorises where a
 * vector sin and cos are declared (-ffast-math, -DSP_LIBMVEC; it does not vectorise
 * a sincos). */
#ifdef SP_SPLIT_TRIG
#define SP_TRIG_LOOPS(s)                                                          \
    SP_TRIG_SIMD for (int l = 0; l < nb; l++) w->sphi[l] = sin(s[1][l]);          \
    SP_TRIG_SIMD for (int l = 0; l < nb; l++) w->cphi[l] = cos(s[1][l]);
#else
#define SP_TRIG_LOOPS(s)                                                          \
    for (int l = 0; l < nb; l++) {                                                \
        w->sphi[l] = sin(s[1][l]);                                                \
        w->cphi[l] = cos(s[1][l]);                                                \
    }
#endif

/* sin/cos of theta and phi of the state s, lanes 0..nb-1. Theta's only where the
 * lane's axis is tilted (sin_tau != 0), as in the generated right-hand side. */
#define TRIG(s, TILTED)                                                  \
    do {                                                                 \
        SP_TRIG_LOOPS(s)                                                 \
        if (SP_THETA_TRIG == 1) {                                        \
            for (int l = 0; l < nb; l++) {                               \
                w->sth[l] = sin(s[0][l]);                                \
                w->cth[l] = cos(s[0][l]);                                \
            }                                                            \
        } else if (SP_THETA_TRIG == 2) {                                 \
            for (int l = 0; l < nb; l++) {                               \
                if (TILTED(l)) {                                         \
                    w->sth[l] = sin(s[0][l]);                            \
                    w->cth[l] = cos(s[0][l]);                            \
                } else {                                                 \
                    w->sth[l] = 0.0;                                     \
                    w->cth[l] = 1.0;                                     \
                }                                                        \
            }                                                            \
        }                                                                \
    } while (0)

#define LANE(s, l, o)                                                              \
    SP_LANE_CALL(PAR, l, s[0][l], s[1][l], s[2][l], s[3][l], w->sth[l], w->cth[l],  \
                 w->sphi[l], w->cphi[l], o)

/* One block from its initial states over n_steps RK4 steps; PAR(j, l) is parameter j
 * of lane l, TILTED(l) whether lane l's axis is tilted. */
#define DEFINE_BLOCK(NAME, ...)                                             \
    static void NAME(work_t *restrict w, int nb, long n_steps, double h,           \
                     __VA_ARGS__)                                                  \
    {                                                                              \
        const double h2 = 0.5 * h, h6 = h / 6.0;                                   \
        for (long i = 0; i < n_steps; i++) {                                       \
            TRIG(w->y, TILTED);                                                    \
            for (int l = 0; l < nb; l++) {                                         \
                double o[4];                                                       \
                LANE(w->y, l, o);                                                  \
                for (int j = 0; j < 4; j++) {                                      \
                    w->k1[j][l] = o[j];                                            \
                    w->tmp[j][l] = w->y[j][l] + h2 * o[j];                         \
                }                                                                  \
            }                                                                      \
            TRIG(w->tmp, TILTED);                                                  \
            for (int l = 0; l < nb; l++) {                                         \
                double o[4];                                                       \
                LANE(w->tmp, l, o);                                                \
                for (int j = 0; j < 4; j++) {                                      \
                    w->k2[j][l] = o[j];                                            \
                    w->tmp[j][l] = w->y[j][l] + h2 * o[j];                         \
                }                                                                  \
            }                                                                      \
            TRIG(w->tmp, TILTED);                                                  \
            for (int l = 0; l < nb; l++) {                                         \
                double o[4];                                                       \
                LANE(w->tmp, l, o);                                                \
                for (int j = 0; j < 4; j++) {                                      \
                    w->k[j][l] = o[j]; /* k3 */                                    \
                    w->tmp[j][l] = w->y[j][l] + h * o[j];                          \
                }                                                                  \
            }                                                                      \
            TRIG(w->tmp, TILTED);                                                  \
            for (int l = 0; l < nb; l++) {                                         \
                double o[4];                                                       \
                LANE(w->tmp, l, o);                                                \
                for (int j = 0; j < 4; j++)                                        \
                    w->y[j][l] += h6 * (w->k1[j][l] + 2.0 * (w->k2[j][l] +         \
                                        w->k[j][l]) + o[j]);                       \
            }                                                                      \
        }                                                                          \
    }

/* the package computes h / 6.0 * (...) and 0.5 * h * k: (0.5 * h) * k, (h / 6.0) * (...) */

#define PAR(j, l) ps[j]
#define TILTED(l) shared_tilted
DEFINE_BLOCK(block_shared, const double *restrict ps, int shared_tilted)
#undef PAR
#undef TILTED
#define PAR(j, l) pl[(size_t)(j) * (size_t)stride + (size_t)(l)]
#define TILTED(l) (PAR(SP_TILT_INDEX, l) != 0.0)
DEFINE_BLOCK(block_per, const double *restrict pl, long stride)
#undef PAR
#undef TILTED

int main(int argc, char **argv)
{
    if (argc != 9) {
        fprintf(stderr, "usage: %s N_TRAJ N_STEPS H BLOCK MODE IN_FILE OUT_FILE REPEAT\n",
                argv[0]);
        return 2;
    }
    const long n = strtol(argv[1], NULL, 10);
    const long n_steps = strtol(argv[2], NULL, 10);
    const double h = strtod(argv[3], NULL);
    const int block = (int)strtol(argv[4], NULL, 10);
    const int per = strcmp(argv[5], "per") == 0;
    const int repeat = (int)strtol(argv[8], NULL, 10);
    if (n < 1 || n_steps < 1 || !(h > 0.0) || block < 1 || block > MAXB || repeat < 1 ||
        (!per && strcmp(argv[5], "shared") != 0)) {
        fprintf(stderr, "bad arguments (N_TRAJ, N_STEPS, REPEAT >= 1, H > 0, "
                        "1 <= BLOCK <= %d, MODE shared|per)\n", MAXB);
        return 2;
    }
    const size_t n_par = per ? (size_t)SP_NPARAM * (size_t)n : SP_NPARAM;
    double *y0 = malloc(sizeof(double) * 4 * (size_t)n);
    double *y = malloc(sizeof(double) * 4 * (size_t)n);
    double *P = malloc(sizeof(double) * n_par);
    if (!y0 || !y || !P) return 1;
    FILE *f = fopen(argv[6], "rb");
    if (!f || fread(y0, sizeof(double), 4 * (size_t)n, f) != 4 * (size_t)n ||
        fread(P, sizeof(double), n_par, f) != n_par) {
        fprintf(stderr, "cannot read %s\n", argv[6]);
        return 1;
    }
    fclose(f);
    const int shared_tilted = !per && P[SP_TILT_INDEX] != 0.0;
    const long n_blocks = (n + block - 1) / block;

    int threads = 1;
    double *loop_s = malloc(sizeof(double) * (size_t)repeat);
    double *loop_cpu_s = malloc(sizeof(double) * (size_t)repeat);
    for (int r = 0; r < repeat; r++) {
        const double t0 = omp_get_wtime(), c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID);
#pragma omp parallel
        {
#pragma omp single
            threads = omp_get_num_threads();
            work_t *w = aligned_alloc(64, sizeof(work_t));
            for (int l = 0; l < MAXB; l++) { /* theta's trig where it is not computed */
                w->sth[l] = 0.0;
                w->cth[l] = 1.0;
            }
#pragma omp for schedule(dynamic, 1)
            for (long b = 0; b < n_blocks; b++) {
                const long i0 = b * block;
                const int nb = (int)(n - i0 < block ? n - i0 : block);
                for (int j = 0; j < 4; j++)
                    memcpy(w->y[j], y0 + (size_t)j * n + i0, sizeof(double) * nb);
                if (per) {
                    /* the block's parameters: P[j * n + i0 + l], stride n */
                    block_per(w, nb, n_steps, h, P + i0, n);
                } else {
                    block_shared(w, nb, n_steps, h, P, shared_tilted);
                }
                for (int j = 0; j < 4; j++)
                    memcpy(y + (size_t)j * n + i0, w->y[j], sizeof(double) * nb);
            }
            free(w);
        }
        loop_s[r] = omp_get_wtime() - t0;
        loop_cpu_s[r] = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0;
    }
    f = fopen(argv[7], "wb");
    if (!f || fwrite(y, sizeof(double), 4 * (size_t)n, f) != 4 * (size_t)n) {
        fprintf(stderr, "cannot write %s\n", argv[7]);
        return 1;
    }
    fclose(f);
    printf("{\"threads\": %d, \"n_traj\": %ld, \"steps\": %ld, \"block\": %d, "
           "\"mode\": \"%s\", \"loop_s\": [", threads, n, n_steps, block,
           per ? "per" : "shared");
    for (int r = 0; r < repeat; r++) printf("%s%.9g", r ? ", " : "", loop_s[r]);
    printf("], \"loop_cpu_s\": [");
    for (int r = 0; r < repeat; r++) printf("%s%.9g", r ? ", " : "", loop_cpu_s[r]);
    printf("]}\n");
    free(y0);
    free(y);
    free(P);
    free(loop_s);
    free(loop_cpu_s);
    return 0;
}
