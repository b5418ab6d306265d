/* Hand-written reference for the benchmarks: the quadrotor's f (plus layout, NED, 3-2-1
 * Euler angles, as in models/quadrotor.py) typed by hand, and classical RK4 loops.
 * This is the practical limit symdyn's generated code is measured against; it is NOT used
 * by symdyn itself. p = {m, g, l, k, Ix, Iy, Iz, D}.
 *
 *   quad_rk4_trajectory: one trajectory, scalar code.
 *   quad_rk4_batch_soa:  N trajectories in structure-of-arrays layout (x[i*N + j] is state i
 *                        of trajectory j, p likewise), per-trajectory parameters, chunks of
 *                        CHUNK trajectories vectorised with omp simd, chunks across threads.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#if defined(SYMDYN_BATCH_VECTOR_MATH) && defined(_OPENMP) && defined(__x86_64__) && \
    defined(__GLIBC__) && !defined(__FAST_MATH__)
/* The same vector-math declarations symdyn's batch kernel makes (glibc only declares them
 * under -ffast-math): the reference gets libmvec's vector sin/cos too, for a fair limit. */
#pragma omp declare simd notinbranch
double sin(double);
#pragma omp declare simd notinbranch
double cos(double);
#endif

#define NX 12
#define NU 4
#define NP 8

static inline void quad_f(const double *restrict x, const double *restrict u,
                          const double *restrict p, double *restrict dx) {
    const double m = p[0], g = p[1], l = p[2], k = p[3];
    const double Ix = p[4], Iy = p[5], Iz = p[6], D = p[7];
    const double sphi = sin(x[6]), cphi = cos(x[6]);
    const double sth = sin(x[7]), cth = cos(x[7]);
    const double spsi = sin(x[8]), cpsi = cos(x[8]);
    const double T = u[0] + u[1] + u[2] + u[3];
    const double P = x[9], Q = x[10], R = x[11];
    const double w = Q * sphi + R * cphi;
    dx[0] = x[3];
    dx[1] = x[4];
    dx[2] = x[5];
    dx[3] = (-D * x[3] - (sphi * spsi + sth * cphi * cpsi) * T) / m;
    dx[4] = (-D * x[4] - (-sphi * cpsi + spsi * sth * cphi) * T) / m;
    dx[5] = (-D * x[5] + g * m - T * cphi * cth) / m;
    dx[6] = P + w * sth / cth;
    dx[7] = Q * cphi - R * sphi;
    dx[8] = w / cth;
    dx[9] = ((Iy - Iz) * Q * R + l * (u[3] - u[1])) / Ix;
    dx[10] = ((Iz - Ix) * P * R + l * (u[0] - u[2])) / Iy;
    dx[11] = ((Ix - Iy) * P * Q + k * (u[0] - u[1] + u[2] - u[3])) / Iz;
}

