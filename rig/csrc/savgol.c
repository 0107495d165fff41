/* Causal Savitzky-Golay velocity (and acceleration) with the rest logic of the estimators' base class.
 *
 * Mirrors rig/estimation/polyfit.py (SavitzkyGolay._reset, _step) and rig/estimation/base.py
 * (Estimator.reset, update, _apply_rest). The weights are the reference's own: the nominal rows are
 * handed in at construction, and off the grid the binding asks polyfit.fit_weights for this step's rows
 * (least squares, numpy's solver), so the only difference is the order of the 30-term sums v_row · q.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

int savgol_init(Savgol *sg) {
    size_t n = (size_t)sg->n, w = (size_t)sg->window;
    sg->grid = calloc(w, sizeof(double));
    sg->v_row = calloc(w, sizeof(double));
    sg->a_row = calloc(w, sizeof(double));
    sg->v_fit = calloc(w, sizeof(double));
    sg->a_fit = calloc(w, sizeof(double));
    sg->tbuf = calloc(w, sizeof(double));
    sg->qbuf = calloc(w * n, sizeof(double));
    sg->tol = calloc(n, sizeof(double));
    sg->anchor = calloc(n, sizeof(double));
    sg->rest_from = calloc(n, sizeof(double));
    sg->vel = calloc(n, sizeof(double));
    sg->acc = calloc(n, sizeof(double));
    if (!sg->grid || !sg->v_row || !sg->a_row || !sg->v_fit || !sg->a_fit || !sg->tbuf || !sg->qbuf ||
        !sg->tol || !sg->anchor || !sg->rest_from || !sg->vel || !sg->acc) {
        savgol_free(sg);
        return -1;
    }
    for (size_t i = 0; i < n; i++) sg->rest_from[i] = INFINITY;
    sg->started = 0;
    sg->off_grid = 0;
    return 0;
}

void savgol_free(Savgol *sg) {
    free(sg->grid); free(sg->v_row); free(sg->a_row); free(sg->v_fit); free(sg->a_fit); free(sg->tbuf);
    free(sg->qbuf); free(sg->tol); free(sg->anchor); free(sg->rest_from); free(sg->vel); free(sg->acc);
    sg->grid = sg->v_row = sg->a_row = sg->v_fit = sg->a_fit = sg->tbuf = sg->qbuf = NULL;
    sg->tol = sg->anchor = sg->rest_from = sg->vel = sg->acc = NULL;
}

/* Estimator._apply_rest: zero the joints whose angle stayed within tol of one value for rest_window */
static void apply_rest(Savgol *sg, const double *q, double t) {
    if (sg->rest_window <= 0.0) return;
    double start = t + sg->window_eps;
    int all_moved = 1;
    for (int i = 0; i < sg->n; i++) {
        if (fabs(q[i] - sg->anchor[i]) > sg->tol[i]) { /* moved: a new anchor, at rest only later */
            sg->anchor[i] = q[i];
            sg->rest_from[i] = start;
        } else {
            all_moved = 0;
        }
    }
    if (all_moved) return;
    for (int i = 0; i < sg->n; i++) {
        if (sg->rest_from[i] <= t) {
            sg->vel[i] = 0.0;
            if (sg->has_acc) sg->acc[i] = 0.0;
        }
    }
}

/* Estimator.reset + SavitzkyGolay._reset: a history consistent with 'at q moving at dq' */
void savgol_reset(Savgol *sg, const double *q, double t, const double *dq) {
    int n = sg->n;
    sg->t = t;
    sg->started = 1;
    double moving_from = t + sg->window_eps;
    for (int j = 0; j < n; j++) {
        sg->anchor[j] = q[j];
        sg->rest_from[j] = dq[j] != 0.0 ? moving_from : t; /* a reset at rest counts as rest already */
    }
    for (int i = 0; i < sg->window; i++) {
        double ti = t + sg->grid[i] * sg->period;
        sg->tbuf[i] = ti;
        for (int j = 0; j < n; j++) sg->qbuf[i * n + j] = q[j] + (ti - t) * dq[j];
    }
    sg->off_grid = 0;
    for (int j = 0; j < n; j++) {
        sg->vel[j] = dq[j];
        sg->acc[j] = 0.0;
    }
    apply_rest(sg, q, t);
}

int savgol_push(Savgol *sg, const double *q, double t, double dt) {
    int n = sg->n, w = sg->window;
    memmove(sg->tbuf, sg->tbuf + 1, sizeof(double) * (size_t)(w - 1));
    sg->tbuf[w - 1] = t;
    memmove(sg->qbuf, sg->qbuf + n, sizeof(double) * (size_t)((w - 1) * n));
    memcpy(sg->qbuf + (w - 1) * n, q, sizeof(double) * (size_t)n);
    if (fabs(dt - sg->period) > 1e-6 * sg->period)
        sg->off_grid = w - 1; /* the new interval spans the window's last N-1 fits */
    if (sg->off_grid > 0) {
        sg->off_grid -= 1;
        return 1;
    }
    return 0;
}

void savgol_finish(Savgol *sg, const double *q, double t, int off_grid) {
    int n = sg->n, w = sg->window;
    const double *v_row = off_grid ? sg->v_fit : sg->v_row;
    const double *a_row = off_grid ? sg->a_fit : sg->a_row;
    for (int j = 0; j < n; j++) {
        double v = 0.0, a = 0.0;
        for (int i = 0; i < w; i++) {
            v += v_row[i] * sg->qbuf[i * n + j];
            if (sg->has_acc) a += a_row[i] * sg->qbuf[i * n + j];
        }
        sg->vel[j] = v;
        if (sg->has_acc) sg->acc[j] = a;
    }
    sg->t = t;
    apply_rest(sg, q, t);
}
