/* One output of the streamed gyro, compiled: gyro.stream_output.DeltaAngleOutput on plain
 * doubles and 64-bit integers, the fast form gyro.kernels chooses where it was built.
 *
 * output m = Q(E sum_s c_s x[end - S + s] + n_m): the weighted sum of the input rows, the
 * scale-factor and misalignment matrix, the output's noise, and the delta-angle quantizer in
 * fixed point with the residual carried (gyro/quantizer.py; its FRACTION_BITS and LIMIT_LSB
 * are given by Python at construction).  Tested against the numpy form within one LSB
 * (tests/test_gyro_stream.py).
 */
#include "satid_floats.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>

typedef struct {
    PyObject_HEAD
    double *weights; /* the S input weights, oldest first */
    Py_ssize_t S;
    double errors[9];
    int has_errors;
    double *noise; /* outputs x 3 */
    Py_ssize_t outputs;
    double lsb, limit;     /* [rad], [LSB] */
    int quantize, fraction_bits;
    int64_t residual[3];   /* carried to the next output [2**-fraction_bits LSB] */
} Output;

/* floor(n / 2**bits), as Python's >> on ints */
static int64_t floor_shift(int64_t n, int bits)
{
    return n >= 0 ? n >> bits : -((-n - 1) >> bits) - 1;
}

/* Copy a sequence of n floats into a new buffer (NULL with an exception set). */
static double *new_floats(PyObject *values, Py_ssize_t n, const char *name)
{
    double *out = PyMem_Malloc((n + 1) * sizeof(double));
    if (out == NULL) {
        PyErr_NoMemory();
        return NULL;
    }
    if (read_floats(values, out, n, name) < 0) {
        PyMem_Free(out);
        return NULL;
    }
    return out;
}

static int Output_init(Output *o, PyObject *args, PyObject *kwargs)
{
    PyObject *weights, *errors, *noise;
    double lsb, limit;
    int quantize, fraction_bits;
    static char *names[] = {"weights", "errors", "noise", "lsb", "quantize", "fraction_bits",
                            "limit", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOdp$id", names, &weights, &errors,
                                     &noise, &lsb, &quantize, &fraction_bits, &limit))
        return -1;
    if (fraction_bits < 1 || fraction_bits > 30) {
        PyErr_SetString(PyExc_ValueError, "fraction_bits must be in 1 .. 30");
        return -1;
    }
    Py_ssize_t S = PySequence_Size(weights), outputs = PySequence_Size(noise);
    if (S < 0 || outputs < 0)
        return -1;
    PyMem_Free(o->weights);
    PyMem_Free(o->noise);
    o->weights = o->noise = NULL;
    if ((o->weights = new_floats(weights, S, "weights")) == NULL)
        return -1;
    PyObject *rows = PySequence_Tuple(noise);
    if (rows == NULL || (o->noise = PyMem_Malloc((3 * outputs + 1) * sizeof(double))) == NULL) {
        Py_XDECREF(rows);
        if (rows != NULL)
            PyErr_NoMemory();
        return -1;
    }
    for (Py_ssize_t m = 0; m < outputs; m++)
        if (read_floats(PyTuple_GET_ITEM(rows, m), o->noise + 3 * m, 3, "a noise row") < 0) {
            Py_DECREF(rows);
            return -1;
        }
    Py_DECREF(rows);
    o->has_errors = errors != Py_None;
    if (o->has_errors && read_floats(errors, o->errors, 9, "errors") < 0)
        return -1;
    o->S = S, o->outputs = outputs, o->lsb = lsb, o->limit = limit;
    o->quantize = quantize, o->fraction_bits = fraction_bits;
    o->residual[0] = o->residual[1] = o->residual[2] = 0;
    return 0;
}

