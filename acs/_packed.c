/* The MEKF's per-step covariance algebra, compiled: the functions of acs/packed_covariance.py
 * (and acs.packed_covariance.transition_rows), same arguments, same results to rounding.
 *
 * Built by `pip install` where a C compiler is found (pyproject.toml, optional extension);
 * without it acs.mekf runs the Python forms.  Plain C99 on doubles, no numpy: arguments are
 * sequences of floats, results tuples of floats.  Layout of a packed covariance (21 floats):
 * Paa upper triangle (00 01 02 11 12 22), Pab row by row, Pbb upper triangle.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

/* Read exactly n floats from a sequence into out; 0 on success, -1 with a TypeError set. */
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

static PyObject *tuple_of(const double *values, Py_ssize_t n)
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

static int arity(Py_ssize_t got, Py_ssize_t wanted, const char *function)
{
    if (got == wanted)
        return 0;
    PyErr_Format(PyExc_TypeError, "%s() takes %zd arguments, got %zd", function, wanted, got);
    return -1;
}

/* The top three rows of the exact error transition for the turn phi over dt. */
static void c_transition_rows(const double *phi, double dt, double *out)
{
    double x = phi[0], y = phi[1], z = phi[2];
    double a2 = x * x + y * y + z * z, s1, c2, s3;
    if (a2 < 1e-10) { /* series of sin(a)/a, (1 - cos a)/a^2, (a - sin a)/a^3 to a^4 */
        s1 = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0);
        c2 = 0.5 - a2 / 24.0 * (1.0 - a2 / 30.0);
        s3 = 1.0 / 6.0 - a2 / 120.0 * (1.0 - a2 / 42.0);
    } else {
        double a = sqrt(a2);
        s1 = sin(a) / a;
        c2 = (1.0 - cos(a)) / a2;
        s3 = (a - sin(a)) / (a2 * a);
    }
    double xx = x * x - a2, yy = y * y - a2, zz = z * z - a2, xy = x * y, xz = x * z,
           yz = y * z, d = -dt;
    double rows[18] = {
        1.0 + c2 * xx, s1 * z + c2 * xy, -s1 * y + c2 * xz,
        d * (1.0 + s3 * xx), d * (c2 * z + s3 * xy), d * (-c2 * y + s3 * xz),
        -s1 * z + c2 * xy, 1.0 + c2 * yy, s1 * x + c2 * yz,
        d * (-c2 * z + s3 * xy), d * (1.0 + s3 * yy), d * (c2 * x + s3 * yz),
        s1 * y + c2 * xz, -s1 * x + c2 * yz, 1.0 + c2 * zz,
        d * (c2 * y + s3 * xz), d * (-c2 * x + s3 * yz), d * (1.0 + s3 * zz)};
    memcpy(out, rows, sizeof rows);
}

static PyObject *transition_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double phi[3], out[18];
    if (arity(nargs, 2, "transition_rows") || read_floats(args[0], phi, 3, "phi"))
        return NULL;
    double dt = PyFloat_AsDouble(args[1]);
    if (dt == -1.0 && PyErr_Occurred())
        return NULL;
    c_transition_rows(phi, dt, out);
    return tuple_of(out, 18);
}

/* (row, column) of each packed entry: Paa's upper triangle, Pab, Pbb's upper triangle. */
static const int PAIRS[21][2] = {
    {0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2},
    {0, 3}, {0, 4}, {0, 5}, {1, 3}, {1, 4}, {1, 5}, {2, 3}, {2, 4}, {2, 5},
    {3, 3}, {3, 4}, {3, 5}, {4, 4}, {4, 5}, {5, 5}};

/* Full 6 x 6 of a packed covariance. */
static void unpack(const double *p, double P[6][6])
{
    for (int n = 0; n < 21; n++) {
        P[PAIRS[n][0]][PAIRS[n][1]] = p[n];
        P[PAIRS[n][1]][PAIRS[n][0]] = p[n];
    }
}

