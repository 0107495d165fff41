/* rig._chal: the HAL's fresh-frame path and per-cycle numerics in C, into preallocated doubles.
 *
 * The Python reference stays rig/hal/driver.py (the cycle loop, the state), rig/devices/encoder.py (unwrap,
 * angle) and rig/devices/daq.py (counts -> forces -> wrench, saturation); rig/hal/compiled.py builds a Hal
 * from what the HAL's Layout and the catalogue already know, or declines and says why.
 *
 *   Hal(slots, joints, daq_slots, daq, not_saturated)
 *   begin(counter)   a new cycle: nothing taken yet, `counter` is the SYNC's
 *   take(fid, data)  True: a fresh frame of this cycle for an expected slot, decoded and kept;
 *                    False: anything else (another counter, a second one, a wrong length, another id),
 *                    which the Python _dispatch then counts exactly as it always has
 *   finish()         (q, counts, daq, changed): the cycle's joint arrays, the DAQ reading as (counts,
 *                    forces, wrench, saturated, valid) or None when a DAQ frame is missing, and the mask
 *                    of joints whose status bits differ from the last ones reported
 *   status()         each joint's last (enabled, brake, fault, watchdog)
 *   reset()          forget the encoders' last counts (activate)
 *   torque(t, counter) the TORQUE_CMD payload for torques t (a tuple or list of floats, or a contiguous
 *                    1-D float64 array, one per drive) and
 *                    the SYNC counter it answers, as bytes; `clamped` is then the mask of the drives
 *                    whose command was saturated. None, with nothing changed, for anything else (not
 *                    floats, a non-finite one, a value the generated encoder would refuse): the Python
 *                    reference (Rig.write, MotorDriver.command, the generated encoder) then runs and
 *                    raises exactly as it always has
 *
 *   Maker(cls)       the python-can messages of the host's sends and the simulated rig's answers, made as
 *                    rig/transport/message.py makes them (see the section below)
 *
 * The frame layout is not declared here: each slot arrives as its length, its counter field and a list
 * of (start bit, length, signed, where) fields read from the DBC; the TORQUE_CMD's command fields arrive
 * likewise, with each drive's quantum and limit. Every expression is the reference's, in
 * its order (compiled with -ffp-contract=off), so the results are bit for bit the same.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>

#include <math.h>
#include <stdint.h>
#include <string.h>

#define MAX_SLOTS 16
#define MAX_JOINTS 8
#define MAX_FIELDS 16
#define N_CH 6
/* Where take() puts a field: joint i's count and status bits at JOINT_STRIDE * i + 0..4, the DAQ's
 * channel codes at DAQ_BASE + k and its saturation flags at DAQ_BASE + N_CH + k (k = 0..5). */
#define JOINT_STRIDE 5
#define DAQ_BASE (JOINT_STRIDE * MAX_JOINTS)
#define N_RAW (DAQ_BASE + 2 * N_CH)

typedef struct {
    int start, length, is_signed, dest;
} Field;

typedef struct {
    long fid;
    int length; /* bytes */
    Field counter;
    int n_fields;
    Field fields[MAX_FIELDS];
} Slot;

typedef struct {
    int slot;
    int64_t mod, half; /* 2^bits, 2^(bits-1): the wire count's width */
    int64_t sign;
    double rad_per_count, zero_offset;
    int has_last;
    int64_t last, value; /* Unwrapper._last, ._value */
    int status[4];       /* enabled, brake, fault, watchdog as last reported */
    int reported;
} Joint;

/* One drive's torque slot of TORQUE_CMD: MotorDriver.command (quantum, limit), then the generated encoder
 * of the signal (its DBC scale, its range widened by cantools' strict tolerance, its bits). */
typedef struct {
    int start, length, is_signed;
    double scale, lo, hi; /* the signal: raw = round(value / scale), value in [lo, hi] */
    double quantum;       /* MotorDriver.scale: N.m per code */
    double raw_limit;     /* MotorDriver._raw_limit (an integer, exact in a double) */
} Command;

typedef struct {
    PyObject_HEAD
    int n_slots, n_joints, n_daq;
    Slot slots[MAX_SLOTS];
    Joint joints[MAX_JOINTS];
    int daq_slots[MAX_SLOTS];
    unsigned got, daq_mask;
    long counter;
    int64_t raw[N_RAW];
    double q[MAX_JOINTS];      /* held when a joint's frame is missing (NaN before its first) */
    int64_t counts[MAX_JOINTS];
    double newton_per_count, zero[N_CH], matrix[N_CH * N_CH], bias[N_CH];
    int64_t min_count, max_count;
    PyObject *not_saturated; /* the reference's shared all-False array */
    int n_cmd, cmd_bytes;     /* drives in TORQUE_CMD (0: torque() declines), its length */
    Command cmd[MAX_JOINTS];
    Field cmd_counter;
    int clamped; /* the drives saturated by the last torque() that gave bytes */
} HalObject;

static PyObject *np_frombuffer, *dt_f8, *dt_i8, *dt_bool;

/* ---- reading the constructor's sequences ------------------------------------------------------------ */

static PyObject *items(PyObject *seq, Py_ssize_t min, Py_ssize_t max, const char *what, Py_ssize_t *n) {
    PyObject *fast = PySequence_Fast(seq, what);
    if (!fast) return NULL;
    *n = PySequence_Fast_GET_SIZE(fast);
    if (*n < min || *n > max) {
        PyErr_Format(PyExc_ValueError, "Hal: %s: %zd entries, expected %zd to %zd", what, *n, min, max);
        Py_DECREF(fast);
        return NULL;
    }
    return fast;
}

static int read_long(PyObject *o, long *out) {
    *out = PyLong_AsLong(o);
    return (*out == -1 && PyErr_Occurred()) ? -1 : 0;
}

