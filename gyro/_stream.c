/* One output of the streamed gyro, compiled: gyro.stream.GyroStream._output and
 * gyro.quantizer.DeltaAngleQuantizer.one in one call, the same operations in the same order
 * (built with -ffp-contract=off, so the same bits; tests/test_gyro_stream.py).
 *
 * Built by `pip install` where a C compiler is found (an optional extension); without it the
 * stream runs the Python forms.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>

#define FRACTION_BITS 24 /* gyro.quantizer.FRACTION_BITS */
#define LIMIT 67108864.0 /* 2**26: largest |delta angle| [LSB] */

static int read_floats(PyObject *object, double *out, Py_ssize_t n, const char *name)
{
    if (PyList_CheckExact(object) && PyList_GET_SIZE(object) == n) {
        /* a list of exact floats: reading them runs no Python code, so nothing can change */
        Py_ssize_t i = 0;
        while (i < n && PyFloat_CheckExact(PyList_GET_ITEM(object, i)))
            i++;
        if (i == n) {
            for (i = 0; i < n; i++)
                out[i] = PyFloat_AS_DOUBLE(PyList_GET_ITEM(object, i));
            return 0;
        }
    }
    /* else a snapshot (the same object for a tuple): converting an item cannot change the rest */
    PyObject *items = PySequence_Tuple(object);
    if (items == NULL)
        return -1;
    if (PyTuple_GET_SIZE(items) != n) {
        PyErr_Format(PyExc_TypeError, "%s must hold %zd floats, got %zd", name, n,
                     PyTuple_GET_SIZE(items));
        Py_DECREF(items);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(items, i));
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(items);
            return -1;
        }
    }
    Py_DECREF(items);
    return 0;
}

/* floor(n / 2**FRACTION_BITS), as Python's >> on ints */
static int64_t floor_shift(int64_t n)
{
    return n >= 0 ? n >> FRACTION_BITS : -((-n - 1) >> FRACTION_BITS) - 1;
}

/* output(weights, recent, end, errors, noise, lsb, residual) -> [x, y, z]
 *   weights: the S input weights, oldest first; recent: list of rows [x, y, z] of floats,
 *   of which rows end - S .. end - 1 are summed; errors: None or the 9 entries of E row by
 *   row; noise: this output's 3 noise angles; residual: None (no quantization) or the list
 *   of 3 carried residuals (ints, updated in place), lsb the delta-angle LSB [rad]. */
static PyObject *output(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "output() takes 7 arguments");
        return NULL;
    }
    Py_ssize_t end = PyLong_AsSsize_t(args[2]);
    if (end == -1 && PyErr_Occurred())
        return NULL;
    if (!PyList_Check(args[0]) || !PyList_Check(args[1])) {
        PyErr_SetString(PyExc_TypeError, "weights and recent must be lists");
        return NULL;
    }
    Py_ssize_t S = PyList_GET_SIZE(args[0]);
    if (end < S || end > PyList_GET_SIZE(args[1])) {
        PyErr_SetString(PyExc_IndexError, "end out of the recent samples");
        return NULL;
    }
    /* snapshots: converting an item cannot change what is summed (cheap next to the sum) */
    PyObject *weights = PyList_GetSlice(args[0], 0, S);
    PyObject *recent = weights ? PyList_GetSlice(args[1], end - S, end) : NULL;
    if (recent == NULL) {
        Py_XDECREF(weights);
        return NULL;
    }
    double x = 0.0, y = 0.0, z = 0.0;
    for (Py_ssize_t s = 0; s < S; s++) {
        double w = PyFloat_AsDouble(PyList_GET_ITEM(weights, s));
        double row[3];
        if ((w == -1.0 && PyErr_Occurred())
            || read_floats(PyList_GET_ITEM(recent, s), row, 3, "a rate sample")) {
            Py_DECREF(weights);
            Py_DECREF(recent);
            return NULL;
        }
        x += w * row[0];
        y += w * row[1];
        z += w * row[2];
    }
    Py_DECREF(weights);
    Py_DECREF(recent);
    if (args[3] != Py_None) {
        double e[9];
        if (read_floats(args[3], e, 9, "errors"))
            return NULL;
        double ex = e[0] * x + e[1] * y + e[2] * z, ey = e[3] * x + e[4] * y + e[5] * z,
               ez = e[6] * x + e[7] * y + e[8] * z;
        x = ex, y = ey, z = ez;
    }
    double n[3];
    if (read_floats(args[4], n, 3, "noise"))
        return NULL;
    double angle[3] = {x + n[0], y + n[1], z + n[2]};
    if (args[6] != Py_None) {
        double lsb = PyFloat_AsDouble(args[5]);
        if (lsb == -1.0 && PyErr_Occurred())
            return NULL;
        PyObject *residual = args[6];
        if (!PyList_Check(residual) || PyList_GET_SIZE(residual) != 3) {
            PyErr_SetString(PyExc_TypeError, "residual must be a list of 3 ints");
            return NULL;
        }
        for (int i = 0; i < 3; i++) {
            if (!(fabs(angle[i]) < LIMIT * lsb)) {
                PyErr_Format(PyExc_ValueError,
                             "delta angles must stay below %g rad (2**26 LSB) per output "
                             "sample to be quantized", LIMIT * lsb);
                return NULL;
            }
            PyObject *item = PyList_GET_ITEM(residual, i);
            if (!PyLong_CheckExact(item)) {
                PyErr_SetString(PyExc_TypeError, "residual must be a list of 3 ints");
                return NULL;
            }
            int64_t carried = PyLong_AsLongLong(item);
            if (carried == -1 && PyErr_Occurred())
                return NULL;
            /* Python's round(): to nearest, ties to even (the default rounding mode) */
            double scaled = nearbyint(angle[i] / lsb * (double)(1LL << FRACTION_BITS));
            int64_t running = carried + (int64_t)scaled;
            int64_t whole = floor_shift(running + (1LL << (FRACTION_BITS - 1)));
            PyObject *left = PyLong_FromLongLong(running - whole * (1LL << FRACTION_BITS));
            if (left == NULL)
                return NULL;
            if (PyList_SetItem(residual, i, left) < 0) /* steals the reference */
                return NULL;
            angle[i] = (double)whole * lsb;
        }
    }
    return Py_BuildValue("[ddd]", angle[0], angle[1], angle[2]);
}

static PyMethodDef methods[] = {
    {"output", (PyCFunction)(void (*)(void))output, METH_FASTCALL,
     "output(weights, recent, end, errors, noise, lsb, residual): one streamed gyro output."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_stream",
    "One output of the streamed gyro, compiled (see gyro/stream.py).", -1, methods};

PyMODINIT_FUNC PyInit__stream(void) { return PyModule_Create(&module); }
