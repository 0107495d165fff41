/* rig._ctext: the run folder's text, byte for byte what the Python reference writes, at a fraction of its cost.
 *
 *   csv_body(data[, int_cols])   samples.csv's rows from a 2-D float64 buffer: each number as Python's
 *                    repr(float), "," between, "\n" after each row; the first int_cols columns (the cycle
 *                    counter) as integers where the value is one (rig/runlog/export.py write_csv is the
 *                    reference)
 *   Trace(fd, parts) the bus trace's candump -L lines (rig/experiment/trace.py BusTrace is the reference):
 *                    calling it with a can.Message appends that frame's line to a buffer, commit()
 *                    hands the buffer to the kernel in one write(2)
 *   store_row(...)   one row of the binary sample record into its mapping (rig/runlog/record.py)
 *
 * Both numbers are formatted here without CPython's dtoa (its bignum arithmetic is most of repr's cost)
 * where exact 128-bit integer arithmetic covers the value, and by PyOS_double_to_string, exactly as Python
 * does, everywhere else:
 *
 *   repr(x), shortest exact (float_repr: PyOS_double_to_string(x, 'r', 0, Py_DTSF_ADD_DOT_0, NULL)):
 *     for 1e-14 <= |x| < 1e16. x = m 2^e; V = x 10^k as a fraction with denominator 2^sh, scaled so that
 *     V has 17-19 integer digits; the doubles' rounding interval around x, scaled alike, gives the
 *     integers [L, H] that read back as x. The fewest digits are the largest j for which a multiple of
 *     10^j lies in [L, H]; of those, the one nearest V (ties to the even digit, as dtoa). Printed in
 *     fixed notation for decimal exponents -4 <= p < 16, else d.ddde+XX, as float_repr.
 *   f"{t:.6f}", correctly rounded (PyOS_double_to_string(t, 'f', 6, 0, NULL)): for |t| < 2^53,
 *     round(m 10^6 / 2^-e) half to even, in 128-bit integers.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#if defined(__SIZEOF_INT128__)
#define HAVE_U128 1
typedef unsigned __int128 u128;
#else
#define HAVE_U128 0
#endif

/* ---- numbers ------------------------------------------------------------------------------------------ */

static uint64_t POW10[20]; /* 10^0 .. 10^19 */