static int read_double(PyObject *o, double *out) {
    *out = PyFloat_AsDouble(o);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int read_doubles(PyObject *seq, double *out, Py_ssize_t n, const char *what) {
    Py_ssize_t got;
    PyObject *fast = items(seq, n, n, what, &got);
    if (!fast) return -1;
    for (Py_ssize_t i = 0; i < n; i++)
        if (read_double(PySequence_Fast_GET_ITEM(fast, i), out + i) < 0) {
            Py_DECREF(fast);
            return -1;
        }
    Py_DECREF(fast);
    return 0;
}

/* (start, length, signed, dest) of a field inside a frame of `bytes` bytes */
static int read_field(PyObject *o, Field *f, int bytes) {
    Py_ssize_t n;
    PyObject *fast = items(o, 4, 4, "field (start, length, signed, dest)", &n);
    if (!fast) return -1;
    long v[4];
    for (int i = 0; i < 4; i++)
        if (read_long(PySequence_Fast_GET_ITEM(fast, i), v + i) < 0) {
            Py_DECREF(fast);
            return -1;
        }
    Py_DECREF(fast);
    if (v[0] < 0 || v[1] < 1 || v[1] > 62 || v[0] + v[1] > 8 * bytes || v[3] < -1 || v[3] >= N_RAW) {
        PyErr_Format(PyExc_ValueError, "Hal: field start %ld length %ld dest %ld does not fit a %d-byte frame",
                     v[0], v[1], v[3], bytes);
        return -1;
    }
    f->start = (int)v[0];
    f->length = (int)v[1];
    f->is_signed = v[2] != 0;
    f->dest = (int)v[3];
    return 0;
}

/* (fid, length, counter field, [fields]) */
static int read_slot(PyObject *o, Slot *s) {
    Py_ssize_t n;
    PyObject *fast = items(o, 4, 4, "slot (fid, length, counter, fields)", &n);
    if (!fast) return -1;
    PyObject **it = PySequence_Fast_ITEMS(fast);
    long length;
    int rc = -1;
    if (read_long(it[0], &s->fid) < 0 || read_long(it[1], &length) < 0) goto done;
    if (length < 1 || length > 8) {
        PyErr_Format(PyExc_ValueError, "Hal: frame 0x%lx: %ld bytes (1 to 8 modelled)", s->fid, length);
        goto done;
    }
    s->length = (int)length;
    if (read_field(it[2], &s->counter, s->length) < 0) goto done;
    Py_ssize_t nf;
    PyObject *fields = items(it[3], 0, MAX_FIELDS, "fields", &nf);
    if (!fields) goto done;
    s->n_fields = (int)nf;
    for (Py_ssize_t i = 0; i < nf; i++)
        if (read_field(PySequence_Fast_GET_ITEM(fields, i), s->fields + i, s->length) < 0) {
            Py_DECREF(fields);
            goto done;
        }
    Py_DECREF(fields);
    rc = 0;
done:
    Py_DECREF(fast);
    return rc;
}

/* (slot, bits, sign, rad_per_count, zero_offset) */
static int read_joint(PyObject *o, Joint *j, int n_slots) {
    Py_ssize_t n;
    PyObject *fast = items(o, 5, 5, "joint (slot, bits, sign, rad_per_count, zero_offset)", &n);
    if (!fast) return -1;
    PyObject **it = PySequence_Fast_ITEMS(fast);
    long slot, bits, sign;
    int rc = -1;
    if (read_long(it[0], &slot) < 0 || read_long(it[1], &bits) < 0 || read_long(it[2], &sign) < 0 ||
        read_double(it[3], &j->rad_per_count) < 0 || read_double(it[4], &j->zero_offset) < 0)
        goto done;
    if (slot < 0 || slot >= n_slots || bits < 2 || bits > 62 || (sign != 1 && sign != -1)) {
        PyErr_Format(PyExc_ValueError, "Hal: joint slot %ld bits %ld sign %ld not modelled", slot, bits, sign);
        goto done;
    }
    j->slot = (int)slot;
    j->mod = (int64_t)1 << bits;
    j->half = (int64_t)1 << (bits - 1);
    j->sign = sign;
    rc = 0;
done:
    Py_DECREF(fast);
    return rc;
}

/* (newton_per_count, zero_offsets[6], matrix[36] row by row, bias[6], min_count, max_count) */
static int read_daq(PyObject *o, HalObject *h) {
    Py_ssize_t n;
    PyObject *fast = items(o, 6, 6, "daq (newton_per_count, zero_offsets, matrix, bias, min, max)", &n);
    if (!fast) return -1;
    PyObject **it = PySequence_Fast_ITEMS(fast);
    long lo, hi;
    int rc = read_double(it[0], &h->newton_per_count) < 0 || read_doubles(it[1], h->zero, N_CH, "zero_offsets") < 0 ||
                     read_doubles(it[2], h->matrix, N_CH * N_CH, "matrix") < 0 ||
                     read_doubles(it[3], h->bias, N_CH, "bias") < 0 || read_long(it[4], &lo) < 0 ||
                     read_long(it[5], &hi) < 0
                 ? -1
                 : 0;
    Py_DECREF(fast);
    h->min_count = lo;
    h->max_count = hi;
    return rc;
}

/* (start, length, signed, scale, lo, hi, quantum, raw_limit) of one drive's torque slot */
static int read_command(PyObject *o, Command *c, int bytes) {
    Py_ssize_t n;
    PyObject *fast = items(o, 8, 8, "command (start, length, signed, scale, lo, hi, quantum, raw_limit)", &n);
    if (!fast) return -1;
    PyObject **it = PySequence_Fast_ITEMS(fast);
    long start, length, is_signed;
    int rc = -1;
    if (read_long(it[0], &start) < 0 || read_long(it[1], &length) < 0 || read_long(it[2], &is_signed) < 0 ||
        read_double(it[3], &c->scale) < 0 || read_double(it[4], &c->lo) < 0 || read_double(it[5], &c->hi) < 0 ||
        read_double(it[6], &c->quantum) < 0 || read_double(it[7], &c->raw_limit) < 0)
        goto done;
    /* 53 bits: every raw value of the field is exact in a double, so the range test below is exact */
    if (start < 0 || length < 2 || length > 53 || start + length > 8 * bytes || !(c->scale > 0) ||
        !(c->quantum > 0) || !(c->raw_limit >= 0 && c->raw_limit < 9007199254740992.0) ||
        c->raw_limit != floor(c->raw_limit)) {
        PyErr_Format(PyExc_ValueError, "Hal: a torque slot at bit %ld, %ld bits, is not modelled", start, length);
        goto done;
    }
    c->start = (int)start;
    c->length = (int)length;
    c->is_signed = is_signed != 0;
    rc = 0;
done:
    Py_DECREF(fast);
    return rc;
}

/* (length, counter field, [command per drive]) of TORQUE_CMD, or None: torque() declines everything */
static int read_torque(PyObject *o, HalObject *h) {
    h->n_cmd = 0;
    if (o == Py_None) return 0;
    Py_ssize_t n;
    PyObject *fast = items(o, 3, 3, "torque (length, counter, commands)", &n);
    if (!fast) return -1;
    PyObject **it = PySequence_Fast_ITEMS(fast);
    long length;
    int rc = -1;
    if (read_long(it[0], &length) < 0) goto done;
    if (length < 1 || length > 8) {
        PyErr_Format(PyExc_ValueError, "Hal: TORQUE_CMD of %ld bytes (1 to 8 modelled)", length);
        goto done;
    }
    h->cmd_bytes = (int)length;
    if (read_field(it[1], &h->cmd_counter, h->cmd_bytes) < 0) goto done;
    Py_ssize_t nc;
    PyObject *cmds = items(it[2], 1, MAX_JOINTS, "commands", &nc);
    if (!cmds) goto done;
    for (Py_ssize_t i = 0; i < nc; i++)
        if (read_command(PySequence_Fast_GET_ITEM(cmds, i), h->cmd + i, h->cmd_bytes) < 0) {
            Py_DECREF(cmds);
            goto done;
        }
    Py_DECREF(cmds);
    h->n_cmd = (int)nc;
    rc = 0;
done:
    Py_DECREF(fast);
    return rc;
}

static int Hal_init(HalObject *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"slots", "joints", "daq_slots", "daq", "not_saturated", "torque", NULL};
    PyObject *slots, *joints, *daq_slots, *daq, *not_sat, *torque = Py_None;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOOOO|O", kwlist, &slots, &joints, &daq_slots, &daq, &not_sat,
                                     &torque))
        return -1;
    Py_ssize_t n;
    PyObject *fast = items(slots, 1, MAX_SLOTS, "slots", &n);
    if (!fast) return -1;
    self->n_slots = (int)n;
    for (Py_ssize_t i = 0; i < n; i++)
        if (read_slot(PySequence_Fast_GET_ITEM(fast, i), self->slots + i) < 0) {
            Py_DECREF(fast);
            return -1;
        }
    Py_DECREF(fast);
    if (!(fast = items(joints, 0, MAX_JOINTS, "joints", &n))) return -1;
    self->n_joints = (int)n;
    for (Py_ssize_t i = 0; i < n; i++)
        if (read_joint(PySequence_Fast_GET_ITEM(fast, i), self->joints + i, self->n_slots) < 0) {
            Py_DECREF(fast);
            return -1;
        }
    Py_DECREF(fast);
    if (!(fast = items(daq_slots, 1, MAX_SLOTS, "daq_slots", &n))) return -1;
    self->n_daq = (int)n;
    self->daq_mask = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        long s;
        if (read_long(PySequence_Fast_GET_ITEM(fast, i), &s) < 0 || s < 0 || s >= self->n_slots) {
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "Hal: a DAQ slot index out of range");
            Py_DECREF(fast);
            return -1;
        }
        self->daq_slots[i] = (int)s;
        self->daq_mask |= 1u << s;
    }
    Py_DECREF(fast);
    if (read_daq(daq, self) < 0 || read_torque(torque, self) < 0) return -1;
    self->clamped = 0;
    Py_XSETREF(self->not_saturated, Py_NewRef(not_sat));
    for (int i = 0; i < MAX_JOINTS; i++) {
        self->q[i] = NAN;
        self->counts[i] = 0;
        self->joints[i].has_last = 0;
        self->joints[i].value = 0;
        self->joints[i].reported = 0;
    }
    memset(self->raw, 0, sizeof self->raw);
    self->got = 0;
    self->counter = -1;
    return 0;
}

