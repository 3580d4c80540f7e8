/* The physics reference's substeps (reference.py, PhysicsReference.integrate) in O(n) per state.
 *
 * The substep matrix A = M(q) + h D + h^2 K + h D_f is not formed. For k > l its entries are
 * A_kl = p_k . T^(k-l-1) q_l with 6 generators per joint:
 *   - 3 from the chain: sum_i w_i (c_i - r_k).(c_i - r_l) + sum_{i >= k} I_i for k >= l is
 *     (S2 - S1.r_k + R)_k + r_l.(S0 r_k - S1)_k (suffix sums S0, S1, S2 of w, w c, w |c|^2;
 *     w = m + h c_surf puts the link-table friction in the same sums);
 *   - 2 from the cable friction h J^T diag(c_t) J (rank 2);
 *   - 1 for the neighbour coupling -h^2 kc on the first subdiagonal (its transition T is 0).
 * A = L D L^T with L lower unitriangular of the same structure is then an O(n r^2) recursion
 * (F_{l+1} = T F_l T + d_l g_l g_l^T, d_l = A_ll - p_l.F_l p_l, g_l = (q_l - T F_l p_l) / d_l),
 * and so are both triangular solves. Everything else (bias, friction torques, tendon
 * Jacobian) is a suffix or prefix sum. 23 joints: about 3000 flops a state and substep
 * instead of a dense 23 x 23 build and Cholesky.
 *
 * The states run W at a time, one per SIMD lane: every loop over `v` below is one vector
 * instruction (sin and cos too, through glibc's vector math library where the compiler
 * provides it). consts layout (doubles): reference.py, PhysicsReference._kernel_constants.
 */
#include <math.h>
#include <string.h>

#ifdef CHAIN_MVEC /* glibc's libmvec: vector sin/cos (<= 4 ulp); math.h declares them only under -ffast-math */
__attribute__((__simd__("notinbranch"))) double sin(double);
__attribute__((__simd__("notinbranch"))) double cos(double);
#endif

#define NMAX 64
#define R 6
#define W 8
#define LANES for (int v = 0; v < W; v++)

enum { C_MASS, C_INERTIA, C_LENGTH, C_CENTRE, C_KDIAG, C_KC, C_DAMP, C_LIMK, C_SFORCE, C_JFRIC, C_QREF,
       C_LOWER, C_UPPER, C_SETBACK, C_OFF0, C_OFF1, C_NVEC };
enum { S_GAIN0, S_GAIN1, S_TF0, S_TF1, S_V0, S_W0, S_MARGIN, S_ARM, S_NSCALAR };

