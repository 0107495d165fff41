/* rig._csafety: the supervisor's all-clear screen. rig/safety/supervisor.py is THE implementation of every
 * check, counter and trip message; this file only recognises the cycle where nothing is wrong.
 *
 *   Screen(counters, ...)        over one Supervisor's rig.safety.counters.Counters, read and written in
 *                                place, each field at the slot its declared name has (found once, here)
 *   screen.state(state, dq)      True: check_state would pass this cycle; the counter updates it would make
 *                                on that path are made. False: nothing was touched, run the Python checks.
 *   screen.command(state, tau, qd)  the same for check_command: the clamp counts and `tau`.
 *
 * A condition the screen cannot decide with certainty (a value beyond a limit, NaN or inf, an input of a
 * type or dtype it does not read, a run of misses or late cycles in progress, an e-stop record of any
 * kind) is a False. Everything is decided before anything is written, so a False leaves the supervisor exactly as it
 * was and the Python path runs as if the screen did not exist. Each test below names the Python it mirrors;
 * the screen's comparison is the negation of the Python's trip condition, so the limit itself passes where
 * Python lets it pass (`v > hi` trips: `v <= hi` clears; NaN fails every comparison here, so it declines).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define MAX_JOINTS 16
#define N_AXES 6
/* The finiteness check `all(map(math.isfinite, values))` over q, wrench, dq is cleared only for values at most
 * BIG in magnitude: no physical reading comes near it, and the Python checks take anything beyond. */
#define BIG 1e300

/* The fields of rig.safety.counters.Counters this screen reads or writes, by their declared names. */
enum { K_OPERATOR, K_MISSING, K_STARTED, K_OVERRUNS_SEEN, K_LATE, K_LATE_CYCLES, K_NOT_FINITE, K_CODES,
       K_SAME, K_CLAMPS, K_TAU, K_SEEN, K_SEEN_Q, N_COUNTERS };
static const char *const COUNTER_NAMES[N_COUNTERS] = {
    "operator", "missing", "started", "overruns_seen", "late", "late_cycles", "not_finite", "codes",
    "same", "clamps", "tau", "seen", "seen_q"};

typedef struct {
    PyObject_HEAD
    PyObject *counters;   /* the Supervisor's Counters: a slotted object, each field at off[K_...] */
    Py_ssize_t off[N_COUNTERS];
    PyObject *state_type; /* rig.hal.state.RigState: its fields are read from the instance's __dict__ */
    PyObject *node_type;  /* rig.hal.state.NodeStatus: a tuple, fields read by position */
    PyObject *ndarray;    /* numpy.ndarray exactly: a subclass (a masked array) may convert otherwise */
    PyObject *deque;      /* collections.deque */
    PyObject *f8, *i8, *b1; /* numpy's float64, int64 and bool dtypes */
    Py_ssize_t i_fault, i_watchdog, i_age, i_max; /* NodeStatus._fields.index(...), the largest */
    Py_ssize_t n;
    double q_low[MAX_JOINTS], q_high[MAX_JOINTS], dq_max[MAX_JOINTS], tau_max[MAX_JOINTS], w_max[N_AXES];
    double fx_max, mz_max, tracking_max, heartbeat_timeout;
    long long overrun_cycles, window_m, window_n, frozen_cycles; /* frozen_cycles 0: the check is off */
    Py_ssize_t cleared_states, cleared_commands;                 /* cycles this screen cleared */
} Screen;

/* interned names: the state's fields */
static PyObject *S_estops, *S_faults, *S_nodes, *S_missing, *S_overruns, *S_cycle, *S_q, *S_wrench,
    *S_saturated, *S_valid, *S_daq;
static PyObject *ZERO, *POPLEFT, *S_dtype;

/* ---- reading inputs: 1 read, 0 not a form read here (the Python path then reads it); never an error ---- */

/* A 1-D view of `obj` when it is an exact numpy array of dtype `dtype` (numpy's built-in descriptor, by
 * identity: any other descriptor, byte-swapped or not, declines). The format string is not asked for:
 * numpy builds it on every request, and the dtype already says what it would say. */