static int Hal_traverse(HalObject *self, visitproc visit, void *arg) {
    Py_VISIT(self->not_saturated);
    return 0;
}

static int Hal_clear(HalObject *self) {
    Py_CLEAR(self->not_saturated);
    return 0;
}

static void Hal_dealloc(HalObject *self) {
    PyObject_GC_UnTrack(self);
    Hal_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* ---- per frame ---------------------------------------------------------------------------------------- */

/* A field of a little-endian payload, sign-extended when signed: the generated decoder's
 * ((raw ^ sign) - sign) on (v >> start) & mask. */
static inline int64_t field(uint64_t v, const Field *f) {
    uint64_t raw = (v >> f->start) & (((uint64_t)1 << f->length) - 1);
    if (!f->is_signed) return (int64_t)raw;
    uint64_t sign = (uint64_t)1 << (f->length - 1);
    return (int64_t)(raw ^ sign) - (int64_t)sign;
}

/* The id as the reference's `fid in pending` sees it (a set of ints: equal value, equal hash): an int,
 * anything with __index__, or an integral float. 0 for anything else (no error left set). */
static int frame_id(PyObject *o, long *fid) {
    int overflow;
    if (PyLong_Check(o)) {
        *fid = PyLong_AsLongAndOverflow(o, &overflow);
        return !overflow && !(*fid == -1 && PyErr_Occurred());
    }
    if (PyFloat_Check(o)) {
        double v = PyFloat_AS_DOUBLE(o);
        if (!(v == floor(v)) || fabs(v) > 1e15) return 0;
        *fid = (long)v;
        return 1;
    }
    PyObject *i = PyNumber_Index(o);
    if (!i) {
        PyErr_Clear();
        return 0;
    }
    *fid = PyLong_AsLongAndOverflow(i, &overflow);
    Py_DECREF(i);
    if (overflow || (*fid == -1 && PyErr_Occurred())) {
        PyErr_Clear();
        return 0;
    }
    return 1;
}

static PyObject *Hal_begin(HalObject *self, PyObject *arg) {
    long counter = PyLong_AsLong(arg);
    if (counter == -1 && PyErr_Occurred()) return NULL;
    self->counter = counter;
    self->got = 0;
    Py_RETURN_NONE;
}

static PyObject *Hal_take(HalObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "take(fid, data) takes 2 arguments");
        return NULL;
    }
    long fid;
    if (!frame_id(args[0], &fid)) Py_RETURN_FALSE; /* not one of our ids: _dispatch says what it is */
    int s = 0;
    while (s < self->n_slots && self->slots[s].fid != fid) s++;
    if (s == self->n_slots || (self->got >> s) & 1u) Py_RETURN_FALSE;
    const Slot *slot = self->slots + s;
    unsigned char buf[8];
    Py_ssize_t len;
    PyObject *data = args[1];
    if (PyBytes_CheckExact(data)) {
        len = PyBytes_GET_SIZE(data);
        if (len != slot->length) Py_RETURN_FALSE;
        memcpy(buf, PyBytes_AS_STRING(data), (size_t)len);
    } else { /* any bytes-like object, as struct.unpack takes it */
        Py_buffer view;
        if (PyObject_GetBuffer(data, &view, PyBUF_SIMPLE) < 0) {
            PyErr_Clear();
            Py_RETURN_FALSE;
        }
        len = view.len;
        if (len == slot->length) memcpy(buf, view.buf, (size_t)len);
        PyBuffer_Release(&view);
        if (len != slot->length) Py_RETURN_FALSE;
    }
    uint64_t v = 0;
    for (Py_ssize_t i = len - 1; i >= 0; i--) v = (v << 8) | buf[i];
    if (field(v, &slot->counter) != self->counter) Py_RETURN_FALSE;
    for (int i = 0; i < slot->n_fields; i++) {
        const Field *f = slot->fields + i;
        if (f->dest >= 0) self->raw[f->dest] = field(v, f);
    }
    self->got |= 1u << s;
    Py_RETURN_TRUE;
}

