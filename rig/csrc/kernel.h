/* The host's estimator + controller kernel in C: the same arithmetic as the Python reference.
 *
 * rig/estimation/polyfit.py + base.py (Savitzky-Golay with the rest logic) and rig/control/law.py with
 * adaptation.py, approximators.py, rig/model/rule.py, constraint.py and reference.py (eqs. (7), (8),
 * (11), (13), (14)) stay the readable reference; every expression here is written in the same order of
 * operations as there (and compiled with -ffp-contract=off), so the results differ from the reference
 * only where numpy sums in another order (BLAS dot products) or evaluates tanh itself.
 *
 * This header and rule.c, law.c, savgol.c are plain C99 with no Python in them; module.c is the binding.
 */
#ifndef RIG_CKERNEL_H
#define RIG_CKERNEL_H

/* ---- rule.c: the reference, σ and the arm's dynamics on the rule of Section 7.1 --------------------- */

typedef struct {
    /* JointReference: q1d(t) from q1_start to q1_end over duration s */
    double q1_start, q1_end, duration;
    /* LineConstraint */
    double l1, l2, l3, beta, k, psi, b_wrist, c, branch, min_cos_u;
    /* RuleDynamics */
    double cpsi, spsi, h11, h22, w12, w13, w23, cc, sc;
    int gravity;
    double gx, gy, m[3], g3, jc3;
} RuleModel;

typedef struct {
    double c1, s1, s, cos_u, d1, d2; /* LineConstraint.sigma_terms */
} Sigma;

typedef struct {
    double d1, d2, ct, st, c1, s1, h12, k12; /* the part of RuleDynamics.terms the controller reads */
} Terms;

double wrap_angle(double a);
void reference_q1(const RuleModel *m, double t, double out[3]);
int sigma_terms(const RuleModel *m, double q1, Sigma *out); /* 0, or -1 outside the rule's reach */
int rule_terms(const RuleModel *m, double q1, Terms *out);  /* 0, or -1 outside the rule's reach */
void rule_f0(const RuleModel *m, const Terms *tm, double dq1, double a, double v, double f[3]);
void rule_jacobian_row1(const RuleModel *m, const Terms *tm, double j[3]);

/* ---- law.c: approximators, eq. (13), eq. (11), eq. (14) ------------------------------------------- */

enum { APPROX_NONE = 0, APPROX_NEURAL = 1, APPROX_FUZZY = 2 };
enum { LAW_OK = 0, LAW_REFERENCE_REACH = 1, LAW_STATE_REACH = 2, LAW_TORQUE = 3 };

typedef struct {
    RuleModel model;
    double p, k0, k_vsc, layer, k_lambda[2], P[2][6], lambda_d[2];
    int include_nominal, kind, n_features;
    double in_w[5];
    double *bias;            /* neural: n_features biases */
    double pos_u, vel_u;     /* fuzzy: the universes, rad and rad/s */
    double inv_rate[3], m_theta, m_sq, m_sq_in;
    int compensated_sum;     /* Python >= 3.12 sums floats with Neumaier's compensation */
    /* state */
    double z[2];
    double *theta;           /* (3, n_features), row-major: one block Θ_k per joint */
    double norm_sq;
    int projected, clamped;
    /* scratch */
    double *xi, *inc, *tmp;
} Law;

typedef struct {
    double tau[3], qd[3], dqd[3], x1, x2, lam[2], lambda_c[2], theta_norm, est[3];
    int projected;
    double where; /* the q1 that left the rule's reach (LAW_*_REACH) */
} LawOut;

double py_sum(const double *x, int n, int compensated); /* sum(x) as Python computes it */
int law_init(Law *law);  /* allocates theta and the scratch for n_features; 0 or -1 (no memory) */
void law_free(Law *law);
void law_reset(Law *law);
int law_update(Law *law, double t, const double q[3], const double dq[3], const double w[6], double dt,
               LawOut *out);

/* ---- savgol.c: causal Savitzky-Golay and the rest logic of rig/estimation/base.py ------------------- */

typedef struct {
    int n, window, has_acc;
    double period, max_gap, rest_window, window_eps;
    double *grid, *v_row, *a_row;   /* nominal weights (window) */
    double *v_fit, *a_fit;          /* off-grid weights for this step (window) */
    double *tol, *anchor, *rest_from; /* (n) */
    double *tbuf, *qbuf;            /* (window), (window, n) row-major, oldest first */
    int off_grid, started;
    double t;
    double *vel, *acc;              /* (n) the last output */
} Savgol;

int savgol_init(Savgol *sg); /* allocates for n, window; 0 or -1 */
void savgol_free(Savgol *sg);
void savgol_reset(Savgol *sg, const double *q, double t, const double *dq);
/* Shift the sample in; 1 if this step's fit must use weights from the real sample times (off grid). */
int savgol_push(Savgol *sg, const double *q, double t, double dt);
/* The fit with the nominal weights (off_grid 0) or with v_fit/a_fit, then the rest logic. */
void savgol_finish(Savgol *sg, const double *q, double t, int off_grid);

#endif