/* output(recent, end, m) -> [x, y, z]: output m from rows end - S .. end - 1 of recent. */
static PyObject *Output_output(Output *o, PyObject *const *args, Py_ssize_t nargs)
{
    if (arity(nargs, 3, "output"))
        return NULL;
    if (!PyList_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "recent must be a list of rows");
        return NULL;
    }
    Py_ssize_t end = PyLong_AsSsize_t(args[1]), m = PyLong_AsSsize_t(args[2]);
    if ((end == -1 || m == -1) && PyErr_Occurred())
        return NULL;
    if (end < o->S || end > PyList_GET_SIZE(args[0]) || m < 0 || m >= o->outputs) {
        PyErr_SetString(PyExc_IndexError, "end or m out of range");
        return NULL;
    }
    /* a snapshot: converting a row cannot change what is summed */
    PyObject *recent = PyList_GetSlice(args[0], end - o->S, end);
    if (recent == NULL)
        return NULL;
    double x = 0.0, y = 0.0, z = 0.0;
    for (Py_ssize_t s = 0; s < o->S; s++) {
        double row[3], w = o->weights[s];
        if (read_floats(PyList_GET_ITEM(recent, s), row, 3, "a rate sample") < 0) {
            Py_DECREF(recent);
            return NULL;
        }
        x += w * row[0];
        y += w * row[1];
        z += w * row[2];
    }
    Py_DECREF(recent);
    if (o->has_errors) {
        const double *e = o->errors;
        double ex = e[0] * x + e[1] * y + e[2] * z, ey = e[3] * x + e[4] * y + e[5] * z,
               ez = e[6] * x + e[7] * y + e[8] * z;
        x = ex, y = ey, z = ez;
    }
    const double *n = o->noise + 3 * m;
    double angle[3] = {x + n[0], y + n[1], z + n[2]};
    if (o->quantize) {
        int64_t one = (int64_t)1 << o->fraction_bits, whole[3], left[3];
        for (int i = 0; i < 3; i++) {
            if (!(fabs(angle[i]) < o->limit * o->lsb)) {
                char message[160]; /* PyErr_Format has no %g */
                snprintf(message, sizeof message, "delta angles must stay below %g rad (%.0f "
                         "LSB) per output sample to be quantized", o->limit * o->lsb, o->limit);
                PyErr_SetString(PyExc_ValueError, message);
                return NULL;
            }
            /* Python's round(): to nearest, ties to even (the default rounding mode) */
            int64_t running = o->residual[i] + (int64_t)nearbyint(angle[i] / o->lsb * (double)one);
            whole[i] = floor_shift(running + one / 2, o->fraction_bits);
            left[i] = running - whole[i] * one;
        }
        for (int i = 0; i < 3; i++) {
            o->residual[i] = left[i];
            angle[i] = (double)whole[i] * o->lsb;
        }
    }
    return Py_BuildValue("[ddd]", angle[0], angle[1], angle[2]);
}

static void Output_dealloc(Output *o)
{
    PyMem_Free(o->weights);
    PyMem_Free(o->noise);
    Py_TYPE(o)->tp_free((PyObject *)o);
}

static PyMethodDef Output_methods[] = {
    {"output", (PyCFunction)(void (*)(void))Output_output, METH_FASTCALL,
     "output(recent, end, m) -> [x, y, z]: output m from the input rows before end."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject OutputType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "gyro._stream.DeltaAngleOutput",
    .tp_doc = "DeltaAngleOutput(weights, errors, noise, lsb, quantize, *, fraction_bits, limit):"
              " gyro.stream_output.DeltaAngleOutput, compiled.",
    .tp_basicsize = sizeof(Output),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Output_init,
    .tp_dealloc = (destructor)Output_dealloc,
    .tp_methods = Output_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_stream",
    "One output of the streamed gyro, compiled (see gyro/stream_output.py).", -1, NULL};

PyMODINIT_FUNC PyInit__stream(void)
{
    if (PyType_Ready(&OutputType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    if (PyModule_AddObjectRef(m, "DeltaAngleOutput", (PyObject *)&OutputType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