/* ---- per cycle ---------------------------------------------------------------------------------------- */

/* A read-only numpy array over a fresh bytes copy of n items: numpy.frombuffer(bytes, dtype). */
static PyObject *frozen(const void *src, Py_ssize_t size, PyObject *dtype) {
    PyObject *b = PyBytes_FromStringAndSize(src, size);
    if (!b) return NULL;
    PyObject *argv[2] = {b, dtype};
    PyObject *arr = PyObject_Vectorcall(np_frombuffer, argv, 2, NULL);
    Py_DECREF(b);
    return arr;
}

/* Unwrapper.update then JointEncoder.update's angle: sign * counts * rad_per_count + zero_offset. */
static void encoder_update(Joint *j, int64_t raw, int64_t *counts, double *q) {
    int64_t r = raw % j->mod;
    if (r < 0) r += j->mod; /* Python's % of a positive modulus */
    if (!j->has_last) {
        j->value = r >= j->half ? r - j->mod : r;
        j->has_last = 1;
    } else {
        int64_t delta = (r - j->last) % j->mod;
        if (delta < 0) delta += j->mod;
        if (delta >= j->half) delta -= j->mod;
        j->value += delta;
    }
    j->last = r;
    *counts = j->value;
    *q = (double)(j->sign * j->value) * j->rad_per_count + j->zero_offset;
}

/* ForceSensorDaq.convert: (counts, forces, wrench, saturated, valid) */
static PyObject *daq_reading(HalObject *h) {
    const int64_t *code = h->raw + DAQ_BASE, *flag = h->raw + DAQ_BASE + N_CH;
    int64_t lo = code[0], hi = code[0];
    int any_flag = 0;
    for (int k = 0; k < N_CH; k++) {
        if (code[k] < lo) lo = code[k];
        if (code[k] > hi) hi = code[k];
        any_flag |= flag[k] != 0;
    }
    double forces[N_CH], wrench[N_CH];
    for (int k = 0; k < N_CH; k++) forces[k] = (double)code[k] * h->newton_per_count - h->zero[k];
    for (int i = 0; i < N_CH; i++) { /* each row in index order, the bias last: the reference's order */
        const double *m = h->matrix + N_CH * i;
        double w = m[0] * forces[0];
        for (int j = 1; j < N_CH; j++) w = w + m[j] * forces[j];
        wrench[i] = w + h->bias[i];
    }
    PyObject *sat;
    int valid;
    if (h->min_count < lo && hi < h->max_count && !any_flag) {
        sat = Py_NewRef(h->not_saturated);
        valid = 1;
    } else {
        unsigned char s[N_CH];
        valid = 1;
        for (int k = 0; k < N_CH; k++) {
            s[k] = code[k] <= h->min_count || code[k] >= h->max_count || flag[k] != 0;
            if (s[k]) valid = 0;
        }
        sat = frozen(s, N_CH, dt_bool);
        if (!sat) return NULL;
    }
    PyObject *c = frozen(code, sizeof(int64_t) * N_CH, dt_i8);
    PyObject *f = c ? frozen(forces, sizeof forces, dt_f8) : NULL;
    PyObject *w = f ? frozen(wrench, sizeof wrench, dt_f8) : NULL;
    if (!w) {
        Py_XDECREF(c);
        Py_XDECREF(f);
        Py_DECREF(sat);
        return NULL;
    }
    PyObject *out = PyTuple_New(5);
    if (!out) {
        Py_DECREF(c);
        Py_DECREF(f);
        Py_DECREF(w);
        Py_DECREF(sat);
        return NULL;
    }
    PyTuple_SET_ITEM(out, 0, c);
    PyTuple_SET_ITEM(out, 1, f);
    PyTuple_SET_ITEM(out, 2, w);
    PyTuple_SET_ITEM(out, 3, sat);
    PyTuple_SET_ITEM(out, 4, PyBool_FromLong(valid));
    return out;
}