static int view_of(Screen *s, PyObject *obj, PyObject *dtype, Py_buffer *v) {
    if ((PyObject *)Py_TYPE(obj) != s->ndarray) return 0;
    PyObject *d = PyObject_GetAttr(obj, S_dtype);
    int same = d == dtype;
    Py_XDECREF(d);
    if (!same) {
        PyErr_Clear();
        return 0;
    }
    if (PyObject_GetBuffer(obj, v, PyBUF_STRIDES) < 0) {
        PyErr_Clear();
        return 0;
    }
    if (v->ndim != 1) {
        PyBuffer_Release(v);
        return 0;
    }
    return 1;
}

/* n floats from an exact tuple or list of exact floats, or a 1-D float64 numpy array: the doubles that
 * rig.floats.floats gives as Python floats. */
static int read_floats(Screen *s, PyObject *obj, Py_ssize_t n, double *out) {
    if (PyTuple_CheckExact(obj) || PyList_CheckExact(obj)) {
        if (PySequence_Fast_GET_SIZE(obj) != n) return 0; /* zip(..., strict=True) raises: Python says so */
        PyObject **items = PySequence_Fast_ITEMS(obj);
        for (Py_ssize_t i = 0; i < n; i++) {
            if (!PyFloat_CheckExact(items[i])) return 0;
            out[i] = PyFloat_AS_DOUBLE(items[i]);
        }
        return 1;
    }
    Py_buffer v;
    if (!view_of(s, obj, s->f8, &v)) return 0;
    int ok = v.shape[0] == n;
    if (ok)
        for (Py_ssize_t i = 0; i < n; i++) memcpy(out + i, (const char *)v.buf + i * v.strides[0], 8);
    PyBuffer_Release(&v);
    return ok;
}

/* n integers from a 1-D int64 numpy array or an exact tuple/list of exact ints within int64 (_items). */
static int read_codes(Screen *s, PyObject *obj, Py_ssize_t n, long long *out) {
    if (PyTuple_CheckExact(obj) || PyList_CheckExact(obj)) {
        if (PySequence_Fast_GET_SIZE(obj) != n) return 0;
        PyObject **items = PySequence_Fast_ITEMS(obj);
        for (Py_ssize_t i = 0; i < n; i++) {
            int overflow = 0;
            if (!PyLong_CheckExact(items[i])) return 0;
            out[i] = PyLong_AsLongLongAndOverflow(items[i], &overflow);
            if (overflow || (out[i] == -1 && PyErr_Occurred())) {
                PyErr_Clear();
                return 0;
            }
        }
        return 1;
    }
    Py_buffer v;
    if (!view_of(s, obj, s->i8, &v)) return 0;
    int ok = v.shape[0] == n;
    if (ok)
        for (Py_ssize_t i = 0; i < n; i++) {
            int64_t x;
            memcpy(&x, (const char *)v.buf + i * v.strides[0], 8);
            out[i] = (long long)x;
        }
    PyBuffer_Release(&v);
    return ok;
}

/* `True in _items(state.saturated)` is certainly False: a 1-D bool array of zeros, or a tuple/list of False. */
static int none_saturated(Screen *s, PyObject *obj) {
    if (PyTuple_CheckExact(obj) || PyList_CheckExact(obj)) {
        Py_ssize_t len = PySequence_Fast_GET_SIZE(obj);
        PyObject **items = PySequence_Fast_ITEMS(obj);
        for (Py_ssize_t i = 0; i < len; i++)
            if (items[i] != Py_False) return 0;
        return 1;
    }
    Py_buffer v;
    if (!view_of(s, obj, s->b1, &v)) return 0;
    int ok = 1;
    for (Py_ssize_t i = 0; ok && i < v.shape[0]; i++)
        if (((const char *)v.buf)[i * v.strides[0]] != 0) ok = 0;
    PyBuffer_Release(&v);
    return ok;
}

/* an exact int within long long */
static int read_int(PyObject *obj, long long *out) {
    int overflow = 0;
    if (obj == NULL || !PyLong_CheckExact(obj)) return 0;
    *out = PyLong_AsLongLongAndOverflow(obj, &overflow);
    if (overflow || (*out == -1 && PyErr_Occurred())) {
        PyErr_Clear();
        return 0;
    }
    return 1;
}

static int empty_tuple(PyObject *obj) { return obj != NULL && PyTuple_CheckExact(obj) && PyTuple_GET_SIZE(obj) == 0; }