void quad_rk4_trajectory(double *x, const double *u, const double *p, double dt,
                         int64_t n_steps) {
    double k1[NX], k2[NX], k3[NX], k4[NX], s[NX];
    for (int64_t step = 0; step < n_steps; ++step) {
        quad_f(x, u, p, k1);
        for (int i = 0; i < NX; ++i) s[i] = x[i] + 0.5 * dt * k1[i];
        quad_f(s, u, p, k2);
        for (int i = 0; i < NX; ++i) s[i] = x[i] + 0.5 * dt * k2[i];
        quad_f(s, u, p, k3);
        for (int i = 0; i < NX; ++i) s[i] = x[i] + dt * k3[i];
        quad_f(s, u, p, k4);
        for (int i = 0; i < NX; ++i)
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

#define CHUNK 64

/* f for one chunk in SoA: arrays [NX][CHUNK], inputs [NU][CHUNK], params [NP][CHUNK]. */
static inline void quad_f_chunk(int64_t c, double x[NX][CHUNK], double u[NU][CHUNK],
                                double p[NP][CHUNK], double dx[NX][CHUNK]) {
#pragma omp simd
    for (int64_t j = 0; j < c; ++j) {
        const double m = p[0][j], g = p[1][j], l = p[2][j], k = p[3][j];
        const double Ix = p[4][j], Iy = p[5][j], Iz = p[6][j], D = p[7][j];
        const double sphi = sin(x[6][j]), cphi = cos(x[6][j]);
        const double sth = sin(x[7][j]), cth = cos(x[7][j]);
        const double spsi = sin(x[8][j]), cpsi = cos(x[8][j]);
        const double T = u[0][j] + u[1][j] + u[2][j] + u[3][j];
        const double P = x[9][j], Q = x[10][j], R = x[11][j];
        const double w = Q * sphi + R * cphi;
        dx[0][j] = x[3][j];
        dx[1][j] = x[4][j];
        dx[2][j] = x[5][j];
        dx[3][j] = (-D * x[3][j] - (sphi * spsi + sth * cphi * cpsi) * T) / m;
        dx[4][j] = (-D * x[4][j] - (-sphi * cpsi + spsi * sth * cphi) * T) / m;
        dx[5][j] = (-D * x[5][j] + g * m - T * cphi * cth) / m;
        dx[6][j] = P + w * sth / cth;
        dx[7][j] = Q * cphi - R * sphi;
        dx[8][j] = w / cth;
        dx[9][j] = ((Iy - Iz) * Q * R + l * (u[3][j] - u[1][j])) / Ix;
        dx[10][j] = ((Iz - Ix) * P * R + l * (u[0][j] - u[2][j])) / Iy;
        dx[11][j] = ((Ix - Iy) * P * Q + k * (u[0][j] - u[1][j] + u[2][j] - u[3][j])) / Iz;
    }
}

void quad_rk4_batch_soa(int64_t N, double *x, const double *u, const double *p, double dt,
                        int64_t n_steps, int n_threads) {
    const int64_t n_chunks = (N + CHUNK - 1) / CHUNK;
#pragma omp parallel for schedule(static) num_threads(n_threads)
    for (int64_t chunk = 0; chunk < n_chunks; ++chunk) {
        const int64_t j0 = chunk * CHUNK;
        const int64_t c = (N - j0) < CHUNK ? (N - j0) : CHUNK;
        double xs[NX][CHUNK], s[NX][CHUNK], k1[NX][CHUNK], k2[NX][CHUNK], k3[NX][CHUNK],
            k4[NX][CHUNK], uu[NU][CHUNK], pp[NP][CHUNK];
        for (int i = 0; i < NX; ++i) memcpy(xs[i], x + i * N + j0, c * sizeof(double));
        for (int i = 0; i < NU; ++i) memcpy(uu[i], u + i * N + j0, c * sizeof(double));
        for (int i = 0; i < NP; ++i) memcpy(pp[i], p + i * N + j0, c * sizeof(double));
        for (int64_t step = 0; step < n_steps; ++step) {
            quad_f_chunk(c, xs, uu, pp, k1);
            for (int i = 0; i < NX; ++i)
#pragma omp simd
                for (int64_t j = 0; j < c; ++j) s[i][j] = xs[i][j] + 0.5 * dt * k1[i][j];
            quad_f_chunk(c, s, uu, pp, k2);
            for (int i = 0; i < NX; ++i)
#pragma omp simd
                for (int64_t j = 0; j < c; ++j) s[i][j] = xs[i][j] + 0.5 * dt * k2[i][j];
            quad_f_chunk(c, s, uu, pp, k3);
            for (int i = 0; i < NX; ++i)
#pragma omp simd
                for (int64_t j = 0; j < c; ++j) s[i][j] = xs[i][j] + dt * k3[i][j];
            quad_f_chunk(c, s, uu, pp, k4);
            for (int i = 0; i < NX; ++i)
#pragma omp simd
                for (int64_t j = 0; j < c; ++j)
                    xs[i][j] += dt / 6.0 * (k1[i][j] + 2.0 * k2[i][j] + 2.0 * k3[i][j] + k4[i][j]);
        }
        for (int i = 0; i < NX; ++i) memcpy(x + i * N + j0, xs[i], c * sizeof(double));
    }
}
