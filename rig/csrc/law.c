/* The control law of eq. (14) on the errors of eq. (7), with eqs. (8), (11) and (13).
 *
 * Mirrors rig/control/law.py (Controller.update), adaptation.py (AdaptiveLaw.step) and approximators.py
 * (NeuralApproximator, FuzzyApproximator) expression by expression; the derivations and the sign
 * readings are written there. Differences from the reference: the dot products ΞΘ, ΘᵀR⁻¹Θ and ‖Θ‖² sum
 * in index order where numpy's BLAS groups them otherwise, and tanh is the C library's where numpy uses
 * its own vectorised one (both within an ulp or two).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

int law_init(Law *law) {
    int p = law->n_features > 0 ? law->n_features : 1;
    law->theta = calloc((size_t)(3 * p), sizeof(double));
    law->inc = calloc((size_t)(3 * p), sizeof(double));
    law->tmp = calloc((size_t)(3 * p), sizeof(double));
    law->xi = calloc((size_t)p, sizeof(double));
    if (!law->theta || !law->inc || !law->tmp || !law->xi) {
        law_free(law);
        return -1;
    }
    law_reset(law);
    return 0;
}

void law_free(Law *law) {
    free(law->theta); free(law->inc); free(law->tmp); free(law->xi); free(law->bias);
    law->theta = law->inc = law->tmp = law->xi = law->bias = NULL;
}

/* back to t = 0: zero force integral, Θ = 0 */
void law_reset(Law *law) {
    law->z[0] = 0.0;
    law->z[1] = 0.0;
    if (law->theta) memset(law->theta, 0, sizeof(double) * (size_t)(3 * law->n_features));
    law->norm_sq = 0.0;
    law->projected = 0;
    law->clamped = 0;
}

/* Python's sum() of floats: plain before 3.12, Neumaier-compensated from 3.12 (the start 0 is an int) */
double py_sum(const double *x, int n, int compensated) {
    double f = 0.0 + x[0], c = 0.0;
    for (int i = 1; i < n; i++) {
        if (compensated) {
            double t = f + x[i];
            if (fabs(f) >= fabs(x[i])) c += (f - t) + x[i];
            else c += (x[i] - t) + f;
            f = t;
        } else {
            f += x[i];
        }
    }
    if (compensated && c != 0.0 && isfinite(c)) f += c;
    return f;
}

/* ---- the approximators of Section 7.1.1 and 7.1.2: ξ(xe), shared by every joint block ------------ */

/* NeuralApproximator.features: tanh(w · xe + b_j) */
static void neural_features(Law *law, double q1, double dq1, double qd1, double dqd1, double ddqd1) {
    const double *w = law->in_w;
    double s = w[0] * q1 + w[1] * dq1 + w[2] * qd1 + w[3] * dqd1 + w[4] * ddqd1;
    for (int j = 0; j < law->n_features; j++) law->xi[j] = tanh(law->bias[j] + s);
}

/* shoulder_triangle: memberships (negative, zero, positive) on ±half_width (Fig. 13) */
static void shoulder_triangle(double u, double half_width, double out[3]) {
    double r = u / half_width;
    if (r <= -1.0) { out[0] = 1.0; out[1] = 0.0; out[2] = 0.0; return; }
    if (r >= 1.0) { out[0] = 0.0; out[1] = 0.0; out[2] = 1.0; return; }
    if (r < 0.0) { out[0] = -r; out[1] = 1.0 + r; out[2] = 0.0; return; }
    out[0] = 0.0; out[1] = 1.0 - r; out[2] = r;
}