static const char PAIRS[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/* The digits of v (no sign, no leading zeros; "0" for 0) at out; returns their count. Two at a time:
 * the division chain is most of the cost of printing 17 digits. */
static int put_u64(char *out, uint64_t v) {
    int n = 1;
    while (n < 20 && v >= POW10[n]) n++;
    char *p = out + n;
    while (v >= 100) {
        unsigned d = (unsigned)(v % 100);
        v /= 100;
        p -= 2;
        memcpy(p, PAIRS + 2 * d, 2);
    }
    if (v >= 10) {
        p -= 2;
        memcpy(p, PAIRS + 2 * v, 2);
    } else {
        *--p = (char)('0' + v);
    }
    return n;
}

/* What PyOS_double_to_string gives, copied to out; the length, or -1 with MemoryError set. */
static int put_python(char *out, double x, char code, int precision, int flags) {
    char *s = PyOS_double_to_string(x, code, precision, flags, NULL);
    if (!s) return -1;
    size_t n = strlen(s);
    memcpy(out, s, n);
    PyMem_Free(s);
    return (int)n;
}

#if HAVE_U128
static u128 POW5[32]; /* 5^0 .. 5^31 */

static void init_pow5(void) {
    POW5[0] = 1;
    for (int i = 1; i < 32; i++) POW5[i] = POW5[i - 1] * 5;
}

/* repr(x) for finite x with 1e-14 <= |x| < 1e16 (normal doubles): at out, returns the length (<= 24). */
static int repr_exact(char *out, double x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    int neg = (int)(bits >> 63);
    int biased = (int)((bits >> 52) & 0x7ff);
    uint64_t m = (bits & ((UINT64_C(1) << 52) - 1)) | (UINT64_C(1) << 52);
    int e = biased - 1075; /* |x| = m 2^e */
    int boundary = (m == (UINT64_C(1) << 52)) && biased > 1; /* the gap below is half the gap above */
    /* |x| in [2^E, 2^(E+1)): floor(log10|x|) is floor(E log10 2) or one more (78913 / 2^18 just under
     * log10 2, exact for |E| < 1650); so V = |x| 10^k lies in [10^17, 10^19) */
    int E = biased - 1023;
    int k = 17 - ((E * 78913) >> 18);
    if (k < 0 || k > 31) return -1;
    /* in quarter units of the scaled value: V = 4m 5^k / 2^sh; the interval's ends (4m - 1 or 2) and (4m + 2) */
    int sh = 2 - e - k;
    if (sh > 120 || sh < -4) return -1;
    u128 v = (u128)(4 * m) * POW5[k];
    u128 lo = (u128)(4 * m - (boundary ? 1 : 2)) * POW5[k];
    u128 hi = (u128)(4 * m + 2) * POW5[k];
    uint64_t vi, lq, hq;
    u128 rem; /* V's fraction, in units of 2^-sh */
    int even = (m & 1) == 0; /* round-half-even reading: the ends read back as x only when m is even */
    if (sh <= 0) {
        vi = (uint64_t)(v << -sh);
        rem = 0;
        lq = (uint64_t)(lo << -sh);
        hq = (uint64_t)(hi << -sh);
        if (!even) { /* integer ends are excluded */
            lq += 1;
            hq -= 1;
        }
    } else {
        u128 mask = (((u128)1) << sh) - 1;
        vi = (uint64_t)(v >> sh);
        rem = v & mask;
        uint64_t lf = (uint64_t)(lo >> sh), hf = (uint64_t)(hi >> sh);
        int lexact = (lo & mask) == 0, hexact = (hi & mask) == 0;
        lq = (lexact && even) ? lf : lf + 1; /* the least integer in the interval */
        hq = (hexact && !even) ? hf - 1 : hf; /* the greatest */
    }
    if (lq > hq) return -1; /* cannot happen with V >= 10^16; be safe */
    /* the most trailing zeros: ceil/floor of the ends by 10 at each step; V's integer part alike, keeping
     * the first digit dropped and whether any digit after it was not 0 (for the rounding below) */
    int j = 0, first = -1, sticky = 0;
    uint64_t c = vi;
    for (;;) {
        uint64_t nl = lq / 10 + (lq % 10 != 0), nh = hq / 10;
        if (nl > nh || j >= 19) break;
        lq = nl;
        hq = nh;
        sticky |= first > 0;
        first = (int)(c % 10);
        c /= 10;
        j++;
    }
    /* the candidate nearest V at 10^j, then clamped into [lq, hq] (the boundary's asymmetric interval) */
    int up;
    if (j == 0) {
        if (sh <= 0 || rem == 0) {
            up = 0;
        } else {
            u128 half = ((u128)1) << (sh - 1);
            up = rem > half || (rem == half && (c & 1));
        }
    } else if (first != 5) {
        up = first > 5;
    } else {
        up = sticky || rem != 0 || (c & 1); /* exactly half only when nothing follows the 5 */
    }
    c += (uint64_t)up;
    if (c < lq) c = lq;
    if (c > hq) c = hq;
    char digits[20];
    int nd = put_u64(digits, c);
    int decpt = nd + j - k; /* |x| ~ 0.digits 10^decpt */
    char *p = out;
    if (neg) *p++ = '-';
    if (decpt <= -4 || decpt > 16) {
        *p++ = digits[0];
        if (nd > 1) {
            *p++ = '.';
            memcpy(p, digits + 1, (size_t)(nd - 1));
            p += nd - 1;
        }
        int ex = decpt - 1;
        *p++ = 'e';
        *p++ = ex < 0 ? '-' : '+';
        if (ex < 0) ex = -ex;
        if (ex < 10) *p++ = '0';
        p += put_u64(p, (uint64_t)ex);
    } else if (decpt <= 0) {
        *p++ = '0';
        *p++ = '.';
        for (int i = 0; i < -decpt; i++) *p++ = '0';
        memcpy(p, digits, (size_t)nd);
        p += nd;
    } else if (decpt >= nd) {
        memcpy(p, digits, (size_t)nd);
        p += nd;
        for (int i = nd; i < decpt; i++) *p++ = '0';
        *p++ = '.';
        *p++ = '0';
    } else {
        memcpy(p, digits, (size_t)decpt);
        p += decpt;
        *p++ = '.';
        memcpy(p, digits + decpt, (size_t)(nd - decpt));
        p += nd - decpt;
    }
    return (int)(p - out);
}

/* f"{t:.6f}" for finite |t| < 2^53; at out, returns the length. */
static int fixed6_exact(char *out, double t) {
    uint64_t bits;
    memcpy(&bits, &t, sizeof bits);
    int neg = (int)(bits >> 63);
    int biased = (int)((bits >> 52) & 0x7ff);
    uint64_t m = bits & ((UINT64_C(1) << 52) - 1);
    int e;
    if (biased == 0) {
        e = -1074; /* subnormal (and zero) */
    } else {
        m |= UINT64_C(1) << 52;
        e = biased - 1075;
    }
    u128 n = (u128)m * 1000000u; /* |t| 10^6 = n 2^e, n < 2^73 */
    u128 q;
    if (e >= 0) {
        q = n << e; /* |t| < 2^53: e <= 0 in fact */
    } else if (-e >= 100) {
        q = 0; /* n / 2^-e < 2^73 / 2^100: rounds to 0 */
    } else {
        int s = -e;
        u128 mask = (((u128)1) << s) - 1, half = ((u128)1) << (s - 1);
        q = n >> s;
        u128 r = n & mask;
        if (r > half || (r == half && (q & 1))) q += 1;
    }
    uint64_t whole = (uint64_t)(q / 1000000u), frac = (uint64_t)(q % 1000000u);
    char *p = out;
    if (neg) *p++ = '-';
    p += put_u64(p, whole);
    *p++ = '.';
    for (int i = 5; i >= 0; i--) {
        p[i] = (char)('0' + frac % 10);
        frac /= 10;
    }
    return (int)(p + 6 - out);
}
#endif /* HAVE_U128 */

/* repr(x) at out (room for 32); the length, or -1 with an exception set. */
static int put_repr(char *out, double x) {
    double ax = fabs(x);
    if (ax < 9007199254740992.0 && x == (double)(int64_t)x) { /* an integer: its digits and ".0" */
        char *p = out;
        if (signbit(x)) *p++ = '-';
        p += put_u64(p, (uint64_t)ax);
        *p++ = '.';
        *p++ = '0';
        return (int)(p - out);
    }
#if HAVE_U128
    if (ax >= 1e-14 && ax < 1e16) {
        int n = repr_exact(out, x);
        if (n >= 0) return n;
    }
#endif
    return put_python(out, x, 'r', 0, Py_DTSF_ADD_DOT_0);
}

/* f"{t:.6f}" at out (room for 32 when |t| < 2^53, else whatever Python gives: see put_line); length or -1 */
static int put_fixed6(char *out, double t) {
#if HAVE_U128
    if (fabs(t) < 9007199254740992.0) return fixed6_exact(out, t);
#endif
    return put_python(out, t, 'f', 6, 0);
}

/* ---- csv_body ----------------------------------------------------------------------------------------- */

#define REPR_MAX 32 /* repr of a double is at most 24 characters ("-2.2250738585072014e-308") */

/* An integral double with |x| < 2^53 as Python's str(int(x)); -1 if x is not one (then repr is written). */
static int put_integral(char *out, double x) {
    if (!(fabs(x) < 9007199254740992.0) || x != floor(x)) return -1;
    int neg = x < 0;
    if (neg) *out = '-';
    return neg + put_u64(out + neg, (uint64_t)fabs(x));
}

static PyObject *csv_body(PyObject *self, PyObject *args) {
    PyObject *arg;
    Py_ssize_t int_cols = 0;
    if (!PyArg_ParseTuple(args, "O|n:csv_body", &arg, &int_cols)) return NULL;
    Py_buffer view;
    if (PyObject_GetBuffer(arg, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
    if (view.ndim != 2 || view.format == NULL || strcmp(view.format, "d") != 0 || view.itemsize != 8) {
        PyBuffer_Release(&view);
        PyErr_SetString(PyExc_TypeError, "csv_body: data must be a C-contiguous 2-D float64 array");
        return NULL;
    }
    Py_ssize_t rows = view.shape[0], cols = view.shape[1];
    if (cols > 0 && rows > (PY_SSIZE_T_MAX / 2) / (cols * (REPR_MAX + 1) + 1)) {
        PyBuffer_Release(&view);
        return PyErr_NoMemory();
    }
    Py_ssize_t cap = rows * (cols * (REPR_MAX + 1) + 1);
    PyObject *out = PyBytes_FromStringAndSize(NULL, cap);
    if (!out) {
        PyBuffer_Release(&view);
        return NULL;
    }
    char *p = PyBytes_AS_STRING(out);
    const double *x = (const double *)view.buf;
    for (Py_ssize_t i = 0; i < rows; i++) {
        for (Py_ssize_t jc = 0; jc < cols; jc++) {
            if (jc) *p++ = ',';
            int n = jc < int_cols ? put_integral(p, x[i * cols + jc]) : -1;
            if (n < 0) n = put_repr(p, x[i * cols + jc]);
            if (n < 0) {
                Py_DECREF(out);
                PyBuffer_Release(&view);
                return NULL;
            }
            p += n;
        }
        *p++ = '\n';
    }
    PyBuffer_Release(&view);
    if (_PyBytes_Resize(&out, p - PyBytes_AS_STRING(out)) < 0) return NULL;
    return out;
}

static PyObject *fmt_repr(PyObject *self, PyObject *arg) {
    double x = PyFloat_AsDouble(arg);
    if (x == -1.0 && PyErr_Occurred()) return NULL;
    char buf[REPR_MAX];
    int n = put_repr(buf, x);
    return n < 0 ? NULL : PyUnicode_FromStringAndSize(buf, n);
}

static PyObject *fmt_fixed6(PyObject *self, PyObject *arg) {
    double x = PyFloat_AsDouble(arg);
    if (x == -1.0 && PyErr_Occurred()) return NULL;
    char buf[400]; /* '%.6f' of 1.8e308 has 316 characters */
    int n = put_fixed6(buf, x);
    return n < 0 ? NULL : PyUnicode_FromStringAndSize(buf, n);
}

/* ---- store_row ---------------------------------------------------------------------------------------- */

/* One row of the sample record (rig/runlog/record.py RecordWriter.append is the reference: struct "<Nd"
 * pack_into, then "<Q" for the commit word): each value converted as struct's "d" converts it
 * (PyFloat_AsDouble), all of them before anything is stored, so a value that is not a number leaves the
 * buffer as it was; then the values, then the commit word, in that order (the word is what makes the row
 * count, so the compiler may not move its store before the values'). */

#define ROW_MAX 512

static void put_le64(unsigned char *p, uint64_t v) {
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(v >> (8 * i));
}

static PyObject *store_row(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "store_row(buffer, offset, values, word) takes 4 arguments");
        return NULL;
    }
    Py_ssize_t offset = PyLong_AsSsize_t(args[1]);
    if (offset == -1 && PyErr_Occurred()) return NULL;
    unsigned long long word = PyLong_AsUnsignedLongLong(args[3]);
    if (word == (unsigned long long)-1 && PyErr_Occurred()) return NULL;
    PyObject *seq = PySequence_Fast(args[2], "store_row: values must be a sequence");
    if (!seq) return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    PyObject **items = PySequence_Fast_ITEMS(seq);
    double values[ROW_MAX];
    if (n > ROW_MAX) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "store_row: %zd values, at most %d", n, ROW_MAX);
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *v = items[i];
        values[i] = PyFloat_CheckExact(v) ? PyFloat_AS_DOUBLE(v) : PyFloat_AsDouble(v);
        if (values[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return NULL;
        }
    }
    Py_DECREF(seq);
    Py_buffer view;
    if (PyObject_GetBuffer(args[0], &view, PyBUF_WRITABLE) < 0) return NULL;
    Py_ssize_t need = 8 * (n + 1);
    if (offset < 0 || offset > view.len - need) {
        PyBuffer_Release(&view);
        PyErr_Format(PyExc_ValueError, "store_row: %zd bytes at offset %zd do not fit a buffer of %zd",
                     need, offset, view.len);
        return NULL;
    }
    unsigned char *p = (unsigned char *)view.buf + offset;
    for (Py_ssize_t i = 0; i < n; i++) {
        uint64_t bits;
        memcpy(&bits, &values[i], 8);
        put_le64(p + 8 * i, bits); /* little-endian whatever the host's order */
    }
#if defined(__GNUC__) || defined(__clang__)
    __asm__ __volatile__("" ::: "memory"); /* the values' stores before the word's */
#endif
    put_le64(p + 8 * n, (uint64_t)word);
    PyBuffer_Release(&view);
    Py_RETURN_NONE;
}