/* One substep of W states: q, qd [n][W] in place, u [2][W]. */
static void substep(int n, double h, const double *cs, const double *sc, double (*q)[W], double (*qd)[W],
                    const double (*u)[W]) {
    const double *mass = cs + C_MASS * n, *inertia = cs + C_INERTIA * n, *len = cs + C_LENGTH * n,
                 *centre = cs + C_CENTRE * n, *kdiag = cs + C_KDIAG * n, *kc = cs + C_KC * n,
                 *damp = cs + C_DAMP * n, *limk = cs + C_LIMK * n, *sforce = cs + C_SFORCE * n,
                 *jfric = cs + C_JFRIC * n, *qref = cs + C_QREF * n, *lower = cs + C_LOWER * n,
                 *upper = cs + C_UPPER * n, *setback = cs + C_SETBACK * n, *off0 = cs + C_OFF0 * n,
                 *off1 = cs + C_OFF1 * n;
    const double v0 = sc[S_V0], w0 = sc[S_W0], margin = sc[S_MARGIN], h2 = h * h;
    double rx[NMAX][W], ry[NMAX][W], cx[NMAX][W], cy[NMAX][W], ax[NMAX][W], ay[NMAX][W], vx[NMAX][W], vy[NMAX][W];
    double j0[NMAX][W], j1[NMAX][W], csurf[NMAX][W], rhs[NMAX][W], diag[NMAX][W], p[NMAX][R][W], g[NMAX][R][W];
    double dd[NMAX][W], sn[NMAX][W], cn[NMAX][W];

    /* Points, centre accelerations at qdd = 0, perpendicular centre velocities, tendon Jacobian. */
    for (int i = 0; i < n; i++) LANES sn[i][v] = sin(q[i][v]);
    for (int i = 0; i < n; i++) LANES cn[i][v] = cos(q[i][v]);
    double cphi[W], sphi[W], px[W], py[W], w[W], sax[W], say[W], rqx[W], rqy[W], rate0[W], rate1[W];
    LANES { cphi[v] = 1.0; sphi[v] = px[v] = py[v] = w[v] = sax[v] = say[v] = rqx[v] = rqy[v] = 0.0;
            rate0[v] = rate1[v] = 0.0; }
    for (int i = 0; i < n; i++) {
        const double d = setback[i], y0 = off0[i], y1 = off1[i], ce = centre[i], le = len[i];
        LANES {
            double s = sn[i][v], c = cn[i][v];
            double cnew = cphi[v] * c - sphi[v] * s, snew = sphi[v] * c + cphi[v] * s;
            cphi[v] = cnew; sphi[v] = snew;
            w[v] += qd[i][v];
            double w2 = w[v] * w[v];
            rx[i][v] = px[v]; ry[i][v] = py[v];
            cx[i][v] = px[v] + ce * cnew; cy[i][v] = py[v] + ce * snew;
            ax[i][v] = sax[v] - ce * w2 * cnew; ay[i][v] = say[v] - ce * w2 * snew;
            sax[v] -= le * w2 * cnew; say[v] -= le * w2 * snew;
            px[v] += le * cnew; py[v] += le * snew;
            rqx[v] += rx[i][v] * qd[i][v]; rqy[v] += ry[i][v] * qd[i][v];
            vx[i][v] = cx[i][v] * w[v] - rqx[v]; vy[i][v] = cy[i][v] * w[v] - rqy[v];
            csurf[i][v] = sforce[i] / sqrt(vx[i][v] * vx[i][v] + vy[i][v] * vy[i][v] + v0 * v0);
            double xr = d * c - y0 * s + d, yr = d * s + y0 * c - y0, dx = -d * s - y0 * c, dy = d * c - y0 * s;
            j0[i][v] = (xr * dx + yr * dy) / sqrt(xr * xr + yr * yr);
            xr = d * c - y1 * s + d; yr = d * s + y1 * c - y1; dx = -d * s - y1 * c; dy = d * c - y1 * s;
            j1[i][v] = (xr * dx + yr * dy) / sqrt(xr * xr + yr * yr);
            rate0[v] += j0[i][v] * qd[i][v]; rate1[v] += j1[i][v] * qd[i][v];
        }
    }
    double ct0[W], ct1[W], u0[W], u1[W];
    LANES {
        ct0[v] = sc[S_TF0] / sqrt(rate0[v] * rate0[v] + v0 * v0);
        ct1[v] = sc[S_TF1] / sqrt(rate1[v] * rate1[v] + v0 * v0);
        u0[v] = u[0][v] > 0 ? u[0][v] : 0.0; u1[v] = u[1][v] > 0 ? u[1][v] : 0.0;
    }

    /* Suffix sums: bias, link-table friction torque, and the generators of A. */
    double t1[W], t2x[W], t2y[W], fs[W], fvx[W], fvy[W], s0[W], s1x[W], s1y[W], s2[W];
    LANES t1[v] = t2x[v] = t2y[v] = fs[v] = fvx[v] = fvy[v] = s0[v] = s1x[v] = s1y[v] = s2[v] = 0.0;
    double rot = 0.0;
    for (int k = n - 1; k >= 0; k--) {
        rot += inertia[k];
        const double m = mass[k], kl = k > 0 ? kc[k - 1] : 0.0, kr = k < n - 1 ? kc[k] : 0.0;
        const double ediag = kdiag[k] + kl + kr, lo = lower[k] + margin, up = upper[k] - margin;
        const double qr = qref[k], qrl = k > 0 ? qref[k - 1] : 0.0, qrr = k < n - 1 ? qref[k + 1] : 0.0;
        const int kp = k > 0 ? k - 1 : k, kn = k < n - 1 ? k + 1 : k;
        LANES {
            t1[v] += m * (cx[k][v] * ay[k][v] - cy[k][v] * ax[k][v]);
            t2x[v] += m * ax[k][v]; t2y[v] += m * ay[k][v];
            double cv = csurf[k][v];
            fs[v] += cv * (cx[k][v] * vx[k][v] + cy[k][v] * vy[k][v]);
            fvx[v] += cv * vx[k][v]; fvy[v] += cv * vy[k][v];
            double wk = m + h * cv;
            s0[v] += wk; s1x[v] += wk * cx[k][v]; s1y[v] += wk * cy[k][v];
            s2[v] += wk * (cx[k][v] * cx[k][v] + cy[k][v] * cy[k][v]);
            double bias = t1[v] - (rx[k][v] * t2y[v] - ry[k][v] * t2x[v]);
            double qk = q[k][v], qdk = qd[k][v];
            double cj = jfric[k] / sqrt(qdk * qdk + w0 * w0);
            double df_qd = fs[v] - (rx[k][v] * fvx[v] + ry[k][v] * fvy[v]) + j0[k][v] * ct0[v] * rate0[v]
                           + j1[k][v] * ct1[v] * rate1[v] + cj * qdk;
            double elastic = ediag * (qk - qr) - kl * (q[kp][v] - qrl) - kr * (q[kn][v] - qrr);
            double over = (qk > up ? qk - up : 0.0) - (qk < lo ? lo - qk : 0.0);
            double near = (qk > up) || (qk < lo) ? 1.0 : 0.0;
            double applied = -elastic - limk[k] * over - damp[k] * qdk - sc[S_GAIN0] * j0[k][v] * u0[v]
                             - sc[S_GAIN1] * j1[k][v] * u1[v];
            rhs[k][v] = h * (applied - bias) - h * df_qd;
            double a = s2[v] - s1x[v] * rx[k][v] - s1y[v] * ry[k][v] + rot;
            double gx = s0[v] * rx[k][v] - s1x[v], gy = s0[v] * ry[k][v] - s1y[v];
            p[k][0][v] = a; p[k][1][v] = gx; p[k][2][v] = gy;
            p[k][3][v] = h * ct0[v] * j0[k][v]; p[k][4][v] = h * ct1[v] * j1[k][v]; p[k][5][v] = -h2 * kl;
            diag[k][v] = a + rx[k][v] * gx + ry[k][v] * gy
                         + h * (ct0[v] * j0[k][v] * j0[k][v] + ct1[v] * j1[k][v] * j1[k][v]) + sc[S_ARM]
                         + h * damp[k] + h2 * ediag + h * cj + near * h2 * limk[k];
        }
    }

    /* A = L D L^T and the solve A dv = rhs; the generators q_l are (1, rx, ry, j0, j1, 1). */
    double F[R][R][W];
    memset(F, 0, sizeof F);
    for (int l = 0; l < n; l++) {
        double qg[R][W], fp[R][W], quad[W];
        LANES { qg[0][v] = 1.0; qg[1][v] = rx[l][v]; qg[2][v] = ry[l][v]; qg[3][v] = j0[l][v]; qg[4][v] = j1[l][v];
                qg[5][v] = 1.0; quad[v] = 0.0; }
        for (int a = 0; a < R; a++) {
            LANES fp[a][v] = 0.0;
            for (int b = 0; b < R; b++) LANES fp[a][v] += F[a][b][v] * p[l][b][v];
            LANES quad[v] += p[l][a][v] * fp[a][v];
        }
        LANES dd[l][v] = diag[l][v] - quad[v];
        for (int a = 0; a < R - 1; a++) LANES g[l][a][v] = (qg[a][v] - fp[a][v]) / dd[l][v];
        LANES g[l][R - 1][v] = qg[R - 1][v] / dd[l][v];
        for (int b = 0; b < R; b++) LANES F[R - 1][b][v] = F[b][R - 1][v] = 0.0;
        for (int a = 0; a < R; a++)
            for (int b = 0; b < R; b++) LANES F[a][b][v] += dd[l][v] * g[l][a][v] * g[l][b][v];
    }
    double z[R][W];
    memset(z, 0, sizeof z);
    for (int k = 0; k < n; k++) {
        double y[W];
        LANES y[v] = rhs[k][v];
        for (int a = 0; a < R; a++) LANES y[v] -= p[k][a][v] * z[a][v];
        LANES z[R - 1][v] = 0.0;
        for (int a = 0; a < R; a++) LANES z[a][v] += g[k][a][v] * y[v];
        LANES rhs[k][v] = y[v] / dd[k][v];
    }
    memset(z, 0, sizeof z);
    for (int l = n - 1; l >= 0; l--) {
        double x[W];
        LANES x[v] = rhs[l][v];
        for (int a = 0; a < R; a++) LANES x[v] -= g[l][a][v] * z[a][v];
        LANES z[R - 1][v] = 0.0;
        for (int a = 0; a < R; a++) LANES z[a][v] += p[l][a][v] * x[v];
        LANES rhs[l][v] = x[v];
    }

    /* Velocity update, position update, joint limits (a joint at its limit stops). */
    for (int i = 0; i < n; i++) {
        const double lo = lower[i], up = upper[i];
        LANES {
            double qdi = qd[i][v] + rhs[i][v];
            double qn = q[i][v] + h * qdi;
            double cl = qn < lo ? lo : (qn > up ? up : qn);
            qd[i][v] = (cl != qn && qdi * (qn - cl) > 0) ? 0.0 : qdi;
            q[i][v] = cl;
        }
    }
}

