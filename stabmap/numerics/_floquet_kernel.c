/* Half-period maps of q'' + (mean + cos(frequency t) amplitude) q = 0, in C.
 *
 * The commutator-free Magnus step of order 4 (Blanes & Moan 2006) with the
 * exact frozen flows of stabmap/numerics/floquet.py (frozen_flow): truncated
 * cosine and sine series evaluated Paterson-Stockmeyer style, scaling and
 * squaring.  Called through ctypes (stabmap/numerics/floquet_kernel.py),
 * which releases the GIL for the call.
 *
 * LANES points are integrated side by side: every matrix entry is a vector of
 * LANES doubles (GCC/Clang vector extensions), so each arithmetic operation
 * is one operation on every lane alike.  A lane whose point has taken all its
 * steps (or squarings) keeps its values by selection, never by arithmetic, and
 * the lanes of a partial group hold copies of a real point: a point's result
 * is the same in whatever group, batch or thread it falls.
 *
 * Only C11 and libm; no -ffast-math and no contraction into fused
 * multiply-adds (-ffp-contract=off): every lane does the same IEEE operations
 * in the same order, so the builds for different vector widths give the same
 * bits, and the results agree with the numpy route to round-off.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* One lane vector fills one SIMD register: 2 doubles (SSE2, the x86-64
 * baseline) or 4 (AVX, the _floquet_kernel_avx2 build of this file).  Wider
 * vectors than the registers measured 2-4x slower (spills). */
#ifndef LANES
#if defined(__AVX__)
#define LANES 4
#else
#define LANES 2
#endif
#endif

#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

typedef double lane __attribute__((vector_size(LANES * sizeof(double))));
typedef int64_t lane_mask __attribute__((vector_size(LANES * sizeof(int64_t))));

/* out = left @ right on size x size matrices of lanes, summed in q order. */
static inline __attribute__((always_inline)) void product(const lane *restrict left,
                                                          const lane *restrict right,
                                                          lane *restrict out, const int size)
{
    for (int i = 0; i < size; ++i) {
        for (int j = 0; j < size; ++j) {
            lane sum = left[i * size] * right[j];
            for (int q = 1; q < size; ++q)
                sum += left[i * size + q] * right[q * size + j];
            out[i * size + j] = sum;
        }
    }
}

/* target = mask ? source : target, lane by lane (a selection, no arithmetic). */
static inline __attribute__((always_inline)) void select_lanes(lane *restrict target,
                                                               const lane *restrict source,
                                                               const lane_mask *mask,
                                                               const int count)
{
    for (int e = 0; e < count; ++e) {
        lane_mask s = (lane_mask)source[e], t = (lane_mask)target[e];
        target[e] = (lane)((s & *mask) | (t & ~*mask));
    }
}

struct scratch {
    lane *phi, *product, *flow;              /* size x size */
    lane *mean, *amplitude, *x, *x2, *cube;  /* m x m */
    lane *series, *temporary;                /* 2 (m x m), m x m */
};