/* ---- Trace -------------------------------------------------------------------------------------------- */

/* One line: "(" t ")" head HEX(data) tail. head and tail are the fixed parts the Python side makes once per
 * (channel, id, direction, error) and passes back through `parts(msg) -> (head: bytes, tail: bytes,
 * with_data: bool)`; this object keeps them in a dict. */
typedef struct {
    PyObject_HEAD
    int fd;            /* -1 once closed */
    PyObject *parts;   /* callable: msg -> (head, tail, with_data) */
    PyObject *cache;   /* dict: (channel, id, is_rx, is_error_frame) -> that tuple */
    char *buf;
    Py_ssize_t len, cap;
    Py_ssize_t lines;  /* lines in buf */
    Py_ssize_t flush_every;
} TraceObject;

static PyObject *S_timestamp, *S_is_error_frame, *S_channel, *S_arbitration_id, *S_is_rx, *S_data;

static int trace_reserve(TraceObject *t, Py_ssize_t more) {
    if (t->len + more <= t->cap) return 0;
    Py_ssize_t cap = t->cap ? t->cap : 4096;
    while (cap < t->len + more) cap *= 2;
    char *nb = PyMem_Realloc(t->buf, (size_t)cap);
    if (!nb) {
        PyErr_NoMemory();
        return -1;
    }
    t->buf = nb;
    t->cap = cap;
    return 0;
}

