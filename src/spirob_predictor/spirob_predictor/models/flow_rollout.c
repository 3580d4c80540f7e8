/* The Flow forecaster's recursive rollout (forecaster.py, recursive_rollout) as one compiled call.
 *
 * At the predictor's sizes (K = 64 rows, widths 32-700) every torch op of a transition is
 * dispatch-bound: about 400 of them, 2-3 ms a transition. Here one call runs all H transitions:
 * the physics step (chain_kernel.c's chain_next, compiled into the same library), the GRU history
 * code, the condition MLP, the ODE steps of the velocity field and the joint-limit projection,
 * with the source draws made beforehand by torch (so the same generator gives the same
 * ensemble as the torch path, to float32 rounding: test_predictor_compiled_flow.py).
 *
 * The windowed GRU (the paper's encoder: the last L samples from a zero state at every
 * transition) keeps each sample's input projection W_ih x + b_ih from when it entered the
 * window, twice: with its true first difference and with the zero difference it has when it is
 * the oldest sample of a window. Only the recurrence W_hh h is re-run, L - 1 small GEMMs a
 * transition. A streaming model (model.history_encoder "stream") runs one GRU step instead.
 *
 * Layout: every Linear is packed transposed, [in][pad8(out)], padded columns zero, so that a row
 * of activations is a whole number of 8-float vectors whose padding stays zero through LayerNorm
 * (zero weight and bias) and SiLU (silu(0) = 0). compiled_flow.py packs the weights.
 */
#include <stdlib.h>
#include <string.h>
#include <time.h>

int chain_next(int batch, int n, int substeps, double dt, const double *consts, const float *q_t,
               const float *q_prev, const float *u, float *out);

#define MAXL 8

typedef struct {
    int n, L, gh, cond_linears, cond_width[MAXL + 1], hh, blocks, steps, midpoint, stream, use_physics, substeps;
    double dt, ln_eps;
    const double *phys;                                            /* chain_kernel constants */
    const float *q_mean, *q_std, *u_mean, *u_std, *d_mean, *d_std, *lower, *upper;
    const float *gru_wqu, *gru_wd, *gru_bih, *gru_whh, *gru_bhh;   /* [n+2][3gp], [n][3gp], [3gp], [gh][3gp], [3gp] */
    /* The condition MLP's hidden layers (each followed by SiLU), [cond_width[i]][pad8(cond_width[i+1])];
     * its output layer is folded into the head's c_in (both linear): c_in [cond_width[cond_linears]][hp]. */
    const float *cond_w[MAXL + 1], *cond_b[MAXL + 1];
    const float *c_in, *c_in_b, *z_in_w, *z_in_b;                  /* [..][hp], [hp], [n][hp], [hp] */
    const float *blk_ln_w[MAXL], *blk_ln_b[MAXL], *blk_w[MAXL], *blk_b[MAXL];
    const float *out_ln_w, *out_ln_b, *out_w, *out_b;              /* [hp], [hp], [hh][np], [np] */
    const float *times;                                            /* [evaluations][hp] time features */
    double *part_seconds; /* NULL, or [5]: physics, history GRU, condition, ODE, the rest (added to) */
    /* bf16: the matmuls between hidden layers (the GRU recurrence W_hh h, the condition MLP's layers
     * after its first, c_in after a hidden layer, the head's blocks) multiply in bf16 (inputs
     * rounded to nearest even, float32 sums) where the build has AVX512-BF16 and the layer's
     * columns are whole 16-float vectors; the layers that read measured quantities (the GRU's input
     * projection, the condition MLP's first layer, the head's z_in) and the output layer stay
     * float32. A NULL weight keeps its layer float32. The bf16 weights are pairs along the input,
     * [ceil(in / 2)][pad8(out)][2] (an odd input's last pair padded with 0). */
    int bf16;
    const unsigned short *cond_w16[MAXL + 1], *c_in16, *blk_w16[MAXL], *gru_whh16;
    /* model.increment_base "reference": q_{t+1} = Pi(q_phys + r_mean + r_std z), not
     * Pi(q_t + mu_d + sigma_d z) (needs use_physics). */
    int from_reference;
    const float *r_mean, *r_std;
} FlowNet;

