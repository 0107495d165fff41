/* firmware_protocol._cframing: the C framing (framing.c) under firmware_protocol/framing.py's functions.
 *
 * Only good input is taken here. Whatever the C cannot take as good (an id over 11 bits, a payload too
 * long or not bytes, a bad packet, an over-long run) goes to framing.py's unchanged Python code, so every
 * error message and every FramingStats rule has one implementation:
 *
 *   encode_frame(id, payload, max_payload) / encode_frames(frames, max_payload)
 *       the wire bytes, or None when the Python must run (it raises the error)
 *   feed(decoder, data)
 *       FrameDecoder.feed: the decoder's own partial-packet buffer (_buf, a bytearray) and overflow flag;
 *       each complete packet that is a good frame is decoded here, any other packet is handed to
 *       decoder._decode(packet, out), a buffer append that would overflow (or one inside an overflow run)
 *       to decoder._append(part) and the end of an overflow run to decoder._end_packet(out)
 *   crc16(data, crc=0xFFFF), cobs_encode(data), cobs_decode(data) (None if not valid COBS)
 *       the primitives, for the tests that compare them with crc.py and cobs.py
 *   StreamDecoder(max_payload)
 *       framing.c's streaming decoder whole (its own buffer and counters), the state a firmware keeps:
 *       feed(data) -> frames, stats -> (frames, crc_errors, framing_errors, bytes_discarded), pending
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <string.h>

#include "framing.h"

static PyObject *S_buf, *S_overflow, *S_limit, *S_max_payload, *S_stats, *S_frames, *S_append, *S_end_packet,
    *S_decode, *S_feed_python;

/* ---- encoding ---------------------------------------------------------------------------------------- */

/* max_payload as the C takes it: an int 0..UF_FD_MAX_PAYLOAD; -1 when the Python must run. */
static Py_ssize_t c_max_payload(PyObject *obj) {
    if (!PyLong_CheckExact(obj)) return -1;
    Py_ssize_t v = PyLong_AsSsize_t(obj);
    if (v == -1 && PyErr_Occurred()) {
        PyErr_Clear();
        return -1;
    }
    return v > (Py_ssize_t)UF_FD_MAX_PAYLOAD ? (Py_ssize_t)UF_FD_MAX_PAYLOAD : v;
}

/* One (id, payload) as the C takes it: an int id 0..0x7FF and a bytes or bytearray payload within
 * max_payload; 0 when the Python must run (it raises the error, or takes the other types). */
static int c_frame(PyObject *id_obj, PyObject *payload, Py_ssize_t max_payload, uf_frame *f) {
    if (!PyLong_Check(id_obj)) return 0;
    int overflow;
    long id = PyLong_AsLongAndOverflow(id_obj, &overflow);
    if (overflow || id < 0 || id > (long)UF_MAX_ID) {
        PyErr_Clear();
        return 0;
    }
    const char *data;
    Py_ssize_t n;
    if (PyBytes_Check(payload)) {
        data = PyBytes_AS_STRING(payload);
        n = PyBytes_GET_SIZE(payload);
    } else if (PyByteArray_Check(payload)) {
        data = PyByteArray_AS_STRING(payload);
        n = PyByteArray_GET_SIZE(payload);
    } else {
        return 0;
    }
    if (n > max_payload) return 0;
    f->id = (uint16_t)id;
    f->len = (uint8_t)n;
    f->data = (const uint8_t *)data;
    return 1;
}

static PyObject *encode_frame(PyObject *mod, PyObject *const *args, Py_ssize_t nargs) {
    (void)mod;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "encode_frame(frame_id, payload, max_payload)");
        return NULL;
    }
    uint8_t out[UF_MAX_FRAME(UF_FD_MAX_PAYLOAD)];
    uf_frame f;
    size_t n;
    Py_ssize_t max_payload = c_max_payload(args[2]);
    if (max_payload < 0 || !c_frame(args[0], args[1], max_payload, &f) ||
        uf_encode_frame(f.id, f.data, f.len, (size_t)max_payload, out, &n) != UF_OK)
        Py_RETURN_NONE;
    return PyBytes_FromStringAndSize((const char *)out, (Py_ssize_t)n);
}

