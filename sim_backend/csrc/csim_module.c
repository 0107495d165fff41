/* sim_backend._csim: the Python glue around the compiled simulated rig (sim_cycle.c and its nodes).
 *
 * Everything here is marshalling: the node logic is in joint_node.c and daq_node.c, the plant in
 * rule_plant.c, the cycle in sim_cycle.c. The node state lives in the Hardware object only; the Python
 * objects in sim_backend/compiled.py read it from here. The DAQ's noise stays numpy's: a Python callable hands
 * over one block of draws at a time, so the stream is the pure-Python SimRig's.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>

#include "sim_cycle.h"

static PyObject *ReachError; /* the plant left the rule's reach: args (q1,) where sigma failed */

typedef struct {
    PyObject_HEAD
    struct sim_rig rig;
    PyObject *draw;     /* () -> C-contiguous float64 (rows, 2, 6): the next block of noise */
    PyObject *block;    /* the block being consumed */
    Py_buffer view;
    int has_view;
    Py_ssize_t rows, row;
    PyObject *external; /* (wrench tuple) -> (codes, flags): a chain sampling instead of the node */
} Hardware;

/* --- callbacks for sim_cycle ---------------------------------------------------------------------- */
static void drop_block(Hardware *c)
{
    if (c->has_view) {
        PyBuffer_Release(&c->view);
        c->has_view = 0;
    }
    Py_CLEAR(c->block);
    c->rows = c->row = 0;
}

