/* The rest (stopped-joint) logic of rig/estimation/base.py, shared by every compiled estimator.
 *
 * Mirrors Estimator.reset (the anchors and rest times) and Estimator._apply_rest: a joint whose angle
 * has stayed within tol of one value for rest_window s reads exactly 0 (and 0 acceleration).
 */
#include <math.h>

#include "kernel.h"

void rest_start(int n, double window_eps, double *anchor, double *rest_from, const double *q, double t,
                const double *dq) {
    double moving_from = t + window_eps;
    for (int j = 0; j < n; j++) {
        anchor[j] = q[j];
        rest_from[j] = dq[j] != 0.0 ? moving_from : t; /* a reset at rest counts as rest already */
    }
}

void rest_apply(int n, double rest_window, double window_eps, const double *tol, double *anchor,
                double *rest_from, const double *q, double t, double *vel, double *acc) {
    if (rest_window <= 0.0) return;
    double start = t + window_eps;
    int all_moved = 1;
    for (int i = 0; i < n; i++) {
        if (fabs(q[i] - anchor[i]) > tol[i]) { /* moved: a new anchor, at rest only rest_window from now */
            anchor[i] = q[i];
            rest_from[i] = start;
        } else {
            all_moved = 0;
        }
    }
    if (all_moved) return; /* the common case while moving: nothing can be at rest */
    for (int i = 0; i < n; i++) {
        if (rest_from[i] <= t) {
            vel[i] = 0.0;
            if (acc) acc[i] = 0.0;
        }
    }
}