/* Everything buffered to the fd; 0, or -1 with OSError set (what was written is gone from the buffer). */
static int trace_flush(TraceObject *t) {
    Py_ssize_t done = 0;
    while (done < t->len) {
        ssize_t n;
        Py_BEGIN_ALLOW_THREADS
        n = write(t->fd, t->buf + done, (size_t)(t->len - done));
        Py_END_ALLOW_THREADS
        if (n < 0) {
            if (errno == EINTR) {
                if (PyErr_CheckSignals() < 0) goto fail;
                continue;
            }
            PyErr_SetFromErrno(PyExc_OSError);
            goto fail;
        }
        done += n;
    }
    t->len = 0;
    t->lines = 0;
    return 0;
fail:
    memmove(t->buf, t->buf + done, (size_t)(t->len - done));
    t->len -= done;
    return -1;
}

static const char HEX[] = "0123456789ABCDEF";

static PyObject *trace_call(PyObject *self, PyObject *args, PyObject *kwargs) {
    TraceObject *t = (TraceObject *)self;
    PyObject *msg;
    if (kwargs && PyDict_GET_SIZE(kwargs)) {
        PyErr_SetString(PyExc_TypeError, "Trace() takes the message only");
        return NULL;
    }
    if (!PyArg_UnpackTuple(args, "Trace", 1, 1, &msg)) return NULL;
    if (t->fd < 0) {
        PyErr_SetString(PyExc_ValueError, "the bus trace is closed");
        return NULL;
    }
    PyObject *ts = NULL, *err = NULL, *chan = NULL, *fid = NULL, *rx = NULL, *key = NULL, *data = NULL;
    PyObject *result = NULL;
    Py_buffer view;
    int have_view = 0;
    if (!(ts = PyObject_GetAttr(msg, S_timestamp)) || !(err = PyObject_GetAttr(msg, S_is_error_frame)) ||
        !(chan = PyObject_GetAttr(msg, S_channel)) || !(fid = PyObject_GetAttr(msg, S_arbitration_id)) ||
        !(rx = PyObject_GetAttr(msg, S_is_rx)))
        goto done;
    double stamp = PyFloat_AsDouble(ts);
    if (stamp == -1.0 && PyErr_Occurred()) goto done;
    key = PyTuple_Pack(4, chan, fid, rx, err);
    if (!key) goto done;
    PyObject *parts = PyDict_GetItemWithError(t->cache, key); /* borrowed */
    if (!parts) {
        if (PyErr_Occurred()) goto done;
        PyObject *made = PyObject_CallOneArg(t->parts, msg);
        if (!made) goto done;
        if (!PyTuple_Check(made) || PyTuple_GET_SIZE(made) != 3 || !PyBytes_Check(PyTuple_GET_ITEM(made, 0)) ||
            !PyBytes_Check(PyTuple_GET_ITEM(made, 1))) {
            Py_DECREF(made);
            PyErr_SetString(PyExc_TypeError, "Trace: parts(msg) must return (head: bytes, tail: bytes, with_data)");
            goto done;
        }
        int rc = PyDict_SetItem(t->cache, key, made);
        Py_DECREF(made);
        if (rc < 0) goto done;
        parts = PyDict_GetItemWithError(t->cache, key);
        if (!parts) goto done;
    }
    PyObject *head = PyTuple_GET_ITEM(parts, 0), *tail = PyTuple_GET_ITEM(parts, 1);
    int with_data = PyObject_IsTrue(PyTuple_GET_ITEM(parts, 2));
    if (with_data < 0) goto done;
    Py_ssize_t nbytes = 0;
    if (with_data) {
        if (!(data = PyObject_GetAttr(msg, S_data))) goto done;
        if (PyObject_GetBuffer(data, &view, PyBUF_SIMPLE) < 0) goto done;
        have_view = 1;
        nbytes = view.len;
    }
    Py_ssize_t hl = PyBytes_GET_SIZE(head), tl = PyBytes_GET_SIZE(tail);
    if (trace_reserve(t, 2 + 400 + hl + 2 * nbytes + tl) < 0) goto done;
    char *p = t->buf + t->len;
    *p++ = '(';
    int n = put_fixed6(p, stamp);
    if (n < 0) goto done;
    p += n;
    *p++ = ')';
    memcpy(p, PyBytes_AS_STRING(head), (size_t)hl);
    p += hl;
    const unsigned char *d = have_view ? (const unsigned char *)view.buf : NULL;
    for (Py_ssize_t i = 0; i < nbytes; i++) {
        *p++ = HEX[d[i] >> 4];
        *p++ = HEX[d[i] & 15];
    }
    memcpy(p, PyBytes_AS_STRING(tail), (size_t)tl);
    p += tl;
    t->len = p - t->buf;
    t->lines++;
    if (t->lines >= t->flush_every && trace_flush(t) < 0) goto done;
    result = Py_NewRef(Py_None);
done:
    if (have_view) PyBuffer_Release(&view);
    Py_XDECREF(ts);
    Py_XDECREF(err);
    Py_XDECREF(chan);
    Py_XDECREF(fid);
    Py_XDECREF(rx);
    Py_XDECREF(key);
    Py_XDECREF(data);
    return result;
}