/* A borrowed field of the state (its instance __dict__, as getattr finds it on an exact RigState: the
 * class defines no descriptor for a field), or NULL when it has none. */
static PyObject *field(PyObject *fields, PyObject *name) { return PyDict_GetItemWithError(fields, name); }

/* A counter, borrowed (NULL while its slot is unset), and a counter written (the slot takes a reference). */
static PyObject *counter(Screen *s, int k) { return *(PyObject **)((char *)s->counters + s->off[k]); }
static void set_counter(Screen *s, int k, PyObject *value) {
    PyObject **slot = (PyObject **)((char *)s->counters + s->off[k]);
    Py_XSETREF(*slot, Py_NewRef(value));
}

/* ---- check_state ------------------------------------------------------------------------------------- */

static PyObject *screen_state(Screen *s, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs < 1 || nargs > 2) {
        PyErr_SetString(PyExc_TypeError, "state(state, dq=None)");
        return NULL;
    }
    PyObject *state = args[0], *dq = nargs > 1 ? args[1] : Py_None;
    if ((PyObject *)Py_TYPE(state) != s->state_type) Py_RETURN_FALSE;
    PyObject *fields = PyObject_GenericGetDict(state, NULL); /* new reference */
    if (!fields) {
        PyErr_Clear();
        Py_RETURN_FALSE;
    }
    int clear = 0;
    Py_ssize_t n = s->n, popped = 0;
    PyObject *overruns, *codes_list = NULL, *same_list = NULL, *started;
    long long codes[N_AXES], same[N_AXES];
    int frozen_ran = 0, frozen_first = 0;
    double q[MAX_JOINTS], w[N_AXES], rates[MAX_JOINTS];

    /* _state_checks: `if self._operator is not None` trips operator_estop */
    if (counter(s, K_OPERATOR) != Py_None) goto done;
    /* _nodes: any ESTOP record (asserted or released) or FAULT record goes to Python */
    if (!empty_tuple(field(fields, S_estops)) || !empty_tuple(field(fields, S_faults))) goto done;
    PyObject *nodes = field(fields, S_nodes);
    if (!nodes || !PyTuple_CheckExact(nodes)) goto done;
    for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(nodes); i++) {
        PyObject *node = PyTuple_GET_ITEM(nodes, i);
        if ((PyObject *)Py_TYPE(node) != s->node_type || PyTuple_GET_SIZE(node) <= s->i_max) goto done;
        /* `if node.fault or node.watchdog` trips node_fault: both exactly False */
        if (PyTuple_GET_ITEM(node, s->i_fault) != Py_False || PyTuple_GET_ITEM(node, s->i_watchdog) != Py_False)
            goto done;
        /* `node.heartbeat_age > timeout` trips heartbeat_lost (NaN or -inf pass it: not all clear here) */
        PyObject *age = PyTuple_GET_ITEM(node, s->i_age);
        if (!PyFloat_CheckExact(age) || !isfinite(PyFloat_AS_DOUBLE(age)) ||
            !(PyFloat_AS_DOUBLE(age) <= s->heartbeat_timeout))
            goto done;
    }
    /* _frames: `if not self._missing and not missing: return None` (before that, `if not self._started`
     * with nothing missing sets _started). A frame missing, or a run of misses to reset, goes to Python. */
    if (!empty_tuple(field(fields, S_missing))) goto done;
    PyObject *run = counter(s, K_MISSING);
    if (!run || !PyDict_CheckExact(run) || PyDict_GET_SIZE(run) != 0) goto done;
    started = counter(s, K_STARTED);
    if (started != Py_True && started != Py_False) goto done;
    /* _overrun: `late = state.overruns > self._overruns_seen` must be False; then _late = 0, and
     * `self._late >= overrun_cycles` is 0 >= overrun_cycles */
    overruns = field(fields, S_overruns);
    long long now_overruns, seen_overruns;
    if (!read_int(overruns, &now_overruns) || !read_int(counter(s, K_OVERRUNS_SEEN), &seen_overruns)) goto done;
    if (now_overruns > seen_overruns || 0 >= s->overrun_cycles) goto done;
    /* the window: `while recent and recent[0] <= state.cycle - n: popleft()`, then `len(recent) >= m` trips */
    PyObject *recent = counter(s, K_LATE_CYCLES);
    if (!recent || (PyObject *)Py_TYPE(recent) != s->deque) goto done;
    Py_ssize_t len = PySequence_Size(recent);
    if (len < 0) {
        PyErr_Clear();
        goto done;
    }
    if (len > 0) {
        long long cycle;
        if (!read_int(field(fields, S_cycle), &cycle) || llabs(cycle) > (1LL << 62)) goto done;
        for (; popped < len; popped++) {
            long long k;
            PyObject *item = PySequence_GetItem(recent, popped);
            int ok = read_int(item, &k);
            Py_XDECREF(item);
            if (!ok) {
                PyErr_Clear();
                goto done;
            }
            if (!(k <= cycle - s->window_n)) break;
        }
        if (len - popped >= s->window_m) goto done;
    }
    /* finiteness: `all(map(math.isfinite, q + w + rates))` (cleared within BIG: see above) */
    if (!read_floats(s, field(fields, S_q), n, q) || !read_floats(s, field(fields, S_wrench), N_AXES, w)) goto done;
    if (dq != Py_None && !read_floats(s, dq, n, rates)) goto done;
    for (Py_ssize_t i = 0; i < n; i++)
        if (!(fabs(q[i]) <= BIG) || (dq != Py_None && !(fabs(rates[i]) <= BIG))) goto done;
    for (int i = 0; i < N_AXES; i++)
        if (!(fabs(w[i]) <= BIG)) goto done;
    /* joint_position: `v < lo or v > hi` trips */
    for (Py_ssize_t i = 0; i < n; i++)
        if (!(q[i] >= s->q_low[i] && q[i] <= s->q_high[i])) goto done;
    /* joint_velocity: `v > top or -v > top` trips */
    if (dq != Py_None)
        for (Py_ssize_t i = 0; i < n; i++)
            if (!(rates[i] <= s->dq_max[i] && -rates[i] <= s->dq_max[i])) goto done;
    /* _wrench: sensor_saturated, `True in sat` */
    PyObject *sat = field(fields, S_saturated);
    if (!sat || !none_saturated(s, sat)) goto done;
    /* sensor_frozen: `if frozen_cycles is not None and state.wrench_valid: _frozen(state)` */
    PyObject *valid = field(fields, S_valid);
    if (valid != Py_True && valid != Py_False) goto done;
    if (s->frozen_cycles > 0 && valid == Py_True) {
        PyObject *daq = field(fields, S_daq), *last = counter(s, K_CODES), *prev = counter(s, K_SAME);
        if (!daq || !read_codes(s, daq, N_AXES, codes)) goto done;
        if (!last || !PyList_CheckExact(last)) goto done;
        frozen_ran = 1;
        if (PyList_GET_SIZE(last) == 0) { /* `if not last: return None` (after self._codes = codes) */
            frozen_first = 1;
        } else {
            long long before[N_AXES], longest = 0;
            if (!read_codes(s, last, N_AXES, before)) goto done;
            if (!prev || !PyList_CheckExact(prev) || !read_codes(s, prev, N_AXES, same)) goto done;
            for (int i = 0; i < N_AXES; i++) {
                if (same[i] < 0 || same[i] >= s->frozen_cycles) goto done; /* no overflow below */
                same[i] = codes[i] == before[i] ? same[i] + 1 : 0;          /* `s + 1 if c == p else 0` */
                if (same[i] > longest) longest = same[i];
            }
            if (longest + 1 >= s->frozen_cycles) goto done; /* `longest + 1 >= n` trips */
        }
    }
    /* force_limit: `v > top or -v > top` trips */
    for (int i = 0; i < N_AXES; i++)
        if (!(w[i] <= s->w_max[i] && -w[i] <= s->w_max[i])) goto done;
    /* constraint_force: `abs(w[0]) > fx_max`, `abs(w[5]) > mz_max` trip */
    if (!(fabs(w[0]) <= s->fx_max) || !(fabs(w[5]) <= s->mz_max)) goto done;

    /* All clear. Make what the writes below need first, so a MemoryError leaves nothing half done. */
    if (frozen_ran) {
        codes_list = PyList_New(N_AXES);
        same_list = frozen_first ? NULL : PyList_New(N_AXES);
        if (!codes_list || (!frozen_first && !same_list)) goto fail;
        for (int i = 0; i < N_AXES; i++) {
            PyObject *a = PyLong_FromLongLong(codes[i]);
            if (!a) goto fail;
            PyList_SET_ITEM(codes_list, i, a);
            if (!frozen_first) {
                PyObject *b = PyLong_FromLongLong(same[i]);
                if (!b) goto fail;
                PyList_SET_ITEM(same_list, i, b);
            }
        }
    }
    /* the Python path's writes on this path, in its order */
    if (started == Py_False) set_counter(s, K_STARTED, Py_True); /* _frames */
    set_counter(s, K_OVERRUNS_SEEN, overruns);
    set_counter(s, K_LATE, ZERO);
    for (Py_ssize_t i = 0; i < popped; i++) { /* recent.popleft() */
        PyObject *r = PyObject_CallMethodNoArgs(recent, POPLEFT);
        if (!r) goto fail;
        Py_DECREF(r);
    }
    set_counter(s, K_NOT_FINITE, ZERO);
    if (codes_list) set_counter(s, K_CODES, codes_list);
    if (same_list) set_counter(s, K_SAME, same_list);
    clear = 1;
    s->cleared_states++;