typedef float vf __attribute__((vector_size(32)));
typedef int vi __attribute__((vector_size(32)));
#define VW 8

static double clock_now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
/* Adds the time since *mark to part `part` of net->part_seconds (if timing) and moves the mark. */
static void lap(const FlowNet *net, int part, double *mark) {
    if (!net->part_seconds) return;
    double t = clock_now();
    net->part_seconds[part] += t - *mark;
    *mark = t;
}
enum { P_PHYSICS, P_HISTORY, P_CONDITION, P_ODE, P_REST };

static inline int pad8(int x) { return (x + VW - 1) / VW * VW; }
static inline vf ld(const float *p) { vf v; memcpy(&v, p, sizeof v); return v; }
static inline void st(float *p, vf v) { memcpy(p, &v, sizeof v); }
static inline vf splat(float a) { return (vf){a, a, a, a, a, a, a, a}; }

/* The elementwise functions, one definition for each vector type V (integer lanes VI) under the
 * suffix S, so that 8- and 16-float vectors compute every lane with the same operations (the same
 * bits). vexp: exp to about 2 ulp on [-87, 88] (Cephes expf: Cody-Waite reduction, degree-5
 * polynomial). A scalar operand of a vector operation is that scalar in every lane. */
#define DEFINE_MATH(S, V, VI)                                                                                 \
    static inline V vsel##S(VI m, V a, V b) { return (V)((m & (VI)a) | (~m & (VI)b)); }                    \
    static inline V vexp##S(V x) {                                                                         \
        const V hi = (V){0} + 88.0f, lo = (V){0} - 87.0f, magic = (V){0} + 12582912.0f;                    \
        x = vsel##S(x > hi, hi, x);                                                                        \
        x = vsel##S(x < lo, lo, x);                                                                        \
        V t = x * 1.44269504088896341f + magic;                                                            \
        V k = t - magic;                                                                                   \
        V r = x - k * 0.693359375f - k * -2.12194440e-4f;                                                  \
        V p = (V){0} + 1.9875691500e-4f;                                                                   \
        p = p * r + 1.3981999507e-3f;                                                                      \
        p = p * r + 8.3334519073e-3f;                                                                      \
        p = p * r + 4.1665795894e-2f;                                                                      \
        p = p * r + 1.6666665459e-1f;                                                                      \
        p = p * r + 5.0000001201e-1f;                                                                      \
        V y = p * r * r + r + 1.0f;                                                                        \
        VI e = ((VI)t - (VI)magic + 127) << 23;                                                            \
        return y * (V)e;                                                                                   \
    }                                                                                                      \
    static inline V vsigmoid##S(V x) { return 1.0f / (1.0f + vexp##S(-x)); }                               \
    static inline V vsilu##S(V x) { return x / (1.0f + vexp##S(-x)); }                                     \
    static inline V vtanh##S(V x) { return 2.0f / (1.0f + vexp##S(-2.0f * x)) - 1.0f; }

DEFINE_MATH(, vf, vi)

#ifdef __AVX512F__
/* 16-float (512-bit) vectors where the compiler targets AVX-512: the GRU gates, LayerNorm + SiLU
 * and the ODE update run on whole 16-float vectors (twice the lanes an instruction), then 8-float
 * ones for what is left. On hosts without it only the 8-float path exists. */
typedef float vf16 __attribute__((vector_size(64)));
typedef int vi16 __attribute__((vector_size(64)));
static inline vf16 ld16(const float *p) { vf16 v; memcpy(&v, p, sizeof v); return v; }
static inline void st16(float *p, vf16 v) { memcpy(p, &v, sizeof v); }
DEFINE_MATH(16, vf16, vi16)
/* for (k...) BODY(V, LD, ST, S, W): 16 floats a time while they fit, then 8 (count: a multiple of 8). */
#define LANES(k, start, count, BODY)                                            \
    do {                                                                        \
        int k = (start);                                                        \
        for (; k + 16 <= (count); k += 16) BODY(vf16, ld16, st16, 16, 16)       \
        for (; k < (count); k += VW) BODY(vf, ld, st, , VW)                     \
    } while (0)