static PyObject *Hal_finish(HalObject *self, PyObject *unused) {
    long changed = 0;
    for (int i = 0; i < self->n_joints; i++) {
        Joint *j = self->joints + i;
        if (!((self->got >> j->slot) & 1u)) continue; /* missing: the last value is held */
        const int64_t *raw = self->raw + JOINT_STRIDE * i;
        encoder_update(j, raw[0], self->counts + i, self->q + i);
        int differs = !j->reported;
        for (int b = 0; b < 4; b++) {
            int bit = raw[1 + b] != 0;
            differs |= bit != j->status[b];
            j->status[b] = bit;
        }
        j->reported = 1;
        if (differs) changed |= 1L << i;
    }
    Py_ssize_t n = self->n_joints;
    PyObject *q = frozen(self->q, sizeof(double) * n, dt_f8);
    PyObject *counts = q ? frozen(self->counts, sizeof(int64_t) * n, dt_i8) : NULL;
    PyObject *daq = NULL;
    if (counts) daq = (self->got & self->daq_mask) == self->daq_mask ? daq_reading(self) : Py_NewRef(Py_None);
    PyObject *mask = daq ? PyLong_FromLong(changed) : NULL;
    if (!mask) {
        Py_XDECREF(q);
        Py_XDECREF(counts);
        Py_XDECREF(daq);
        return NULL;
    }
    PyObject *out = PyTuple_New(4);
    if (!out) {
        Py_DECREF(q);
        Py_DECREF(counts);
        Py_DECREF(daq);
        Py_DECREF(mask);
        return NULL;
    }
    PyTuple_SET_ITEM(out, 0, q);
    PyTuple_SET_ITEM(out, 1, counts);
    PyTuple_SET_ITEM(out, 2, daq);
    PyTuple_SET_ITEM(out, 3, mask);
    return out;
}

static PyObject *Hal_status(HalObject *self, PyObject *unused) {
    PyObject *out = PyTuple_New(self->n_joints);
    if (!out) return NULL;
    for (int i = 0; i < self->n_joints; i++) {
        const int *s = self->joints[i].status;
        PyObject *t = Py_BuildValue("(NNNN)", PyBool_FromLong(s[0]), PyBool_FromLong(s[1]), PyBool_FromLong(s[2]),
                                    PyBool_FromLong(s[3]));
        if (!t) {
            Py_DECREF(out);
            return NULL;
        }
        PyTuple_SET_ITEM(out, i, t);
    }
    return out;
}

static PyObject *Hal_reset(HalObject *self, PyObject *unused) {
    for (int i = 0; i < self->n_joints; i++) self->joints[i].has_last = 0;
    Py_RETURN_NONE;
}

/* ---- the command ------------------------------------------------------------------------------------- */

/* round() of a finite double as Python's round(float) gives it: to the nearest integer, ties to even
 * (nearbyint in the default rounding mode, which Python never changes). */
static inline double round_half_even(double x) { return nearbyint(x); }

/* The generated encoder's float field: value in [lo, hi] (cantools' strict tolerance), then
 * raw = round(value / scale) on the field's bits; 0 when the encoder would refuse the value. */
static inline int command_raw(const Command *c, double value, uint64_t *bits) {
    if (!(c->lo <= value && value <= c->hi)) return 0;
    double raw = round_half_even(value / c->scale);
    double top = ldexp(1.0, c->length - c->is_signed); /* 2^(length-1) signed, 2^length unsigned */
    if (!(raw < top && raw >= (c->is_signed ? -top : 0.0))) return 0; /* struct.pack would refuse it */
    uint64_t mask = ((uint64_t)1 << c->length) - 1;
    *bits |= ((uint64_t)(int64_t)raw & mask) << c->start;
    return 1;
}

/* Rig.write's command for the common case: each drive's MotorDriver.command(v) * scale (nearest code,
 * saturated at +-raw_limit, each saturation counted), the other slots 0, the counter; then the bytes the
 * generated TORQUE_CMD encoder packs. None for anything it does not take: the Python reference then runs. */