static PyObject *encode_frames(PyObject *mod, PyObject *const *args, Py_ssize_t nargs) {
    (void)mod;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "encode_frames(frames, max_payload)");
        return NULL;
    }
    PyObject *frames = args[0];
    Py_ssize_t max_payload = c_max_payload(args[1]);
    if (max_payload < 0 || !(PyList_CheckExact(frames) || PyTuple_CheckExact(frames))) Py_RETURN_NONE;
    Py_ssize_t count = PySequence_Fast_GET_SIZE(frames);
    if (count == 0) return PyBytes_FromStringAndSize("", 0);
    PyObject **items = PySequence_Fast_ITEMS(frames);

    uf_frame stack_frames[16];
    uint8_t stack_out[16 * (UF_MAX_PACKET(UF_FD_MAX_PAYLOAD) + 1) + 1];
    uf_frame *fs = stack_frames;
    uint8_t *out = stack_out;
    size_t cap = (size_t)count * (UF_MAX_PACKET(UF_FD_MAX_PAYLOAD) + 1) + 1;
    PyObject *result = NULL;
    if (count > 16) {
        fs = PyMem_Malloc((size_t)count * sizeof *fs);
        out = PyMem_Malloc(cap);
        if (!fs || !out) {
            PyErr_NoMemory();
            goto done;
        }
    }
    for (Py_ssize_t k = 0; k < count; k++) {
        PyObject *item = items[k];
        if (!PyTuple_CheckExact(item) || PyTuple_GET_SIZE(item) != 2 ||
            !c_frame(PyTuple_GET_ITEM(item, 0), PyTuple_GET_ITEM(item, 1), max_payload, &fs[k])) {
            result = Py_NewRef(Py_None);
            goto done;
        }
    }
    size_t n, bad;
    if (uf_encode_frames(fs, (size_t)count, (size_t)max_payload, out, &n, &bad) != UF_OK)
        result = Py_NewRef(Py_None);
    else
        result = PyBytes_FromStringAndSize((const char *)out, (Py_ssize_t)n);
done:
    if (fs != stack_frames) PyMem_Free(fs);
    if (out != stack_out) PyMem_Free(out);
    return result;
}

/* ---- FrameDecoder.feed -------------------------------------------------------------------------------- */

static int append_frame(PyObject *out, uint16_t id, const uint8_t *payload, size_t n) {
    PyObject *fid = PyLong_FromLong(id);
    PyObject *data = PyBytes_FromStringAndSize((const char *)payload, (Py_ssize_t)n);
    PyObject *pair = fid && data ? PyTuple_Pack(2, fid, data) : NULL;
    Py_XDECREF(fid);
    Py_XDECREF(data);
    if (!pair) return -1;
    int rc = PyList_Append(out, pair);
    Py_DECREF(pair);
    return rc;
}

/* A call decoder.method(arg[, out]) whose result is discarded; -1 if it raised. */
static int call_python(PyObject *decoder, PyObject *method, PyObject *arg, PyObject *out) {
    PyObject *r = out ? PyObject_CallMethodObjArgs(decoder, method, arg, out, NULL)
                      : PyObject_CallMethodObjArgs(decoder, method, arg, NULL);
    if (!r) return -1;
    Py_DECREF(r);
    return 0;
}

/* One whole packet (delimiters removed): a good frame goes to out here, anything else to the Python. */
static int take_packet(PyObject *decoder, const uint8_t *p, size_t n, size_t max_payload, PyObject *out,
                       Py_ssize_t *good) {
    uint8_t payload[UF_FD_MAX_PAYLOAD];
    uint16_t id;
    size_t len;
    if (uf_unpack(p, n, max_payload, &id, payload, &len) == UF_OK) {
        ++*good;
        return append_frame(out, id, payload, len);
    }
    PyObject *packet = PyBytes_FromStringAndSize((const char *)p, (Py_ssize_t)n);
    if (!packet) return -1;
    int rc = call_python(decoder, S_decode, packet, out);
    Py_DECREF(packet);
    return rc;
}

/* The decoder's _overflow flag: 1, 0, or -1 if reading it raised. */
static int overflowing(PyObject *decoder) {
    PyObject *flag = PyObject_GetAttr(decoder, S_overflow);
    if (!flag) return -1;
    int on = PyObject_IsTrue(flag);
    Py_DECREF(flag);
    return on;
}