#else
#define LANES(k, start, count, BODY)                                            \
    do {                                                                        \
        for (int k = (start); k < (count); k += VW) BODY(vf, ld, st, , VW)      \
    } while (0)
#endif

/* y[rows][ldy] (+)= x[rows][ldx][:kd] w[kd][ldw] + bias, nv (<= 3) vectors of columns from y, w, bias:
 * one definition for each vector type V of W floats (loaded and stored with LD / ST). */
#define DEFINE_TILE(NAME, V, W, LD, ST)                                                                          \
    static inline __attribute__((always_inline)) void NAME(const int rows, const int nv, int kd, const float *x, \
                                                           int ldx, const float *w, int ldw, const float *bias,  \
                                                           float *y, int ldy, int accumulate) {                  \
        V c[4][3];                                                                                               \
        for (int r = 0; r < rows; r++)                                                                           \
            for (int v = 0; v < nv; v++) {                                                                       \
                V init = bias ? LD(bias + (W) * v) : (V){0};                                                     \
                c[r][v] = accumulate ? LD(y + r * ldy + (W) * v) + init : init;                                  \
            }                                                                                                    \
        for (int k = 0; k < kd; k++) {                                                                           \
            V b[3];                                                                                              \
            for (int v = 0; v < nv; v++) b[v] = LD(w + k * ldw + (W) * v);                                       \
            for (int r = 0; r < rows; r++) {                                                                     \
                const float a = x[r * ldx + k];                                                                  \
                for (int v = 0; v < nv; v++) c[r][v] += a * b[v];                                                \
            }                                                                                                    \
        }                                                                                                        \
        for (int r = 0; r < rows; r++)                                                                           \
            for (int v = 0; v < nv; v++) ST(y + r * ldy + (W) * v, c[r][v]);                                     \
    }

DEFINE_TILE(tile, vf, VW, ld, st)

#ifdef __AVX512F__
/* The same tile in 16-float (512-bit) vectors: on AVX-512 hosts it runs the paper-size head about
 * 1.4x faster than the 8-float tile (64 x 384 x 384: 67 against 47 GFLOP/s on an AMD EPYC with
 * AVX-512). Every output sums a * b over k in the same order, so the results are the same bits.
 * Without AVX-512 the compiler would split it into twice the 256-bit registers there are. */
DEFINE_TILE(tile16, vf16, 16, ld16, st16)
#endif

/* gemm's column blocks of COLS = NV vectors, rows four at a time, then one at a time. */
#define COLUMN_BLOCKS(TILE, NV, COLS)                                                                              \
    for (; j + (COLS) <= n; j += (COLS)) {                                                                         \
        int i = 0;                                                                                                 \
        for (; i + 4 <= m; i += 4)                                                                                 \
            TILE(4, NV, kd, x + i * ldx, ldx, w + j, ldw, bias ? bias + j : 0, y + i * ldy + j, ldy, accumulate); \
        for (; i < m; i++)                                                                                         \
            TILE(1, NV, kd, x + i * ldx, ldx, w + j, ldw, bias ? bias + j : 0, y + i * ldy + j, ldy, accumulate); \
    }

/* y (+)= x w + bias for m rows, kd inputs, n (a multiple of 8) columns: column blocks outermost so
 * that a block of w stays in L1 while every row passes it. */
static void gemm(int m, int kd, int n, const float *x, int ldx, const float *w, const float *bias, float *y, int ldy,
                 int accumulate) {
    const int ldw = n;
    int j = 0;
#ifdef __AVX512F__
    COLUMN_BLOCKS(tile16, 3, 48)
#endif
    COLUMN_BLOCKS(tile, 3, 3 * VW)
    COLUMN_BLOCKS(tile, 1, VW)
}

