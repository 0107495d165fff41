/* The true UARM on the rule: see rule_plant.h. Comments name the Python each block repeats. */
#include <math.h>
#include <string.h>

#include "rule_plant.h"

/* terms(q1): (A_L, h, LtG, theta', theta'', cos theta, sin theta, cos q1, sin q1, H12, K12), eq. (6) */
struct terms {
    double a, h, g, d1, d2, ct, st, c1, s1, h12, k12;
};

/* LineConstraint.sigma_terms + RuleDynamics.terms; -1 outside the reach (as its ConstraintError). */
static int terms_at(const struct rule_params *p, double q1, struct terms *tr)
{
    double c1 = cos(q1), s1 = sin(q1);
    double den = p->l2 * p->k;
    double s = (p->l1 * (p->beta * c1 - s1) + p->b_wrist) / den;
    if (!(s * s < p->max_s2)) {
        return -1;
    }
    double cos_u = p->branch * sqrt(1.0 - s * s);
    double ds = -p->l1 * (p->beta * s1 + c1) / den;
    double dds = p->l1 * (s1 - p->beta * c1) / den;
    double d1 = ds / cos_u;
    double d2 = (dds + s * d1 * d1) / cos_u;
    double ct = p->cpsi * cos_u - p->spsi * s; /* theta = psi + u */
    double st = p->spsi * cos_u + p->cpsi * s;
    double h12 = p->w12 * (c1 * ct + s1 * st); /* W12 cos(q1 - theta) */
    double k12 = p->w12 * (s1 * ct - c1 * st); /* W12 sin(q1 - theta) */
    tr->a = p->h11 + 2.0 * h12 * d1 + p->h22 * d1 * d1;
    tr->h = -k12 * (1.0 - d1) * d1 + (h12 + p->h22 * d1) * d2;
    tr->g = 0.0;
    if (p->gravity) {
        double g1 = -p->m0 * (-p->gx * s1 + p->gy * c1);
        double g2 = -p->m1 * (-p->gx * st + p->gy * ct);
        tr->g = g1 + d1 * g2;
    }
    tr->d1 = d1;
    tr->d2 = d2;
    tr->ct = ct;
    tr->st = st;
    tr->c1 = c1;
    tr->s1 = s1;
    tr->h12 = h12;
    tr->k12 = k12;
    return 0;
}

/* plant._net_torque: u - b w - fc tanh(w / v) */
static double net_torque(double u, double b, double fc, double iv, double w)
{
    return u - b * w - fc * tanh(w * iv);
}

/* plant._make_accel: q1'' of eq. (6) under u = tau_a + tau_d, and tau_net = u - friction */
static double accel(const struct rule_params *p, const struct terms *tr, double dq1, const double u[3],
                    double tau_net[3])
{
    double d1 = tr->d1;
    double l2 = d1 - 1.0; /* L = (1, l2, -d1) */
    double w2 = l2 * dq1, w3 = -d1 * dq1;
    double iv = p->inverse_velocity;
    double n1 = net_torque(u[0], p->viscous[0], p->coulomb[0], iv, dq1);
    double n2 = net_torque(u[1], p->viscous[1], p->coulomb[1], iv, w2);
    double n3 = net_torque(u[2], p->viscous[2], p->coulomb[2], iv, w3);
    if (tau_net != NULL) {
        tau_net[0] = n1;
        tau_net[1] = n2;
        tau_net[2] = n3;
    }
    return (n1 + l2 * n2 - d1 * n3 - tr->h * dq1 * dq1 - tr->g) / tr->a;
}

/* Disturbance.values: A_i exp(-(t - td)^2 / (2 mu^2)) sin(2 pi f_i t), zero before the onset */
static void disturbance(const struct rule_params *p, double t, double out[3])
{
    t = t - p->origin;
    if (!p->disturbance || t < p->onset) {
        out[0] = out[1] = out[2] = 0.0;
        return;
    }
    double dt = t - p->centre;
    double env = exp(-dt * dt * p->inv_2mu2);
    for (int i = 0; i < 3; i++) {
        out[i] = p->amplitudes[i] * env * sin(p->omegas[i] * t);
    }
}

int plant_reset(struct rule_plant *pl, const struct rule_params *p, double q1, double dq1, double t)
{
    struct terms tr;
    pl->p = p;
    if (terms_at(p, q1, &tr) != 0) { /* the reach check of constraint.link2_angle */
        pl->bad_q1 = q1;
        return -1;
    }
    pl->steps = 0;
    pl->q1 = q1;
    pl->dq1 = dq1;
    pl->tau_a[0] = pl->tau_a[1] = pl->tau_a[2] = 0.0;
    plant_set_time(pl, t);
    return 0;
}

void plant_set_time(struct rule_plant *pl, double t)
{
    pl->t = t;
    pl->t_carry = 0.0;
    disturbance(pl->p, t, pl->td_now);
    pl->state_valid = 0;
    pl->version++;
}

