/* rig._ckernel: the CPython binding of the estimators (savgol.c, observer.c) and controller (law.c, rule.c) kernel.
 *
 * Plain C API, no numpy headers: inputs are read through the buffer protocol (any sequence of numbers
 * works too), outputs are fresh numpy arrays from numpy.empty filled through their buffers (`update`), or
 * plain float tuples (`update_values`, the loop's form: the same computation, no array). Bad input is
 * never described here: the binding calls back into the Python reference (its checks raise the one
 * message), so the compiled and the Python paths fail alike. The wrappers are rig/estimation/compiled.py
 * and rig/control/compiled.py.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>

#include "kernel.h"

static PyObject *np_empty; /* numpy.empty */

/* ---- helpers -------------------------------------------------------------------------------------- */

/* A fresh float64 array (n,) holding x. */
static PyObject *new_vec(const double *x, Py_ssize_t n) {
    PyObject *size = PyLong_FromSsize_t(n);
    if (!size) return NULL;
    PyObject *arr = PyObject_CallOneArg(np_empty, size);
    Py_DECREF(size);
    if (!arr) return NULL;
    Py_buffer view;
    if (PyObject_GetBuffer(arr, &view, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) {
        Py_DECREF(arr);
        return NULL;
    }
    memcpy(view.buf, x, sizeof(double) * (size_t)n);
    PyBuffer_Release(&view);
    return arr;
}

/* A tuple of the n floats x (update_values' output). */
static PyObject *float_tuple(const double *x, Py_ssize_t n) {
    PyObject *out = PyTuple_New(n);
    if (!out) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(x[i]);
        if (!f) {
            Py_DECREF(out);
            return NULL;
        }
        PyTuple_SET_ITEM(out, i, f);
    }
    return out;
}

/* n floats from a 1-D float64 buffer or any sequence of numbers; 0, or -1 (no error left set) if obj
 * is not that (wrong shape, not numbers): the caller then lets the reference describe the problem. */
static int read_vec(PyObject *obj, double *out, Py_ssize_t n) {
    Py_buffer view;
    if (PyObject_CheckBuffer(obj) && PyObject_GetBuffer(obj, &view, PyBUF_RECORDS_RO) == 0) {
        int ndim = view.ndim;
        int ok = ndim == 1 && view.shape[0] == n && view.format != NULL && strcmp(view.format, "d") == 0;
        if (ok) {
            const char *p = view.buf;
            Py_ssize_t stride = view.strides ? view.strides[0] : (Py_ssize_t)sizeof(double);
            for (Py_ssize_t i = 0; i < n; i++) memcpy(out + i, p + i * stride, sizeof(double));
        }
        PyBuffer_Release(&view);
        if (ok) return 0;
        if (ndim != 1) return -1; /* a 2-D array is not a vector, whatever its length */
    }
    PyErr_Clear();
    PyObject *seq = PySequence_Fast(obj, "");
    if (!seq) {
        PyErr_Clear();
        return -1;
    }
    int rc = 0;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        rc = -1;
    } else {
        PyObject **items = PySequence_Fast_ITEMS(seq);
        for (Py_ssize_t i = 0; i < n && rc == 0; i++) {
            out[i] = PyFloat_AsDouble(items[i]);
            if (out[i] == -1.0 && PyErr_Occurred()) {
                PyErr_Clear();
                rc = -1;
            }
        }
    }
    Py_DECREF(seq);
    return rc;
}

/* t as float(t) would give; 0, or -1 (no error left set) */
static int read_time(PyObject *obj, double *t) {
    if (PyFloat_CheckExact(obj)) {
        *t = PyFloat_AS_DOUBLE(obj);
        return 0;
    }
    PyObject *f = PyNumber_Float(obj);
    if (!f) {
        PyErr_Clear();
        return -1;
    }
    *t = PyFloat_AS_DOUBLE(f);
    Py_DECREF(f);
    return 0;
}