#ifdef __AVX512BF16__
#include <immintrin.h>
/* x [m][:kd] (row stride ldx) -> xw [m][ceil(kd / 2)]: bf16 pairs (x[2p] low, x[2p+1] high, 0 past kd). */
static void bf16_pairs(int m, int kd, const float *x, int ldx, unsigned *xw) {
    const int kd2 = (kd + 1) / 2;
    for (int i = 0; i < m; i++)
        for (int k = 0; k < kd; k += 32) {
            const int left = kd - k, lo_n = left < 16 ? left : 16, hi_n = left - 16 < 0 ? 0 : (left - 16 < 16 ? left - 16 : 16);
            const __m512 lo = _mm512_maskz_loadu_ps((__mmask16)((1u << lo_n) - 1), x + i * ldx + k);
            const __m512 hi = _mm512_maskz_loadu_ps((__mmask16)((1u << hi_n) - 1), x + i * ldx + k + 16);
            const int words = (left < 32 ? left + 1 : 32) / 2;
            _mm512_mask_storeu_epi32(xw + i * kd2 + k / 2, (__mmask16)((1u << words) - 1),
                                     (__m512i)_mm512_cvtne2ps_pbh(hi, lo));
        }
}

/* gemm's tile in bf16: y (+)= xw w16 + bias for rows (<= 4) x nv (<= 3) vectors of 16 columns. */
static inline __attribute__((always_inline)) void tile_bf16(const int rows, const int nv, int kd2, const unsigned *xw,
                                                            const unsigned short *w16, int n, const float *bias,
                                                            float *y, int ldy, int accumulate) {
    __m512 c[4][3];
    for (int r = 0; r < rows; r++)
        for (int v = 0; v < nv; v++) {
            __m512 init = bias ? _mm512_loadu_ps(bias + 16 * v) : _mm512_setzero_ps();
            c[r][v] = accumulate ? _mm512_add_ps(_mm512_loadu_ps(y + r * ldy + 16 * v), init) : init;
        }
    for (int p = 0; p < kd2; p++) {
        __m512bh b[3];
        for (int v = 0; v < nv; v++) b[v] = (__m512bh)_mm512_loadu_si512(w16 + ((size_t)p * n + 16 * v) * 2);
        for (int r = 0; r < rows; r++) {
            const __m512bh a = (__m512bh)_mm512_set1_epi32((int)xw[r * kd2 + p]);
            for (int v = 0; v < nv; v++) c[r][v] = _mm512_dpbf16_ps(c[r][v], a, b[v]);
        }
    }
    for (int r = 0; r < rows; r++)
        for (int v = 0; v < nv; v++) _mm512_storeu_ps(y + r * ldy + 16 * v, c[r][v]);
}

#define BF16_BLOCKS(NV)                                                                                             \
    for (; j + 16 * (NV) <= n; j += 16 * (NV)) {                                                                     \
        int i = 0;                                                                                                  \
        for (; i + 4 <= m; i += 4)                                                                                  \
            tile_bf16(4, NV, kd2, xw + i * kd2, w16 + 2 * j, n, bias ? bias + j : 0, y + i * ldy + j, ldy, accumulate); \
        for (; i < m; i++)                                                                                          \
            tile_bf16(1, NV, kd2, xw + i * kd2, w16 + 2 * j, n, bias ? bias + j : 0, y + i * ldy + j, ldy, accumulate); \
    }
#endif

/* 1 where this build multiplies in bf16 (FlowNet.bf16 takes effect), else 0. */
int flow_rollout_bf16(void) {
#ifdef __AVX512BF16__
    return 1;
#else
    return 0;
#endif
}

/* y (+)= x w + bias, as gemm, in bf16 where net->bf16, the host and the shape allow it (w16 given,
 * n a multiple of 16); xw: scratch of m * ceil(kd / 2) words. */
static void matmul(const FlowNet *net, int m, int kd, int n, const float *x, int ldx, const float *w,
                   const unsigned short *w16, const float *bias, float *y, int ldy, int accumulate, unsigned *xw) {
#ifdef __AVX512BF16__
    if (net->bf16 && w16 && n % 16 == 0) {
        const int kd2 = (kd + 1) / 2;
        bf16_pairs(m, kd, x, ldx, xw);
        int j = 0;
        BF16_BLOCKS(3)
        BF16_BLOCKS(1)
        return;
    }
#endif
    (void)w16; (void)xw;
    gemm(m, kd, n, x, ldx, w, bias, y, ldy, accumulate);
}

