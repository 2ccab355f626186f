/* Half-period maps of q'' + (mean + cos(frequency t) amplitude) q = 0, in C.
 *
 * The commutator-free Magnus step of order 4 (Blanes & Moan 2006) with the
 * exact frozen flows of stabmap/numerics/floquet.py (frozen_flow): truncated
 * cosine and sine series evaluated Paterson-Stockmeyer style, scaling and
 * squaring.  Called through ctypes (stabmap/numerics/floquet_kernel.py),
 * which releases the GIL for the call.  Also here: the monodromy block
 * M11 from the half-period map (stabmap_monodromy_blocks) and the
 * eigenvalues of real matrices (stabmap_eigenvalues), the rest of a point's
 * Floquet arithmetic; and, for the pulsating beam, its matrices from their
 * cached parts (stabmap_pulsating_system) and what numpy did after the
 * integration (stabmap_finish, stabmap_classify_roots), numpy's arithmetic
 * operation for operation, so that a batch holds the GIL for little more
 * than its Python calls.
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
 * bits, and the results agree with the numpy route to round-off.  The only
 * fused multiply-adds are explicit fma() calls where numpy's own loops fuse
 * (its complex product and modulus, numpy_modulus).
 */
#include <complex.h>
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

/* M11 = (W^-1)_11 W_11 - (W^-1)_12 W_21 of every map W (n, 2m x 2m, row-major)
 * into blocks (n, m x m): the upper-left block of the monodromy S W^-1 S W
 * (stabmap.numerics.floquet.monodromy_block).  W^-1 by LU with partial (row)
 * pivoting, as LAPACK's getrf/getri that numpy uses; a zero pivot gives inf or
 * NaN, never an error.  Returns 0, or -1 if out of memory. */
static inline __attribute__((always_inline)) void monodromy_block(
    const int m, const double *restrict w, double *restrict out, double *restrict lu,
    int *restrict pivot)
{
    const int size = 2 * m;
    double *restrict inverse = lu + size * size;
    {
        memcpy(lu, w, (size_t)(size * size) * sizeof(double));
        /* P W = L U, column by column (getf2) */
        for (int k = 0; k < size; ++k) {
            int best = k;
            for (int i = k + 1; i < size; ++i)
                if (fabs(lu[i * size + k]) > fabs(lu[best * size + k]))
                    best = i;
            pivot[k] = best;
            if (best != k)
                for (int j = 0; j < size; ++j) {
                    const double t = lu[k * size + j];
                    lu[k * size + j] = lu[best * size + j];
                    lu[best * size + j] = t;
                }
            const double reciprocal = 1.0 / lu[k * size + k];
            for (int i = k + 1; i < size; ++i) {
                const double factor = lu[i * size + k] * reciprocal;
                lu[i * size + k] = factor;
                for (int j = k + 1; j < size; ++j)
                    lu[i * size + j] -= factor * lu[k * size + j];
            }
        }
        /* W X = I: X = U^-1 L^-1 P, the columns solved side by side */
        for (int i = 0; i < size * size; ++i)
            inverse[i] = 0.0;
        for (int i = 0; i < size; ++i)
            inverse[i * size + i] = 1.0;
        for (int k = 0; k < size; ++k)
            if (pivot[k] != k)
                for (int j = 0; j < size; ++j) {
                    const double t = inverse[k * size + j];
                    inverse[k * size + j] = inverse[pivot[k] * size + j];
                    inverse[pivot[k] * size + j] = t;
                }
        for (int i = 1; i < size; ++i)
            for (int q = 0; q < i; ++q)
                for (int j = 0; j < size; ++j)
                    inverse[i * size + j] -= lu[i * size + q] * inverse[q * size + j];
        for (int i = size - 1; i >= 0; --i) {
            for (int q = i + 1; q < size; ++q)
                for (int j = 0; j < size; ++j)
                    inverse[i * size + j] -= lu[i * size + q] * inverse[q * size + j];
            for (int j = 0; j < size; ++j)
                inverse[i * size + j] /= lu[i * size + i];
        }
        /* M11 = X11 W11 - X12 W21, each product summed in q order */
        for (int i = 0; i < m; ++i)
            for (int j = 0; j < m; ++j) {
                double first = inverse[i * size] * w[j];
                for (int q = 1; q < m; ++q)
                    first += inverse[i * size + q] * w[q * size + j];
                double second = inverse[i * size + m] * w[m * size + j];
                for (int q = 1; q < m; ++q)
                    second += inverse[i * size + m + q] * w[(m + q) * size + j];
                out[i * m + j] = first - second;
            }
    }
}

#define BLOCK_CASE(M)                                                                      \
    case M:                                                                                \
        for (int64_t p = 0; p < n; ++p)                                                    \
            monodromy_block(M, maps + p * 4 * M * M, blocks + p * M * M, lu, pivot);       \
        break;