static int trace_init(PyObject *self, PyObject *args, PyObject *kwargs) {
    TraceObject *t = (TraceObject *)self;
    static char *names[] = {"fd", "parts", "flush_every", NULL};
    int fd;
    PyObject *parts;
    Py_ssize_t flush_every = 256;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "iO|n", names, &fd, &parts, &flush_every)) return -1;
    if (!PyCallable_Check(parts)) {
        PyErr_SetString(PyExc_TypeError, "Trace: parts must be callable");
        return -1;
    }
    PyObject *cache = PyDict_New();
    if (!cache) return -1;
    Py_XSETREF(t->cache, cache);
    Py_XSETREF(t->parts, Py_NewRef(parts));
    t->fd = fd;
    t->flush_every = flush_every > 0 ? flush_every : 1;
    t->len = 0;
    t->lines = 0;
    return 0;
}

static PyObject *trace_commit(PyObject *self, PyObject *unused) {
    TraceObject *t = (TraceObject *)self;
    if (t->fd >= 0 && t->len && trace_flush(t) < 0) return NULL;
    Py_RETURN_NONE;
}

/* Commit, then forget the fd (the caller closes it). */
static PyObject *trace_detach(PyObject *self, PyObject *unused) {
    TraceObject *t = (TraceObject *)self;
    if (t->fd >= 0 && t->len && trace_flush(t) < 0) return NULL;
    int fd = t->fd;
    t->fd = -1;
    return PyLong_FromLong(fd);
}