/* FrameDecoder._append of n bytes (the part before the first or after the last delimiter). */
static int append_part(PyObject *decoder, PyObject *buf, const uint8_t *p, size_t n, size_t limit) {
    if (n == 0) return 0; /* nothing to add, and the buffer is within its limit already */
    int on = overflowing(decoder);
    if (on < 0) return -1;
    Py_ssize_t have = PyByteArray_GET_SIZE(buf);
    if (on || (size_t)have + n > limit) { /* counted and dropped: the Python's rule */
        PyObject *part = PyBytes_FromStringAndSize((const char *)p, (Py_ssize_t)n);
        if (!part) return -1;
        int rc = call_python(decoder, S_append, part, NULL);
        Py_DECREF(part);
        return rc;
    }
    if (PyByteArray_Resize(buf, have + (Py_ssize_t)n) < 0) return -1;
    memcpy(PyByteArray_AS_STRING(buf) + have, p, n);
    return 0;
}

/* FrameDecoder._end_packet: a delimiter ends the packet in the buffer. */
static int end_packet(PyObject *decoder, PyObject *buf, size_t max_payload, PyObject *out, Py_ssize_t *good) {
    int on = overflowing(decoder);
    if (on < 0) return -1;
    if (on) return call_python(decoder, S_end_packet, out, NULL);
    Py_ssize_t n = PyByteArray_GET_SIZE(buf);
    if (n == 0) return 0; /* back-to-back delimiters: idle line or a frame's leading delimiter */
    uint8_t packet[UF_MAX_PACKET(UF_FD_MAX_PAYLOAD)];
    memcpy(packet, PyByteArray_AS_STRING(buf), (size_t)n); /* within the limit: _append bounds it */
    if (PyByteArray_Resize(buf, 0) < 0) return -1;
    return take_packet(decoder, packet, (size_t)n, max_payload, out, good);
}

/* An attribute of the decoder that must be an int; -1 if it is not one in [0, max] (or reading raised). */
static Py_ssize_t int_attr(PyObject *decoder, PyObject *name, Py_ssize_t max) {
    PyObject *v = PyObject_GetAttr(decoder, name);
    if (!v) {
        PyErr_Clear();
        return -1;
    }
    Py_ssize_t x = PyLong_CheckExact(v) ? PyLong_AsSsize_t(v) : -1;
    Py_DECREF(v);
    if (x == -1 && PyErr_Occurred()) PyErr_Clear();
    return x > max ? -1 : x;
}

static int add_frames(PyObject *decoder, Py_ssize_t good) {
    PyObject *stats = PyObject_GetAttr(decoder, S_stats);
    if (!stats) return -1;
    PyObject *frames = PyObject_GetAttr(stats, S_frames);
    PyObject *add = frames ? PyLong_FromSsize_t(good) : NULL;
    PyObject *sum = add ? PyNumber_Add(frames, add) : NULL;
    int rc = sum ? PyObject_SetAttr(stats, S_frames, sum) : -1;
    Py_XDECREF(sum);
    Py_XDECREF(add);
    Py_XDECREF(frames);
    Py_DECREF(stats);
    return rc;
}

static PyObject *feed(PyObject *mod, PyObject *const *args, Py_ssize_t nargs) {
    (void)mod;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "feed(decoder, data)");
        return NULL;
    }
    PyObject *decoder = args[0], *data = args[1];
    Py_ssize_t max_payload = int_attr(decoder, S_max_payload, UF_FD_MAX_PAYLOAD);
    Py_ssize_t limit = int_attr(decoder, S_limit, PY_SSIZE_T_MAX);
    PyObject *buf = PyObject_GetAttr(decoder, S_buf);
    if (!buf) PyErr_Clear();
    Py_buffer view;
    int viewed = 0;
    /* what the C does not model (a decoder changed by hand, data that is not a buffer): the Python whole */
    if (max_payload < 0 || (size_t)limit != UF_MAX_PACKET((size_t)max_payload) || !buf ||
        !PyByteArray_CheckExact(buf) || PyByteArray_GET_SIZE(buf) > limit ||
        !(viewed = PyObject_GetBuffer(data, &view, PyBUF_SIMPLE) == 0)) {
        PyErr_Clear();
        Py_XDECREF(buf);
        return PyObject_CallMethodOneArg(decoder, S_feed_python, data);
    }
    PyObject *out = PyList_New(0);
    Py_ssize_t good = 0;
    if (!out) goto fail;
    const uint8_t *p = view.buf, *end = p + view.len;
    const uint8_t *delim = memchr(p, 0, (size_t)(end - p));
    if (append_part(decoder, buf, p, (size_t)((delim ? delim : end) - p), (size_t)limit) < 0) goto fail;
    if (delim) { /* a delimiter ended the packet in the buffer */
        if (end_packet(decoder, buf, (size_t)max_payload, out, &good) < 0) goto fail;
        /* each part between two delimiters is a whole packet; what follows the last starts the next */
        p = delim + 1;
        while ((delim = memchr(p, 0, (size_t)(end - p))) != NULL) {
            if (delim > p && take_packet(decoder, p, (size_t)(delim - p), (size_t)max_payload, out, &good) < 0)
                goto fail;
            p = delim + 1;
        }
        if (append_part(decoder, buf, p, (size_t)(end - p), (size_t)limit) < 0) goto fail;
    }
    if (good && add_frames(decoder, good) < 0) goto fail;
    PyBuffer_Release(&view);
    Py_DECREF(buf);
    return out;