static int all_finite(const double *x, Py_ssize_t n) {
    for (Py_ssize_t i = 0; i < n; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* The reference's check raised (the error stays set): NULL. It did not: a bug here, say so. */
static PyObject *rejected(PyObject *result, const char *what) {
    if (!result) return NULL;
    Py_DECREF(result);
    PyErr_Format(PyExc_RuntimeError, "the compiled %s rejected an input that the Python reference accepts",
                 what);
    return NULL;
}

/* Positional args of a METH_FASTCALL | METH_KEYWORDS call, keywords resolved by PyArg's parser. */
static int parse_args(PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames, const char *format,
                      char **kwlist, PyObject **out, int n_out) {
    PyObject *tuple = PyTuple_New(nargs);
    if (!tuple) return -1;
    for (Py_ssize_t i = 0; i < nargs; i++) {
        Py_INCREF(args[i]);
        PyTuple_SET_ITEM(tuple, i, args[i]);
    }
    PyObject *kw = NULL;
    if (kwnames) {
        kw = PyDict_New();
        if (!kw) {
            Py_DECREF(tuple);
            return -1;
        }
        for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(kwnames); i++)
            if (PyDict_SetItem(kw, PyTuple_GET_ITEM(kwnames, i), args[nargs + i]) < 0) {
                Py_DECREF(tuple);
                Py_DECREF(kw);
                return -1;
            }
    }
    for (int i = 0; i < n_out; i++) out[i] = NULL;
    int ok;
    switch (n_out) {
        case 2: ok = PyArg_ParseTupleAndKeywords(tuple, kw, format, kwlist, &out[0], &out[1]); break;
        case 3: ok = PyArg_ParseTupleAndKeywords(tuple, kw, format, kwlist, &out[0], &out[1], &out[2]); break;
        default:
            ok = PyArg_ParseTupleAndKeywords(tuple, kw, format, kwlist, &out[0], &out[1], &out[2], &out[3],
                                             &out[4]);
    }
    Py_DECREF(tuple);
    Py_XDECREF(kw);
    return ok ? 0 : -1;
}

static int dict_double(PyObject *d, const char *key, double *out) {
    PyObject *v = PyDict_GetItemString(d, key); /* borrowed */
    if (!v) {
        PyErr_Format(PyExc_KeyError, "compiled kernel parameters: missing %s", key);
        return -1;
    }
    *out = PyFloat_AsDouble(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int dict_doubles(PyObject *d, const char *key, double *out, Py_ssize_t n) {
    PyObject *v = PyDict_GetItemString(d, key);
    if (!v) {
        PyErr_Format(PyExc_KeyError, "compiled kernel parameters: missing %s", key);
        return -1;
    }
    if (read_vec(v, out, n) < 0) {
        PyErr_Format(PyExc_ValueError, "compiled kernel parameters: %s needs %zd numbers", key, n);
        return -1;
    }
    return 0;
}

/* ==== Savgol ========================================================================================= */

typedef struct {
    PyObject_HEAD
    Savgol sg;
    PyObject *velocity;     /* the last velocity array handed out (built when asked for after a reset or
                               update_values, until the next sample) */
    PyObject *acceleration; /* built when asked for, until the next sample */
    PyObject *fit;          /* fit(times, t) -> (v_row, a_row or None): polyfit.fit_weights off the grid */
    PyObject *reject_reset; /* the reference's reset(q, t, dq): raises the error for a bad sample */
    PyObject *reject_update;
} SavgolObject;

/* The callbacks are the wrapper's bound methods, and the wrapper holds this object: a cycle the
 * garbage collector must be able to see and break. */
static int Savgol_traverse(SavgolObject *self, visitproc visit, void *arg) {
    Py_VISIT(self->velocity);
    Py_VISIT(self->acceleration);
    Py_VISIT(self->fit);
    Py_VISIT(self->reject_reset);
    Py_VISIT(self->reject_update);
    return 0;
}

static int Savgol_clear(SavgolObject *self) {
    Py_CLEAR(self->velocity);
    Py_CLEAR(self->acceleration);
    Py_CLEAR(self->fit);
    Py_CLEAR(self->reject_reset);
    Py_CLEAR(self->reject_update);
    return 0;
}

static void Savgol_dealloc(SavgolObject *self) {
    PyObject_GC_UnTrack(self);
    Savgol_clear(self);
    savgol_free(&self->sg);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Savgol_init(SavgolObject *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"n", "window", "polyorder", "period", "max_gap", "rest_window", "window_eps",
                             "rest_tolerance", "grid", "v_row", "a_row", "fit", "reject_reset",
                             "reject_update", NULL};
    int n, window, polyorder;
    double period, max_gap, rest_window, window_eps;
    PyObject *tol, *grid, *v_row, *a_row, *fit, *rr, *ru;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "iiiddddOOOOOOO", kwlist, &n, &window, &polyorder, &period,
                                     &max_gap, &rest_window, &window_eps, &tol, &grid, &v_row, &a_row, &fit,
                                     &rr, &ru))
        return -1;
    if (n < 1 || window < 2 || polyorder < 1 || polyorder >= window) {
        PyErr_SetString(PyExc_ValueError, "Savgol: needs n >= 1 and 1 <= polyorder < window");
        return -1;
    }
    savgol_free(&self->sg);
    Savgol *sg = &self->sg;
    sg->n = n;
    sg->window = window;
    sg->has_acc = polyorder >= 2;
    sg->period = period;
    sg->max_gap = max_gap;
    sg->rest_window = rest_window;
    sg->window_eps = window_eps;
    if (savgol_init(sg) < 0) {
        PyErr_NoMemory();
        return -1;
    }
    if (read_vec(tol, sg->tol, n) < 0 || read_vec(grid, sg->grid, window) < 0 ||
        read_vec(v_row, sg->v_row, window) < 0 || (sg->has_acc && read_vec(a_row, sg->a_row, window) < 0)) {
        PyErr_SetString(PyExc_ValueError, "Savgol: rest_tolerance (n), grid, v_row, a_row (window) expected");
        return -1;
    }
    Py_CLEAR(self->velocity);
    Py_CLEAR(self->acceleration);
    Py_INCREF(fit);
    Py_XSETREF(self->fit, fit);
    Py_INCREF(rr);
    Py_XSETREF(self->reject_reset, rr);
    Py_INCREF(ru);
    Py_XSETREF(self->reject_update, ru);
    return 0;
}

/* 0, or -1 with RuntimeError: the object was not initialised, or the collector has cleared it */
static int savgol_ready(SavgolObject *self) {
    if (self->fit && self->reject_reset && self->reject_update) return 0;
    PyErr_SetString(PyExc_RuntimeError, "compiled estimator used before __init__ or after being cleared");
    return -1;
}

/* reset after the checks; the arrays of the last sample are gone (the getters build the new ones) */
static void savgol_do_reset(SavgolObject *self, const double *q, double t, const double *dq) {
    savgol_reset(&self->sg, q, t, dq);
    Py_CLEAR(self->acceleration);
    Py_CLEAR(self->velocity);
}

static PyObject *Savgol_reset(SavgolObject *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames) {
    static char *kwlist[] = {"q", "t", "dq", NULL};
    PyObject *a[3] = {NULL, NULL, Py_None};
    if (kwnames == NULL && (nargs == 2 || nargs == 3)) {
        for (Py_ssize_t i = 0; i < nargs; i++) a[i] = args[i];
    } else if (parse_args(args, nargs, kwnames, "OO|O:reset", kwlist, a, 3) < 0) {
        return NULL;
    }
    if (!a[2]) a[2] = Py_None;
    if (savgol_ready(self) < 0) return NULL;
    int n = self->sg.n;
    double q[64], dq[64], t;
    double *qb = n <= 64 ? q : PyMem_Calloc((size_t)n, sizeof(double));
    double *dqb = n <= 64 ? dq : PyMem_Calloc((size_t)n, sizeof(double));
    PyObject *res = NULL;
    if (!qb || !dqb) {
        res = PyErr_NoMemory();
        goto done;
    }
    int bad = read_time(a[1], &t) < 0 || !isfinite(t) || read_vec(a[0], qb, n) < 0 || !all_finite(qb, n);
    if (!bad) {
        if (a[2] == Py_None) memset(dqb, 0, sizeof(double) * (size_t)n);
        else bad = read_vec(a[2], dqb, n) < 0 || !all_finite(dqb, n);
    }
    if (bad) {
        res = rejected(PyObject_CallFunctionObjArgs(self->reject_reset, a[0], a[1], a[2], NULL), "estimator");
        goto done;
    }
    savgol_do_reset(self, qb, t, dqb);
    res = Py_NewRef(Py_None);
done:
    if (qb != q) PyMem_Free(qb);
    if (dqb != dq) PyMem_Free(dqb);
    return res;
}

/* polyfit.fit_weights for the real sample times of the window: this step's rows into v_fit, a_fit */
static int savgol_fit_off_grid(SavgolObject *self, double t) {
    Savgol *sg = &self->sg;
    PyObject *times = PyTuple_New(sg->window);
    if (!times) return -1;
    for (int i = 0; i < sg->window; i++) {
        PyObject *f = PyFloat_FromDouble(sg->tbuf[i]);
        if (!f) {
            Py_DECREF(times);
            return -1;
        }
        PyTuple_SET_ITEM(times, i, f);
    }
    PyObject *tt = PyFloat_FromDouble(t);
    PyObject *rows = tt ? PyObject_CallFunctionObjArgs(self->fit, times, tt, NULL) : NULL;
    Py_DECREF(times);
    Py_XDECREF(tt);
    if (!rows) return -1;
    int rc = -1;
    if (PyTuple_Check(rows) && PyTuple_GET_SIZE(rows) == 2 &&
        read_vec(PyTuple_GET_ITEM(rows, 0), sg->v_fit, sg->window) == 0 &&
        (!sg->has_acc || read_vec(PyTuple_GET_ITEM(rows, 1), sg->a_fit, sg->window) == 0))
        rc = 0;
    else
        PyErr_SetString(PyExc_ValueError, "Savgol: fit(times, t) must return (v_row, a_row)");
    Py_DECREF(rows);
    return rc;
}

/* The sample (q, t) of update / update_values: the checks, then the step. 1 after the first sample
 * (which initialises, as reset(q, t) would), 0 after a step, -1 with the error set. */
static int savgol_take(SavgolObject *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames,
                       const char *format) {
    /* tau, the torque held since the last sample, is taken and ignored: a model-free method, as in the
       Python reference's interface */
    static char *kwlist[] = {"q", "t", "tau", NULL};
    PyObject *a[3];
    if (kwnames == NULL && (nargs == 2 || nargs == 3)) {
        a[0] = args[0];
        a[1] = args[1];
    } else if (parse_args(args, nargs, kwnames, format, kwlist, a, 3) < 0) {
        return -1;
    }
    if (savgol_ready(self) < 0) return -1;
    Savgol *sg = &self->sg;
    int n = sg->n;
    double qs[64], t;
    double *q = n <= 64 ? qs : PyMem_Calloc((size_t)n, sizeof(double));
    if (!q) {
        PyErr_NoMemory();
        return -1;
    }
    int rc = -1;
    int bad = read_time(a[1], &t) < 0 || !isfinite(t) || read_vec(a[0], q, n) < 0 || !all_finite(q, n);
    double dt = sg->started ? t - sg->t : 0.0;
    if (!bad && sg->started) bad = !(dt > 0) || dt > sg->max_gap;
    if (bad) {
        rejected(PyObject_CallFunctionObjArgs(self->reject_update, a[0], a[1], NULL), "estimator");
        goto done;
    }
    if (!sg->started) { /* the first update without a reset initialises, as reset(q, t) would */
        double *zero = PyMem_Calloc((size_t)n, sizeof(double));
        if (!zero) {
            PyErr_NoMemory();
            goto done;
        }
        savgol_do_reset(self, q, t, zero);
        PyMem_Free(zero);
        rc = 1;
        goto done;
    }
    int off = savgol_push(sg, q, t, dt);
    if (off && savgol_fit_off_grid(self, t) < 0) goto done;
    savgol_finish(sg, q, t, off);
    Py_CLEAR(self->acceleration);
    Py_CLEAR(self->velocity);
    rc = 0;
done:
    if (q != qs) PyMem_Free(q);
    return rc;
}

static PyObject *Savgol_update(SavgolObject *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames) {
    int rc = savgol_take(self, args, nargs, kwnames, "OO|O:update");
    if (rc < 0) return NULL;
    if (rc == 1) return new_vec(self->sg.vel, self->sg.n); /* a copy, as the reference returns */
    self->velocity = new_vec(self->sg.vel, self->sg.n);   /* the array is also .velocity, as the reference's */
    return Py_XNewRef(self->velocity);
}

static PyObject *Savgol_update_values(SavgolObject *self, PyObject *const *args, Py_ssize_t nargs,
                                      PyObject *kwnames) {
    if (savgol_take(self, args, nargs, kwnames, "OO|O:update_values") < 0) return NULL;
    return float_tuple(self->sg.vel, self->sg.n);
}

static PyObject *Savgol_get_velocity(SavgolObject *self, void *closure) {
    (void)closure;
    if (!self->fit) Py_RETURN_NONE; /* not initialised, or cleared */
    if (!self->velocity) self->velocity = new_vec(self->sg.vel, self->sg.n);
    return Py_XNewRef(self->velocity);
}

static PyObject *Savgol_get_acceleration(SavgolObject *self, void *closure) {
    (void)closure;
    if (!self->sg.has_acc) Py_RETURN_NONE;
    if (!self->acceleration) self->acceleration = new_vec(self->sg.acc, self->sg.n);
    return Py_XNewRef(self->acceleration);
}

static PyObject *Savgol_get_t(SavgolObject *self, void *closure) {
    (void)closure;
    if (!self->sg.started) Py_RETURN_NONE;
    return PyFloat_FromDouble(self->sg.t);
}

static PyMethodDef Savgol_methods[] = {
    {"reset", (PyCFunction)(void (*)(void))Savgol_reset, METH_FASTCALL | METH_KEYWORDS,
     "reset(q, t, dq=None): start from angle q at time t, moving at dq (default at rest)"},
    {"update", (PyCFunction)(void (*)(void))Savgol_update, METH_FASTCALL | METH_KEYWORDS,
     "update(q, t) -> velocity (n,): take the sample"},
    {"update_values", (PyCFunction)(void (*)(void))Savgol_update_values, METH_FASTCALL | METH_KEYWORDS,
     "update_values(q, t) -> the velocity as a tuple of n floats: update's numbers, no array"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Savgol_getset[] = {
    {"velocity", (getter)Savgol_get_velocity, NULL, "the last velocity estimate, rad/s", NULL},
    {"acceleration", (getter)Savgol_get_acceleration, NULL, "the last acceleration estimate or None", NULL},
    {"t", (getter)Savgol_get_t, NULL, "time of the last sample, s (None before the first)", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject SavgolType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rig._ckernel.Savgol",
    .tp_basicsize = sizeof(SavgolObject),
    .tp_dealloc = (destructor)Savgol_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_traverse = (traverseproc)Savgol_traverse,
    .tp_clear = (inquiry)Savgol_clear,
    .tp_doc = "Causal Savitzky-Golay velocity estimator with the rest logic (rig/estimation/polyfit.py)",
    .tp_methods = Savgol_methods,
    .tp_getset = Savgol_getset,
    .tp_init = (initproc)Savgol_init,
    .tp_new = PyType_GenericNew,
};

/* ==== the rule's constants, shared by Law and Observer ================================================= */

/* The RuleModel fields of LineConstraint and RuleDynamics (the reference q1d(t)'s are the Law's own) */
static int dict_rule_model(PyObject *d, RuleModel *m) {
    double gravity;
    struct { const char *key; double *dst; } scalars[] = {
        {"l1", &m->l1}, {"l2", &m->l2}, {"l3", &m->l3}, {"beta", &m->beta}, {"k", &m->k},
        {"psi", &m->psi}, {"b_wrist", &m->b_wrist}, {"c", &m->c}, {"branch", &m->branch},
        {"min_cos_u", &m->min_cos_u}, {"cpsi", &m->cpsi}, {"spsi", &m->spsi}, {"h11", &m->h11},
        {"h22", &m->h22}, {"w12", &m->w12}, {"w13", &m->w13}, {"w23", &m->w23}, {"cc", &m->cc},
        {"sc", &m->sc}, {"gravity", &gravity}, {"gx", &m->gx}, {"gy", &m->gy}, {"g3", &m->g3},
        {"jc3", &m->jc3},
    };
    for (size_t i = 0; i < sizeof scalars / sizeof scalars[0]; i++)
        if (dict_double(d, scalars[i].key, scalars[i].dst) < 0) return -1;
    if (dict_doubles(d, "masses_moments", m->m, 3) < 0) return -1;
    m->gravity = gravity != 0.0;
    return 0;
}

/* ==== Observer ======================================================================================= */

typedef struct {
    PyObject_HEAD
    Observer ob;
    PyObject *velocity;     /* the last velocity array handed out (built when asked for after a reset or
                               update_values, until the next sample) */
    PyObject *acceleration; /* built when asked for, until the next sample */
    PyObject *reach;        /* the constraint's sigma_terms(q1): raises ConstraintError off the reach */
    PyObject *reject_reset; /* the reference's reset(q, t, dq): raises the error for a bad sample */
    PyObject *reject_update; /* reject_update(q, t, tau, t_last): the reference's update raises it */
} ObserverObject;

static int Observer_traverse(ObserverObject *self, visitproc visit, void *arg) {
    Py_VISIT(self->velocity);
    Py_VISIT(self->acceleration);
    Py_VISIT(self->reach);
    Py_VISIT(self->reject_reset);
    Py_VISIT(self->reject_update);
    return 0;
}

static int Observer_clear(ObserverObject *self) {
    Py_CLEAR(self->velocity);
    Py_CLEAR(self->acceleration);
    Py_CLEAR(self->reach);
    Py_CLEAR(self->reject_reset);
    Py_CLEAR(self->reject_update);
    return 0;
}

static void Observer_dealloc(ObserverObject *self) {
    PyObject_GC_UnTrack(self);
    Observer_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Observer_init(ObserverObject *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"rule", "period", "bandwidth_hz", "gains", "max_gap", "rest_window",
                             "window_eps", "rest_tolerance", "reach", "reject_reset", "reject_update", NULL};
    PyObject *rule, *gains, *tol, *reach, *rr, *ru;
    Observer *ob = &self->ob;
    double period, bandwidth, max_gap, rest_window, window_eps;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O!ddOdddOOOO", kwlist, &PyDict_Type, &rule, &period,
                                     &bandwidth, &gains, &max_gap, &rest_window, &window_eps, &tol, &reach,
                                     &rr, &ru))
        return -1;
    Observer_clear(self);
    observer_init(ob);
    ob->period = period;
    ob->bandwidth = bandwidth;
    ob->max_gap = max_gap;
    ob->rest_window = rest_window;
    ob->window_eps = window_eps;
    if (dict_rule_model(rule, &ob->model) < 0) return -1;
    if (read_vec(gains, ob->gains, 3) < 0 || read_vec(tol, ob->tol, OBS_N) < 0) {
        PyErr_SetString(PyExc_ValueError, "Observer: gains (3) and rest_tolerance (3) expected");
        return -1;
    }
    self->reach = Py_NewRef(reach);
    self->reject_reset = Py_NewRef(rr);
    self->reject_update = Py_NewRef(ru);
    return 0;
}

static int observer_ready(ObserverObject *self) {
    if (self->reach && self->reject_reset && self->reject_update) return 0;
    PyErr_SetString(PyExc_RuntimeError, "compiled estimator used before __init__ or after being cleared");
    return -1;
}

/* a new sample: the arrays of the last one are gone (the getters build the new ones) */
static void observer_output(ObserverObject *self) {
    Py_CLEAR(self->acceleration);
    Py_CLEAR(self->velocity);
}

static PyObject *Observer_reset(ObserverObject *self, PyObject *const *args, Py_ssize_t nargs,
                                PyObject *kwnames) {
    static char *kwlist[] = {"q", "t", "dq", NULL};
    PyObject *a[3] = {NULL, NULL, Py_None};
    if (kwnames == NULL && (nargs == 2 || nargs == 3)) {
        for (Py_ssize_t i = 0; i < nargs; i++) a[i] = args[i];
    } else if (parse_args(args, nargs, kwnames, "OO|O:reset", kwlist, a, 3) < 0) {
        return NULL;
    }
    if (!a[2]) a[2] = Py_None;
    if (observer_ready(self) < 0) return NULL;
    double q[OBS_N], dq[OBS_N] = {0.0, 0.0, 0.0}, t;
    int bad = read_time(a[1], &t) < 0 || !isfinite(t) || read_vec(a[0], q, OBS_N) < 0 || !all_finite(q, OBS_N);
    if (!bad && a[2] != Py_None) bad = read_vec(a[2], dq, OBS_N) < 0 || !all_finite(dq, OBS_N);
    if (bad) return rejected(PyObject_CallFunctionObjArgs(self->reject_reset, a[0], a[1], a[2], NULL), "estimator");
    observer_reset(&self->ob, q, t, dq);
    observer_output(self);
    Py_RETURN_NONE;
}

/* The sample (q, t, tau) of update / update_values: the checks, then the step. 1 after the first sample
 * (which initialises, as reset(q, t) would), 0 after a step, -1 with the error set. */
static int observer_take(ObserverObject *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames,
                         const char *format) {
    static char *kwlist[] = {"q", "t", "tau", NULL};
    PyObject *a[3] = {NULL, NULL, Py_None};
    if (kwnames == NULL && (nargs == 2 || nargs == 3)) {
        for (Py_ssize_t i = 0; i < nargs; i++) a[i] = args[i];
    } else if (parse_args(args, nargs, kwnames, format, kwlist, a, 3) < 0) {
        return -1;
    }
    if (!a[2]) a[2] = Py_None;
    if (observer_ready(self) < 0) return -1;
    Observer *ob = &self->ob;
    double q[OBS_N], tau[OBS_N], t;
    int has_tau = a[2] != Py_None;
    /* the reference's order: t, q, tau; then (after a first sample) dt > 0 and dt <= max_gap */
    int bad = read_time(a[1], &t) < 0 || !isfinite(t) || read_vec(a[0], q, OBS_N) < 0 || !all_finite(q, OBS_N) ||
              (has_tau && (read_vec(a[2], tau, OBS_N) < 0 || !all_finite(tau, OBS_N)));
    double dt = ob->started ? t - ob->t : 0.0;
    if (!bad && ob->started) bad = !(dt > 0) || dt > ob->max_gap;
    if (bad) {
        PyObject *last = ob->started ? PyFloat_FromDouble(ob->t) : Py_NewRef(Py_None);
        if (!last) return -1;
        PyObject *r = PyObject_CallFunctionObjArgs(self->reject_update, a[0], a[1], a[2], last, NULL);
        Py_DECREF(last);
        rejected(r, "estimator");
        return -1;
    }
    if (!ob->started) { /* the first update without a reset initialises, as reset(q, t) would */
        double zero[OBS_N] = {0.0, 0.0, 0.0};
        observer_reset(ob, q, t, zero);
        observer_output(self);
        return 1;
    }
    double where;
    if (observer_update(ob, q, t, dt, has_tau ? tau : NULL, &where) < 0) {
        PyObject *w = PyFloat_FromDouble(where);
        if (!w) return -1;
        PyObject *r = PyObject_CallOneArg(self->reach, w);
        Py_DECREF(w);
        rejected(r, "estimator");
        return -1;
    }
    observer_output(self);
    return 0;
}

static PyObject *Observer_update(ObserverObject *self, PyObject *const *args, Py_ssize_t nargs,
                                 PyObject *kwnames) {
    int rc = observer_take(self, args, nargs, kwnames, "OO|O:update");
    if (rc < 0) return NULL;
    if (rc == 1) return new_vec(self->ob.vel, OBS_N); /* a copy, as the reference returns */
    self->velocity = new_vec(self->ob.vel, OBS_N);   /* the array is also .velocity, as the reference's */
    return Py_XNewRef(self->velocity);
}

static PyObject *Observer_update_values(ObserverObject *self, PyObject *const *args, Py_ssize_t nargs,
                                        PyObject *kwnames) {
    if (observer_take(self, args, nargs, kwnames, "OO|O:update_values") < 0) return NULL;
    return float_tuple(self->ob.vel, OBS_N);
}

static PyObject *Observer_get_velocity(ObserverObject *self, void *closure) {
    (void)closure;
    if (!self->reach) Py_RETURN_NONE; /* not initialised, or cleared */
    if (!self->velocity) self->velocity = new_vec(self->ob.vel, OBS_N);
    return Py_XNewRef(self->velocity);
}

static PyObject *Observer_get_acceleration(ObserverObject *self, void *closure) {
    (void)closure;
    if (!self->acceleration) self->acceleration = new_vec(self->ob.acc, OBS_N);
    return Py_XNewRef(self->acceleration);
}

static PyObject *Observer_get_t(ObserverObject *self, void *closure) {
    (void)closure;
    if (!self->ob.started) Py_RETURN_NONE;
    return PyFloat_FromDouble(self->ob.t);
}

static PyMethodDef Observer_methods[] = {
    {"reset", (PyCFunction)(void (*)(void))Observer_reset, METH_FASTCALL | METH_KEYWORDS,
     "reset(q, t, dq=None): start from angle q at time t, moving at dq (default at rest)"},
    {"update", (PyCFunction)(void (*)(void))Observer_update, METH_FASTCALL | METH_KEYWORDS,
     "update(q, t, tau=None) -> velocity (3,): take the sample; tau is the torque held since the last"},
    {"update_values", (PyCFunction)(void (*)(void))Observer_update_values, METH_FASTCALL | METH_KEYWORDS,
     "update_values(q, t, tau=None) -> the velocity as a tuple of 3 floats: update's numbers, no array"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Observer_getset[] = {
    {"velocity", (getter)Observer_get_velocity, NULL, "the last velocity estimate, rad/s", NULL},
    {"acceleration", (getter)Observer_get_acceleration, NULL, "the last acceleration estimate, rad/s^2", NULL},
    {"t", (getter)Observer_get_t, NULL, "time of the last sample, s (None before the first)", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject ObserverType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rig._ckernel.Observer",
    .tp_basicsize = sizeof(ObserverObject),
    .tp_dealloc = (destructor)Observer_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_traverse = (traverseproc)Observer_traverse,
    .tp_clear = (inquiry)Observer_clear,
    .tp_doc = "The model observer on the rule's eq. (6) with the rest logic (rig/estimation/observer.py)",
    .tp_methods = Observer_methods,
    .tp_getset = Observer_getset,
    .tp_init = (initproc)Observer_init,
    .tp_new = PyType_GenericNew,
};

/* ==== Law ============================================================================================ */

typedef struct {
    PyObject_HEAD
    Law law;
    int ready;
    PyObject *reject;      /* the reference's _check(t, q, dq, wrench, dt): raises ControlError */
    PyObject *reach;       /* the constraint's sigma_terms(q1): raises ConstraintError off the reach */
    PyObject *torque_fail; /* torque_fail(t, tau, x2): raises ControlError for a non-finite torque */
    PyObject *out_type;    /* ControlOutput */
    PyObject *zeros;       /* the read-only zeros NOM reports as its estimate */
} LawObject;

static int Law_traverse(LawObject *self, visitproc visit, void *arg) {
    Py_VISIT(self->reject);
    Py_VISIT(self->reach);
    Py_VISIT(self->torque_fail);
    Py_VISIT(self->out_type);
    Py_VISIT(self->zeros);
    return 0;
}

static int Law_clear(LawObject *self) {
    self->ready = 0; /* its callbacks are gone: update refuses from here */
    Py_CLEAR(self->reject);
    Py_CLEAR(self->reach);
    Py_CLEAR(self->torque_fail);
    Py_CLEAR(self->out_type);
    Py_CLEAR(self->zeros);
    return 0;
}

static void Law_dealloc(LawObject *self) {
    PyObject_GC_UnTrack(self);
    Law_clear(self);
    law_free(&self->law);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Law_init(LawObject *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"params", "reject", "reach", "torque_fail", "output", "zeros", NULL};
    PyObject *d, *reject, *reach, *tf, *out_type, *zeros;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O!OOOOO", kwlist, &PyDict_Type, &d, &reject, &reach, &tf,
                                     &out_type, &zeros))
        return -1;
    law_free(&self->law);
    self->ready = 0;
    Law *law = &self->law;
    RuleModel *m = &law->model;
    double kind, include_nominal, n_features, compensated;
    struct { const char *key; double *dst; } scalars[] = {
        {"q1_start", &m->q1_start}, {"q1_end", &m->q1_end}, {"duration", &m->duration},
        {"p", &law->p}, {"k0", &law->k0}, {"k_vsc", &law->k_vsc},
        {"boundary_layer", &law->layer}, {"include_nominal", &include_nominal}, {"kind", &kind},
        {"n_features", &n_features}, {"position_universe", &law->pos_u},
        {"velocity_universe", &law->vel_u}, {"m_theta", &law->m_theta}, {"m_sq", &law->m_sq},
        {"m_sq_in", &law->m_sq_in}, {"compensated_sum", &compensated},
    };
    if (dict_rule_model(d, m) < 0) return -1;
    for (size_t i = 0; i < sizeof scalars / sizeof scalars[0]; i++)
        if (dict_double(d, scalars[i].key, scalars[i].dst) < 0) return -1;
    if (dict_doubles(d, "k_lambda", law->k_lambda, 2) < 0 ||
        dict_doubles(d, "p_row1", law->P[0], 6) < 0 || dict_doubles(d, "p_row2", law->P[1], 6) < 0 ||
        dict_doubles(d, "lambda_d", law->lambda_d, 2) < 0 || dict_doubles(d, "input_weights", law->in_w, 5) < 0 ||
        dict_doubles(d, "inv_rate", law->inv_rate, 3) < 0)
        return -1;
    law->kind = (int)kind;
    law->include_nominal = include_nominal != 0.0;
    law->n_features = (int)n_features;
    law->compensated_sum = compensated != 0.0;
    if (law->kind < APPROX_NONE || law->kind > APPROX_FUZZY || law->n_features < 0 ||
        (law->kind == APPROX_FUZZY && law->n_features != 27)) {
        PyErr_SetString(PyExc_ValueError, "compiled controller parameters: bad kind or n_features");
        return -1;
    }
    if (law_init(law) < 0) {
        PyErr_NoMemory();
        return -1;
    }
    if (law->kind == APPROX_NEURAL) {
        law->bias = calloc((size_t)(law->n_features ? law->n_features : 1), sizeof(double));
        if (!law->bias) {
            PyErr_NoMemory();
            return -1;
        }
        if (dict_doubles(d, "biases", law->bias, law->n_features) < 0) return -1;
    }
    Py_INCREF(reject);
    Py_XSETREF(self->reject, reject);
    Py_INCREF(reach);
    Py_XSETREF(self->reach, reach);
    Py_INCREF(tf);
    Py_XSETREF(self->torque_fail, tf);
    Py_INCREF(out_type);
    Py_XSETREF(self->out_type, out_type);
    Py_INCREF(zeros);
    Py_XSETREF(self->zeros, zeros);
    self->ready = 1;
    return 0;
}

/* ControlOutput(t, tau, qd, dqd, x1, x2, lam, lambda_c, theta_norm, estimate, projected), made as the
 * NamedTuple's own _make does: tuple.__new__(ControlOutput, items). */
static PyObject *law_output(LawObject *self, PyObject *t, const LawOut *o) {
    PyObject *items = PyTuple_New(11);
    if (!items) return NULL;
    Py_INCREF(t);
    PyTuple_SET_ITEM(items, 0, t);
    PyTuple_SET_ITEM(items, 1, new_vec(o->tau, 3));
    PyTuple_SET_ITEM(items, 2, new_vec(o->qd, 3));
    PyTuple_SET_ITEM(items, 3, new_vec(o->dqd, 3));
    PyTuple_SET_ITEM(items, 4, PyFloat_FromDouble(o->x1));
    PyTuple_SET_ITEM(items, 5, PyFloat_FromDouble(o->x2));
    PyTuple_SET_ITEM(items, 6, new_vec(o->lam, 2));
    PyTuple_SET_ITEM(items, 7, new_vec(o->lambda_c, 2));
    PyTuple_SET_ITEM(items, 8, PyFloat_FromDouble(o->theta_norm));
    PyTuple_SET_ITEM(items, 9, self->law.kind == APPROX_NONE ? Py_NewRef(self->zeros) : new_vec(o->est, 3));
    PyTuple_SET_ITEM(items, 10, PyBool_FromLong(o->projected));
    for (int i = 0; i < 11; i++)
        if (!PyTuple_GET_ITEM(items, i)) {
            Py_DECREF(items);
            return NULL;
        }
    PyObject *wrapped = PyTuple_Pack(1, items);
    Py_DECREF(items);
    if (!wrapped) return NULL;
    PyObject *out = PyTuple_Type.tp_new((PyTypeObject *)self->out_type, wrapped, NULL);
    Py_DECREF(wrapped);
    return out;
}

/* One cycle of update / update_values into *o: the checks, then law_update. 0, or -1 with the error
 * set; *t is the caller's t (borrowed), which ControlOutput carries as given. */
static int law_take(LawObject *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames,
                    const char *format, LawOut *o, PyObject **t_obj) {
    static char *kwlist[] = {"t", "q", "dq", "wrench", "dt", NULL};
    PyObject *a[5];
    if (kwnames == NULL && nargs == 5) {
        for (int i = 0; i < 5; i++) a[i] = args[i];
    } else if (parse_args(args, nargs, kwnames, format, kwlist, a, 5) < 0) {
        return -1;
    }
    if (!self->ready) {
        PyErr_SetString(PyExc_RuntimeError, "compiled controller used before __init__ or after being cleared");
        return -1;
    }
    double t, q[3], dq[3], w[6], dt;
    int bad = read_time(a[0], &t) < 0 || read_time(a[4], &dt) < 0 || read_vec(a[1], q, 3) < 0 ||
              read_vec(a[2], dq, 3) < 0 || read_vec(a[3], w, 6) < 0;
    if (!bad) { /* the reference's test: a finite sum of each input, finite t and dt, dt > 0 */
        int cs = self->law.compensated_sum;
        double s = py_sum(q, 3, cs) + py_sum(dq, 3, cs) + py_sum(w, 6, cs);
        bad = !(isfinite(s) && isfinite(t) && isfinite(dt)) || dt <= 0.0;
    }
    if (bad) {
        rejected(PyObject_CallFunctionObjArgs(self->reject, a[0], a[1], a[2], a[3], a[4], NULL), "controller");
        return -1;
    }
    int rc = law_update(&self->law, t, q, dq, w, dt, o);
    if (rc == LAW_REFERENCE_REACH || rc == LAW_STATE_REACH) {
        PyObject *where = PyFloat_FromDouble(o->where);
        if (!where) return -1;
        PyObject *r = PyObject_CallOneArg(self->reach, where);
        Py_DECREF(where);
        rejected(r, "controller");
        return -1;
    }
    if (rc == LAW_TORQUE) {
        PyObject *r = PyObject_CallFunction(self->torque_fail, "O(ddd)d", a[0], o->tau[0], o->tau[1], o->tau[2],
                                            o->x2);
        rejected(r, "controller");
        return -1;
    }
    *t_obj = a[0];
    return 0;
}

static PyObject *Law_update(LawObject *self, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames) {
    LawOut o;
    PyObject *t;
    if (law_take(self, args, nargs, kwnames, "OOOOO:update", &o, &t) < 0) return NULL;
    return law_output(self, t, &o);
}

/* update_values' 16 floats, in the order of rig/control/law.py's VALUES: qd (3), dqd (3), x1, x2, tau (3),
 * lam (2), lambda_c (2), theta_norm */
#define LAW_VALUES 16

static PyObject *Law_update_values(LawObject *self, PyObject *const *args, Py_ssize_t nargs,
                                   PyObject *kwnames) {
    LawOut o;
    PyObject *t;
    if (law_take(self, args, nargs, kwnames, "OOOOO:update_values", &o, &t) < 0) return NULL;
    double v[LAW_VALUES];
    memcpy(v, o.qd, 3 * sizeof(double));
    memcpy(v + 3, o.dqd, 3 * sizeof(double));
    v[6] = o.x1;
    v[7] = o.x2;
    memcpy(v + 8, o.tau, 3 * sizeof(double));
    memcpy(v + 11, o.lam, 2 * sizeof(double));
    memcpy(v + 13, o.lambda_c, 2 * sizeof(double));
    v[15] = o.theta_norm;
    return float_tuple(v, LAW_VALUES);
}

static PyObject *Law_reset(LawObject *self, PyObject *unused) {
    (void)unused;
    law_reset(&self->law);
    Py_RETURN_NONE;
}

static PyObject *Law_get_theta(LawObject *self, void *closure) {
    (void)closure;
    int p = self->law.n_features;
    PyObject *flat = new_vec(self->law.theta, 3 * p);
    if (!flat) return NULL;
    PyObject *shaped = PyObject_CallMethod(flat, "reshape", "ii", 3, p);
    Py_DECREF(flat);
    return shaped;
}

static PyObject *Law_get_theta_norm(LawObject *self, void *closure) {
    (void)closure;
    return PyFloat_FromDouble(sqrt(self->law.norm_sq));
}

static PyObject *Law_get_force_integral(LawObject *self, void *closure) {
    (void)closure;
    return Py_BuildValue("(dd)", self->law.z[0], self->law.z[1]);
}

static PyObject *Law_get_clamped(LawObject *self, void *closure) {
    (void)closure;
    return PyBool_FromLong(self->law.clamped);
}

static PyMethodDef Law_methods[] = {
    {"update", (PyCFunction)(void (*)(void))Law_update, METH_FASTCALL | METH_KEYWORDS,
     "update(t, q, dq, wrench, dt) -> ControlOutput: one cycle of eq. (14)"},
    {"update_values", (PyCFunction)(void (*)(void))Law_update_values, METH_FASTCALL | METH_KEYWORDS,
     "update_values(t, q, dq, wrench, dt) -> update's numbers as 16 floats (law.py's VALUES order)"},
    {"reset", (PyCFunction)Law_reset, METH_NOARGS, "back to t = 0: zero force integral, Theta = 0"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Law_getset[] = {
    {"theta", (getter)Law_get_theta, NULL, "a copy of Theta (n, p), one row per joint block", NULL},
    {"theta_norm", (getter)Law_get_theta_norm, NULL, "||Theta||", NULL},
    {"force_integral", (getter)Law_get_force_integral, NULL, "the integral of lambda - lambda_d, eq. (11)", NULL},
    {"clamped", (getter)Law_get_clamped, NULL, "the post-step clamp moved Theta on the last step", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject LawType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rig._ckernel.Law",
    .tp_basicsize = sizeof(LawObject),
    .tp_dealloc = (destructor)Law_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_traverse = (traverseproc)Law_traverse,
    .tp_clear = (inquiry)Law_clear,
    .tp_doc = "The control law of eq. (14) with eqs. (7), (8), (11), (13) (rig/control/law.py)",
    .tp_methods = Law_methods,
    .tp_getset = Law_getset,
    .tp_init = (initproc)Law_init,
    .tp_new = PyType_GenericNew,
};

/* ==== module ========================================================================================= */

static struct PyModuleDef ckernel_module = {
    PyModuleDef_HEAD_INIT, "rig._ckernel",
    "The host's estimator + controller kernel in C (the Python reference: rig.estimation, rig.control).",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ckernel(void) {
    PyObject *numpy = PyImport_ImportModule("numpy");
    if (!numpy) return NULL;
    np_empty = PyObject_GetAttrString(numpy, "empty");
    Py_DECREF(numpy);
    if (!np_empty) return NULL;
    if (PyType_Ready(&SavgolType) < 0 || PyType_Ready(&ObserverType) < 0 || PyType_Ready(&LawType) < 0)
        return NULL;
    PyObject *mod = PyModule_Create(&ckernel_module);
    if (!mod) return NULL;
    Py_INCREF(&SavgolType);
    Py_INCREF(&ObserverType);
    Py_INCREF(&LawType);
    if (PyModule_AddObject(mod, "Savgol", (PyObject *)&SavgolType) < 0 ||
        PyModule_AddObject(mod, "Observer", (PyObject *)&ObserverType) < 0 ||
        PyModule_AddObject(mod, "Law", (PyObject *)&LawType) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