/* Phi P Phi^T + Q for Phi = [[A, B], [0, I]], in the order of the Python form. */
static void c_propagate(const double *p, const double *r, const double *q, double *out)
{
    double P[6][6];
    unpack(p, P);
    double A[3][3], B[3][3], N[3][3], M[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            A[i][j] = r[6 * i + j];
            B[i][j] = r[6 * i + 3 + j];
        }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            /* N = A Pab + B Pbb,  M = A Paa + B Pab^T */
            N[i][j] = A[i][0] * P[0][3 + j] + A[i][1] * P[1][3 + j] + A[i][2] * P[2][3 + j]
                      + B[i][0] * P[3][3 + j] + B[i][1] * P[4][3 + j] + B[i][2] * P[5][3 + j];
            M[i][j] = A[i][0] * P[0][j] + A[i][1] * P[1][j] + A[i][2] * P[2][j]
                      + B[i][0] * P[3][j] + B[i][1] * P[4][j] + B[i][2] * P[5][j];
        }
    int n = 0; /* the noise is added to the diagonals only (x + 0.0 would turn -0.0 into 0.0) */
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++) {
            out[n] = M[i][0] * A[j][0] + M[i][1] * A[j][1] + M[i][2] * A[j][2]
                     + N[i][0] * B[j][0] + N[i][1] * B[j][1] + N[i][2] * B[j][2];
            if (i == j)
                out[n] += q[0];
            n++;
        }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            out[n] = N[i][j];
            if (i == j)
                out[n] += q[1];
            n++;
        }
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++) {
            out[n] = P[3 + i][3 + j];
            if (i == j)
                out[n] += q[2];
            n++;
        }
}

static PyObject *propagate(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double p[21], r[18], q[3], out[21];
    if (arity(nargs, 3, "propagate") || read_floats(args[0], p, 21, "packed")
        || read_floats(args[1], r, 18, "rows") || read_floats(args[2], q, 3, "noise"))
        return NULL;
    c_propagate(p, r, q, out);
    return tuple_of(out, 21);
}

/* The attitude rows of Phi C for a cross-covariance C = [top; bottom] (3 x 3 each). */
static void c_carry_cross(const double *t, const double *c, const double *r, double *out)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            const double *a = r + 6 * i, *b = r + 6 * i + 3;
            out[3 * i + j] = a[0] * t[j] + a[1] * t[3 + j] + a[2] * t[6 + j]
                             + b[0] * c[j] + b[1] * c[3 + j] + b[2] * c[6 + j];
        }
}

static PyObject *carry_cross(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double t[9], c[9], r[18], out[9];
    if (arity(nargs, 3, "carry_cross") || read_floats(args[0], t, 9, "top")
        || read_floats(args[1], c, 9, "bottom") || read_floats(args[2], r, 18, "rows"))
        return NULL;
    c_carry_cross(t, c, r, out);
    return tuple_of(out, 9);
}

/* Joseph update P + E K^T + K E^T (K = C S^-1, E = K S / 2 - C) and the correction K z. */
static void c_joseph(const double *p, const double *top, const double *bottom, const double *s,
                     const double *si, const double *z, double *out, double *correction)
{
    double C[6][3], K[6][3], E[6][3];
    double S[3][3] = {{s[0], s[1], s[2]}, {s[1], s[3], s[4]}, {s[2], s[4], s[5]}};
    double I[3][3] = {{si[0], si[1], si[2]}, {si[1], si[3], si[4]}, {si[2], si[4], si[5]}};
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++) {
            C[i][j] = top[3 * i + j];
            C[3 + i][j] = bottom[3 * i + j];
        }
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 3; j++)
            K[i][j] = C[i][0] * I[0][j] + C[i][1] * I[1][j] + C[i][2] * I[2][j];
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 3; j++)
            E[i][j] = 0.5 * (K[i][0] * S[0][j] + K[i][1] * S[1][j] + K[i][2] * S[2][j])
                      - C[i][j];
    for (int n = 0; n < 21; n++) {
        int i = PAIRS[n][0], j = PAIRS[n][1];
        out[n] = p[n] + E[i][0] * K[j][0] + E[i][1] * K[j][1] + E[i][2] * K[j][2]
                 + K[i][0] * E[j][0] + K[i][1] * E[j][1] + K[i][2] * E[j][2];
    }
    for (int i = 0; i < 6; i++)
        correction[i] = K[i][0] * z[0] + K[i][1] * z[1] + K[i][2] * z[2];
}