done:
    if (PyErr_Occurred()) goto fail; /* only a failing dict lookup leaves one: never a silent decline */
    Py_XDECREF(codes_list);
    Py_XDECREF(same_list);
    Py_DECREF(fields);
    return PyBool_FromLong(clear);
fail:
    Py_XDECREF(codes_list);
    Py_XDECREF(same_list);
    Py_DECREF(fields);
    return NULL;
}

/* ---- check_command ----------------------------------------------------------------------------------- */

static PyObject *screen_command(Screen *s, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs < 2 || nargs > 3) {
        PyErr_SetString(PyExc_TypeError, "command(state, tau, qd=None)");
        return NULL;
    }
    PyObject *state = args[0], *tau = args[1], *qd = nargs > 2 ? args[2] : Py_None;
    Py_ssize_t n = s->n;
    double q[MAX_JOINTS], r[MAX_JOINTS], t[MAX_JOINTS];
    int clamped[MAX_JOINTS];
    long long count[MAX_JOINTS];
    if (qd != Py_None) {
        /* tracking_error: `abs(v - r) > top` trips, v from _floats_of(state): the cached floats when the
         * state is the one check_state last converted, else the state's own q */
        PyObject *seen = counter(s, K_SEEN), *from;
        if (seen == state) {
            from = counter(s, K_SEEN_Q);
        } else {
            if ((PyObject *)Py_TYPE(state) != s->state_type) goto decline;
            PyObject *fields = PyObject_GenericGetDict(state, NULL);
            if (!fields) goto decline;
            from = field(fields, S_q);
            Py_DECREF(fields); /* the state still holds q */
        }
        if (!from || !read_floats(s, from, n, q) || !read_floats(s, qd, n, r)) goto decline;
        for (Py_ssize_t i = 0; i < n; i++)
            if (!(fabs(q[i] - r[i]) <= s->tracking_max)) goto decline;
    }
    if (tau == Py_None) goto cleared; /* `None if tau is None else self._torque(...)`: _tau unchanged */
    /* _torque: a value not finite trips torque_command; `v > top or v < -top` is clamped and counted */
    if (!read_floats(s, tau, n, t)) goto decline;
    PyObject *clamps = counter(s, K_CLAMPS);
    if (!clamps || !PyList_CheckExact(clamps) || PyList_GET_SIZE(clamps) != n) goto decline;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (!isfinite(t[i])) goto decline;
        double top = s->tau_max[i];
        clamped[i] = t[i] > top || t[i] < -top;
        if (clamped[i]) {
            if (!read_int(PyList_GET_ITEM(clamps, i), &count[i]) || count[i] == LLONG_MAX) goto decline;
            t[i] = t[i] > 0 ? top : -top; /* `v = top if v > 0 else -top` */
        }
    }
    PyObject *out = PyTuple_New(n), *bumped[MAX_JOINTS] = {0};
    if (!out) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(t[i]);
        if (!f || (clamped[i] && !(bumped[i] = PyLong_FromLongLong(count[i] + 1)))) {
            Py_XDECREF(f);
            Py_DECREF(out);
            for (Py_ssize_t j = 0; j < n; j++) Py_XDECREF(bumped[j]);
            return NULL;
        }
        PyTuple_SET_ITEM(out, i, f);
    }
    for (Py_ssize_t i = 0; i < n; i++)
        if (clamped[i]) PyList_SetItem(clamps, i, bumped[i]); /* `self.clamps[i] += 1`; steals bumped[i] */
    set_counter(s, K_TAU, out); /* `self.counters.tau = tuple(out)` */
    Py_DECREF(out);