/* FuzzyApproximator.features: ξ = [w1, w1 u1, w1 u2, …, w9, w9 u1, w9 u2], rule 3i + j */
static void fuzzy_features(Law *law, double q1, double dq1, double qd1, double dqd1) {
    double u1 = q1 - qd1;
    double u2 = dq1 - dqd1;
    double a[3], b[3];
    shoulder_triangle(u1, law->pos_u, a);
    shoulder_triangle(u2, law->vel_u, b);
    double scale = 1.0 / ((a[0] + a[1] + a[2]) * (b[0] + b[1] + b[2]));
    double *xi = law->xi;
    memset(xi, 0, sizeof(double) * 27);
    for (int i = 0; i < 3; i++) {
        double ai = a[i];
        if (ai == 0.0) continue;
        for (int j = 0; j < 3; j++) {
            double w = ai * b[j];
            if (w != 0.0) {
                w *= scale;
                int r = 9 * i + 3 * j;
                xi[r] = w;
                xi[r + 1] = w * u1;
                xi[r + 2] = w * u2;
            }
        }
    }
}

/* ---- eq. (13): ΞΘ with Θ_k into est, then one Euler step of the projected law and the clamp ------ */

static void adaptive_step(Law *law, const double l_x2[3], double dt, double est[3]) {
    int p = law->n_features;
    const double *xi = law->xi;
    double *theta = law->theta, *inc = law->inc, *tmp = law->tmp;
    double c[3];
    for (int k = 0; k < 3; k++) {
        double s = 0.0;
        for (int j = 0; j < p; j++) s += theta[k * p + j] * xi[j];
        est[k] = s; /* ΞΘ: joint k's estimate ξ · Θ_k */
        c[k] = -dt * law->inv_rate[k] * l_x2[k]; /* c_k = −dt L_k x̄2 / ρ_k */
    }
    for (int k = 0; k < 3; k++)
        for (int j = 0; j < p; j++) inc[k * p + j] = c[k] * xi[j]; /* dt g = c ξᵀ */
    law->projected = 0;
    if (law->norm_sq >= law->m_sq_in) {
        double terms[3] = {c[0] * est[0], c[1] * est[1], c[2] * est[2]};
        double radial = py_sum(terms, 3, law->compensated_sum); /* dt Θᵀg */
        if (radial > 0.0) { /* on the ball heading out: branch 2, remove the R-weighted radial part */
            double den = 0.0;
            for (int k = 0; k < 3; k++)
                for (int j = 0; j < p; j++) {
                    tmp[k * p + j] = law->inv_rate[k] * theta[k * p + j];
                    den += theta[k * p + j] * tmp[k * p + j];
                }
            double f = radial / den;
            for (int i = 0; i < 3 * p; i++) {
                tmp[i] *= f;
                inc[i] -= tmp[i];
            }
            law->projected = 1;
        }
    }
    double norm_sq = 0.0;
    for (int i = 0; i < 3 * p; i++) {
        theta[i] += inc[i];
        norm_sq += theta[i] * theta[i];
    }
    law->clamped = norm_sq > law->m_sq;
    if (law->clamped) { /* the Euler step left the ball by O(dt²): back onto it */
        double f = law->m_theta / sqrt(norm_sq);
        for (int i = 0; i < 3 * p; i++) theta[i] *= f;
        norm_sq = law->m_sq;
    }
    law->norm_sq = norm_sq;
}

/* ---- one cycle of Controller.update (the input checks are the binding's) --------------------------- */