/* One group of LANES points; m is a constant in the specialised copies. */
static inline __attribute__((always_inline)) void group(
    const int m, const int64_t *restrict points, const int width, const double *restrict mean,
    const double *restrict amplitude, const double *restrict frequency,
    const double *restrict span, const int64_t *restrict steps, const double *restrict nodes,
    const double *restrict weights, const double *restrict coefficients, const int blocks,
    const double scaled_norm, double *restrict result, struct scratch *restrict s)
{
    const int size = 2 * m, mm = m * m, square = size * size;
    lane *phi = s->phi, *prod = s->product, *flow = s->flow;
    lane *x = s->x, *x2 = s->x2, *cube = s->cube, *temporary = s->temporary;
    lane *cosine = s->series, *sine = s->series + mm;
    lane h, omega, step, weight, norm, scale2;
    int64_t count[LANES], squarings[LANES];
    int64_t most = 0, least = INT64_MAX;
    for (int l = 0; l < LANES; ++l) {
        /* lanes beyond width repeat the last point: valid numbers, discarded */
        const int64_t p = points[l < width ? l : width - 1];
        count[l] = steps[p];
        h[l] = span[p] / (double)steps[p];
        omega[l] = frequency[p];
        for (int e = 0; e < mm; ++e) {
            s->mean[e][l] = mean[p * mm + e];
            s->amplitude[e][l] = amplitude[p * mm + e];
        }
        if (count[l] > most)
            most = count[l];
        if (count[l] < least)
            least = count[l];
    }
    for (int e = 0; e < square; ++e)
        phi[e] = (lane){0};
    for (int i = 0; i < size; ++i)
        phi[i * size + i] += 1.0;
    for (int64_t k = 0; k < most; ++k) {
        double c1[LANES], c2[LANES];
        for (int l = 0; l < LANES; ++l) {
            const double t0 = (double)k * h[l];
            c1[l] = cos(omega[l] * (t0 + nodes[0] * h[l]));
            c2[l] = cos(omega[l] * (t0 + nodes[1] * h[l]));
        }
        for (int stage = 0; stage < 2; ++stage) {
            /* Q = mean + 2 (a c1 + b c2) amplitude: first (a2, a1), then (a1, a2) */
            const double a = weights[stage == 0 ? 1 : 0], b = weights[stage == 0 ? 0 : 1];
            for (int l = 0; l < LANES; ++l)
                weight[l] = 2.0 * (a * c1[l] + b * c2[l]);
            step = 0.5 * h;
            /* X = step^2 Q and its infinity norm (row sums in j order) */
            norm = (lane){0};
            for (int i = 0; i < m; ++i) {
                lane row = (lane){0};
                for (int j = 0; j < m; ++j) {
                    const int e = i * m + j;
                    x[e] = (step * step) * (s->mean[e] + weight * s->amplitude[e]);
                    for (int l = 0; l < LANES; ++l)
                        row[l] += fabs(x[e][l]);
                }
                for (int l = 0; l < LANES; ++l)
                    norm[l] = row[l] > norm[l] ? row[l] : norm[l];
            }
            int64_t deepest = 0;
            for (int l = 0; l < LANES; ++l) {
                squarings[l] = 0;
                if (norm[l] > scaled_norm) {
                    const double levels = ceil(log(norm[l] / scaled_norm) / log(4.0));
                    squarings[l] = levels > 0.0 ? (int64_t)levels : 0;
                }
                if (squarings[l] > deepest)
                    deepest = squarings[l];
            }
            if (deepest > 0) {
                /* halve the step s times (X / 4^s); lanes with s = 0 scale by 1 */
                for (int l = 0; l < LANES; ++l) {
                    const double factor = ldexp(1.0, -(int)squarings[l]);
                    step[l] = step[l] * factor;
                    scale2[l] = factor * factor;
                }
                for (int e = 0; e < mm; ++e)
                    x[e] = x[e] * scale2;
            }
            product(x, x, x2, m);
            product(x2, x, cube, m);
            /* Paterson-Stockmeyer: p = B0 + Y (B1 + Y B2), Y = X^3, B_j quadratic */
            for (int kind = 0; kind < 2; ++kind) {
                lane *series = s->series + kind * mm;
                const double *c = coefficients + 3 * (kind * blocks + blocks - 1);
                for (int i = 0; i < m; ++i)
                    for (int j = 0; j < m; ++j) {
                        const int e = i * m + j;
                        series[e] = c[0] * (i == j ? 1.0 : 0.0) + c[1] * x[e] + c[2] * x2[e];
                    }
                for (int block = blocks - 2; block >= 0; --block) {
                    c = coefficients + 3 * (kind * blocks + block);
                    product(cube, series, temporary, m);
                    for (int i = 0; i < m; ++i)
                        for (int j = 0; j < m; ++j) {
                            const int e = i * m + j;
                            series[e] = c[0] * (i == j ? 1.0 : 0.0) + c[1] * x[e]
                                        + c[2] * x2[e] + temporary[e];
                        }
                }
            }
            /* flow = [[C, step S], [-(X S) / step, C]] */
            product(x, sine, temporary, m);
            for (int i = 0; i < m; ++i)
                for (int j = 0; j < m; ++j) {
                    const int e = i * m + j;
                    flow[i * size + j] = cosine[e];
                    flow[(m + i) * size + m + j] = cosine[e];
                    flow[i * size + m + j] = step * sine[e];
                    flow[(m + i) * size + j] = -temporary[e] / step;
                }
            for (int64_t level = 0; level < deepest; ++level) {
                product(flow, flow, prod, size);
                lane_mask active;
                for (int l = 0; l < LANES; ++l)
                    active[l] = squarings[l] > level ? -1 : 0;
                select_lanes(flow, prod, &active, square);
            }
            /* Phi <- flow Phi, for the lanes that still step */
            product(flow, phi, prod, size);
            if (k < least) {
                lane *swap = phi;  /* every lane steps: take the product whole */
                phi = prod;
                prod = swap;
            } else {
                lane_mask active;
                for (int l = 0; l < LANES; ++l)
                    active[l] = k < count[l] ? -1 : 0;
                select_lanes(phi, prod, &active, square);
            }
        }
    }
    for (int l = 0; l < width; ++l) {
        double *out = result + points[l] * square;
        for (int e = 0; e < square; ++e)
            out[e] = phi[e][l];
    }
    /* the swaps may have exchanged the two buffers */
    s->phi = phi;
    s->product = prod;
}