cleared:
    s->cleared_commands++;
    Py_RETURN_TRUE;
decline:
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_FALSE;
}

/* ---- the type ---------------------------------------------------------------------------------------- */

static int vector(PyObject *obj, double *out, Py_ssize_t n, const char *name) {
    PyObject *seq = PySequence_Fast(obj, name);
    if (!seq) return -1;
    int rc = 0;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s: %zd values, expected %zd", name, PySequence_Fast_GET_SIZE(seq), n);
        rc = -1;
    }
    for (Py_ssize_t i = 0; rc == 0 && i < n; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
        if (out[i] == -1.0 && PyErr_Occurred()) rc = -1;
    }
    Py_DECREF(seq);
    return rc;
}

static int screen_init(Screen *s, PyObject *args, PyObject *kw) {
    static char *names[] = {"counters", "state_type", "node_type", "ndarray", "deque", "dtypes", "node_fields", "q_low",
                            "q_high", "dq_max", "tau_max", "wrench_max", "fx_max", "mz_max", "tracking_max",
                            "heartbeat_timeout", "overrun_cycles", "overrun_window", "frozen_cycles", NULL};
    PyObject *counters, *state_type, *node_type, *ndarray, *deque, *f8, *i8, *b1, *q_low, *q_high, *dq_max, *tau_max, *w_max;
    Py_ssize_t i_fault, i_watchdog, i_age;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOOOO(OOO)(nnn)OOOOOddddL(LL)L", names,
                                     &counters, &state_type, &node_type, &ndarray, &deque, &f8, &i8, &b1, &i_fault, &i_watchdog, &i_age,
                                     &q_low, &q_high, &dq_max, &tau_max, &w_max, &s->fx_max, &s->mz_max,
                                     &s->tracking_max, &s->heartbeat_timeout, &s->overrun_cycles, &s->window_m,
                                     &s->window_n, &s->frozen_cycles))
        return -1;
    Py_ssize_t n = PyObject_Length(q_low);
    if (n < 0) return -1;
    if (n < 1 || n > MAX_JOINTS) {
        PyErr_Format(PyExc_ValueError, "%zd joints (the screen models 1 to %d)", n, MAX_JOINTS);
        return -1;
    }
    s->n = n;
    if (vector(q_low, s->q_low, n, "q_low") || vector(q_high, s->q_high, n, "q_high") ||
        vector(dq_max, s->dq_max, n, "dq_max") || vector(tau_max, s->tau_max, n, "tau_max") ||
        vector(w_max, s->w_max, N_AXES, "wrench_max"))
        return -1;
    if (i_fault < 0 || i_watchdog < 0 || i_age < 0) {
        PyErr_SetString(PyExc_ValueError, "node_fields: negative index");
        return -1;
    }
    s->i_fault = i_fault, s->i_watchdog = i_watchdog, s->i_age = i_age;
    s->i_max = i_fault > i_watchdog ? i_fault : i_watchdog;
    if (i_age > s->i_max) s->i_max = i_age;
    /* Each counter's slot in the Counters object: its class's member descriptor for the declared name (an
     * object field, writable), so a name the Python no longer declares is an error here, not a silent miss. */
    for (int k = 0; k < N_COUNTERS; k++) {
        PyObject *d = PyObject_GetAttrString((PyObject *)Py_TYPE(counters), COUNTER_NAMES[k]);
        if (!d) return -1;
        int ok = Py_IS_TYPE(d, &PyMemberDescr_Type) &&
                 ((PyMemberDescrObject *)d)->d_member->type == T_OBJECT_EX &&
                 !(((PyMemberDescrObject *)d)->d_member->flags & READONLY);
        if (ok) s->off[k] = ((PyMemberDescrObject *)d)->d_member->offset;
        Py_DECREF(d);
        if (!ok) {
            PyErr_Format(PyExc_TypeError, "counters: %s is not a writable __slots__ field of %s", COUNTER_NAMES[k],
                         Py_TYPE(counters)->tp_name);
            return -1;
        }
    }
    Py_XSETREF(s->counters, Py_NewRef(counters));
    Py_XSETREF(s->state_type, Py_NewRef(state_type));
    Py_XSETREF(s->node_type, Py_NewRef(node_type));
    Py_XSETREF(s->ndarray, Py_NewRef(ndarray));
    Py_XSETREF(s->deque, Py_NewRef(deque));
    Py_XSETREF(s->f8, Py_NewRef(f8));
    Py_XSETREF(s->i8, Py_NewRef(i8));
    Py_XSETREF(s->b1, Py_NewRef(b1));
    return 0;
}