fail:
    if (viewed) PyBuffer_Release(&view);
    Py_DECREF(buf);
    Py_XDECREF(out);
    return NULL;
}

/* ---- primitives -------------------------------------------------------------------------------------- */

static PyObject *crc16(PyObject *mod, PyObject *args) {
    (void)mod;
    Py_buffer data;
    unsigned int crc = UF_CRC_INIT;
    if (!PyArg_ParseTuple(args, "y*|I:crc16", &data, &crc)) return NULL;
    uint16_t r = uf_crc16(data.buf, (size_t)data.len, (uint16_t)crc);
    PyBuffer_Release(&data);
    return PyLong_FromLong(r);
}

static PyObject *cobs_encode(PyObject *mod, PyObject *arg) {
    (void)mod;
    Py_buffer data;
    if (PyObject_GetBuffer(arg, &data, PyBUF_SIMPLE) < 0) return NULL;
    size_t cap = (size_t)data.len + (size_t)data.len / 254 + 1;
    PyObject *out = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)cap);
    if (out) {
        size_t n = uf_cobs_encode(data.buf, (size_t)data.len, (uint8_t *)PyBytes_AS_STRING(out));
        if (_PyBytes_Resize(&out, (Py_ssize_t)n) < 0) out = NULL;
    }
    PyBuffer_Release(&data);
    return out;
}

static PyObject *cobs_decode(PyObject *mod, PyObject *arg) {
    (void)mod;
    Py_buffer data;
    if (PyObject_GetBuffer(arg, &data, PyBUF_SIMPLE) < 0) return NULL;
    PyObject *out = PyBytes_FromStringAndSize(NULL, data.len);
    size_t n;
    if (out) {
        if (uf_cobs_decode(data.buf, (size_t)data.len, (uint8_t *)PyBytes_AS_STRING(out), &n) != UF_OK) {
            Py_DECREF(out);
            out = Py_NewRef(Py_None);
        } else if (_PyBytes_Resize(&out, (Py_ssize_t)n) < 0) {
            out = NULL;
        }
    }
    PyBuffer_Release(&data);
    return out;
}

/* ---- StreamDecoder: framing.c's decoder state, whole ------------------------------------------------- */

typedef struct {
    PyObject_HEAD
    uf_decoder dec;
} StreamDecoder;

static int StreamDecoder_init(StreamDecoder *self, PyObject *args, PyObject *kw) {
    Py_ssize_t max_payload = UF_CLASSIC_MAX_PAYLOAD;
    static char *names[] = {"max_payload", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kw, "|n:StreamDecoder", names, &max_payload)) return -1;
    if (max_payload < 0 || uf_decoder_init(&self->dec, (size_t)max_payload) != UF_OK) {
        PyErr_Format(PyExc_ValueError, "max_payload %zd outside [0, %u]", max_payload, UF_FD_MAX_PAYLOAD);
        return -1;
    }
    return 0;
}

typedef struct {
    PyObject *out;
    int failed;
} sink;

static void to_list(void *ctx, uint16_t id, const uint8_t *payload, size_t n) {
    sink *s = ctx;
    if (!s->failed && append_frame(s->out, id, payload, n) < 0) s->failed = 1;
}

static PyObject *StreamDecoder_feed(StreamDecoder *self, PyObject *arg) {
    Py_buffer data;
    if (PyObject_GetBuffer(arg, &data, PyBUF_SIMPLE) < 0) return NULL;
    sink s = {PyList_New(0), 0};
    if (s.out) uf_decoder_feed(&self->dec, data.buf, (size_t)data.len, to_list, &s);
    PyBuffer_Release(&data);
    if (s.failed) Py_CLEAR(s.out);
    return s.out;
}