static PyObject *joseph(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double p[21], top[9], bottom[9], s[6], si[6], z[3], out[21], correction[6];
    if (arity(nargs, 6, "joseph") || read_floats(args[0], p, 21, "packed")
        || read_floats(args[1], top, 9, "top") || read_floats(args[2], bottom, 9, "bottom")
        || read_floats(args[3], s, 6, "S") || read_floats(args[4], si, 6, "S_inverse")
        || read_floats(args[5], z, 3, "residual"))
        return NULL;
    c_joseph(p, top, bottom, s, si, z, out, correction);
    PyObject *posterior = tuple_of(out, 21);
    if (posterior == NULL)
        return NULL;
    PyObject *gain = tuple_of(correction, 6);
    if (gain == NULL) {
        Py_DECREF(posterior);
        return NULL;
    }
    return Py_BuildValue("(NN)", posterior, gain);
}

/* Inverse of a symmetric 3 x 3 by its cofactors, upper triangles in and out. */
/* 0 on success, -1 for a singular S (out untouched), as Python's division by zero. */
static int c_symmetric_inverse(const double *s, double *out)
{
    double a = s[0], b = s[1], c = s[2], e = s[3], f = s[4], i = s[5];
    double m00 = e * i - f * f, m01 = c * f - b * i, m02 = b * f - c * e;
    double m11 = a * i - c * c, m12 = b * c - a * f, m22 = a * e - b * b;
    double det = a * m00 + b * m01 + c * m02;
    if (det == 0.0)
        return -1;
    out[0] = m00 / det, out[1] = m01 / det, out[2] = m02 / det;
    out[3] = m11 / det, out[4] = m12 / det, out[5] = m22 / det;
    return 0;
}

static PyObject *symmetric_inverse(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double s[6], out[6];
    if (arity(nargs, 1, "symmetric_inverse") || read_floats(args[0], s, 6, "S"))
        return NULL;
    if (c_symmetric_inverse(s, out) < 0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return NULL;
    }
    return tuple_of(out, 6);
}

/* The Hamilton product p * q: acs.rotations.multiply. */
static void c_multiply(const double *p, const double *q, double *out)
{
    double px = p[0], py = p[1], pz = p[2], pw = p[3];
    out[0] = pw * q[0] + q[3] * px + py * q[2] - pz * q[1];
    out[1] = pw * q[1] + q[3] * py + pz * q[0] - px * q[2];
    out[2] = pw * q[2] + q[3] * pz + px * q[1] - py * q[0];
    out[3] = pw * q[3] - px * q[0] - py * q[1] - pz * q[2];
}

/* q * exp(phi), renormalized: acs.rotations.turned (quaternion_from_vector, multiply). */
/* 0 on success, -1 for a zero quaternion (out untouched), as Python's division by zero. */
static int c_turned(const double *q, const double *phi, double *out)
{
    double r[4];
    double x = phi[0], y = phi[1], z = phi[2];
    double angle = sqrt(x * x + y * y + z * z);
    if (angle < 1e-8) { /* sin(a/2)/a to second order */
        double half = 0.5 - angle * angle / 48.0;
        r[0] = half * x, r[1] = half * y, r[2] = half * z, r[3] = 1.0 - angle * angle / 8.0;
    } else {
        double half = sin(0.5 * angle) / angle;
        r[0] = half * x, r[1] = half * y, r[2] = half * z, r[3] = cos(0.5 * angle);
    }
    double o[4];
    c_multiply(q, r, o);
    double norm = sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2] + o[3] * o[3]);
    if (norm == 0.0)
        return -1;
    out[0] = o[0] / norm, out[1] = o[1] / norm, out[2] = o[2] / norm, out[3] = o[3] / norm;
    return 0;
}