static inline float hsum(vf v) {
    float s = 0.0f;
    for (int l = 0; l < VW; l++) s += v[l];
    return s;
}

/* out = silu(LayerNorm(x)) row by row over the first `width` of pad8(width) columns (the padding
 * is zero, so it adds nothing to the sum and (pad) mean^2 to the sum of squared deviations). */
static void norm_silu(int m, int width, const float *x, const float *g, const float *b, double eps, float *out) {
    const int stride = pad8(width);
    for (int i = 0; i < m; i++) {
        const float *xr = x + i * stride;
        float *o = out + i * stride;
        vf acc = splat(0.0f);
        for (int k = 0; k < stride; k += VW) acc += ld(xr + k);
        const float mean = hsum(acc) / width;
        vf dev = splat(0.0f);
        for (int k = 0; k < stride; k += VW) {
            vf d = ld(xr + k) - splat(mean);
            dev += d * d;
        }
        const float var = (hsum(dev) - (stride - width) * mean * mean) / width;
        const float inv = 1.0f / __builtin_sqrtf(var + (float)eps);
#define NORM_SILU(V, LD, ST, S, W) ST(o + k, vsilu##S((LD(xr + k) - mean) * inv * LD(g + k) + LD(b + k)));
        LANES(k, 0, stride, NORM_SILU);
    }
}

static void silu_inplace(int count, float *x) {
#define SILU(V, LD, ST, S, W) ST(x + k, vsilu##S(LD(x + k)));
    LANES(k, 0, count, SILU);
}

/* One GRU step for m rows: h [m][gp] <- GRU(gi, h); gi = W_ih x + b_ih [m][3gp]; h_zero: h is 0. */
static void gru_step(const FlowNet *net, int m, const float *gi, float *h, float *gh_buf, int h_zero, unsigned *xw) {
    const int gp = pad8(net->gh), g3 = 3 * gp;
    if (h_zero)
        for (int i = 0; i < m; i++) memcpy(gh_buf + i * g3, net->gru_bhh, g3 * sizeof(float));
    else
        matmul(net, m, net->gh, g3, h, gp, net->gru_whh, net->gru_whh16, net->gru_bhh, gh_buf, g3, 0, xw);
    for (int i = 0; i < m; i++) {
        const float *a = gi + i * g3, *b = gh_buf + i * g3;
        float *hr = h + i * gp;
#define GRU_GATES(V, LD, ST, S, W)                                        \
    {                                                                     \
        V r = vsigmoid##S(LD(a + k) + LD(b + k));                         \
        V z = vsigmoid##S(LD(a + gp + k) + LD(b + gp + k));               \
        V nn = vtanh##S(LD(a + 2 * gp + k) + r * LD(b + 2 * gp + k));     \
        V hp = h_zero ? (V){0} : LD(hr + k);                              \
        ST(hr + k, (1.0f - z) * nn + z * hp);                             \
    }
        LANES(k, 0, gp, GRU_GATES);
    }
}

/* The input projections of m new samples: gi0 with the zero first difference, giT with the true
 * one; q, u, q_prev row-major [m][n], [m][2], [m][n] with strides; q_prev NULL: giT not needed. */
static void project_inputs(const FlowNet *net, int m, const float *q, int ldq, const float *u, int ldu,
                           const float *q_prev, int ldp, float *x_buf, float *const0, float *gi0, float *giT) {
    const int n = net->n, g3 = 3 * pad8(net->gh), lx = n + 2;
    for (int i = 0; i < m; i++) {
        for (int k = 0; k < n; k++) x_buf[i * lx + k] = (q[i * ldq + k] - net->q_mean[k]) / net->q_std[k];
        for (int k = 0; k < 2; k++) x_buf[i * lx + n + k] = (u[i * ldu + k] - net->u_mean[k]) / net->u_std[k];
    }
    gemm(m, n + 2, g3, x_buf, lx, net->gru_wqu, net->gru_bih, gi0, g3, 0);
    if (q_prev) {
        for (int i = 0; i < m; i++) memcpy(giT + i * g3, gi0 + i * g3, g3 * sizeof(float));
        for (int i = 0; i < m; i++)
            for (int k = 0; k < n; k++)
                x_buf[i * lx + k] = (q[i * ldq + k] - q_prev[i * ldp + k] - net->d_mean[k]) / net->d_std[k];
        gemm(m, n, g3, x_buf, lx, net->gru_wd, 0, giT, g3, 1);
    }
    for (int i = 0; i < m; i++)
        for (int k = 0; k < g3; k++) gi0[i * g3 + k] += const0[k];
}