static PyObject *StreamDecoder_stats(StreamDecoder *self, void *closure) {
    (void)closure;
    const uf_stats *st = &self->dec.stats;
    return Py_BuildValue("(kkkk)", (unsigned long)st->frames, (unsigned long)st->crc_errors,
                         (unsigned long)st->framing_errors, (unsigned long)st->bytes_discarded);
}

static PyObject *StreamDecoder_pending(StreamDecoder *self, void *closure) {
    (void)closure;
    return PyBytes_FromStringAndSize((const char *)self->dec.buf, (Py_ssize_t)self->dec.len);
}

static PyObject *StreamDecoder_last(StreamDecoder *self, void *closure) {
    (void)closure;
    static const char *const names[] = {"", "long", "cobs", "short", "payload", "crc", "reserved", "id", "size"};
    return PyUnicode_FromString(names[self->dec.last]);
}

static PyMethodDef StreamDecoder_methods[] = {
    {"feed", (PyCFunction)StreamDecoder_feed, METH_O, "feed(data) -> the frames completed, [(id, payload)]"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef StreamDecoder_getset[] = {
    {"stats", (getter)StreamDecoder_stats, NULL, "(frames, crc_errors, framing_errors, bytes_discarded)", NULL},
    {"pending", (getter)StreamDecoder_pending, NULL, "the packet so far, waiting for its delimiter", NULL},
    {"last", (getter)StreamDecoder_last, NULL, "why the latest bad packet was dropped ('' if none was)", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject StreamDecoderType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "firmware_protocol._cframing.StreamDecoder",
    .tp_basicsize = sizeof(StreamDecoder),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "framing.c's streaming decoder: its own buffer and counters, as a firmware keeps them",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)StreamDecoder_init,
    .tp_methods = StreamDecoder_methods,
    .tp_getset = StreamDecoder_getset,
};

static PyMethodDef methods[] = {
    {"encode_frame", (PyCFunction)(void (*)(void))encode_frame, METH_FASTCALL,
     "encode_frame(frame_id, payload, max_payload) -> wire bytes, or None: the Python must run"},
    {"encode_frames", (PyCFunction)(void (*)(void))encode_frames, METH_FASTCALL,
     "encode_frames(frames, max_payload) -> wire bytes, or None: the Python must run"},
    {"feed", (PyCFunction)(void (*)(void))feed, METH_FASTCALL,
     "feed(decoder, data) -> FrameDecoder.feed's frames; bad packets go to the decoder's Python"},
    {"crc16", crc16, METH_VARARGS, "crc16(data, crc=0xFFFF) -> CRC-16/CCITT-FALSE"},
    {"cobs_encode", cobs_encode, METH_O, "cobs_encode(data) -> the COBS packet (no delimiter)"},
    {"cobs_decode", cobs_decode, METH_O, "cobs_decode(packet) -> the data, or None if not valid COBS"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef cframing_module = {
    PyModuleDef_HEAD_INIT, "firmware_protocol._cframing",
    "The serial framing in C (firmware_protocol/csrc/framing.c) under firmware_protocol.framing.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__cframing(void) {
    struct {
        PyObject **slot;
        const char *text;
    } names[] = {{&S_buf, "_buf"}, {&S_overflow, "_overflow"}, {&S_limit, "_limit"},
                 {&S_max_payload, "max_payload"}, {&S_stats, "stats"}, {&S_frames, "frames"},
                 {&S_append, "_append"}, {&S_end_packet, "_end_packet"}, {&S_decode, "_decode"},
                 {&S_feed_python, "_feed"}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (!(*names[i].slot = PyUnicode_InternFromString(names[i].text))) return NULL;
    }
    if (PyType_Ready(&StreamDecoderType) < 0) return NULL;
    PyObject *m = PyModule_Create(&cframing_module);
    if (!m) return NULL;
    Py_INCREF(&StreamDecoderType);
    if (PyModule_AddObject(m, "StreamDecoder", (PyObject *)&StreamDecoderType) < 0) {
        Py_DECREF(&StreamDecoderType);
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddIntConstant(m, "MAX_PAYLOAD", UF_FD_MAX_PAYLOAD) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