/* What the screen holds, for the collector (the supervisor holds both the screen and the counters). */
static int screen_traverse(Screen *s, visitproc visit, void *arg) {
    Py_VISIT(s->counters);
    Py_VISIT(s->state_type);
    Py_VISIT(s->node_type);
    Py_VISIT(s->ndarray);
    Py_VISIT(s->deque);
    Py_VISIT(s->f8);
    Py_VISIT(s->i8);
    Py_VISIT(s->b1);
    return 0;
}

static int screen_clear(Screen *s) {
    Py_CLEAR(s->counters);
    Py_CLEAR(s->state_type);
    Py_CLEAR(s->node_type);
    Py_CLEAR(s->ndarray);
    Py_CLEAR(s->deque);
    Py_CLEAR(s->f8);
    Py_CLEAR(s->i8);
    Py_CLEAR(s->b1);
    return 0;
}

static void screen_dealloc(Screen *s) {
    PyObject_GC_UnTrack(s);
    screen_clear(s);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

static PyMethodDef screen_methods[] = {
    {"state", (PyCFunction)(void (*)(void))screen_state, METH_FASTCALL,
     "state(state, dq=None) -> True when check_state certainly passes (its counters updated), else False"},
    {"command", (PyCFunction)(void (*)(void))screen_command, METH_FASTCALL,
     "command(state, tau, qd=None) -> True when check_command certainly passes (clamps, tau updated)"},
    {NULL, NULL, 0, NULL},
};

static PyMemberDef screen_members[] = {
    {"cleared_states", T_PYSSIZET, offsetof(Screen, cleared_states), READONLY, "state checks cleared here"},
    {"cleared_commands", T_PYSSIZET, offsetof(Screen, cleared_commands), READONLY,
     "command checks cleared here"},
    {NULL, 0, 0, 0, NULL},
};

static PyTypeObject ScreenType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rig._csafety.Screen",
    .tp_basicsize = sizeof(Screen),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_doc = "The supervisor's all-clear screen (rig/safety/screen.py)",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)screen_init,
    .tp_dealloc = (destructor)screen_dealloc,
    .tp_traverse = (traverseproc)screen_traverse,
    .tp_clear = (inquiry)screen_clear,
    .tp_methods = screen_methods,
    .tp_members = screen_members,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "rig._csafety",
    .m_doc = "The supervisor's all-clear screen; every trip is the Python code's.",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__csafety(void) {
    struct {
        PyObject **slot;
        const char *text;
    } strings[] = {
        {&S_estops, "estops"},       {&S_faults, "faults"},          {&S_nodes, "nodes"},
        {&S_missing, "missing"},     {&S_overruns, "overruns"},      {&S_cycle, "cycle"},
        {&S_q, "q"},                 {&S_wrench, "wrench"},          {&S_saturated, "saturated"},
        {&S_valid, "wrench_valid"},  {&S_daq, "daq_counts"},
        {&POPLEFT, "popleft"},       {&S_dtype, "dtype"},
    };
    for (size_t i = 0; i < sizeof strings / sizeof strings[0]; i++)
        if (!(*strings[i].slot = PyUnicode_InternFromString(strings[i].text))) return NULL;
    if (!(ZERO = PyLong_FromLong(0))) return NULL;
    if (PyType_Ready(&ScreenType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    if (PyModule_AddObjectRef(m, "Screen", (PyObject *)&ScreenType) < 0 ||
        PyModule_AddIntConstant(m, "MAX_JOINTS", MAX_JOINTS) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