static int use_block(Hardware *c, PyObject *block)
{
    drop_block(c);
    if (PyObject_GetBuffer(block, &c->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        return -1;
    }
    c->has_view = 1;
    if (c->view.itemsize != 8 || c->view.format == NULL || strcmp(c->view.format, "d") != 0 ||
        c->view.len % (12 * 8) != 0) {
        drop_block(c);
        PyErr_SetString(PyExc_ValueError, "noise block: want C-contiguous float64 with 12 values a row");
        return -1;
    }
    Py_INCREF(block);
    c->block = block;
    c->rows = c->view.len / (12 * 8);
    c->row = 0;
    return 0;
}

static const double *next_noise(void *ctx)
{
    Hardware *c = (Hardware *)ctx;
    if (c->row >= c->rows) {
        PyObject *block = PyObject_CallNoArgs(c->draw);
        if (block == NULL) {
            return NULL;
        }
        int bad = use_block(c, block);
        Py_DECREF(block);
        if (bad || c->rows == 0) {
            if (!bad) {
                PyErr_SetString(PyExc_ValueError, "noise block: empty");
            }
            return NULL;
        }
    }
    return (const double *)c->view.buf + 12 * c->row++;
}

static int external_daq(void *ctx, const double wrench[6], int32_t codes[6], uint8_t saturated[6])
{
    Hardware *c = (Hardware *)ctx;
    if (c->external == NULL) {
        return 0;
    }
    PyObject *w = Py_BuildValue("(dddddd)", wrench[0], wrench[1], wrench[2], wrench[3], wrench[4],
                                wrench[5]);
    if (w == NULL) {
        return -1;
    }
    PyObject *res = PyObject_CallOneArg(c->external, w);
    Py_DECREF(w);
    if (res == NULL) {
        return -1;
    }
    PyObject *cs = NULL, *fs = NULL;
    int ok = PyArg_ParseTuple(res, "OO", &cs, &fs);
    for (int i = 0; ok && i < 6; i++) {
        PyObject *ci = PySequence_GetItem(cs, i), *fi = PySequence_GetItem(fs, i);
        if (ci == NULL || fi == NULL) {
            ok = 0;
        } else {
            long v = PyLong_AsLong(ci);
            int f = PyObject_IsTrue(fi);
            ok = !(v == -1 && PyErr_Occurred()) && f >= 0;
            codes[i] = (int32_t)v;
            saturated[i] = (uint8_t)f;
        }
        Py_XDECREF(ci);
        Py_XDECREF(fi);
    }
    Py_DECREF(res);
    return ok ? 1 : -1;
}

/* --- construction from a dict of the Python objects' floats ------------------------------------------ */
static int get_f(PyObject *spec, const char *key, double *out)
{
    PyObject *v = PyDict_GetItemString(spec, key);
    if (v == NULL) {
        PyErr_Format(PyExc_KeyError, "compiled hardware parameters: missing %s", key);
        return -1;
    }
    *out = PyFloat_AsDouble(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int get_i(PyObject *spec, const char *key, long long *out)
{
    PyObject *v = PyDict_GetItemString(spec, key);
    if (v == NULL) {
        PyErr_Format(PyExc_KeyError, "compiled hardware parameters: missing %s", key);
        return -1;
    }
    *out = PyLong_AsLongLong(v);
    return (*out == -1 && PyErr_Occurred()) ? -1 : 0;
}

static int get_fs(PyObject *spec, const char *key, double *out, Py_ssize_t n)
{
    PyObject *v = PyDict_GetItemString(spec, key);
    if (v == NULL) {
        PyErr_Format(PyExc_KeyError, "compiled hardware parameters: missing %s", key);
        return -1;
    }
    PyObject *seq = PySequence_Fast(v, key);
    if (seq == NULL) {
        return -1;
    }
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "compiled hardware parameters: %s must have %zd values", key, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
    }
    Py_DECREF(seq);
    return 0;
}

#define F(key, dst) if (get_f(spec, key, &(dst))) return -1
#define I(key, dst) do { long long v_; if (get_i(spec, key, &v_)) return -1; (dst) = v_; } while (0)
#define FS(key, dst, n) if (get_fs(spec, key, (dst), (n))) return -1

static int hw_init(Hardware *self, PyObject *args, PyObject *kw)
{
    PyObject *spec, *draw;
    if (!PyArg_ParseTuple(args, "O!O:Hardware", &PyDict_Type, &spec, &draw)) {
        return -1;
    }
    struct sim_rig *r = &self->rig;
    struct rule_params *p = &r->params;
    drop_block(self); /* a second __init__ starts from scratch */
    memset(r, 0, sizeof *r);
    F("h11", p->h11); F("h22", p->h22); F("w12", p->w12); F("w13", p->w13); F("w23", p->w23);
    F("cc", p->cc); F("sc", p->sc); F("cpsi", p->cpsi); F("spsi", p->spsi);
    I("gravity", p->gravity);
    F("gx", p->gx); F("gy", p->gy); F("m0", p->m0); F("m1", p->m1); F("g3", p->g3); F("jc3", p->jc3);
    F("l1", p->l1); F("l2", p->l2); F("beta", p->beta); F("b_wrist", p->b_wrist); F("k", p->k);
    F("branch", p->branch); F("max_s2", p->max_s2); F("c", p->c); F("two_pi", p->two_pi);
    F("ex", p->ex); F("ey", p->ey);
    FS("viscous", p->viscous, 3); FS("coulomb", p->coulomb, 3); F("inverse_velocity", p->inverse_velocity);
    FS("gain", p->gain, 3);
    I("substeps", p->substeps);
    I("disturbance", p->disturbance);
    FS("amplitudes", p->amplitudes, 3); FS("omegas", p->omegas, 3);
    F("centre", p->centre); F("inv_2mu2", p->inv_2mu2); F("onset", p->onset);
    p->origin = 0.0;
    F("period", r->period);
    I("heartbeat_every", r->heartbeat_every);
    I("count_bits", r->count_bits);
    I("detail_max", r->detail_max);
    I("boot", r->boot);
    if (p->substeps < 1 || r->heartbeat_every < 1 || r->count_bits < 2 || r->count_bits > 32) {
        PyErr_SetString(PyExc_ValueError, "compiled hardware parameters: substeps, heartbeat_every, count_bits");
        return -1;
    }
    PyObject *joints = PyDict_GetItemString(spec, "joints");
    if (joints == NULL || !PyList_Check(joints) || PyList_GET_SIZE(joints) != SIM_JOINTS) {
        PyErr_SetString(PyExc_ValueError, "compiled hardware parameters: joints must be a list of 3 dicts");
        return -1;
    }
    for (int i = 0; i < SIM_JOINTS; i++) {
        PyObject *js = PyList_GET_ITEM(joints, i);
        struct joint_config jc;
        PyObject *saved = spec;
        spec = js;
        I("node_id", jc.node_id);
        F("rad_per_count", jc.rad_per_count);
        I("sign", jc.sign);
        F("zero_offset", jc.zero_offset);
        F("torque_limit", jc.torque_limit);
        I("watchdog_periods", jc.watchdog_periods);
        spec = saved;
        joint_init(&r->joints[i], &jc);
    }
    struct daq_config dc;
    I("daq_node_id", dc.node_id);
    FS("forward", &dc.forward[0][0], 36);
    FS("offset_a", dc.offset_a, 6); FS("offset_b", dc.offset_b, 6);
    F("preload", dc.preload); F("cell_range", dc.cell_range); F("newton_per_count", dc.newton_per_count);
    I("min_code", dc.min_code); I("max_code", dc.max_code);
    daq_init(&r->daq, &dc);
    double q1, dq1;
    F("q1", q1);
    F("dq1", dq1);
    if (plant_reset(&r->plant, p, q1, dq1, 0.0) != 0) {
        PyObject *where = Py_BuildValue("(d)", q1);
        if (where != NULL) {
            PyErr_SetObject(ReachError, where);
            Py_DECREF(where);
        }
        return -1;
    }
    r->last_counter = -1;
    Py_INCREF(draw);
    Py_XSETREF(self->draw, draw);
    r->io.ctx = self;
    r->io.next_noise = next_noise;
    r->io.external_daq = NULL;
    return 0;
}
#undef F
#undef I
#undef FS

static void hw_dealloc(Hardware *self)
{
    drop_block(self);
    Py_CLEAR(self->draw);
    Py_CLEAR(self->external);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* --- results --------------------------------------------------------------------------------------- */
static PyObject *frames_list(const struct sim_frames *out)
{
    PyObject *list = PyList_New(out->n);
    if (list == NULL) {
        return NULL;
    }
    for (int i = 0; i < out->n; i++) {
        const struct sim_frame *f = &out->f[i];
        PyObject *t = Py_BuildValue("(Iy#)", (unsigned int)f->id, (const char *)f->data, (Py_ssize_t)f->len);
        if (t == NULL) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, i, t);
    }
    return list;
}

static PyObject *raise_status(Hardware *self, int status)
{
    if (PyErr_Occurred()) {
        return NULL; /* a callback's exception */
    }
    switch (status) {
    case SIM_PLANT: {
        PyObject *where = Py_BuildValue("(d)", self->rig.plant.bad_q1);
        if (where != NULL) {
            PyErr_SetObject(ReachError, where);
            Py_DECREF(where);
        }
        break;
    }
    case SIM_ENCODER:
        PyErr_SetString(PyExc_ValueError, "joint node: the plant's angle has no encoder count (not finite)");
        break;
    default:
        PyErr_SetString(PyExc_ValueError, "DAQ node: a differential force is not finite (no ADC code)");
    }
    return NULL;
}

static PyObject *states_tuple(const uint8_t *states, int n)
{
    PyObject *t = PyTuple_New(n);
    for (int i = 0; t != NULL && i < n; i++) {
        PyTuple_SET_ITEM(t, i, PyLong_FromLong(states[i]));
    }
    return t;
}

/* --- the bus ----------------------------------------------------------------------------------------- */
/* handle(frame_id, data): SYNC -> its answers (a list of (id, bytes)); TORQUE_CMD -> True if fresh,
 * False if stale; anything else -> None (the Python decodes it: NMT, ESTOP, bad frames). */
static PyObject *hw_handle(Hardware *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "handle(frame_id, data)");
        return NULL;
    }
    long fid = PyLong_AsLong(args[0]);
    if (fid == -1 && PyErr_Occurred()) {
        return NULL;
    }
    if (fid != UARM_SYNC_FRAME_ID && fid != UARM_TORQUE_CMD_FRAME_ID) {
        Py_RETURN_NONE;
    }
    Py_buffer buf;
    if (PyObject_GetBuffer(args[1], &buf, PyBUF_SIMPLE) != 0) { /* not bytes-like: as bytes(data) reads it */
        PyErr_Clear();
        PyObject *copy = PyBytes_FromObject(args[1]);
        if (copy == NULL) {
            return NULL;
        }
        int bad = PyObject_GetBuffer(copy, &buf, PyBUF_SIMPLE);
        Py_DECREF(copy); /* buf holds its own reference */
        if (bad) {
            return NULL;
        }
    }
    PyObject *res;
    if (fid == UARM_SYNC_FRAME_ID && buf.len == UARM_SYNC_LENGTH) {
        struct uarm_sync_t msg;
        uarm_sync_unpack(&msg, buf.buf, (size_t)buf.len);
        struct sim_frames out;
        int status = sim_sync(&self->rig, msg.counter, &out);
        res = status == SIM_OK ? frames_list(&out) : raise_status(self, status);
    } else if (fid == UARM_TORQUE_CMD_FRAME_ID && buf.len == UARM_TORQUE_CMD_LENGTH) {
        struct uarm_torque_cmd_t msg;
        uarm_torque_cmd_unpack(&msg, buf.buf, (size_t)buf.len);
        res = PyBool_FromLong(sim_torque(&self->rig, &msg));
    } else {
        res = Py_NewRef(Py_None); /* a wrong length: the Python counts it */
    }
    PyBuffer_Release(&buf);
    return res;
}