static PyObject *turned(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double q[4], phi[3], out[4];
    if (arity(nargs, 2, "turned") || read_floats(args[0], q, 4, "q")
        || read_floats(args[1], phi, 3, "phi"))
        return NULL;
    if (c_turned(q, phi, out) < 0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return NULL;
    }
    return tuple_of(out, 4);
}


/* ---- The filter's core: acs.filter_core.PythonCore, compiled ------------------------------ */

#define TOLERANCE 1e-9

typedef struct {
    double t, q[4], bias[3], P[21], delta[3], dt, rows[18], phi[3];
    int ready; /* P and rows done (the covariance step is no longer deferred) */
} Step;

typedef struct {
    double tag, until, top[9], bottom[9], S[6], Si[6], z[3];
} Correction;

typedef struct {
    PyObject_HEAD
    double t, q[4], bias[3], P[21], arw, rrw, max_latency;
    Step *steps;
    Py_ssize_t count, capacity, deferred;
    Correction *pending;
    Py_ssize_t npending, cpending;
    PyObject *record; /* list of packed covariances at each step's start, or NULL */
} Core;

static void noise_terms(const Core *c, double dt, double *out)
{
    double v2 = c->arw * c->arw, u2 = c->rrw * c->rrw;
    out[0] = v2 * dt + u2 * pow(dt, 3.0) / 3.0;
    out[1] = -u2 * pow(dt, 2.0) / 2.0;
    out[2] = u2 * dt;
}

static void corrected(double *q, double *bias, const double *correction)
{
    double turned_q[4];
    c_turned(q, correction, turned_q);
    memcpy(q, turned_q, sizeof turned_q);
    for (int i = 0; i < 3; i++)
        bias[i] = bias[i] + correction[3 + i];
}