static PyObject *Hal_torque(HalObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "torque(torques, counter) takes 2 arguments");
        return NULL;
    }
    PyObject *seq = args[0];
    if (self->n_cmd == 0 || !PyLong_CheckExact(args[1])) Py_RETURN_NONE;
    double vals[MAX_JOINTS];
    if (PyTuple_CheckExact(seq) || PyList_CheckExact(seq)) { /* the supervisor's tuple of floats */
        if (PySequence_Fast_GET_SIZE(seq) != self->n_cmd) Py_RETURN_NONE;
        PyObject **item = PySequence_Fast_ITEMS(seq);
        for (int i = 0; i < self->n_cmd; i++) {
            if (!PyFloat_CheckExact(item[i])) Py_RETURN_NONE;
            vals[i] = PyFloat_AS_DOUBLE(item[i]);
        }
    } else { /* a contiguous 1-D float64 array of n (np.asarray(torques, dtype=float) gives its doubles) */
        Py_buffer view;
        if (PyObject_GetBuffer(seq, &view, PyBUF_ND | PyBUF_FORMAT) < 0) {
            PyErr_Clear();
            Py_RETURN_NONE;
        }
        int ok = view.ndim == 1 && view.shape && view.shape[0] == self->n_cmd && view.itemsize == 8 &&
                 view.format && strcmp(view.format, "d") == 0;
        if (ok) memcpy(vals, view.buf, (size_t)self->n_cmd * sizeof(double));
        PyBuffer_Release(&view);
        if (!ok) Py_RETURN_NONE;
    }
    uint64_t bits = 0;
    int clamped = 0;
    for (int i = 0; i < self->n_cmd; i++) {
        double v = vals[i];
        if (!isfinite(v)) Py_RETURN_NONE; /* refused, with every drive named, by the reference */
        const Command *c = self->cmd + i;
        double q = v / c->quantum;
        if (!isfinite(q)) Py_RETURN_NONE; /* round() raises OverflowError there */
        double raw = round_half_even(q);  /* MotorDriver.command: round(torque / scale) */
        if (fabs(raw) > c->raw_limit) {   /* ... saturated at the largest code within the limit */
            clamped |= 1 << i;
            raw = raw > 0 ? c->raw_limit : -c->raw_limit;
        }
        if (!command_raw(c, raw * c->quantum, &bits)) Py_RETURN_NONE; /* Rig.write: command * scale */
    }
    int overflow;
    long counter = PyLong_AsLongAndOverflow(args[1], &overflow);
    const Field *f = &self->cmd_counter;
    if (overflow || counter < 0 || (counter >> f->length) != 0) Py_RETURN_NONE; /* `not counter >> 4` */
    bits |= (uint64_t)counter << f->start;
    unsigned char buf[8];
    for (int b = 0; b < self->cmd_bytes; b++) buf[b] = (unsigned char)(bits >> (8 * b)); /* little-endian */
    PyObject *out = PyBytes_FromStringAndSize((const char *)buf, self->cmd_bytes);
    if (out) self->clamped = clamped;
    return out;
}

static PyMethodDef Hal_methods[] = {
    {"begin", (PyCFunction)Hal_begin, METH_O, "begin(counter): a new cycle, nothing taken yet"},
    {"take", (PyCFunction)(void (*)(void))Hal_take, METH_FASTCALL,
     "take(fid, data) -> bool: True for a fresh frame of this cycle's counter for a slot not yet taken"},
    {"finish", (PyCFunction)Hal_finish, METH_NOARGS,
     "finish() -> (q, counts, daq reading or None, changed status mask): the cycle's state"},
    {"status", (PyCFunction)Hal_status, METH_NOARGS, "status() -> per joint (enabled, brake, fault, watchdog)"},
    {"reset", (PyCFunction)Hal_reset, METH_NOARGS, "reset(): the next counts are read around zero (activate)"},
    {"torque", (PyCFunction)(void (*)(void))Hal_torque, METH_FASTCALL,
     "torque(torques, counter) -> bytes or None: the TORQUE_CMD payload, as the Python reference makes it"},
    {NULL, NULL, 0, NULL},
};

static PyMemberDef Hal_members[] = {
    {"clamped", T_INT, offsetof(HalObject, clamped), READONLY,
     "bit i set: drive i's command was saturated by the last torque() that gave bytes"},
    {NULL, 0, 0, 0, NULL},
};

static PyTypeObject HalType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rig._chal.Hal",
    .tp_basicsize = sizeof(HalObject),
    .tp_dealloc = (destructor)Hal_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_traverse = (traverseproc)Hal_traverse,
    .tp_clear = (inquiry)Hal_clear,
    .tp_doc = "The HAL's fresh state frames, encoders and DAQ conversion (rig/hal/driver.py, rig/devices)",
    .tp_methods = Hal_methods,
    .tp_members = Hal_members,
    .tp_init = (initproc)Hal_init,
    .tp_new = PyType_GenericNew,
};

/* ---- python-can messages ------------------------------------------------------------------------------
 *
 * Maker(cls, frame, fallback): makes cls instances (rig.transport.message.CheapCopyMessage, a can.Message
 * with python-can's __slots__) field by field as rig/transport/message.py frame() does, without its twelve
 * attribute stores a frame (~1 µs here; seven frames a lockstep cycle), and takes received messages as its
 * accept() does. Each slot is read and written at the offset its member descriptor gives; a class whose
 * fields are not such slots of one class is refused, and the Python reference runs.
 *
 *   one(frame_id, data, timestamp=0.0, channel=None, is_rx=True, is_fd=False)   frame()
 *   burst(frames, timestamp, channel)   [frame(fid, data, timestamp, channel) for fid, data in frames]
 *   accept(msg)                          accept(msg); `fallback` (the Python accept) for a non-can.Message
 */

static const char *const MSG_FIELDS[] = {
    "timestamp", "arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame", "channel",
    "data", "dlc", "is_fd", "is_rx", "bitrate_switch", "error_state_indicator",
};
enum { F_TS, F_ID, F_EXT, F_RTR, F_ERR, F_CH, F_DATA, F_DLC, F_FD, F_RX, F_BRS, F_ESI, F_COUNT };

typedef struct {
    PyObject_HEAD
    PyTypeObject *cls;
    PyTypeObject *base;     /* the class whose slots the offsets are (can.Message): accept() reads any of it */
    PyTypeObject *frame;    /* rig.transport.base.Frame, a tuple subclass */
    PyObject *fallback;     /* the Python accept(), for a received object that is not a `base` */
    Py_ssize_t at[F_COUNT]; /* byte offset of each field's slot in an instance */
} MakerObject;