/* Advance B states [B, n] in place by `substeps` substeps of length h under commands u [B, 2].
 * A last partial block fills its spare lanes with copies of its last state. */
int chain_integrate(int batch, int n, int substeps, double h, const double *consts, double *q, double *qd,
                    const double *u) {
    if (n < 1 || n > NMAX) return -1;
    const double *sc = consts + C_NVEC * n;
    double qb[NMAX][W], qdb[NMAX][W], ub[2][W];
    for (int b0 = 0; b0 < batch; b0 += W) {
        for (int v = 0; v < W; v++) {
            int b = b0 + v < batch ? b0 + v : batch - 1;
            for (int i = 0; i < n; i++) { qb[i][v] = q[b * n + i]; qdb[i][v] = qd[b * n + i]; }
            ub[0][v] = u[2 * b]; ub[1][v] = u[2 * b + 1];
        }
        for (int s = 0; s < substeps; s++) substep(n, h, consts, sc, qb, qdb, (const double (*)[W])ub);
        for (int v = 0; v < W && b0 + v < batch; v++)
            for (int i = 0; i < n; i++) { q[(b0 + v) * n + i] = qb[i][v]; qd[(b0 + v) * n + i] = qdb[i][v]; }
    }
    return 0;
}

/* PhysicsReference.next_configuration on float32 rows [B, n]: q_phys_{t+1} from the joint-limited
 * q_t, the backward-difference velocity (q_t - q_prev) / dt (both in float64) and u_t [B, 2]. */