static int grow_steps(Core *c)
{
    if (c->count < c->capacity)
        return 0;
    Py_ssize_t capacity = c->capacity ? 2 * c->capacity : 16;
    Step *steps = PyMem_Realloc(c->steps, capacity * sizeof(Step));
    if (steps == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    c->steps = steps, c->capacity = capacity;
    return 0;
}

static int catch_up(Core *c)
{
    for (Py_ssize_t i = c->count - c->deferred; i < c->count; i++) {
        Step *step = &c->steps[i];
        if (c->record != NULL) {
            PyObject *start = tuple_of(c->P, 21);
            if (start == NULL || PyList_Append(c->record, start) < 0) {
                Py_XDECREF(start);
                return -1;
            }
            Py_DECREF(start);
        }
        double noise[3], next[21];
        c_transition_rows(step->phi, step->dt, step->rows);
        memcpy(step->P, c->P, sizeof c->P);
        step->ready = 1;
        noise_terms(c, step->dt, noise);
        c_propagate(c->P, step->rows, noise, next);
        memcpy(c->P, next, sizeof next);
    }
    c->deferred = 0;
    return 0;
}

static void correct_history(Core *c, const Correction *k)
{
    double top[9];
    memcpy(top, k->top, sizeof top);
    for (Py_ssize_t i = 0; i < c->count; i++) {
        Step *step = &c->steps[i];
        if (!(k->tag - TOLERANCE <= step->t && step->t < k->until - TOLERANCE))
            continue;
        double posterior[21], correction[6], carried[9];
        c_joseph(step->P, top, k->bottom, k->S, k->Si, k->z, posterior, correction);
        corrected(step->q, step->bias, correction);
        memcpy(step->P, posterior, sizeof posterior);
        c_carry_cross(top, k->bottom, step->rows, carried);
        memcpy(top, carried, sizeof top);
    }
}

static void settle(Core *c, double tag)
{
    Py_ssize_t waiting = 0;
    for (Py_ssize_t i = 0; i < c->npending; i++)
        if (c->pending[i].until > tag + TOLERANCE)
            c->pending[waiting++] = c->pending[i];
    c->npending = 0;
    for (Py_ssize_t i = 0; i < waiting; i++)
        correct_history(c, &c->pending[i]);
}

/* Index of the stored period that starts at tag, splitting the one it falls in; -1 with an
 * exception set when none starts at or before it. */
static Py_ssize_t step_at(Core *c, double tag)
{
    Py_ssize_t index = c->count - 1;
    while (index >= 0 && c->steps[index].t > tag + TOLERANCE)
        index--;
    if (index < 0) {
        PyObject *value = PyFloat_FromDouble(tag);
        if (value != NULL) {
            PyErr_SetObject(PyExc_LookupError, value);
            Py_DECREF(value);
        }
        return -1;
    }
    double before = tag - c->steps[index].t;
    if (before <= TOLERANCE)
        return index;
    if (grow_steps(c) < 0)
        return -1;
    Step *step = &c->steps[index];
    double after = step->dt - before, share = before / step->dt, part[3], rest[3], phi[3],
           turn[3], noise[3];
    for (int i = 0; i < 3; i++) {
        part[i] = step->delta[i] * share;
        rest[i] = step->delta[i] - part[i];
        phi[i] = part[i] - step->bias[i] * before;
        turn[i] = rest[i] - step->bias[i] * after;
    }
    Step at_tag;
    at_tag.t = tag;
    c_turned(step->q, phi, at_tag.q);
    memcpy(at_tag.bias, step->bias, sizeof at_tag.bias);
    c_transition_rows(phi, before, step->rows);
    noise_terms(c, before, noise);
    c_propagate(step->P, step->rows, noise, at_tag.P);
    memcpy(at_tag.delta, rest, sizeof rest);
    at_tag.dt = after;
    c_transition_rows(turn, after, at_tag.rows);
    memcpy(at_tag.phi, turn, sizeof turn);
    at_tag.ready = 1;
    memcpy(step->delta, part, sizeof part);
    step->dt = before;
    memcpy(step->phi, phi, sizeof phi);
    memmove(&c->steps[index + 2], &c->steps[index + 1],
            (c->count - index - 1) * sizeof(Step));
    c->steps[index + 1] = at_tag;
    c->count++;
    return index + 1;
}

static void rotation_vector(const double *q, double *out)
{
    double x = q[0], y = q[1], z = q[2], w = q[3];
    if (w < 0.0)
        x = -x, y = -y, z = -z, w = -w;
    double sine = sqrt(x * x + y * y + z * z), scale;
    if (sine < 1e-8)
        scale = 2.0 / w * (1.0 + sine * sine / (3.0 * w * w));
    else
        scale = 2.0 * atan2(sine, w) / sine;
    out[0] = scale * x, out[1] = scale * y, out[2] = scale * z;
}

static PyObject *Core_propagate(Core *c, PyObject *const *args, Py_ssize_t nargs)
{
    double v[4];
    if (arity(nargs, 4, "propagate"))
        return NULL;
    for (int i = 0; i < 4; i++) {
        v[i] = PyFloat_AsDouble(args[i]);
        if (v[i] == -1.0 && PyErr_Occurred())
            return NULL;
    }
    if (grow_steps(c) < 0)
        return NULL;
    double dt = v[3];
    Step *step = &c->steps[c->count++];
    step->t = c->t;
    memcpy(step->q, c->q, sizeof c->q);
    memcpy(step->bias, c->bias, sizeof c->bias);
    for (int i = 0; i < 3; i++) {
        step->delta[i] = v[i];
        step->phi[i] = v[i] - c->bias[i] * dt;
    }
    step->dt = dt;
    step->ready = 0;
    c->deferred++;
    c->t += dt;
    double turned_q[4];
    c_turned(c->q, step->phi, turned_q);
    memcpy(c->q, turned_q, sizeof turned_q);
    double cutoff = c->t - c->max_latency - TOLERANCE;
    while (c->steps[0].t < cutoff && c->count > 1) {
        if (!c->steps[0].ready && catch_up(c) < 0)
            return NULL;
        memmove(&c->steps[0], &c->steps[1], (c->count - 1) * sizeof(Step));
        c->count--;
    }
    Py_RETURN_NONE;
}

static PyObject *Core_update(Core *c, PyObject *const *args, Py_ssize_t nargs)
{
    double fix[4], noise[6];
    if (arity(nargs, 3, "update") || read_floats(args[0], fix, 4, "fix")
        || read_floats(args[1], noise, 6, "noise"))
        return NULL;
    double tag = PyFloat_AsDouble(args[2]);
    if (tag == -1.0 && PyErr_Occurred())
        return NULL;
    if (!isfinite(tag)) {
        PyErr_SetString(PyExc_ValueError, "tag must be a finite time");
        return NULL;
    }
    if (catch_up(c) < 0)
        return NULL;
    settle(c, tag);
    Py_ssize_t first = c->count;
    if (tag < c->t - TOLERANCE && (first = step_at(c, tag)) < 0)
        return NULL;
    const double *q = first < c->count ? c->steps[first].q : c->q;
    const double *P = first < c->count ? c->steps[first].P : c->P;
    double inverse[4] = {-q[0], -q[1], -q[2], q[3]}, relative[4], residual[3], S[6], Si[6];
    c_multiply(inverse, fix, relative);
    rotation_vector(relative, residual);
    for (int i = 0; i < 6; i++)
        S[i] = P[i] + noise[i];
    if (c_symmetric_inverse(S, Si) < 0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return NULL;
    }
    double top[9] = {P[0], P[1], P[2], P[1], P[3], P[4], P[2], P[4], P[5]};
    double bottom[9] = {P[6], P[9], P[12], P[7], P[10], P[13], P[8], P[11], P[14]};
    if (first < c->count) {
        if (c->npending == c->cpending) {
            Py_ssize_t capacity = c->cpending ? 2 * c->cpending : 8;
            Correction *pending = PyMem_Realloc(c->pending, capacity * sizeof(Correction));
            if (pending == NULL)
                return PyErr_NoMemory();
            c->pending = pending, c->cpending = capacity;
        }
        Correction *k = &c->pending[c->npending++];
        k->tag = c->steps[first].t, k->until = c->t;
        memcpy(k->top, top, sizeof top);
        memcpy(k->bottom, bottom, sizeof bottom);
        memcpy(k->S, S, sizeof S);
        memcpy(k->Si, Si, sizeof Si);
        memcpy(k->z, residual, sizeof residual);
    }
    for (Py_ssize_t i = first; i < c->count; i++) {
        double carried[9];
        c_carry_cross(top, bottom, c->steps[i].rows, carried);
        memcpy(top, carried, sizeof top);
    }
    double posterior[21], correction[6];
    c_joseph(c->P, top, bottom, S, Si, residual, posterior, correction);
    memcpy(c->P, posterior, sizeof posterior);
    corrected(c->q, c->bias, correction);
    PyObject *r = tuple_of(residual, 3);
    if (r == NULL)
        return NULL;
    PyObject *s = tuple_of(S, 6);
    if (s == NULL) {
        Py_DECREF(r);
        return NULL;
    }
    return Py_BuildValue("(NN)", r, s);
}

static PyObject *Core_covariance(Core *c, PyObject *unused)
{
    if (catch_up(c) < 0)
        return NULL;
    return tuple_of(c->P, 21);
}

static PyObject *Core_record(Core *c, PyObject *unused)
{
    if (catch_up(c) < 0)
        return NULL;
    return c->record ? PyList_GetSlice(c->record, 0, PyList_GET_SIZE(c->record)) : PyList_New(0);
}

static PyObject *Core_oldest(Core *c, PyObject *unused)
{
    if (c->count == 0)
        Py_RETURN_NONE;
    return PyFloat_FromDouble(c->steps[0].t);
}

static PyObject *Core_get_t(Core *c, void *closure) { return PyFloat_FromDouble(c->t); }
static PyObject *Core_get_q(Core *c, void *closure) { return tuple_of(c->q, 4); }
static PyObject *Core_get_bias(Core *c, void *closure) { return tuple_of(c->bias, 3); }

static int Core_init(Core *c, PyObject *args, PyObject *kwargs)
{
    PyObject *q, *bias, *P;
    double t0, arw, rrw, max_latency;
    int record;
    static char *names[] = {"t0", "q", "bias", "P", "arw", "rrw", "max_latency", "record",
                            NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "dOOOdddp", names, &t0, &q, &bias, &P, &arw,
                                     &rrw, &max_latency, &record))
        return -1;
    if (read_floats(q, c->q, 4, "q") || read_floats(bias, c->bias, 3, "bias")
        || read_floats(P, c->P, 21, "P"))
        return -1;
    c->t = t0, c->arw = arw, c->rrw = rrw, c->max_latency = max_latency;
    c->count = c->deferred = c->npending = 0;
    Py_CLEAR(c->record);
    if (record && (c->record = PyList_New(0)) == NULL)
        return -1;
    return 0;
}