/* --- the plant ---------------------------------------------------------------------------------------- */
/* (t, the 23 doubles of the state as bytes) */
static PyObject *hw_state(Hardware *self, PyObject *unused)
{
    const double *b;
    if (plant_state(&self->rig.plant, &b) != 0) {
        return raise_status(self, SIM_PLANT);
    }
    return Py_BuildValue("(dy#)", self->rig.plant.t, (const char *)b,
                         (Py_ssize_t)(sizeof(double) * PLANT_STATE_LEN));
}

static PyObject *hw_plant_info(Hardware *self, PyObject *unused)
{
    const struct rule_plant *pl = &self->rig.plant;
    return Py_BuildValue("(dLdd)", pl->t, (long long)pl->steps, pl->q1, pl->dq1);
}

static PyObject *hw_plant_step(Hardware *self, PyObject *args)
{
    double tau[3], dt;
    if (!PyArg_ParseTuple(args, "dddd", &tau[0], &tau[1], &tau[2], &dt)) {
        return NULL;
    }
    if (plant_step(&self->rig.plant, tau, dt) != 0) {
        return raise_status(self, SIM_PLANT);
    }
    Py_RETURN_NONE;
}

static PyObject *hw_plant_reset(Hardware *self, PyObject *args)
{
    double q1, dq1, t;
    if (!PyArg_ParseTuple(args, "ddd", &q1, &dq1, &t)) {
        return NULL;
    }
    if (plant_reset(&self->rig.plant, &self->rig.params, q1, dq1, t) != 0) {
        return raise_status(self, SIM_PLANT);
    }
    self->rig.held = 0; /* a brake still on holds the arm where it is now, from the next SYNC */
    Py_RETURN_NONE;
}