/* v [m][np] = the velocity field at z [m][np], time features t [hp], condition features cf [m][hp]. */
static void velocity(const FlowNet *net, int m, const float *z, int ldz, const float *t, const float *cf, float *x,
                     float *tmp, float *v, unsigned *xw) {
    const int hp = pad8(net->hh), np = pad8(net->n);
    gemm(m, net->n, hp, z, ldz, net->z_in_w, net->z_in_b, x, hp, 0);
    for (int i = 0; i < m; i++)
        for (int k = 0; k < hp; k += VW) st(x + i * hp + k, ld(x + i * hp + k) + ld(t + k) + ld(cf + i * hp + k));
    for (int b = 0; b < net->blocks; b++) {
        norm_silu(m, net->hh, x, net->blk_ln_w[b], net->blk_ln_b[b], net->ln_eps, tmp);
        matmul(net, m, net->hh, hp, tmp, hp, net->blk_w[b], net->blk_w16[b], net->blk_b[b], x, hp, 1, xw);
    }
    norm_silu(m, net->hh, x, net->out_ln_w, net->out_ln_b, net->ln_eps, tmp);
    gemm(m, net->hh, np, tmp, hp, net->out_w, net->out_b, v, np, 0);
}

/* Rows r >= distinct repeat row r % distinct of a [rows][width] buffer. */
static void replicate(float *x, int rows, int distinct, int width) {
    for (int r = distinct; r < rows; r++) memcpy(x + (size_t)r * width, x + (size_t)(r % distinct) * width, width * sizeof(float));
}

/* rows trajectories of H transitions from distinct histories: q_hist [distinct][L][n], u_hist
 * [distinct][L][2], u_future [distinct][H][2], noise [H][rows][n] (the source draw of each
 * transition) -> out [rows][H][n]. Row r starts from history r % distinct (the K samples of B
 * histories): the window's projections and the first transition's condition are computed on the
 * distinct rows only, and for H = 1 (a next step) nothing is spread to the other rows but the
 * condition. row_bias: NULL, or [rows][hp] added to every transition's condition features of a row
 * (a per-rollout latent). Returns 0, -1 for sizes it does not support, -2 when out of memory. */