static void Core_dealloc(Core *c)
{
    PyMem_Free(c->steps);
    PyMem_Free(c->pending);
    Py_XDECREF(c->record);
    Py_TYPE(c)->tp_free((PyObject *)c);
}

static PyMethodDef Core_methods[] = {
    {"propagate", (PyCFunction)(void (*)(void))Core_propagate, METH_FASTCALL,
     "propagate(dx, dy, dz, dt): one gyro period."},
    {"update", (PyCFunction)(void (*)(void))Core_update, METH_FASTCALL,
     "update(fix, noise, tag) -> (residual, S): one star tracker fix."},
    {"covariance", (PyCFunction)Core_covariance, METH_NOARGS, "The current covariance."},
    {"record", (PyCFunction)Core_record, METH_NOARGS,
     "The covariance at the start of every step so far."},
    {"oldest", (PyCFunction)Core_oldest, METH_NOARGS,
     "Start of the oldest stored gyro period, or None."},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef Core_getset[] = {
    {"t", (getter)Core_get_t, NULL, "time of the estimate [s]", NULL},
    {"q", (getter)Core_get_q, NULL, "attitude quaternion (x, y, z, w)", NULL},
    {"bias", (getter)Core_get_bias, NULL, "gyro bias [rad/s]", NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject CoreType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "acs._packed.Core",
    .tp_doc = "Core(t0, q, bias, P, arw, rrw, max_latency, record): "
              "acs.filter_core.PythonCore, compiled.",
    .tp_basicsize = sizeof(Core),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Core_init,
    .tp_dealloc = (destructor)Core_dealloc,
    .tp_methods = Core_methods,
    .tp_getset = Core_getset,
};

static PyMethodDef methods[] = {
    {"transition_rows", (PyCFunction)(void (*)(void))transition_rows, METH_FASTCALL,
     "transition_rows(phi, dt): acs.packed_covariance.transition_rows, compiled."},
    {"propagate", (PyCFunction)(void (*)(void))propagate, METH_FASTCALL,
     "propagate(packed, rows, noise): acs.packed_covariance.propagate, compiled."},
    {"carry_cross", (PyCFunction)(void (*)(void))carry_cross, METH_FASTCALL,
     "carry_cross(top, bottom, rows): acs.packed_covariance.carry_cross, compiled."},
    {"joseph", (PyCFunction)(void (*)(void))joseph, METH_FASTCALL,
     "joseph(packed, top, bottom, S, S_inverse, residual): acs.packed_covariance.joseph, "
     "compiled."},
    {"turned", (PyCFunction)(void (*)(void))turned, METH_FASTCALL,
     "turned(q, phi): acs.rotations.turned, compiled."},
    {"symmetric_inverse", (PyCFunction)(void (*)(void))symmetric_inverse, METH_FASTCALL,
     "symmetric_inverse(S): acs.packed_covariance.symmetric_inverse, compiled."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_packed",
    "The MEKF's per-step covariance algebra, compiled (see acs/packed_covariance.py).", -1,
    methods};

PyMODINIT_FUNC PyInit__packed(void)
{
    if (PyType_Ready(&CoreType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    Py_INCREF(&CoreType);
    if (PyModule_AddObject(m, "Core", (PyObject *)&CoreType) < 0) {
        Py_DECREF(&CoreType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
