/* Plain floats between Python and C, shared by satid's two extensions (acs/_mekf.c,
 * gyro/_stream.c): reading a sequence of floats safely, building a tuple of them, checking an
 * argument count.  Header-only (static inline), included by both. */
#ifndef SATID_FLOATS_H
#define SATID_FLOATS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

/* Read exactly n floats from a sequence into out; 0 on success, -1 with an exception set. */
static inline int read_floats(PyObject *object, double *out, Py_ssize_t n, const char *name)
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

/* A new tuple of n floats, or NULL with an exception set. */
static inline PyObject *tuple_of(const double *values, Py_ssize_t n)
{
    PyObject *tuple = PyTuple_New(n);
    if (tuple == NULL)
        return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *value = PyFloat_FromDouble(values[i]);
        if (value == NULL) {
            Py_DECREF(tuple);
            return NULL;
        }
        PyTuple_SET_ITEM(tuple, i, value);
    }
    return tuple;
}

/* 0 if a function got the arguments it takes, else -1 with a TypeError set. */
static inline int arity(Py_ssize_t got, Py_ssize_t wanted, const char *function)
{
    if (got == wanted)
        return 0;
    PyErr_Format(PyExc_TypeError, "%s() takes %zd arguments, got %zd", function, wanted, got);
    return -1;
}

#endif