int flow_rollout(const FlowNet *net, int rows, int distinct, int horizon, const float *q_hist, const float *u_hist,
                 const float *u_future, const float *noise, const float *row_bias, float *out) {
    const int n = net->n, L = net->L, gp = pad8(net->gh), g3 = 3 * gp, hp = pad8(net->hh), np = pad8(n);
    if (n < 1 || n > 64 || L < 2 || net->cond_linears < 0 || net->cond_linears > MAXL || net->blocks > MAXL ||
        net->steps < 1 || rows < 1 || horizon < 1 || distinct < 1 || rows % distinct ||
        (net->from_reference && !net->use_physics))
        return -1;
    int widest = hp > g3 ? hp : g3;
    for (int i = 0; i <= net->cond_linears; i++) widest = widest > pad8(net->cond_width[i]) ? widest : pad8(net->cond_width[i]);
    const int win = net->stream ? 1 : L;
    const int ring = horizon > 1 ? rows : distinct;  /* rows of the window rings (only the first transition reads them at H = 1) */
    size_t sizes[] = {
        (size_t)win * ring * g3, (size_t)win * ring * g3,  /* gi0, giT rings */
        (size_t)rows * gp, (size_t)rows * g3, (size_t)rows * (n + 2 > widest ? n + 2 : widest),
        (size_t)rows * n, (size_t)rows * n, (size_t)rows * n, (size_t)rows * 2,  /* q_t, q_prev, q_phys, u_now */
        (size_t)rows * n,  /* q_next */
        (size_t)rows * widest, (size_t)rows * widest,  /* MLP ping-pong */
        (size_t)rows * hp, (size_t)rows * hp, (size_t)rows * hp, (size_t)rows * np, (size_t)rows * np,
        (size_t)rows * np, (size_t)g3, (size_t)rows * widest};
    enum { GI0, GIT, HST, GHB, XB, QT, QP, QPH, UN, QN, MA, MB, CF, XH, TMP, Z, V, ZH, C0, XW, NBUF };
    float *buf[NBUF];
    size_t total = 0;
    for (int i = 0; i < NBUF; i++) total += (sizes[i] + 15) / 16 * 16;
    float *mem = aligned_alloc(64, total * sizeof(float));
    if (!mem) return -2;
    memset(mem, 0, total * sizeof(float));
    size_t off = 0;
    for (int i = 0; i < NBUF; i++) { buf[i] = mem + off; off += (sizes[i] + 15) / 16 * 16; }

    /* The zero-difference constant of the oldest sample's projection: W_d (0 - mu_d) / sigma_d. */
    for (int k = 0; k < n; k++) buf[XB][k] = -net->d_mean[k] / net->d_std[k];
    gemm(1, n, g3, buf[XB], n, net->gru_wd, 0, buf[C0], g3, 0);

    /* The window's projections (ring slot p = window position p), then the GRU over it. */
    for (int p = 0; p < L; p++) {
        float *gi0 = buf[GI0] + (size_t)(net->stream ? 0 : p) * ring * g3;
        float *giT = buf[GIT] + (size_t)(net->stream ? 0 : p) * ring * g3;
        project_inputs(net, distinct, q_hist + p * n, L * n, u_hist + p * 2, L * 2, p ? q_hist + (p - 1) * n : 0, L * n,
                       buf[XB], buf[C0], gi0, giT);
        if (net->stream) gru_step(net, distinct, p ? giT : gi0, buf[HST], buf[GHB], p == 0, (unsigned *)buf[XW]);
        replicate(gi0, ring, distinct, g3);
        if (p) replicate(giT, ring, distinct, g3);
    }
    if (net->stream && horizon > 1) replicate(buf[HST], rows, distinct, gp);
    for (int i = 0; i < rows; i++) {
        const float *qi = q_hist + (size_t)(i % distinct) * L * n;
        memcpy(buf[QT] + i * n, qi + (size_t)(L - 1) * n, n * sizeof(float));
        memcpy(buf[QP] + i * n, qi + (size_t)(L - 2) * n, n * sizeof(float));
    }
    int head = 0; /* ring slot of the oldest sample */
    double mark = net->part_seconds ? clock_now() : 0.0;
    lap(net, P_HISTORY, &mark);
    const float h = 1.0f / net->steps;
    for (int j = 0; j < horizon; j++) {
        for (int i = 0; i < rows; i++)
            memcpy(buf[UN] + 2 * i, u_future + ((size_t)(i % distinct) * horizon + j) * 2, 2 * sizeof(float));
        /* History code (the first transition's on the distinct rows: its condition is shared). */
        const int m = j ? rows : distinct;
        float *hist = buf[HST];
        if (!net->stream) {
            for (int p = 0; p < L; p++) {
                int slot = (head + p) % L;
                gru_step(net, m, (p ? buf[GIT] : buf[GI0]) + (size_t)slot * ring * g3, hist, buf[GHB], p == 0, (unsigned *)buf[XW]);
            }
        }
        lap(net, P_HISTORY, &mark);
        /* Condition c_t = MLP([history, u_t normalized, (q_phys - q_t - mu_d) / sigma_d]). */
        const int c0 = net->cond_width[0], l0 = pad8(c0);
        float *a = buf[MA], *b = buf[MB];
        if (net->use_physics) chain_next(m, n, net->substeps, net->dt, net->phys, buf[QT], buf[QP], buf[UN], buf[QPH]);
        lap(net, P_PHYSICS, &mark);
        for (int i = 0; i < m; i++) {
            float *row = a + i * l0;
            memcpy(row, hist + i * gp, net->gh * sizeof(float));
            for (int k = 0; k < 2; k++) row[net->gh + k] = (buf[UN][2 * i + k] - net->u_mean[k]) / net->u_std[k];
            if (net->use_physics)
                for (int k = 0; k < n; k++)
                    row[net->gh + 2 + k] = (buf[QPH][i * n + k] - buf[QT][i * n + k] - net->d_mean[k]) / net->d_std[k];
        }
        int width = c0;
        for (int l = 0; l < net->cond_linears; l++) {
            const int next = net->cond_width[l + 1];
            matmul(net, m, width, pad8(next), a, pad8(width), net->cond_w[l], net->cond_w16[l], net->cond_b[l], b,
                   pad8(next), 0, (unsigned *)buf[XW]);
            silu_inplace(m * pad8(next), b);
            float *swap = a; a = b; b = swap;
            width = next;
        }
        matmul(net, m, width, hp, a, pad8(width), net->c_in, net->c_in16, net->c_in_b, buf[CF], hp, 0, (unsigned *)buf[XW]);
        replicate(buf[CF], rows, m, hp);
        if (row_bias)  /* a per-rollout latent's c_in (A w) [rows][hp], the same at every transition */
            for (size_t i = 0; i < (size_t)rows * hp; i++) buf[CF][i] += row_bias[i];
        lap(net, P_CONDITION, &mark);
        /* ODE from the source draw. */
        float *z = buf[Z];
        for (int i = 0; i < rows; i++) memcpy(z + i * np, noise + ((size_t)j * rows + i) * n, n * sizeof(float));
        for (int s = 0; s < net->steps; s++) {
            velocity(net, rows, z, np, net->times + (size_t)s * hp, buf[CF], buf[XH], buf[TMP], buf[V], (unsigned *)buf[XW]);
            if (net->midpoint) {
#define HALF_STEP(V_, LD, ST, S, W) ST(buf[ZH] + i, LD(z + i) + (0.5f * h) * LD(buf[V] + i));
                LANES(i, 0, rows * np, HALF_STEP);
                velocity(net, rows, buf[ZH], np, net->times + (size_t)(net->steps + s) * hp, buf[CF], buf[XH], buf[TMP],
                         buf[V], (unsigned *)buf[XW]);
            }
#define EULER_STEP(V_, LD, ST, S, W) ST(z + i, LD(z + i) + h * LD(buf[V] + i));
            LANES(i, 0, rows * np, EULER_STEP);
        }
        lap(net, P_ODE, &mark);
        /* q_{t+1} = Pi(q_t + mu_d + sigma_d z), or Pi(q_phys + r_mean + r_std z) (from_reference; the
         * first transition's q_phys is on the distinct rows, row i's is row i % m); the window moves on. */
        float *q_next = buf[QN];
        for (int i = 0; i < rows; i++)
            for (int k = 0; k < n; k++) {
                float q = net->from_reference ? buf[QPH][(i % m) * n + k] + (net->r_mean[k] + net->r_std[k] * z[i * np + k])
                                              : buf[QT][i * n + k] + (net->d_mean[k] + net->d_std[k] * z[i * np + k]);
                q = q < net->upper[k] ? q : net->upper[k];
                q = q > net->lower[k] ? q : net->lower[k];
                q_next[i * n + k] = q;
                out[((size_t)i * horizon + j) * n + k] = q;
            }
        if (j + 1 < horizon) {
            float *gi0 = buf[GI0] + (size_t)(net->stream ? 0 : head) * ring * g3;
            float *giT = buf[GIT] + (size_t)(net->stream ? 0 : head) * ring * g3;
            project_inputs(net, rows, q_next, n, buf[UN], 2, buf[QT], n, buf[XB], buf[C0], gi0, giT);
            if (net->stream) gru_step(net, rows, giT, buf[HST], buf[GHB], 0, (unsigned *)buf[XW]);
            lap(net, P_HISTORY, &mark);
            head = (head + 1) % L;
            float *swap = buf[QP]; buf[QP] = buf[QT]; buf[QT] = swap;
            memcpy(buf[QT], q_next, (size_t)rows * n * sizeof(float));
        }
        lap(net, P_REST, &mark);
    }
    free(mem);
    return 0;
}