#define GROUP_CASE(M)                                                                      \
    case M:                                                                                \
        group(M, points + first, width, mean, amplitude, frequency, span, steps, nodes,    \
              weights, coefficients, blocks, scaled_norm, result, &s);                     \
        break;

/* Fundamental matrices Phi(span) of the points order[0..n), written to
 * result[order[p]] (row-major 2m x 2m).  The arrays are indexed by point:
 * mean, amplitude (n_all, m, m), frequency, span, steps (n_all).  order
 * should list points of like step counts together (lanes run as many steps
 * as the longest of their group).  Returns 0, or -1 if out of memory. */
EXPORT int stabmap_half_period_maps(int64_t n, int64_t m, const int64_t *order,
                                    const double *mean, const double *amplitude,
                                    const double *frequency, const double *span,
                                    const int64_t *steps, const double *nodes,
                                    const double *weights, const double *coefficients,
                                    int64_t blocks, double scaled_norm, double *result)
{
    const int64_t size = 2 * m, square = size * size, mm = m * m;
    const int64_t entries = 3 * square + 8 * mm;
    const size_t bytes = (size_t)entries * sizeof(lane);
    lane *buffer = aligned_alloc(sizeof(lane), bytes);
    if (buffer == NULL)
        return -1;
    struct scratch s;
    s.phi = buffer;
    s.product = s.phi + square;
    s.flow = s.product + square;
    s.mean = s.flow + square;
    s.amplitude = s.mean + mm;
    s.x = s.amplitude + mm;
    s.x2 = s.x + mm;
    s.cube = s.x2 + mm;
    s.series = s.cube + mm;
    s.temporary = s.series + 2 * mm;
    const int64_t *points = order;
    for (int64_t first = 0; first < n; first += LANES) {
        const int width = (int)(n - first < LANES ? n - first : LANES);
        switch (m) {
            GROUP_CASE(1)
            GROUP_CASE(2)
            GROUP_CASE(3)
            GROUP_CASE(4)
            GROUP_CASE(5)
            GROUP_CASE(6)
        default:
            group((int)m, points + first, width, mean, amplitude, frequency, span, steps,
                  nodes, weights, coefficients, (int)blocks, scaled_norm, result, &s);
        }
    }
    free(buffer);
    return 0;
}

/* The lane count this file was compiled with (the wrapper groups by it). */
EXPORT int stabmap_lanes(void) { return LANES; }

/* 1 if this processor runs the AVX2 build (_floquet_kernel_avx2), else 0. */
EXPORT int stabmap_cpu_has_avx2(void)
{
#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") ? 1 : 0;
#else
    return 0;
#endif
}

#if defined(_WIN32)
/* setuptools exports PyInit_<name> from every extension; these are loaded
 * with ctypes, never imported */
EXPORT void *PyInit__floquet_kernel(void) { return NULL; }
EXPORT void *PyInit__floquet_kernel_avx2(void) { return NULL; }
#endif