int law_update(Law *law, double t, const double q[3], const double dq[3], const double w[6], double dt,
               LawOut *o) {
    const RuleModel *m = &law->model;
    double p = law->p;
    /* the reference [qd1; σ(qd1)] */
    double r[3];
    reference_q1(m, t, r);
    double qd1 = r[0], dqd1 = r[1], ddqd1 = r[2];
    Sigma sd;
    if (sigma_terms(m, qd1, &sd) != 0) {
        o->where = qd1;
        return LAW_REFERENCE_REACH;
    }
    double th_d = m->psi + atan2(sd.s, sd.cos_u), d1_d = sd.d1;
    o->qd[0] = qd1;
    o->qd[1] = wrap_angle(th_d - qd1);
    o->qd[2] = wrap_angle(m->c - th_d);
    o->dqd[0] = dqd1;
    o->dqd[1] = (d1_d - 1.0) * dqd1;
    o->dqd[2] = -d1_d * dqd1;
    double q1 = q[0], dq1 = dq[0];
    double x1 = q1 - qd1;
    double dx1 = dq1 - dqd1;
    double x2 = dx1 + p * x1; /* eq. (7) */

    /* eq. (8): F0 on the reduced state, and L = [1, θ' − 1, −θ'] at q1 */
    Terms tm;
    if (rule_terms(m, q1, &tm) != 0) {
        o->where = q1;
        return LAW_STATE_REACH;
    }
    double d1 = tm.d1;
    double f[3] = {0.0, 0.0, 0.0};
    if (law->include_nominal) rule_f0(m, &tm, dq1, ddqd1 - p * dx1, dqd1 - p * x1, f);
    double l2 = d1 - 1.0, l3 = -d1;

    /* eq. (11): λ = P w from the wrench, then the force integral over dt */
    const double *a = law->P[0], *b = law->P[1];
    double lam1 = a[0] * w[0] + a[1] * w[1] + a[2] * w[2] + a[3] * w[3] + a[4] * w[4] + a[5] * w[5];
    double lam2 = b[0] * w[0] + b[1] * w[1] + b[2] * w[2] + b[3] * w[3] + b[4] * w[4] + b[5] * w[5];
    double lam_d1 = law->lambda_d[0], lam_d2 = law->lambda_d[1];
    law->z[0] += (lam1 - lam_d1) * dt;
    law->z[1] += (lam2 - lam_d2) * dt;
    double lc1 = lam_d1 - law->k_lambda[0] * law->z[0];
    double lc2 = lam_d2 - law->k_lambda[1] * law->z[1];

    /* ΞΘ with Θ_k, then eq. (13) advances Θ to the next sample */
    double e[3] = {0.0, 0.0, 0.0};
    if (law->kind != APPROX_NONE) {
        if (law->kind == APPROX_NEURAL) neural_features(law, q1, dq1, qd1, dqd1, ddqd1);
        else fuzzy_features(law, q1, dq1, qd1, dqd1);
        double l_x2[3] = {x2, l2 * x2, l3 * x2};
        adaptive_step(law, l_x2, dt, e);
        o->projected = law->projected;
        o->theta_norm = sqrt(law->norm_sq);
    } else {
        o->projected = 0;
        o->theta_norm = 0.0;
    }

    /* eq. (14) with the stable VSC sign; −k0 E x2 acts on joint 1 only */
    double k = law->k_vsc;
    double s[3] = {x2, l2 * x2, l3 * x2}; /* L x2 */
    double v[3];
    double wl = law->layer;
    for (int i = 0; i < 3; i++) {
        if (wl > 0.0) /* sat(L x2 / w) */
            v[i] = s[i] < -wl ? -1.0 : s[i] > wl ? 1.0 : s[i] / wl;
        else /* sgn(L x2), sgn(0) = 0 */
            v[i] = (double)((s[i] > 0.0) - (s[i] < 0.0));
    }
    double j[3];
    rule_jacobian_row1(m, &tm, j); /* Jc row 2 is [1, 1, 1] */
    o->tau[0] = f[0] + e[0] - law->k0 * x2 - k * v[0] - (j[0] * lc1 + lc2);
    o->tau[1] = f[1] + e[1] - k * v[1] - (j[1] * lc1 + lc2);
    o->tau[2] = f[2] + e[2] - k * v[2] - (j[2] * lc1 + lc2);
    o->x1 = x1;
    o->x2 = x2;
    o->lam[0] = lam1; o->lam[1] = lam2;
    o->lambda_c[0] = lc1; o->lambda_c[1] = lc2;
    o->est[0] = e[0]; o->est[1] = e[1]; o->est[2] = e[2];
    if (!isfinite(o->tau[0] + o->tau[1] + o->tau[2])) return LAW_TORQUE;
    return LAW_OK;
}