static PyObject *trace_pending(PyObject *self, PyObject *unused) {
    TraceObject *t = (TraceObject *)self;
    return PyLong_FromSsize_t(t->lines);
}

static int trace_traverse(PyObject *self, visitproc visit, void *arg) {
    TraceObject *t = (TraceObject *)self;
    Py_VISIT(t->parts);
    Py_VISIT(t->cache);
    return 0;
}

static int trace_clear(PyObject *self) {
    TraceObject *t = (TraceObject *)self;
    Py_CLEAR(t->parts);
    Py_CLEAR(t->cache);
    return 0;
}

static void trace_dealloc(PyObject *self) {
    TraceObject *t = (TraceObject *)self;
    PyObject_GC_UnTrack(self);
    trace_clear(self);
    PyMem_Free(t->buf);
    Py_TYPE(self)->tp_free(self);
}

static PyObject *trace_new(PyTypeObject *type, PyObject *args, PyObject *kwargs) {
    TraceObject *t = (TraceObject *)type->tp_alloc(type, 0);
    if (t) t->fd = -1;
    return (PyObject *)t;
}

static PyMethodDef trace_methods[] = {
    {"commit", trace_commit, METH_NOARGS, "Hand every buffered line to the kernel in one write."},
    {"detach", trace_detach, METH_NOARGS, "Commit and forget the fd (returned, for the caller to close)."},
    {"pending", trace_pending, METH_NOARGS, "Lines buffered since the last commit."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject TraceType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rig._ctext.Trace",
    .tp_basicsize = sizeof(TraceObject),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_BASETYPE | Py_TPFLAGS_HAVE_GC,
    .tp_doc = "Trace(fd, parts, flush_every=256): candump -L lines of can.Messages, one write(2) per commit().",
    .tp_new = trace_new,
    .tp_init = trace_init,
    .tp_call = trace_call,
    .tp_dealloc = trace_dealloc,
    .tp_traverse = trace_traverse,
    .tp_clear = trace_clear,
    .tp_methods = trace_methods,
};

/* ---- module ------------------------------------------------------------------------------------------- */

static PyMethodDef methods[] = {
    {"csv_body", csv_body, METH_VARARGS, "csv_body(data, int_cols=0) -> bytes: rows of repr(float), ',' "
     "between, '\\n' after each; the first int_cols columns' integral values as integers."},
    {"fmt_repr", fmt_repr, METH_O, "fmt_repr(x) -> str: repr(float(x)), as csv_body writes it (for tests)."},
    {"store_row", (PyCFunction)(void (*)(void))store_row, METH_FASTCALL,
     "store_row(buffer, offset, values, word): one record row, as struct '<Nd' then '<Q' store it."},
    {"fmt_fixed6", fmt_fixed6, METH_O, "fmt_fixed6(t) -> str: f'{t:.6f}', as Trace writes it (for tests)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "rig._ctext",
    "The run folder's text (samples.csv rows, bus trace lines) as the Python reference writes it.", -1, methods,
};

PyMODINIT_FUNC PyInit__ctext(void) {
    POW10[0] = 1;
    for (int i = 1; i < 20; i++) POW10[i] = POW10[i - 1] * 10;
#if HAVE_U128
    init_pow5();
#endif
    if (!(S_timestamp = PyUnicode_InternFromString("timestamp")) ||
        !(S_is_error_frame = PyUnicode_InternFromString("is_error_frame")) ||
        !(S_channel = PyUnicode_InternFromString("channel")) ||
        !(S_arbitration_id = PyUnicode_InternFromString("arbitration_id")) ||
        !(S_is_rx = PyUnicode_InternFromString("is_rx")) || !(S_data = PyUnicode_InternFromString("data")))
        return NULL;
    if (PyType_Ready(&TraceType) < 0) return NULL;
    PyObject *mod = PyModule_Create(&moduledef);
    if (!mod) return NULL;
    if (PyModule_AddObjectRef(mod, "Trace", (PyObject *)&TraceType) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