static int Maker_init(MakerObject *self, PyObject *args, PyObject *kwds) {
    PyObject *cls, *frame, *fallback;
    static char *kwlist[] = {"cls", "frame", "fallback", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O!O!O:Maker", kwlist, &PyType_Type, &cls, &PyType_Type,
                                     &frame, &fallback))
        return -1;
    PyTypeObject *type = (PyTypeObject *)cls, *base = NULL;
    if (!PyType_IsSubtype((PyTypeObject *)frame, &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "Maker: frame must be a tuple subclass (a NamedTuple)");
        return -1;
    }
    for (int i = 0; i < F_COUNT; i++) {
        PyObject *d = PyObject_GetAttrString(cls, MSG_FIELDS[i]);
        if (!d) return -1;
        int ok = Py_IS_TYPE(d, &PyMemberDescr_Type);
        PyMemberDef *m = ok ? ((PyMemberDescrObject *)d)->d_member : NULL;
        ok = ok && m->type == T_OBJECT_EX && !(m->flags & READONLY) &&
             PyType_IsSubtype(type, PyDescr_TYPE(d)) && m->offset > 0 &&
             (size_t)m->offset + sizeof(PyObject *) <= (size_t)type->tp_basicsize;
        Py_ssize_t at = ok ? m->offset : 0;
        PyTypeObject *owner = ok ? PyDescr_TYPE(d) : NULL;
        Py_DECREF(d);
        if (ok && base && owner != base) ok = 0; /* every field a slot of one class */
        base = owner;
        if (!ok) {
            PyErr_Format(PyExc_TypeError, "Maker: %s.%s is not a plain __slots__ field", type->tp_name,
                         MSG_FIELDS[i]);
            return -1;
        }
        self->at[i] = at;
    }
    Py_XSETREF(self->cls, (PyTypeObject *)Py_NewRef(cls));
    Py_XSETREF(self->base, (PyTypeObject *)Py_NewRef((PyObject *)base));
    Py_XSETREF(self->frame, (PyTypeObject *)Py_NewRef(frame));
    Py_XSETREF(self->fallback, Py_NewRef(fallback));
    return 0;
}