int chain_next(int batch, int n, int substeps, double dt, const double *consts, const float *q_t,
               const float *q_prev, const float *u, float *out) {
    if (n < 1 || n > NMAX) return -1;
    const double *sc = consts + C_NVEC * n, *lower = consts + C_LOWER * n, *upper = consts + C_UPPER * n;
    const double h = dt / substeps;
    double qb[NMAX][W], qdb[NMAX][W], ub[2][W];
    for (int b0 = 0; b0 < batch; b0 += W) {
        for (int v = 0; v < W; v++) {
            int b = b0 + v < batch ? b0 + v : batch - 1;
            for (int i = 0; i < n; i++) {
                double x = q_t[b * n + i];
                qb[i][v] = x < lower[i] ? lower[i] : (x > upper[i] ? upper[i] : x);
                qdb[i][v] = (x - (double)q_prev[b * n + i]) / dt;
            }
            ub[0][v] = u[2 * b]; ub[1][v] = u[2 * b + 1];
        }
        for (int s = 0; s < substeps; s++) substep(n, h, consts, sc, qb, qdb, (const double (*)[W])ub);
        for (int v = 0; v < W && b0 + v < batch; v++)
            for (int i = 0; i < n; i++) out[(b0 + v) * n + i] = (float)qb[i][v];
    }
    return 0;
}