/* ConstrainedPlant.step */
int plant_step(struct rule_plant *pl, const double tau[3], double dt)
{
    const struct rule_params *p = pl->p;
    double *ta = pl->tau_a; /* set first, as the Python sets _tau_a before integrating */
    ta[0] = p->gain[0] * tau[0];
    ta[1] = p->gain[1] * tau[1];
    ta[2] = p->gain[2] * tau[2];
    double h = dt / p->substeps;
    double t0 = pl->t, x = pl->q1, v = pl->dq1;
    double td[3], th[3], u0[3], uh[3], u1[3];
    struct terms tr0, tr;
    if (terms_at(p, x, &tr0) != 0) {
        pl->bad_q1 = x;
        return -1;
    }
    memcpy(td, pl->td_now, sizeof td);
    for (int i = 0; i < 3; i++) {
        u0[i] = ta[i] + td[i];
    }
    for (int k = 0; k < p->substeps; k++) {
        disturbance(p, t0 + (k + 0.5) * h, th);
        disturbance(p, t0 + (k + 1) * h, td);
        for (int i = 0; i < 3; i++) {
            uh[i] = ta[i] + th[i];
            u1[i] = ta[i] + td[i];
        }
        double k1v = accel(p, &tr0, v, u0, NULL);
        double k2x = v + 0.5 * h * k1v;
        double xs = x + 0.5 * h * v;
        if (terms_at(p, xs, &tr) != 0) {
            pl->bad_q1 = xs;
            return -1;
        }
        double k2v = accel(p, &tr, k2x, uh, NULL);
        double k3x = v + 0.5 * h * k2v;
        xs = x + 0.5 * h * k2x;
        if (terms_at(p, xs, &tr) != 0) {
            pl->bad_q1 = xs;
            return -1;
        }
        double k3v = accel(p, &tr, k3x, uh, NULL);
        double k4x = v + h * k3v;
        xs = x + h * k3x;
        if (terms_at(p, xs, &tr) != 0) {
            pl->bad_q1 = xs;
            return -1;
        }
        double k4v = accel(p, &tr, k4x, u1, NULL);
        x += h / 6.0 * (v + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        memcpy(u0, u1, sizeof u0);
        if (k + 1 < p->substeps && terms_at(p, x, &tr0) != 0) {
            pl->bad_q1 = x;
            return -1;
        }
    }
    pl->steps += 1;
    double y = dt - pl->t_carry; /* compensated sum: t stays the sum of the dt's to rounding */
    double t_new = t0 + y;
    pl->t_carry = (t_new - t0) - y;
    pl->t = t_new;
    memcpy(pl->td_now, td, sizeof td);
    pl->q1 = x;
    pl->dq1 = v;
    pl->state_valid = 0;
    pl->version++;
    return 0;
}

/* ConstrainedPlant._compute_state, with RuleDynamics.multipliers (lambda of eq. (1)) inlined */
int plant_state(struct rule_plant *pl, const double **out)
{
    const struct rule_params *p = pl->p;
    double *b = pl->state;
    *out = b;
    if (pl->state_valid) {
        return 0;
    }
    double q1 = pl->q1, dq1 = pl->dq1;
    const double *td = pl->td_now, *ta = pl->tau_a;
    struct terms tr;
    if (terms_at(p, q1, &tr) != 0) {
        pl->bad_q1 = q1;
        return -1;
    }
    double u[3] = {ta[0] + td[0], ta[1] + td[1], ta[2] + td[2]};
    double tn[3];
    double ddq1 = accel(p, &tr, dq1, u, tn);
    /* multipliers: rows 2 and 3 of Jc^T lambda = M q'' + C q' + G - tau_net */
    double c1 = tr.c1, s1 = tr.s1, ct = tr.ct, st = tr.st, d1 = tr.d1, d2 = tr.d2;
    double h13 = p->w13 * (c1 * p->cc + s1 * p->sc);
    double k13 = p->w13 * (s1 * p->cc - c1 * p->sc);
    double h23 = p->w23 * (ct * p->cc + st * p->sc);
    double k23 = p->w23 * (st * p->cc - ct * p->sc);
    double v1 = dq1, v2 = d1 * dq1;
    double a1 = ddq1, a2 = d1 * ddq1 + d2 * dq1 * dq1;
    double r2 = tr.h12 * a1 + p->h22 * a2 - tr.k12 * v1 * v1;
    double r3 = h13 * a1 + h23 * a2 - k13 * v1 * v1 - k23 * v2 * v2;
    if (p->gravity) {
        r2 += -p->m1 * (-p->gx * st + p->gy * ct);
        r3 += p->g3;
    }
    double g2 = -p->l2 * (ct + p->beta * st);
    double lam1 = (r2 - tn[1] + tn[2]) / g2;
    double lam2 = r3 - tn[2] - p->jc3 * lam1;
    double theta = atan2(st, ct);
    double r = d2 * dq1 * dq1;
    b[0] = q1;
    b[1] = remainder(theta - q1, p->two_pi);
    b[2] = remainder(p->c - theta, p->two_pi);
    b[3] = dq1;
    b[4] = (d1 - 1.0) * dq1;
    b[5] = -d1 * dq1;
    b[6] = ddq1;
    b[7] = (d1 - 1.0) * ddq1 + r;
    b[8] = -d1 * ddq1 - r;
    b[9] = lam1;
    b[10] = lam2;
    b[11] = lam1 * p->ex; /* rig.model.contact.wrench_components */
    b[12] = lam1 * p->ey;
    b[13] = b[14] = b[15] = 0.0;
    b[16] = lam2;
    for (int i = 0; i < 3; i++) {
        b[17 + i] = ta[i];
        b[20 + i] = td[i];
    }
    pl->state_valid = 1;
    return 0;
}
