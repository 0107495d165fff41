/* The true UARM on the rule (sim_backend/plant.py in C): RK4 in the one free coordinate q1 of eq. (6).
 *
 * Every expression is the Python's, term for term and in the same order (no reassociation, no fused
 * multiply-add: the build passes -ffp-contract=off), and the transcendental functions are the C
 * library's that CPython's math module calls, so both give the same doubles. The parameters are the
 * plant's own floats, computed once by the Python objects (rig.model.rule, rig.model.constraint,
 * rig.model.disturbance) and copied here: one derivation of each constant.
 */
#ifndef UARM_RULE_PLANT_H
#define UARM_RULE_PLANT_H

#include <stdint.h>

#define PLANT_STATE_LEN 23 /* q(3) dq(3) ddq(3) lam(2) wrench(6) tau_applied(3) tau_d(3) */

struct rule_params {
    /* the arm's H, K entries (rig.model.rule.RuleDynamics) */
    double h11, h22, w12, w13, w23;
    double cc, sc;     /* cos c, sin c: link 3's fixed absolute angle */
    double cpsi, spsi; /* cos psi, sin psi, psi = atan(beta) */
    int gravity;
    double gx, gy, m0, m1, g3; /* G_theta terms; g3 = G_theta3, constant */
    double jc3;                /* g_3 = dphi1/dtheta3, constant */
    /* sigma (rig.model.constraint.LineConstraint.sigma_terms) */
    double l1, l2, beta, b_wrist, k, branch, max_s2; /* max_s2 = 1 - MIN_COS_U^2 */
    double c, two_pi;
    double ex, ey; /* (Fx, Fy) per unit lambda1 at the sensor (rig.model.contact) */
    /* friction b w + fc tanh(w / v), torque-constant gain, substeps per period */
    double viscous[3], coulomb[3], inverse_velocity;
    double gain[3];
    int substeps;
    /* tau_d(t) of Section 7.1 (rig.model.disturbance) */
    int disturbance;
    double amplitudes[3], omegas[3], centre, inv_2mu2, onset;
    double origin; /* s: tau_d is timed from here (the drives' last NMT enable), Disturbance.origin */
};

struct rule_plant {
    const struct rule_params *p;
    double t, t_carry; /* the clock, and the compensated sum's carry */
    double q1, dq1;
    double tau_a[3];  /* (1 + err) x the held command */
    double td_now[3]; /* tau_d at t */
    int64_t steps;
    uint64_t version; /* counts every change of the state: a reader's cache key */
    int state_valid;
    double state[PLANT_STATE_LEN];
    double bad_q1; /* where sigma failed, after an error */
};

/* 0, or -1 when q1 is off the rule's reach (bad_q1 says where). */
int plant_reset(struct rule_plant *pl, const struct rule_params *p, double q1, double dq1, double t);
void plant_set_time(struct rule_plant *pl, double t);
/* Hold tau (commanded, N.m) for dt s: 0, or -1 when a stage left the reach (nothing is committed). */
int plant_step(struct rule_plant *pl, const double tau[3], double dt);
/* The state at t (computed at its first read after a change): 0, or -1 as above. */
int plant_state(struct rule_plant *pl, const double **out);

#endif