static PyObject *hw_plant_set_time(Hardware *self, PyObject *arg)
{
    double t = PyFloat_AsDouble(arg);
    if (t == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    plant_set_time(&self->rig.plant, t);
    Py_RETURN_NONE;
}

/* --- the nodes ---------------------------------------------------------------------------------------- */
static struct joint_node *joint_at(Hardware *self, PyObject *arg)
{
    long i = PyLong_AsLong(arg);
    if (i == -1 && PyErr_Occurred()) {
        return NULL;
    }
    if (i < 0 || i >= SIM_JOINTS) {
        PyErr_Format(PyExc_IndexError, "joint %ld: the compiled hardware has joints 0..%d", i, SIM_JOINTS - 1);
        return NULL;
    }
    return &self->rig.joints[i];
}

/* (state, enabled, brake, torque, watchdog_tripped, fault_code, periods_without_command,
 *  heartbeat_counter, applied, stale, refused, clamped, watchdog_trips, nmt_refused) */
static PyObject *hw_joint(Hardware *self, PyObject *arg)
{
    struct joint_node *j = joint_at(self, arg);
    if (j == NULL) {
        return NULL;
    }
    const struct joint_counters *n = &j->counters;
    return Py_BuildValue("(iiidiiLiLLLLLL)", j->state, j->enabled, j->brake, j->torque, j->watchdog_tripped,
                         j->fault_code, (long long)j->periods_without_command, j->heartbeat_counter,
                         (long long)n->applied, (long long)n->stale, (long long)n->refused,
                         (long long)n->clamped, (long long)n->watchdog_trips, (long long)n->nmt_refused);
}

static PyObject *hw_joint_boot(Hardware *self, PyObject *arg)
{
    struct joint_node *j = joint_at(self, arg);
    uint8_t states[2];
    return j == NULL ? NULL : states_tuple(states, joint_boot(j, states));
}

static PyObject *hw_joint_nmt(Hardware *self, PyObject *args)
{
    PyObject *idx;
    int command;
    if (!PyArg_ParseTuple(args, "Oi", &idx, &command)) {
        return NULL;
    }
    struct joint_node *j = joint_at(self, idx);
    uint8_t states[2];
    return j == NULL ? NULL : states_tuple(states, joint_nmt(j, (uint8_t)command, states));
}

static PyObject *hw_joint_command(Hardware *self, PyObject *args)
{
    PyObject *idx;
    double torque;
    int fresh;
    if (!PyArg_ParseTuple(args, "Odp", &idx, &torque, &fresh)) {
        return NULL;
    }
    struct joint_node *j = joint_at(self, idx);
    if (j == NULL) {
        return NULL;
    }
    joint_command(j, torque, fresh);
    Py_RETURN_NONE;
}

static PyObject *hw_joint_trip(Hardware *self, PyObject *args)
{
    PyObject *idx;
    int code;
    if (!PyArg_ParseTuple(args, "Oi", &idx, &code)) {
        return NULL;
    }
    struct joint_node *j = joint_at(self, idx);
    if (j == NULL) {
        return NULL;
    }
    joint_trip(j, (uint8_t)code);
    Py_RETURN_NONE;
}

static PyObject *hw_joint_tick(Hardware *self, PyObject *arg)
{
    struct joint_node *j = joint_at(self, arg);
    return j == NULL ? NULL : PyBool_FromLong(joint_tick(j));
}

static PyObject *hw_joint_counts(Hardware *self, PyObject *args)
{
    PyObject *idx;
    double q;
    if (!PyArg_ParseTuple(args, "Od", &idx, &q)) {
        return NULL;
    }
    struct joint_node *j = joint_at(self, idx);
    int64_t counts;
    if (j == NULL) {
        return NULL;
    }
    if (joint_counts(j, q, &counts) != 0) {
        return raise_status(self, SIM_ENCODER);
    }
    return PyLong_FromLongLong(counts);
}

static PyObject *hw_joint_next_heartbeat(Hardware *self, PyObject *arg)
{
    struct joint_node *j = joint_at(self, arg);
    return j == NULL ? NULL : PyLong_FromLong(joint_next_heartbeat_counter(j));
}

/* tau_d timed from t (s): the drives were enabled then (Disturbance.origin) */
static PyObject *hw_set_disturbance_origin(Hardware *self, PyObject *arg)
{
    double t = PyFloat_AsDouble(arg);
    if (t == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    self->rig.params.origin = t;
    Py_RETURN_NONE;
}

/* A power cycle: the nodes' boot count, and each drive's count 0 now at zero_offsets[i] (rad). */
static PyObject *hw_power_up(Hardware *self, PyObject *args)
{
    int boot;
    double z[SIM_JOINTS];
    if (!PyArg_ParseTuple(args, "i(ddd)", &boot, &z[0], &z[1], &z[2])) {
        return NULL;
    }
    self->rig.boot = (uint8_t)boot;
    for (int i = 0; i < SIM_JOINTS; i++) {
        self->rig.joints[i].cfg.zero_offset = z[i];
    }
    Py_RETURN_NONE;
}

static PyObject *hw_daq(Hardware *self, PyObject *unused)
{
    const struct daq_node *d = &self->rig.daq;
    return Py_BuildValue("(iiL)", d->state, d->heartbeat_counter, (long long)d->nmt_refused);
}

static PyObject *hw_daq_boot(Hardware *self, PyObject *unused)
{
    uint8_t states[2];
    return states_tuple(states, daq_boot(&self->rig.daq, states));
}

static PyObject *hw_daq_nmt(Hardware *self, PyObject *arg)
{
    long command = PyLong_AsLong(arg);
    if (command == -1 && PyErr_Occurred()) {
        return NULL;
    }
    uint8_t states[2];
    return states_tuple(states, daq_nmt(&self->rig.daq, (uint8_t)command, states));
}

static PyObject *hw_daq_next_heartbeat(Hardware *self, PyObject *unused)
{
    return PyLong_FromLong(daq_next_heartbeat_counter(&self->rig.daq));
}

/* --- the DAQ's noise and an external chain (a calibration fixture) ---------------------------------- */
static PyObject *hw_take_noise(Hardware *self, PyObject *unused)
{
    Py_ssize_t left = self->rows - self->row;
    PyObject *out = PyBytes_FromStringAndSize(
        left > 0 ? (const char *)((const double *)self->view.buf + 12 * self->row) : "",
        left > 0 ? left * 12 * (Py_ssize_t)sizeof(double) : 0);
    if (out != NULL) {
        drop_block(self);
    }
    return out;
}

static PyObject *hw_give_noise(Hardware *self, PyObject *block)
{
    if (use_block(self, block) != 0) {
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyObject *hw_set_external(Hardware *self, PyObject *fn)
{
    if (fn == Py_None) {
        Py_CLEAR(self->external);
        self->rig.io.external_daq = NULL;
    } else {
        Py_INCREF(fn);
        Py_XSETREF(self->external, fn);
        self->rig.io.external_daq = external_daq;
    }
    Py_RETURN_NONE;
}

static PyObject *get_syncs(Hardware *self, void *closure)
{
    return PyLong_FromLongLong(self->rig.syncs);
}

static PyObject *get_last_counter(Hardware *self, void *closure)
{
    if (self->rig.last_counter < 0) {
        Py_RETURN_NONE;
    }
    return PyLong_FromLong(self->rig.last_counter);
}

static PyObject *get_version(Hardware *self, void *closure)
{
    return PyLong_FromUnsignedLongLong(self->rig.plant.version);
}

static PyObject *get_held(Hardware *self, void *closure)
{
    return PyBool_FromLong(self->rig.held);
}

static PyGetSetDef hw_getset[] = {
    {"syncs", (getter)get_syncs, NULL, "SYNCs handled: simulated time is syncs x period", NULL},
    {"last_counter", (getter)get_last_counter, NULL, "the last SYNC's counter, None before the first", NULL},
    {"held", (getter)get_held, NULL, "True while a brake holds the arm", NULL},
    {"version", (getter)get_version, NULL, "changes whenever the plant's state does", NULL},
    {NULL},
};

static PyMethodDef hw_methods[] = {
    {"handle", (PyCFunction)(void (*)(void))hw_handle, METH_FASTCALL,
     "handle(frame_id, data): SYNC -> answers, TORQUE_CMD -> fresh, else None"},
    {"state", (PyCFunction)hw_state, METH_NOARGS, "(t, the plant's 23-double state as bytes)"},
    {"plant_info", (PyCFunction)hw_plant_info, METH_NOARGS, "(t, steps, q1, dq1)"},
    {"plant_step", (PyCFunction)hw_plant_step, METH_VARARGS, "plant_step(tau1, tau2, tau3, dt)"},
    {"plant_reset", (PyCFunction)hw_plant_reset, METH_VARARGS, "plant_reset(q1, dq1, t)"},
    {"plant_set_time", (PyCFunction)hw_plant_set_time, METH_O, "plant_set_time(t)"},
    {"joint", (PyCFunction)hw_joint, METH_O, "joint(i) -> its state and counters"},
    {"joint_boot", (PyCFunction)hw_joint_boot, METH_O, "joint_boot(i) -> states to announce"},
    {"joint_nmt", (PyCFunction)hw_joint_nmt, METH_VARARGS, "joint_nmt(i, command) -> states"},
    {"joint_command", (PyCFunction)hw_joint_command, METH_VARARGS, "joint_command(i, torque, fresh)"},
    {"joint_trip", (PyCFunction)hw_joint_trip, METH_VARARGS, "joint_trip(i, code)"},
    {"joint_tick", (PyCFunction)hw_joint_tick, METH_O, "joint_tick(i) -> tripped now"},
    {"joint_counts", (PyCFunction)hw_joint_counts, METH_VARARGS, "joint_counts(i, q) -> count"},
    {"joint_next_heartbeat", (PyCFunction)hw_joint_next_heartbeat, METH_O, "the next HEARTBEAT.counter"},
    {"set_disturbance_origin", (PyCFunction)hw_set_disturbance_origin, METH_O, "tau_d timed from t (s)"},
    {"power_up", (PyCFunction)hw_power_up, METH_VARARGS, "power_up(boot, (zero_1, zero_2, zero_3))"},
    {"daq", (PyCFunction)hw_daq, METH_NOARGS, "(state, heartbeat_counter, nmt_refused)"},
    {"daq_boot", (PyCFunction)hw_daq_boot, METH_NOARGS, "states to announce"},
    {"daq_nmt", (PyCFunction)hw_daq_nmt, METH_O, "daq_nmt(command) -> states"},
    {"daq_next_heartbeat", (PyCFunction)hw_daq_next_heartbeat, METH_NOARGS, "the next HEARTBEAT.counter"},
    {"take_noise", (PyCFunction)hw_take_noise, METH_NOARGS, "the unused noise rows as float64 bytes"},
    {"give_noise", (PyCFunction)hw_give_noise, METH_O, "use this float64 block before drawing again"},
    {"set_external", (PyCFunction)hw_set_external, METH_O, "a chain (wrench -> codes, flags) or None"},
    {NULL},
};

static PyTypeObject HardwareType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "sim_backend._csim.Hardware",
    .tp_doc = "Hardware(parameters, draw_noise): the compiled simulated rig (nodes, plant, SYNC cycle)",
    .tp_basicsize = sizeof(Hardware),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)hw_init,
    .tp_dealloc = (destructor)hw_dealloc,
    .tp_methods = hw_methods,
    .tp_getset = hw_getset,
};

static struct PyModuleDef csim_module = {
    PyModuleDef_HEAD_INIT, "sim_backend._csim",
    "The compiled simulated rig: reference firmware of the nodes (C) and the true plant on the rule.", -1,
    NULL,
};

PyMODINIT_FUNC PyInit__csim(void)
{
    if (PyType_Ready(&HardwareType) < 0) {
        return NULL;
    }
    PyObject *m = PyModule_Create(&csim_module);
    if (m == NULL) {
        return NULL;
    }
    ReachError = PyErr_NewException("sim_backend._csim.ReachError", NULL, NULL);
    if (ReachError == NULL || PyModule_AddObjectRef(m, "ReachError", ReachError) < 0 ||
        PyModule_AddObjectRef(m, "Hardware", (PyObject *)&HardwareType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
