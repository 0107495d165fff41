/* The rule of Section 7.1 in floats: the reference q1d(t), σ(q1) and the arm's dynamics on the rule.
 *
 * Mirrors rig/model/reference.py (JointReference.q1), rig/model/constraint.py (sigma_terms, wrap_angle)
 * and rig/model/rule.py (terms, f0, jacobian_row1), expression by expression.
 */
#include <math.h>

#include "kernel.h"

/* 2.0 * math.pi: the double nearest 2π (M_PI is not C99) */
static const double TWO_PI = 6.283185307179586476925286766559;

/* a in [-π, π]: math.remainder(a, 2π) (exact in both libraries) */
double wrap_angle(double a) { return remainder(a, TWO_PI); }

/* q1d(t), q̇1d, q̈1d: 10τ³ − 15τ⁴ + 6τ⁵ with τ = t/T, held outside [0, T] */
void reference_q1(const RuleModel *m, double t, double out[3]) {
    double T = m->duration;
    double delta = m->q1_end - m->q1_start;
    if (t <= 0.0) {
        out[0] = m->q1_start; out[1] = 0.0; out[2] = 0.0;
        return;
    }
    if (t >= T) {
        out[0] = m->q1_end; out[1] = 0.0; out[2] = 0.0;
        return;
    }
    double s = t / T;
    double s2 = s * s;
    double pos = s2 * s * (10.0 - 15.0 * s + 6.0 * s2);
    double vel = s2 * (30.0 - 60.0 * s + 30.0 * s2) / T;
    double acc = s * (60.0 - 180.0 * s + 120.0 * s2) / (T * T);
    out[0] = m->q1_start + delta * pos;
    out[1] = delta * vel;
    out[2] = delta * acc;
}

/* σ at q1 without the atan2: sin u, cos u (u = θ − ψ), θ' and θ'' */
int sigma_terms(const RuleModel *m, double q1, Sigma *o) {
    double c1 = cos(q1), s1 = sin(q1);
    double den = m->l2 * m->k;
    double s = (m->l1 * (m->beta * c1 - s1) + m->b_wrist) / den;
    if (!(s * s < 1.0 - m->min_cos_u * m->min_cos_u)) return -1;
    double cos_u = m->branch * sqrt(1.0 - s * s);
    double ds = -m->l1 * (m->beta * s1 + c1) / den;
    double dds = m->l1 * (s1 - m->beta * c1) / den;
    double d1 = ds / cos_u;
    double d2 = (dds + s * d1 * d1) / cos_u;
    o->c1 = c1; o->s1 = s1; o->s = s; o->cos_u = cos_u; o->d1 = d1; o->d2 = d2;
    return 0;
}

/* RuleDynamics.terms(q1): what F0 and Jc need (A_L, h and LᵀG are the plant's, not read here) */
int rule_terms(const RuleModel *m, double q1, Terms *o) {
    Sigma g;
    if (sigma_terms(m, q1, &g) != 0) return -1;
    double ct = m->cpsi * g.cos_u - m->spsi * g.s, st = m->spsi * g.cos_u + m->cpsi * g.s; /* θ = ψ + u */
    o->h12 = m->w12 * (g.c1 * ct + g.s1 * st); /* W12 cos(q1 − θ) */
    o->k12 = m->w12 * (g.s1 * ct - g.c1 * st); /* W12 sin(q1 − θ) */
    o->d1 = g.d1; o->d2 = g.d2; o->ct = ct; o->st = st; o->c1 = g.c1; o->s1 = g.s1;
    return 0;
}

/* G_θ1, G_θ2 in absolute angles: −m_j (−g_x sin θ_j + g_y cos θ_j) */
static void gravity_theta(const RuleModel *m, const Terms *tm, double *g1, double *g2) {
    *g1 = -m->m[0] * (-m->gx * tm->s1 + m->gy * tm->c1);
    *g2 = -m->m[1] * (-m->gx * tm->st + m->gy * tm->ct);
}

/* F0 = M L a + C_L v + G of eq. (8): a = q̈d1 − pẋ1, v = q̇d1 − px1 */
void rule_f0(const RuleModel *m, const Terms *tm, double dq1, double a, double v, double f[3]) {
    double c1 = tm->c1, s1 = tm->s1, ct = tm->ct, st = tm->st, d1 = tm->d1, d2 = tm->d2;
    double h12 = tm->h12, k12 = tm->k12;
    /* H13, K13, H23, K23 with θ3 = c */
    double h13 = m->w13 * (c1 * m->cc + s1 * m->sc);
    double k13 = m->w13 * (s1 * m->cc - c1 * m->sc);
    double h23 = m->w23 * (ct * m->cc + st * m->sc);
    double k23 = m->w23 * (st * m->cc - ct * m->sc);
    double h22 = m->h22;
    /* C_θ S L q̇1 with θ̇ = [q̇1, θ' q̇1, 0] */
    double dd = d1 * d1;
    double cor1 = k12 * dd * dq1;
    double cor2 = -k12 * dq1;
    double cor3 = -(k13 + k23 * dd) * dq1;
    double k = d2 * dq1;
    double f1 = (m->h11 + d1 * h12) * a + (h12 * k + cor1) * v;
    double f2 = (h12 + d1 * h22) * a + (h22 * k + cor2) * v;
    double f3 = (h13 + d1 * h23) * a + (h23 * k + cor3) * v;
    if (m->gravity) {
        double g1, g2;
        gravity_theta(m, tm, &g1, &g2);
        f1 += g1;
        f2 += g2;
        f3 += m->g3;
    }
    /* Sᵀ: (Sᵀx)_i = Σ_{j≥i} x_j */
    f[0] = f1 + f2 + f3;
    f[1] = f2 + f3;
    f[2] = f3;
}

/* ∂φ1/∂q at [q1; σ(q1)]: Sᵀ g with g_j = −l_j (cos θ_j + β sin θ_j) */
void rule_jacobian_row1(const RuleModel *m, const Terms *tm, double j[3]) {
    double g1 = -m->l1 * (tm->c1 + m->beta * tm->s1);
    double g2 = -m->l2 * (tm->ct + m->beta * tm->st);
    double g3 = m->jc3;
    j[0] = g1 + g2 + g3;
    j[1] = g2 + g3;
    j[2] = g3;
}