EXPORT int stabmap_monodromy_blocks(int64_t n, int64_t m, const double *maps, double *blocks)
{
    const int64_t size = 2 * m;
    double *lu = malloc((size_t)(2 * size * size) * sizeof(double));
    int *pivot = malloc((size_t)size * sizeof(int));
    if (lu == NULL || pivot == NULL) {
        free(lu);
        free(pivot);
        return -1;
    }
    /* m a constant in the common cases: the loops unroll */
    switch (m) {
        BLOCK_CASE(1)
        BLOCK_CASE(2)
        BLOCK_CASE(3)
        BLOCK_CASE(4)
    default:
        for (int64_t p = 0; p < n; ++p)
            monodromy_block((int)m, maps + p * size * size, blocks + p * m * m, lu, pivot);
    }
    free(lu);
    free(pivot);
    return 0;
}

/* Eigenvalues of a real n x n matrix (1-based a[i * (n + 1) + j], destroyed):
 * balancing by powers of 2, reduction to Hessenberg form by stabilised
 * elementary similarity transforms, Francis double-shift QR (the EISPACK
 * balanc, elmhes and hqr of Wilkinson & Reinsch 1971, as in Press et al.,
 * Numerical Recipes, 2nd ed., section 11.5-11.6).  Complex pairs come as
 * (+imag, -imag), the order of LAPACK's geev.  Returns 0, or -1 (and NaN
 * values) if the QR iteration did not converge in 30 sweeps per root. */
