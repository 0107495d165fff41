/* The model-based velocity observer on the rule's eq. (6), with the rest logic of the estimators' base.
 *
 * Mirrors rig/estimation/observer.py (ModelObserver._reset, _step with RuleModel as its model),
 * rig/estimation/tracking.py (tracking_gains, order 3) and rig/estimation/base.py (Estimator.reset,
 * update, _apply_rest: rest.c), expression by expression: per joint the state (q, q̇, d) is predicted over
 * dt under the held torque with q̈m = model(q, q̇, τ) and corrected by the innovation r = q_measured − q.
 */
#include <math.h>

#include "kernel.h"

/* math.pi */
static const double PI = 3.141592653589793238462643383279;

void observer_init(Observer *ob) {
    for (int j = 0; j < OBS_N; j++) {
        ob->anchor[j] = 0.0;
        ob->rest_from[j] = INFINITY;
        ob->q[j] = ob->v[j] = ob->d[j] = 0.0;
        ob->vel[j] = ob->acc[j] = 0.0;
    }
    ob->started = 0;
    ob->t = 0.0;
}

/* alpha-beta-gamma: characteristic polynomial (z − p)³; `**` in Python is the C library's pow */
void observer_gains(double bandwidth_hz, double dt, double g[3]) {
    double p = exp(-2.0 * PI * bandwidth_hz * dt);
    g[0] = 1.0 - pow(p, 3.0);
    g[1] = 1.5 * pow(1.0 - p, 2.0) * (1.0 + p);
    g[2] = pow(1.0 - p, 3.0);
}

/* Estimator.reset + ModelObserver._reset: at q moving at dq, no disturbance */
void observer_reset(Observer *ob, const double q[OBS_N], double t, const double dq[OBS_N]) {
    ob->t = t;
    ob->started = 1;
    rest_start(OBS_N, ob->window_eps, ob->anchor, ob->rest_from, q, t, dq);
    for (int j = 0; j < OBS_N; j++) {
        ob->q[j] = q[j];
        ob->v[j] = dq[j];
        ob->d[j] = 0.0;
        ob->vel[j] = dq[j];
        ob->acc[j] = 0.0;
    }
    rest_apply(OBS_N, ob->rest_window, ob->window_eps, ob->tol, ob->anchor, ob->rest_from, q, t, ob->vel,
               ob->acc);
}

/* ModelObserver._step, then the rest logic of Estimator.update */
int observer_update(Observer *ob, const double q[OBS_N], double t, double dt, const double *tau, double *where) {
    double am[OBS_N] = {0.0, 0.0, 0.0};
    if (tau && rule_acceleration(&ob->model, ob->q[0], ob->v[0], tau, am) != 0) { /* eq. (6) on the rule */
        *where = ob->q[0];
        return -1;
    }
    double g[3];
    int on_grid = fabs(dt - ob->period) <= 1e-9 * ob->period;
    if (on_grid) {
        g[0] = ob->gains[0]; g[1] = ob->gains[1]; g[2] = ob->gains[2];
    } else { /* a late or missed sample: the same bandwidth over the real interval */
        observer_gains(ob->bandwidth, dt, g);
    }
    double gq = g[0], kv = g[1] / dt, ka = g[2] / (dt * dt);
    double half = 0.5 * dt * dt;
    for (int j = 0; j < OBS_N; j++) {
        double a = am[j] + ob->d[j];
        double qp = ob->q[j] + ob->v[j] * dt + half * a; /* predict */
        double vp = ob->v[j] + a * dt;
        double r = q[j] - qp; /* correct with the innovation */
        ob->q[j] = qp + gq * r;
        ob->v[j] = vp + kv * r;
        ob->d[j] += ka * r;
        ob->vel[j] = ob->v[j];
        ob->acc[j] = am[j] + ob->d[j];
    }
    ob->t = t;
    rest_apply(OBS_N, ob->rest_window, ob->window_eps, ob->tol, ob->anchor, ob->rest_from, q, t, ob->vel,
               ob->acc);
    return 0;
}