static void Maker_dealloc(MakerObject *self) {
    PyObject_GC_UnTrack(self);
    Py_CLEAR(self->cls);
    Py_CLEAR(self->base);
    Py_CLEAR(self->frame);
    Py_CLEAR(self->fallback);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Maker_traverse(MakerObject *self, visitproc visit, void *arg) {
    Py_VISIT(self->cls);
    Py_VISIT(self->base);
    Py_VISIT(self->frame);
    Py_VISIT(self->fallback); /* a function: its globals reach this Maker through the module */
    return 0;
}

static int Maker_clear(MakerObject *self) {
    Py_CLEAR(self->cls);
    Py_CLEAR(self->base);
    Py_CLEAR(self->frame);
    Py_CLEAR(self->fallback);
    return 0;
}

/* Store v (a new reference) in field f of m, dropping what was there. */
static inline void put_field(MakerObject *self, PyObject *m, int f, PyObject *v) {
    PyObject **slot = (PyObject **)((char *)m + self->at[f]);
    PyObject *old = *slot;
    *slot = v;
    Py_XDECREF(old);
}

/* frame(): a new message, or NULL with an exception set (bytearray(data) refusing data, no memory). */
static PyObject *make_message(MakerObject *self, PyObject *fid, PyObject *data, PyObject *ts, PyObject *ch,
                              PyObject *is_rx, PyObject *is_fd) {
    if (!self->cls) {
        PyErr_SetString(PyExc_RuntimeError, "Maker: not initialised");
        return NULL;
    }
    PyObject *payload = PyByteArray_FromObject(data); /* bytearray(data), as the reference */
    if (!payload) return NULL;
    PyObject *dlc = PyLong_FromSsize_t(PyByteArray_GET_SIZE(payload));
    PyObject *m = dlc ? self->cls->tp_alloc(self->cls, 0) : NULL;
    if (!m) {
        Py_DECREF(payload);
        Py_XDECREF(dlc);
        return NULL;
    }
    put_field(self, m, F_TS, Py_NewRef(ts));
    put_field(self, m, F_ID, Py_NewRef(fid));
    put_field(self, m, F_EXT, Py_NewRef(Py_False));
    put_field(self, m, F_RTR, Py_NewRef(Py_False));
    put_field(self, m, F_ERR, Py_NewRef(Py_False));
    put_field(self, m, F_CH, Py_NewRef(ch));
    put_field(self, m, F_DATA, payload);
    put_field(self, m, F_DLC, dlc);
    put_field(self, m, F_FD, Py_NewRef(is_fd));
    put_field(self, m, F_RX, Py_NewRef(is_rx));
    put_field(self, m, F_BRS, Py_NewRef(Py_False));
    put_field(self, m, F_ESI, Py_NewRef(Py_False));
    return m;
}

static PyObject *Maker_one(MakerObject *self, PyObject *const *args, Py_ssize_t n) {
    if (n < 2 || n > 6) {
        PyErr_Format(PyExc_TypeError, "one() takes 2 to 6 positional arguments (%zd given)", n);
        return NULL;
    }
    PyObject *ts = NULL, *zero = NULL;
    if (n > 2) {
        ts = args[2];
    } else {
        zero = ts = PyFloat_FromDouble(0.0);
        if (!ts) return NULL;
    }
    PyObject *m = make_message(self, args[0], args[1], ts, n > 3 ? args[3] : Py_None, n > 4 ? args[4] : Py_True,
                               n > 5 ? args[5] : Py_False);
    Py_XDECREF(zero);
    return m;
}

static PyObject *Maker_burst(MakerObject *self, PyObject *const *args, Py_ssize_t n) {
    if (n != 3) {
        PyErr_Format(PyExc_TypeError, "burst() takes 3 positional arguments (%zd given)", n);
        return NULL;
    }
    PyObject *seq = PySequence_Fast(args[0], "burst(): frames must be a sequence of (frame id, data)");
    if (!seq) return NULL;
    Py_ssize_t count = PySequence_Fast_GET_SIZE(seq);
    PyObject *out = PyList_New(count);
    for (Py_ssize_t i = 0; out && i < count; i++) {
        /* any pair unpacks, as `for frame_id, data in frames` does: TypeError for what is not iterable,
         * ValueError for the wrong count */
        PyObject *pair = PySequence_Fast(PySequence_Fast_GET_ITEM(seq, i), "burst(): a frame is not a pair");
        if (pair && PySequence_Fast_GET_SIZE(pair) != 2) {
            PyErr_Format(PyExc_ValueError, "burst(): frame %zd is not a (frame id, data) pair", i);
            Py_CLEAR(pair);
        }
        PyObject *m = pair ? make_message(self, PySequence_Fast_GET_ITEM(pair, 0),
                                          PySequence_Fast_GET_ITEM(pair, 1), args[1], args[2], Py_True,
                                          Py_False)
                           : NULL;
        Py_XDECREF(pair);
        if (!m) {
            Py_CLEAR(out);
            break;
        }
        PyList_SET_ITEM(out, i, m);
    }
    Py_DECREF(seq);
    return out;
}

/* The slot of field f of m (a `base` instance); NULL only if never set, as a missing attribute. */
static inline PyObject *get_field(MakerObject *self, PyObject *m, int f) {
    return *(PyObject **)((char *)m + self->at[f]);
}

/* accept(msg): is_rx = True; a data frame with an 11-bit id -> Frame(id, bytes(data), timestamp), else
 * None. The reference is rig/transport/message.py accept(), which also takes what is not a can.Message. */
static PyObject *Maker_accept(MakerObject *self, PyObject *msg) {
    if (!self->base) {
        PyErr_SetString(PyExc_RuntimeError, "Maker: not initialised");
        return NULL;
    }
    if (!PyObject_TypeCheck(msg, self->base)) return PyObject_CallOneArg(self->fallback, msg);
    put_field(self, msg, F_RX, Py_NewRef(Py_True));
    static const int flags[] = {F_ERR, F_RTR, F_EXT}; /* the reference's `or`, in its order */
    for (int i = 0; i < 3; i++) {
        PyObject *v = get_field(self, msg, flags[i]);
        if (!v) return PyObject_CallOneArg(self->fallback, msg); /* unset: let Python raise as it would */
        int truth = PyObject_IsTrue(v);
        if (truth < 0) return NULL;
        if (truth) Py_RETURN_NONE;
    }
    PyObject *fid = get_field(self, msg, F_ID), *data = get_field(self, msg, F_DATA),
             *ts = get_field(self, msg, F_TS);
    if (!fid || !data || !ts) return PyObject_CallOneArg(self->fallback, msg);
    PyObject *payload = PyBytes_FromObject(data); /* bytes(msg.data) */
    if (!payload) return NULL;
    PyObject *out = self->frame->tp_alloc(self->frame, 3);
    if (!out) {
        Py_DECREF(payload);
        return NULL;
    }
    PyTuple_SET_ITEM(out, 0, Py_NewRef(fid));
    PyTuple_SET_ITEM(out, 1, payload);
    PyTuple_SET_ITEM(out, 2, Py_NewRef(ts));
    return out;
}

static PyMethodDef Maker_methods[] = {
    {"accept", (PyCFunction)Maker_accept, METH_O,
     "accept(msg) -> Frame or None: marks it received; the Frame of a data frame with an 11-bit id"},
    {"one", (PyCFunction)(void (*)(void))Maker_one, METH_FASTCALL,
     "one(frame_id, data, timestamp=0.0, channel=None, is_rx=True, is_fd=False): as message.frame()"},
    {"burst", (PyCFunction)(void (*)(void))Maker_burst, METH_FASTCALL,
     "burst(frames, timestamp, channel) -> [frame(fid, data, timestamp, channel) for fid, data in frames]"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject MakerType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rig._chal.Maker",
    .tp_basicsize = sizeof(MakerObject),
    .tp_dealloc = (destructor)Maker_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_traverse = (traverseproc)Maker_traverse,
    .tp_clear = (inquiry)Maker_clear,
    .tp_doc = "Makes python-can messages of one class, and Frames of received ones, as rig/transport/message.py",
    .tp_methods = Maker_methods,
    .tp_init = (initproc)Maker_init,
    .tp_new = PyType_GenericNew,
};

/* ---- module ------------------------------------------------------------------------------------------- */

static struct PyModuleDef chal_module = {
    PyModuleDef_HEAD_INIT, "rig._chal",
    "The HAL's host data path in C (the Python reference: rig.hal.driver, rig.devices).",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__chal(void) {
    PyObject *numpy = PyImport_ImportModule("numpy");
    if (!numpy) return NULL;
    np_frombuffer = PyObject_GetAttrString(numpy, "frombuffer");
    PyObject *dtype = np_frombuffer ? PyObject_GetAttrString(numpy, "dtype") : NULL;
    Py_DECREF(numpy);
    if (!dtype) return NULL;
    dt_f8 = PyObject_CallFunction(dtype, "s", "f8");
    dt_i8 = dt_f8 ? PyObject_CallFunction(dtype, "s", "i8") : NULL;
    dt_bool = dt_i8 ? PyObject_CallFunction(dtype, "s", "?") : NULL;
    Py_DECREF(dtype);
    if (!dt_bool || PyType_Ready(&HalType) < 0 || PyType_Ready(&MakerType) < 0) return NULL;
    PyObject *mod = PyModule_Create(&chal_module);
    if (!mod) return NULL;
    if (PyModule_AddObjectRef(mod, "Hal", (PyObject *)&HalType) < 0 ||
        PyModule_AddObjectRef(mod, "Maker", (PyObject *)&MakerType) < 0 ||
        PyModule_AddIntConstant(mod, "JOINT_STRIDE", JOINT_STRIDE) < 0 ||
        PyModule_AddIntConstant(mod, "DAQ_BASE", DAQ_BASE) < 0 ||
        PyModule_AddIntConstant(mod, "MAX_JOINTS", MAX_JOINTS) < 0 ||
        PyModule_AddIntConstant(mod, "MAX_FIELDS", MAX_FIELDS) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