#define ENTRY(i, j) a[(i) * (n + 1) + (j)]
static int eigenvalues(double *a, const int64_t n, double *wr, double *wi)
{
    /* balance: rows and columns scaled by powers of 2 (exact) */
    int done = 0;
    while (!done) {
        done = 1;
        for (int64_t i = 1; i <= n; ++i) {
            double r = 0.0, c = 0.0;
            for (int64_t j = 1; j <= n; ++j)
                if (j != i) {
                    c += fabs(ENTRY(j, i));
                    r += fabs(ENTRY(i, j));
                }
            if (c != 0.0 && r != 0.0) {
                double g = r / 2.0, f = 1.0;
                const double total = c + r;
                while (c < g) {
                    f *= 2.0;
                    c *= 4.0;
                }
                g = r * 2.0;
                while (c > g) {
                    f /= 2.0;
                    c /= 4.0;
                }
                if ((c + r) / f < 0.95 * total) {
                    done = 0;
                    g = 1.0 / f;
                    for (int64_t j = 1; j <= n; ++j)
                        ENTRY(i, j) *= g;
                    for (int64_t j = 1; j <= n; ++j)
                        ENTRY(j, i) *= f;
                }
            }
        }
    }
    /* Hessenberg form, pivoting on the largest subdiagonal entry */
    for (int64_t m = 2; m < n; ++m) {
        double x = 0.0;
        int64_t i = m;
        for (int64_t j = m; j <= n; ++j)
            if (fabs(ENTRY(j, m - 1)) > fabs(x)) {
                x = ENTRY(j, m - 1);
                i = j;
            }
        if (i != m) {
            for (int64_t j = m - 1; j <= n; ++j) {
                const double t = ENTRY(i, j);
                ENTRY(i, j) = ENTRY(m, j);
                ENTRY(m, j) = t;
            }
            for (int64_t j = 1; j <= n; ++j) {
                const double t = ENTRY(j, i);
                ENTRY(j, i) = ENTRY(j, m);
                ENTRY(j, m) = t;
            }
        }
        if (x != 0.0)
            for (i = m + 1; i <= n; ++i) {
                double y = ENTRY(i, m - 1);
                if (y != 0.0) {
                    y /= x;
                    ENTRY(i, m - 1) = y;
                    for (int64_t j = m; j <= n; ++j)
                        ENTRY(i, j) -= y * ENTRY(m, j);
                    for (int64_t j = 1; j <= n; ++j)
                        ENTRY(j, m) += y * ENTRY(j, i);
                }
            }
    }
    for (int64_t i = 3; i <= n; ++i)  /* the multipliers left below the subdiagonal */
        for (int64_t j = 1; j <= i - 2; ++j)
            ENTRY(i, j) = 0.0;
    /* Francis double-shift QR on the Hessenberg matrix */
    double anorm = 0.0;
    for (int64_t i = 1; i <= n; ++i)
        for (int64_t j = (i > 1 ? i - 1 : 1); j <= n; ++j)
            anorm += fabs(ENTRY(i, j));
    int64_t nn = n, l = 1;
    double t = 0.0, p = 0.0, q = 0.0, r = 0.0, x, y, z, w, u, v, s;
    while (nn >= 1) {
        int its = 0;
        do {
            for (l = nn; l >= 2; --l) {
                s = fabs(ENTRY(l - 1, l - 1)) + fabs(ENTRY(l, l));
                if (s == 0.0)
                    s = anorm;
                if (fabs(ENTRY(l, l - 1)) + s == s) {
                    ENTRY(l, l - 1) = 0.0;
                    break;
                }
            }
            x = ENTRY(nn, nn);
            if (l == nn) {  /* one root found */
                wr[nn] = x + t;
                wi[nn--] = 0.0;
            } else {
                y = ENTRY(nn - 1, nn - 1);
                w = ENTRY(nn, nn - 1) * ENTRY(nn - 1, nn);
                if (l == nn - 1) {  /* two roots found */
                    p = 0.5 * (y - x);
                    q = p * p + w;
                    z = sqrt(fabs(q));
                    x += t;
                    if (q >= 0.0) {
                        z = p + (p >= 0.0 ? z : -z);
                        wr[nn - 1] = wr[nn] = x + z;
                        if (z != 0.0)
                            wr[nn] = x - w / z;
                        wi[nn - 1] = wi[nn] = 0.0;
                    } else {
                        wr[nn - 1] = wr[nn] = x + p;
                        wi[nn - 1] = z;
                        wi[nn] = -z;
                    }
                    nn -= 2;
                } else {
                    if (its == 30) {
                        for (int64_t i = 1; i <= n; ++i)
                            wr[i] = wi[i] = NAN;
                        return -1;
                    }
                    if (its == 10 || its == 20) {  /* exceptional shift */
                        t += x;
                        for (int64_t i = 1; i <= nn; ++i)
                            ENTRY(i, i) -= x;
                        s = fabs(ENTRY(nn, nn - 1)) + fabs(ENTRY(nn - 1, nn - 2));
                        y = x = 0.75 * s;
                        w = -0.4375 * s * s;
                    }
                    ++its;
                    int64_t m;
                    for (m = nn - 2; m >= l; --m) {
                        z = ENTRY(m, m);
                        r = x - z;
                        s = y - z;
                        p = (r * s - w) / ENTRY(m + 1, m) + ENTRY(m, m + 1);
                        q = ENTRY(m + 1, m + 1) - z - r - s;
                        r = ENTRY(m + 2, m + 1);
                        s = fabs(p) + fabs(q) + fabs(r);
                        p /= s;
                        q /= s;
                        r /= s;
                        if (m == l)
                            break;
                        u = fabs(ENTRY(m, m - 1)) * (fabs(q) + fabs(r));
                        v = fabs(p) * (fabs(ENTRY(m - 1, m - 1)) + fabs(z)
                                       + fabs(ENTRY(m + 1, m + 1)));
                        if (u + v == v)
                            break;
                    }
                    for (int64_t i = m + 2; i <= nn; ++i) {
                        ENTRY(i, i - 2) = 0.0;
                        if (i != m + 2)
                            ENTRY(i, i - 3) = 0.0;
                    }
                    for (int64_t k = m; k <= nn - 1; ++k) {
                        if (k != m) {
                            p = ENTRY(k, k - 1);
                            q = ENTRY(k + 1, k - 1);
                            r = 0.0;
                            if (k != nn - 1)
                                r = ENTRY(k + 2, k - 1);
                            if ((x = fabs(p) + fabs(q) + fabs(r)) != 0.0) {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        s = sqrt(p * p + q * q + r * r);
                        if (p < 0.0)
                            s = -s;
                        if (s != 0.0) {
                            if (k == m) {
                                if (l != m)
                                    ENTRY(k, k - 1) = -ENTRY(k, k - 1);
                            } else
                                ENTRY(k, k - 1) = -s * x;
                            p += s;
                            x = p / s;
                            y = q / s;
                            z = r / s;
                            q /= p;
                            r /= p;
                            for (int64_t j = k; j <= nn; ++j) {
                                p = ENTRY(k, j) + q * ENTRY(k + 1, j);
                                if (k != nn - 1) {
                                    p += r * ENTRY(k + 2, j);
                                    ENTRY(k + 2, j) -= p * z;
                                }
                                ENTRY(k + 1, j) -= p * y;
                                ENTRY(k, j) -= p * x;
                            }
                            const int64_t last = nn < k + 3 ? nn : k + 3;
                            for (int64_t i = l; i <= last; ++i) {
                                p = x * ENTRY(i, k) + y * ENTRY(i, k + 1);
                                if (k != nn - 1) {
                                    p += z * ENTRY(i, k + 2);
                                    ENTRY(i, k + 2) -= p * r;
                                }
                                ENTRY(i, k + 1) -= p * q;
                                ENTRY(i, k) -= p;
                            }
                        }
                    }
                }
            }
        } while (l < nn - 1);
    }
    return 0;
}
#undef ENTRY

/* Eigenvalues of one m x m block (row-major) into out, m (real, imaginary)
 * pairs, through the 1-based work matrix a ((m+1)^2) and wr, wi (m+1 each).
 * Returns eigenvalues()'s status. */
static int block_eigenvalues(const double *block, const int64_t m, double *a, double *wr,
                             double *wi, double *out)
{
    for (int64_t i = 0; i < m; ++i)
        for (int64_t j = 0; j < m; ++j)
            a[(i + 1) * (m + 1) + j + 1] = block[i * m + j];
    const int status = eigenvalues(a, m, wr, wi);
    for (int64_t i = 0; i < m; ++i) {
        out[2 * i] = wr[i + 1];
        out[2 * i + 1] = wi[i + 1];
    }
    return status;
}

/* Eigenvalues of every matrix of blocks (count, m x m, row-major) into
 * values (count, m) of (real, imaginary) pairs.  Returns the number of
 * matrices whose iteration did not converge (their values NaN), or -1 if
 * out of memory. */
EXPORT int64_t stabmap_eigenvalues(int64_t count, int64_t m, const double *blocks,
                                   double *values)
{
    const int64_t n = m;
    double *a = malloc((size_t)((n + 1) * (n + 1) + 2 * (n + 1)) * sizeof(double));
    if (a == NULL)
        return -1;
    double *wr = a + (n + 1) * (n + 1), *wi = wr + (n + 1);
    int64_t failed = 0;
    for (int64_t p = 0; p < count; ++p)
        if (block_eigenvalues(blocks + p * m * m, n, a, wr, wi, values + 2 * p * m) != 0)
            ++failed;
    free(a);
    return failed;
}

/* The Floquet arithmetic of the points order[0..n) of an even system in one
 * call (stabmap.numerics.floquet.floquet_even, compiled route): the
 * half-period map W at steps and its monodromy block into block[p]; the same
 * at coarse_steps into coarse[p], unless have_coarse (coarse[p] given); the
 * Richardson estimate error[p] = max |block - coarse| / (2^4 - 1) (NaN if any
 * difference is NaN, as numpy's max); the eigenvalues of the extrapolated
 * block + (block - coarse) / (2^4 - 1) into values[p] as (real, imaginary)
 * pairs.  Each step is the arithmetic of stabmap_half_period_maps,
 * stabmap_monodromy_blocks and stabmap_eigenvalues and of numpy's elementwise
 * operations in floquet_even, so the results are bitwise those of the calls
 * one by one; one call instead of five leaves the GIL released for the whole
 * of a batch's arithmetic.  maps is scratch of (n_all, 2m, 2m).  Returns the
 * number of points whose QR iteration did not converge (NaN values), or -1
 * if out of memory. */
#define FUSED_BLOCK_CASE(M)                                                                \
    case M:                                                                                \
        for (int64_t k = 0; k < n; ++k)                                                    \
            monodromy_block(M, maps + order[k] * 4 * M * M, target + order[k] * M * M, lu,   \
                            pivot);                                                        \
        break;

EXPORT int64_t stabmap_floquet_even(int64_t n, int64_t m, const int64_t *order,
                                    const double *mean, const double *amplitude,
                                    const double *frequency, const double *span,
                                    const int64_t *steps, const int64_t *coarse_steps,
                                    const double *nodes, const double *weights,
                                    const double *coefficients, int64_t blocks,
                                    double scaled_norm, int64_t have_coarse, double *maps,
                                    double *block, double *coarse, double *error,
                                    double *values)
{
    const int64_t size = 2 * m, mm = m * m;
    double *lu = malloc((size_t)(2 * size * size) * sizeof(double));
    int *pivot = malloc((size_t)size * sizeof(int));
    double *a = malloc((size_t)((m + 1) * (m + 1) + 2 * (m + 1) + mm) * sizeof(double));
    if (lu == NULL || pivot == NULL || a == NULL) {
        free(lu);
        free(pivot);
        free(a);
        return -1;
    }
    double *wr = a + (m + 1) * (m + 1), *wi = wr + (m + 1), *extrapolated = wi + (m + 1);
    int64_t failed = 0;
    for (int pass = have_coarse ? 1 : 0; pass < 2; ++pass) {
        /* pass 0: the coarse integration, pass 1: the fine one */
        double *target = pass == 0 ? coarse : block;
        if (stabmap_half_period_maps(n, m, order, mean, amplitude, frequency, span,
                                     pass == 0 ? coarse_steps : steps, nodes, weights,
                                     coefficients, blocks, scaled_norm, maps) != 0) {
            failed = -1;
            goto done;
        }
        /* m a constant in the common cases: the loops unroll */
        switch (m) {
            FUSED_BLOCK_CASE(1)
            FUSED_BLOCK_CASE(2)
            FUSED_BLOCK_CASE(3)
            FUSED_BLOCK_CASE(4)
        default:
            for (int64_t k = 0; k < n; ++k)
                monodromy_block((int)m, maps + order[k] * size * size, target + order[k] * mm,
                                lu, pivot);
        }
    }
    for (int64_t k = 0; k < n; ++k) {
        const int64_t p = order[k];
        const double *fine = block + p * mm, *rough = coarse + p * mm;
        double largest = 0.0;
        for (int64_t e = 0; e < mm; ++e) {
            const double difference = fine[e] - rough[e];
            const double size_of = fabs(difference);
            /* NaN once any difference is NaN, as numpy's max */
            if (e == 0 || (largest == largest && (size_of > largest || size_of != size_of)))
                largest = size_of;
            extrapolated[e] = fine[e] + difference / 15.0;
        }
        error[p] = largest / 15.0;
        if (block_eigenvalues(extrapolated, m, a, wr, wi, values + 2 * p * m) != 0)
            ++failed;
    }
done:
    free(lu);
    free(pivot);
    free(a);
    return failed;
}

/* stabmap_floquet_even at steps (coarse_steps for the coarse integration),
 * then the points whose error estimate is too large redone with twice the
 * steps, each on its own, at most refinements times: the retry loop of
 * stabmap.numerics.floquet.floquet_even_refined without a return to Python
 * between rounds.  A point is retried while 2 steps <= max_steps and not
 * error <= max_z_error (1 + max_i |Z_i|) (NaN retries); its retry's coarse
 * block is its last fine block, as the Python loop passes coarse_block, so a
 * retried point's results are bitwise those of the calls one by one.  numpy
 * computes |Z| by its own vector code, which may differ from hypot in the
 * last bits: where the error lies within a relative margin of the threshold,
 * or a root is not finite, the point is not decided here but marked pending
 * (the caller decides it with numpy's |Z| and goes on).  steps: in the
 * steps of the first integration, out the steps of the last; rounds: the
 * retries done per point. */
EXPORT int64_t stabmap_floquet_refined(int64_t n, int64_t m, const int64_t *order,
                                       const double *mean, const double *amplitude,
                                       const double *frequency, const double *span,
                                       int64_t *steps, const int64_t *coarse_steps,
                                       const double *nodes, const double *weights,
                                       const double *coefficients, int64_t blocks,
                                       double scaled_norm, int64_t refinements,
                                       double max_z_error, int64_t max_steps, double margin,
                                       int64_t *rounds, int8_t *pending, double *maps,
                                       double *block, double *coarse, double *error,
                                       double *values)
{
    const int64_t mm = m * m;
    int64_t failed = stabmap_floquet_even(n, m, order, mean, amplitude, frequency, span, steps,
                                          coarse_steps, nodes, weights, coefficients, blocks,
                                          scaled_norm, 0, maps, block, coarse, error, values);
    if (failed < 0)
        return failed;
    int64_t *current = malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
    if (current == NULL)
        return -1;
    int64_t count = n;
    for (int64_t k = 0; k < n; ++k) {
        current[k] = order[k];
        rounds[order[k]] = 0;
        pending[order[k]] = 0;
    }
    for (int64_t round = 0; round < refinements && count > 0; ++round) {
        /* the retried points, kept in the order of the last call (sorted by steps) */
        int64_t retried = 0;
        for (int64_t k = 0; k < count; ++k) {
            const int64_t p = current[k];
            if (!(2 * steps[p] <= max_steps))
                continue;
            const double *root = values + 2 * p * m;
            double largest = 0.0;
            int finite = 1;
            for (int64_t i = 0; i < m; ++i) {
                finite &= isfinite(root[2 * i]) && isfinite(root[2 * i + 1]);
                const double size = hypot(root[2 * i], root[2 * i + 1]);
                if (i == 0 || size > largest)
                    largest = size;
            }
            const double estimate = error[p];
            if (estimate != estimate) {
                current[retried++] = p; /* NaN <= anything is false: retried */
                continue;
            }
            if (!finite) {
                pending[p] = 1;
                continue;
            }
            const double threshold = max_z_error * (1.0 + largest);
            if (estimate <= threshold * (1.0 - margin))
                continue;
            if (estimate > threshold * (1.0 + margin))
                current[retried++] = p;
            else
                pending[p] = 1;
        }
        count = retried;
        if (count == 0)
            break;
        for (int64_t k = 0; k < count; ++k) {
            const int64_t p = current[k];
            steps[p] *= 2;
            ++rounds[p];
            memcpy(coarse + p * mm, block + p * mm, (size_t)mm * sizeof(double));
        }
        const int64_t again = stabmap_floquet_even(count, m, current, mean, amplitude, frequency,
                                                   span, steps, coarse_steps, nodes, weights,
                                                   coefficients, blocks, scaled_norm, 1, maps,
                                                   block, coarse, error, values);
        if (again < 0) {
            failed = again;
            break;
        }
        failed += again;
    }
    free(current);
    return failed;
}

/* numpy's NaN-propagating maximum and minimum (np.maximum, np.minimum, and
 * the max/min reductions): the first NaN met wins. */
static inline double nan_maximum(const double a, const double b)
{
    return a != a ? a : (b != b ? b : (a >= b ? a : b));
}

static inline double nan_minimum(const double a, const double b)
{
    return a != a ? a : (b != b ? b : (a <= b ? a : b));
}

/* Mettler type, stability margin and edge indicator of n points from their
 * roots Z (z: n x m (real, imaginary) pairs), computed by numpy before the
 * call: modulus |Z_i| and distance of each root from [-1, 1] (n x m), gap
 * |Z_i - Z_j| (n x m x m); and the error estimates z_error (n).  The
 * arithmetic of stabmap.numerics.floquet.z_tolerance, region_type,
 * stability_margin and edge_indicator, operation for operation (the same
 * selections, NaN-propagating max/min, first maximum of argmax), so the
 * results are bitwise numpy's: about 70 numpy calls a batch become one.
 * Writes tolerance, kind (0, 1, 2), margin, indicator and
 * scale = 1 + max |Z_i| (n each). */
/* The classification of one point (stabmap_classify), from its roots and
 * numpy's elementwise parts of them. */
static inline void classify_point(const int64_t m, const double *root, const double *size,
                                  const double *away, const double *apart,
                                  const double error, const double floor, double *tolerance,
                                  int8_t *kind, double *margin, double *indicator,
                                  double *scale)
{
    double largest = size[0], worst = away[0], to_type_1 = 1.0 - fabs(root[0]);
    int64_t worst_index = 0;
    for (int64_t i = 1; i < m; ++i) {
        largest = nan_maximum(largest, size[i]);
        /* argmax: the first maximum, the first NaN */
        if (worst == worst && (away[i] > worst || away[i] != away[i])) {
            worst = away[i];
            worst_index = i;
        }
        to_type_1 = nan_minimum(to_type_1, 1.0 - fabs(root[2 * i]));
    }
    const double one_plus = 1.0 + largest;
    const double estimate = isfinite(error) ? error : 0.0;
    const double bound = nan_maximum(estimate, floor * one_plus);
    /* region_type: the worst root (largest distance) decides 1 or 2 */
    const int unstable = worst > bound;
    const int complex_root = fabs(root[2 * worst_index + 1]) > bound;
    const int8_t type = unstable ? (complex_root ? 2 : 1) : 0;
    double to_edge = to_type_1, half_gap = INFINITY;
    if (m > 1) {
        double closest = INFINITY;
        int first = 1;
        for (int64_t i = 0; i < m; ++i)
            for (int64_t j = 0; j < m; ++j) {
                const double value = i == j ? INFINITY : apart[i * m + j];
                closest = first ? value : nan_minimum(closest, value);
                first = 0;
            }
        half_gap = 0.5 * closest;
        to_edge = nan_minimum(to_type_1, half_gap);
    }
    const double stable_value = to_type_1 <= half_gap ? to_type_1 : half_gap * half_gap;
    const double unstable_value = type == 2 ? -(worst * worst) : -worst;
    *tolerance = bound;
    *kind = type;
    *margin = worst > bound ? -worst : to_edge;
    *indicator = type == 0 ? stable_value : unstable_value;
    *scale = one_plus;
}

EXPORT void stabmap_classify(int64_t n, int64_t m, const double *z, const double *modulus,
                             const double *distance, const double *gap,
                             const double *z_error, double floor, double *tolerance,
                             int8_t *kind, double *margin, double *indicator, double *scale)
{
    for (int64_t p = 0; p < n; ++p)
        classify_point(m, z + 2 * p * m, modulus + p * m, distance + p * m, gap + p * m * m,
                       z_error[p], floor, tolerance + p, kind + p, margin + p,
                       indicator + p, scale + p);
}

/* numpy's |a + ib| (np.abs of complex128) as its SIMD loop computes it on
 * x86-64 with FMA3 (Highway's OpCabs): inf where a part is inf, NaN where a
 * part is NaN (after that), else larger * sqrt(fma(r, r, 1)) with
 * r = smaller / larger (0 where larger is 0 or smaller inf).  Not hypot:
 * the two differ in the last bit.  floquet_kernel checks these bits against
 * numpy's on first use and keeps numpy's own where they differ. */
static inline double numpy_modulus(const double a, const double b)
{
    double re = fabs(a), im = fabs(b);
    const int re_inf = isinf(re), im_inf = isinf(im);
    if (re_inf)
        im = INFINITY;
    if (im_inf)
        re = INFINITY;
    const int re_nan = isnan(re), im_nan = isnan(im);
    if (re_nan)
        im = NAN;
    if (im_nan)
        re = NAN;
    const double larger = re > im ? re : im, smaller = re > im ? im : re;
    const double ratio = (larger == 0.0 || isinf(smaller)) ? 0.0 : smaller / larger;
    return sqrt(fma(ratio, ratio, 1.0)) * larger;
}

/* numpy's NaN-last, stable order of m <= 3 real parts (np.argsort's
 * insertion sort): less(a, b) = a < b or (b is NaN and a is not). */
static inline int sort_less(const double a, const double b)
{
    return a < b || (b != b && a == a);
}

/* The elementwise parts numpy computes before stabmap_classify, for one
 * point: |Z_i| (numpy_modulus), the distance hypot(max(|Re Z| - 1, 0), Im Z)
 * of each root from [-1, 1] (np.maximum's NaN), and |Z_i - Z_j|. */
static inline void root_parts(const int64_t m, const double *root, double *size, double *away,
                              double *apart)
{
    for (int64_t i = 0; i < m; ++i) {
        const double re = root[2 * i], im = root[2 * i + 1];
        size[i] = numpy_modulus(re, im);
        const double beyond_raw = fabs(re) - 1.0;
        const double beyond = nan_maximum(beyond_raw, 0.0);
        away[i] = hypot(beyond, im);
        for (int64_t j = 0; j < m; ++j)
            apart[i * m + j] = numpy_modulus(re - root[2 * j], im - root[2 * j + 1]);
    }
}

/* stabmap_classify with numpy's elementwise parts computed here (root_parts):
 * stabmap.numerics.floquet_roots.classify in one call.  Returns 0, or -1 if
 * out of memory. */
EXPORT int stabmap_classify_roots(int64_t n, int64_t m, const double *z,
                                  const double *z_error, double floor, double *tolerance,
                                  int8_t *kind, double *margin, double *indicator,
                                  double *scale)
{
    double *size = malloc((size_t)(2 * m + m * m) * sizeof(double));
    if (size == NULL)
        return -1;
    double *away = size + m, *apart = away + m;
    for (int64_t p = 0; p < n; ++p) {
        const double *root = z + 2 * p * m;
        root_parts(m, root, size, away, apart);
        classify_point(m, root, size, away, apart, z_error[p], floor, tolerance + p, kind + p,
                       margin + p, indicator + p, scale + p);
    }
    free(size);
    return 0;
}

/* The roots Z of n points sorted by real part (when sort; numpy's order,
 * m <= 3) into sorted, their Floquet multipliers rho = Z +- (Z^2 - 1)^(1/2)
 * (the larger modulus of each pair, then its reciprocal) into multipliers
 * (n x 2m complex) and max ln|rho| / period into growth: the numpy
 * arithmetic of stabmap.numerics.floquet._result, multipliers_from_z and
 * _growth_rate operation for operation: Z Z with numpy's fused complex
 * product, csqrt (numpy's sqrt), the moduli by numpy_modulus, 1 / larger by
 * numpy's complex division (Smith's), NaN-propagating max, libm's log. */
EXPORT void stabmap_finish(int64_t n, int64_t m, const double *z, int64_t sort,
                           const double *period, double *sorted, double *multipliers,
                           double *growth)
{
    for (int64_t p = 0; p < n; ++p) {
        const double *in = z + 2 * p * m;
        double *out = sorted + 2 * p * m, *rho = multipliers + 4 * p * m;
        int64_t order[64];
        for (int64_t i = 0; i < m; ++i)
            order[i] = i;
        if (sort)
            for (int64_t i = 1; i < m; ++i) {
                const int64_t moving = order[i];
                int64_t j = i;
                while (j > 0 && sort_less(in[2 * moving], in[2 * order[j - 1]])) {
                    order[j] = order[j - 1];
                    --j;
                }
                order[j] = moving;
            }
        double largest = 0.0;
        for (int64_t i = 0; i < m; ++i) {
            const double re = in[2 * order[i]], im = in[2 * order[i] + 1];
            out[2 * i] = re;
            out[2 * i + 1] = im;
            /* Z Z - 1 (numpy: fused multiply-add-subtract, then minus 1 + 0i) */
            const double square_re = fma(re, re, -(im * im)) - 1.0;
            const double square_im = fma(re, im, im * re) - 0.0;
            const double complex root = csqrt(CMPLX(square_re, square_im));
            const double plus_re = re + creal(root), plus_im = im + cimag(root);
            const double minus_re = re - creal(root), minus_im = im - cimag(root);
            const int take_plus =
                numpy_modulus(plus_re, plus_im) >= numpy_modulus(minus_re, minus_im);
            const double big_re = take_plus ? plus_re : minus_re;
            const double big_im = take_plus ? plus_im : minus_im;
            /* 1 / (big_re + i big_im), numpy's CDOUBLE_divide with 1 + 0i */
            double small_re, small_im;
            const double abs_re = fabs(big_re), abs_im = fabs(big_im);
            if (abs_re >= abs_im) {
                if (abs_re == 0 && abs_im == 0) {
                    small_re = 1.0 / abs_re;
                    small_im = 0.0 / abs_re;
                } else {
                    const double rat = big_im / big_re;
                    const double scl = 1.0 / (big_re + big_im * rat);
                    small_re = (1.0 + 0.0 * rat) * scl;
                    small_im = (0.0 - 1.0 * rat) * scl;
                }
            } else {
                const double rat = big_re / big_im;
                const double scl = 1.0 / (big_im + big_re * rat);
                small_re = (1.0 * rat + 0.0) * scl;
                small_im = (0.0 * rat - 1.0) * scl;
            }
            rho[2 * i] = big_re;
            rho[2 * i + 1] = big_im;
            rho[2 * (m + i)] = small_re;
            rho[2 * (m + i) + 1] = small_im;
        }
        /* max over the 2m moduli in order, NaN-propagating (numpy's max) */
        for (int64_t k = 0; k < 2 * m; ++k) {
            const double size = numpy_modulus(rho[2 * k], rho[2 * k + 1]);
            largest = k == 0 ? size : nan_maximum(largest, size);
        }
        growth[p] = log(largest) / period[p];
    }
}

/* out[i q + k] = sin(pi r_i xi_k) / sin(pi r_i) for n ratios r and q stations
 * xi: the pulsating axial-force shape of Beal 1965, Eq. (8), before the
 * special rows (resonance, r = 0) the caller overwrites.  numpy's
 * sin(np.pi * r[:, None] * xi) / sin(np.pi * r[:, None]), operation for
 * operation ((pi r) xi, libm's sin, one division): the same bits where
 * numpy's sin is libm's (it is on x86-64 without AVX-512), without the
 * temporaries of three (n, q) arrays. */
EXPORT void stabmap_sine_ratio(int64_t n, int64_t q, const double *ratio, const double *xi,
                               double *out)
{
    const double pi = 3.141592653589793; /* np.pi, the double nearest pi */
    for (int64_t i = 0; i < n; ++i) {
        const double phase = pi * ratio[i];
        const double denominator = sin(phase);
        double *row = out + i * q;
        for (int64_t k = 0; k < q; ++k)
            row[k] = sin(phase * xi[k]) / denominator;
    }
}

/* numpy's sum of a contiguous run of doubles (add.reduce's pairwise summation:
 * below 8 terms in order from -0.0; up to 128 in 8 partial sums combined
 * pairwise, the rest added in order; beyond, halves of multiples of 8). */
static double pairwise_sum(const double *a, const int64_t n)
{
    if (n < 8) {
        double result = -0.0;
        for (int64_t i = 0; i < n; ++i)
            result += a[i];
        return result;
    }
    if (n <= 128) {
        double r[8];
        for (int j = 0; j < 8; ++j)
            r[j] = a[j];
        int64_t i = 8;
        for (; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; ++j)
                r[j] += a[i + j];
        double result = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; ++i)
            result += a[i];
        return result;
    }
    int64_t half = n / 2;
    half -= half % 8;
    return pairwise_sum(a, half) + pairwise_sum(a + half, n - half);
}

/* The matrices of q'' + (F + cos(W t) A) q = 0 for the pulsating beam from
 * their cached parts (stabmap.models.beam_thrust.matrices.pulsating_system):
 *   F = base + T (axial + K control[c_p]),  A = r ((T loads[l_p]) / lambda),
 * per entry in that order, numpy's broadcast products of constant_thrust_matrix
 * and pulsating_thrust_matrix times the thrust ratio r; finite[p] = 1 where
 * every entry of both is finite; norm[p] = ||F||_F + ||A||_F with numpy's
 * Frobenius norm (sqrt of the pairwise sum of the squares): bitwise numpy's.
 * base, axial: m x m; control: (*, m, m) indexed by control_index (n);
 * loads: (*, m, m) indexed by loads_index (n); thrust, gain, ratio: n.
 * Returns 0, or -1 if out of memory. */
EXPORT int stabmap_pulsating_system(int64_t n, int64_t m, const double *base,
                                    const double *axial, const double *control,
                                    const int64_t *control_index, const double *loads,
                                    const int64_t *loads_index, const double *thrust,
                                    const double *gain, const double *ratio, double lambda,
                                    double *mean, double *amplitude, int8_t *finite,
                                    double *norm)
{
    const int64_t mm = m * m;
    double *square = malloc((size_t)(2 * mm) * sizeof(double));
    if (square == NULL)
        return -1;
    for (int64_t p = 0; p < n; ++p) {
        const double t = thrust[p], k = gain[p], r = ratio[p];
        const double *c = control + control_index[p] * mm, *g = loads + loads_index[p] * mm;
        double *f = mean + p * mm, *a = amplitude + p * mm;
        int all_finite = 1;
        for (int64_t e = 0; e < mm; ++e) {
            f[e] = base[e] + t * (axial[e] + k * c[e]);
            a[e] = r * ((t * g[e]) / lambda);
            all_finite &= isfinite(f[e]) && isfinite(a[e]);
            square[e] = f[e] * f[e];
            square[mm + e] = a[e] * a[e];
        }
        finite[p] = (int8_t)all_finite;
        norm[p] = sqrt(pairwise_sum(square, mm)) + sqrt(pairwise_sum(square + mm, mm));
    }
    free(square);
    return 0;
}

/* Half-period step counts (stabmap.numerics.floquet.half_period_steps),
 * numpy's operations in its order: the phase (period / 2) sqrt(norm) of the
 * fastest mode, at least `least` steps, rounded up to the ladder
 * ceil(granularity^ceil(log(needed) / log(granularity) - 1e-9) - 1e-9), then
 * to even; `beyond` where not finite or above limit.  libm's log and pow:
 * numpy's where its float64 log and power are libm's (checked once per
 * process by floquet_kernel). */
EXPORT void stabmap_half_period_steps(int64_t n, const double *period, const double *norm,
                                      double steps_per_radian, double least,
                                      double granularity, double limit, double beyond,
                                      int64_t *steps)
{
    const double log_granularity = log(granularity);
    for (int64_t p = 0; p < n; ++p) {
        const double phase = (0.5 * period[p]) * sqrt(norm[p]);
        const double needed = nan_maximum(steps_per_radian * phase, least);
        const double rung = ceil(log(needed) / log_granularity - 1e-9);
        double count = ceil(pow(granularity, rung) - 1e-9);
        count = 2.0 * ceil(count / 2.0);
        steps[p] = (int64_t)(isfinite(count) && count <= limit ? count : beyond);
    }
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
