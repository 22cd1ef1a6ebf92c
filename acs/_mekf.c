/* The MEKF compiled: acs.filter_core.DelayedStateFilter's algorithm on plain doubles, the fast
 * form of the filter acs.Mekf runs (acs.kernels chooses it where it was built).
 *
 * The same steps as the numpy form (acs/filter_core.py, acs/mekf_algebra.py), written out on
 * the structure of the problem: the covariance is kept as its 21 distinct entries (Paa's upper
 * triangle 00 01 02 11 12 22, Pab row by row, Pbb's upper triangle); the transition is
 * Phi = [[A, B], [0, I]], so only its top rows are stored; a fix (H = [I 0]) works on the
 * 6 x 3 cross-covariance C of a state with the attitude error at its tag, and the Joseph form
 * is P - K C^T - C K^T + K S K^T with K = C S^-1.  Tested against the numpy form within stated
 * tolerances (tests/test_acs_mekf.py).  Constants (time tolerance, series cut-offs) are given by
 * Python at construction.  The stored gyro periods are a ring buffer.
 */
#include "satid_floats.h"
#include <math.h>
#include <string.h>

/* ---- algebra on plain doubles ------------------------------------------------------------ */

/* The top three rows of the exact error transition for the turn phi over dt. */
static void transition_rows(const double *phi, double dt, double series_below, double *out)
{
    double x = phi[0], y = phi[1], z = phi[2];
    double a2 = x * x + y * y + z * z, s1, c2, s3;
    if (a2 < series_below) { /* series of sin(a)/a, (1 - cos a)/a^2, (a - sin a)/a^3 to a^4 */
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

/* (row, column) of each packed entry: Paa's upper triangle, Pab, Pbb's upper triangle. */
static const int PAIRS[21][2] = {
    {0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2},
    {0, 3}, {0, 4}, {0, 5}, {1, 3}, {1, 4}, {1, 5}, {2, 3}, {2, 4}, {2, 5},
    {3, 3}, {3, 4}, {3, 5}, {4, 4}, {4, 5}, {5, 5}};

/* Phi P Phi^T + Q for Phi = [[A, B], [0, I]] (rows r: A and B side by side) and
 * Q = [[qa I, qx I], [qx I, qb I]]. */
static void propagate_packed(const double *p, const double *r, const double *q, double *out)
{
    double P[6][6];
    for (int n = 0; n < 21; n++)
        P[PAIRS[n][0]][PAIRS[n][1]] = P[PAIRS[n][1]][PAIRS[n][0]] = p[n];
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

/* The attitude rows of Phi C for a cross-covariance C = [top; bottom] (3 x 3 each, in place;
 * the bias rows are unchanged by [0 I]). */
static void carry_cross(double *top, const double *bottom, const double *r)
{
    double out[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            const double *a = r + 6 * i, *b = r + 6 * i + 3;
            out[3 * i + j] = a[0] * top[j] + a[1] * top[3 + j] + a[2] * top[6 + j]
                             + b[0] * bottom[j] + b[1] * bottom[3 + j] + b[2] * bottom[6 + j];
        }
    memcpy(top, out, sizeof out);
}

/* Inverse of a symmetric 3 x 3 by its cofactors, upper triangles in and out;
 * -1 (out untouched) for a singular S. */
static int symmetric_inverse(const double *s, double *out)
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

/* Joseph update of a packed covariance p in place, P + E K^T + K E^T (K = C S^-1,
 * E = K S / 2 - C), and the correction K z; -1 with ZeroDivisionError for a singular S. */
static int joseph(double *p, const double *top, const double *bottom, const double *s,
                  const double *z, double *correction)
{
    double si[6];
    if (symmetric_inverse(s, si) < 0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "singular innovation covariance");
        return -1;
    }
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
        p[n] = p[n] + E[i][0] * K[j][0] + E[i][1] * K[j][1] + E[i][2] * K[j][2]
               + K[i][0] * E[j][0] + K[i][1] * E[j][1] + K[i][2] * E[j][2];
    }
    for (int i = 0; i < 6; i++)
        correction[i] = K[i][0] * z[0] + K[i][1] * z[1] + K[i][2] * z[2];
    return 0;
}

/* The Hamilton product p * q: acs.rotations.multiply. */
static void multiply(const double *p, const double *q, double *out)
{
    double px = p[0], py = p[1], pz = p[2], pw = p[3];
    out[0] = pw * q[0] + q[3] * px + py * q[2] - pz * q[1];
    out[1] = pw * q[1] + q[3] * py + pz * q[0] - px * q[2];
    out[2] = pw * q[2] + q[3] * pz + px * q[1] - py * q[0];
    out[3] = pw * q[3] - px * q[0] - py * q[1] - pz * q[2];
}

/* q * exp(phi), renormalized, in place: acs.rotations.rotated_by; -1 with ZeroDivisionError
 * (q untouched) for a zero quaternion, as in Python. */
static int rotate(double *q, const double *phi, double small_angle)
{
    double r[4];
    double x = phi[0], y = phi[1], z = phi[2];
    double angle = sqrt(x * x + y * y + z * z);
    if (angle < small_angle) { /* sin(a/2)/a to second order */
        double half = 0.5 - angle * angle / 48.0;
        r[0] = half * x, r[1] = half * y, r[2] = half * z, r[3] = 1.0 - angle * angle / 8.0;
    } else {
        double half = sin(0.5 * angle) / angle;
        r[0] = half * x, r[1] = half * y, r[2] = half * z, r[3] = cos(0.5 * angle);
    }
    double o[4];
    multiply(q, r, o);
    double norm = sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2] + o[3] * o[3]);
    if (norm == 0.0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero (a zero quaternion)");
        return -1;
    }
    q[0] = o[0] / norm, q[1] = o[1] / norm, q[2] = o[2] / norm, q[3] = o[3] / norm;
    return 0;
}

/* Rotation vector of a unit quaternion: acs.rotations.rotation_vector. */
static void rotation_vector(const double *q, double small_angle, double *out)
{
    double x = q[0], y = q[1], z = q[2], w = q[3];
    if (w < 0.0)
        x = -x, y = -y, z = -z, w = -w;
    double sine = sqrt(x * x + y * y + z * z), scale;
    if (sine < small_angle)
        scale = 2.0 / w * (1.0 + sine * sine / (3.0 * w * w));
    else
        scale = 2.0 * atan2(sine, w) / sine;
    out[0] = scale * x, out[1] = scale * y, out[2] = scale * z;
}

/* rotated_by(small_angle, q, phi) -> q * exp(phi) */
static PyObject *rotated_by(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double q[4], phi[3];
    if (arity(nargs, 3, "rotated_by") || read_floats(args[1], q, 4, "q")
        || read_floats(args[2], phi, 3, "phi"))
        return NULL;
    double small_angle = PyFloat_AsDouble(args[0]);
    if ((small_angle == -1.0 && PyErr_Occurred()) || rotate(q, phi, small_angle) < 0)
        return NULL;
    return tuple_of(q, 4);
}

/* ---- the filter ---------------------------------------------------------------------------- */

/* One stored gyro period, 55 doubles in the order of acs.filter_core.STEP_SIZE. */
typedef struct {
    double t, q[4], bias[3], P[21], delta[3], dt, rows[18], phi[3];
    double ready; /* 1.0: P and rows done (the covariance step is no longer deferred) */
} Step;

/* A fix's correction waiting for the stored periods in [tag, until): CORRECTION_SIZE doubles. */
typedef struct {
    double tag, until, top[9], bottom[9], S[6], z[3];
} Correction;

#define STEP_DOUBLES 55
#define CORRECTION_DOUBLES 29
_Static_assert(sizeof(Step) == STEP_DOUBLES * sizeof(double), "Step is 55 doubles");
_Static_assert(sizeof(Correction) == CORRECTION_DOUBLES * sizeof(double),
               "Correction is 29 doubles");

typedef struct {
    PyObject_HEAD
    double t, q[4], bias[3], P[21], arw, rrw, max_latency;
    double tolerance, series_below, small_angle; /* given by Python */
    Step *steps;            /* ring buffer of capacity (a power of two) entries */
    Py_ssize_t head, count, capacity, deferred;
    Correction *pending;
    Py_ssize_t npending, cpending;
    PyObject *record; /* list of packed covariances at each step's start, or NULL */
} Filter;

/* Stored period i (0: the oldest). */
static inline Step *step_of(const Filter *f, Py_ssize_t i)
{
    return &f->steps[(f->head + i) & (f->capacity - 1)];
}

static void noise_terms(const Filter *f, double dt, double *out)
{
    double v2 = f->arw * f->arw, u2 = f->rrw * f->rrw;
    out[0] = v2 * dt + u2 * pow(dt, 3.0) / 3.0;
    out[1] = -u2 * pow(dt, 2.0) / 2.0;
    out[2] = u2 * dt;
}

/* The MEKF's reset q <- q * exp(dtheta), b <- b + db; -1 with an exception set. */
static int reset(const Filter *f, double *q, double *bias, const double *correction)
{
    if (rotate(q, correction, f->small_angle) < 0)
        return -1;
    for (int i = 0; i < 3; i++)
        bias[i] = bias[i] + correction[3 + i];
    return 0;
}

/* Room for one more stored period (the ring unrolled into a buffer twice the size). */
static int reserve_step(Filter *f)
{
    if (f->count < f->capacity)
        return 0;
    Py_ssize_t capacity = f->capacity ? 2 * f->capacity : 16;
    Step *steps = PyMem_Malloc(capacity * sizeof(Step));
    if (steps == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    for (Py_ssize_t i = 0; i < f->count; i++)
        steps[i] = *step_of(f, i);
    PyMem_Free(f->steps);
    f->steps = steps, f->capacity = capacity, f->head = 0;
    return 0;
}

static int reserve_correction(Filter *f)
{
    if (f->npending < f->cpending)
        return 0;
    Py_ssize_t capacity = f->cpending ? 2 * f->cpending : 8;
    Correction *pending = PyMem_Realloc(f->pending, capacity * sizeof(Correction));
    if (pending == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    f->pending = pending, f->cpending = capacity;
    return 0;
}

/* The deferred covariance steps, oldest first. */
static int catch_up(Filter *f)
{
    for (Py_ssize_t i = f->count - f->deferred; i < f->count; i++) {
        Step *step = step_of(f, i);
        if (f->record != NULL) {
            PyObject *start = tuple_of(f->P, 21);
            if (start == NULL || PyList_Append(f->record, start) < 0) {
                Py_XDECREF(start);
                return -1;
            }
            Py_DECREF(start);
        }
        double noise[3], next[21];
        transition_rows(step->phi, step->dt, f->series_below, step->rows);
        memcpy(step->P, f->P, sizeof f->P);
        step->ready = 1.0;
        noise_terms(f, step->dt, noise);
        propagate_packed(f->P, step->rows, noise, next);
        memcpy(f->P, next, sizeof next);
    }
    f->deferred = 0;
    return 0;
}

/* Apply correction k to the stored periods that start in [k->tag, k->until). */
static int correct_history(Filter *f, const Correction *k)
{
    double top[9];
    memcpy(top, k->top, sizeof top);
    for (Py_ssize_t i = 0; i < f->count; i++) {
        Step *step = step_of(f, i);
        if (!(k->tag - f->tolerance <= step->t && step->t < k->until - f->tolerance))
            continue;
        double correction[6];
        if (joseph(step->P, top, k->bottom, k->S, k->z, correction) < 0
            || reset(f, step->q, step->bias, correction) < 0)
            return -1;
        carry_cross(top, k->bottom, step->rows);
    }
    return 0;
}

/* Bring the stored periods from tag on up to date with the earlier fixes (filter_core.settle). */
static int settle(Filter *f, double tag)
{
    Py_ssize_t waiting = 0;
    for (Py_ssize_t i = 0; i < f->npending; i++)
        if (f->pending[i].until > tag + f->tolerance)
            f->pending[waiting++] = f->pending[i];
    f->npending = 0;
    for (Py_ssize_t i = 0; i < waiting; i++)
        if (correct_history(f, &f->pending[i]) < 0)
            return -1;
    return 0;
}

/* Index of the stored period that starts at tag, splitting the one it falls in; -1 with an
 * exception set (LookupError when none starts at or before it). */
static Py_ssize_t period_at(Filter *f, double tag)
{
    Py_ssize_t index = f->count - 1;
    while (index >= 0 && step_of(f, index)->t > tag + f->tolerance)
        index--;
    if (index < 0) {
        PyObject *value = PyFloat_FromDouble(tag);
        if (value != NULL) {
            PyErr_SetObject(PyExc_LookupError, value);
            Py_DECREF(value);
        }
        return -1;
    }
    double before = tag - step_of(f, index)->t;
    if (before <= f->tolerance)
        return index;
    if (reserve_step(f) < 0)
        return -1;
    Step *step = step_of(f, index);
    double after = step->dt - before, share = before / step->dt, part[3], rest[3], phi[3],
           turn[3], noise[3];
    for (int i = 0; i < 3; i++) {
        part[i] = step->delta[i] * share;
        rest[i] = step->delta[i] - part[i];
        phi[i] = part[i] - step->bias[i] * before;
        turn[i] = rest[i] - step->bias[i] * after;
    }
    Step at_tag = *step;
    at_tag.t = tag;
    if (rotate(at_tag.q, phi, f->small_angle) < 0)
        return -1;
    transition_rows(phi, before, f->series_below, step->rows);
    noise_terms(f, before, noise);
    propagate_packed(step->P, step->rows, noise, at_tag.P);
    memcpy(at_tag.delta, rest, sizeof rest);
    at_tag.dt = after;
    transition_rows(turn, after, f->series_below, at_tag.rows);
    memcpy(at_tag.phi, turn, sizeof turn);
    at_tag.ready = 1.0;
    memcpy(step->delta, part, sizeof part);
    step->dt = before;
    memcpy(step->phi, phi, sizeof phi);
    for (Py_ssize_t i = f->count; i > index + 1; i--)
        *step_of(f, i) = *step_of(f, i - 1);
    *step_of(f, index + 1) = at_tag;
    f->count++;
    return index + 1;
}

static PyObject *Filter_propagate(Filter *f, PyObject *const *args, Py_ssize_t nargs)
{
    double v[4];
    if (arity(nargs, 4, "propagate"))
        return NULL;
    for (int i = 0; i < 4; i++) {
        v[i] = PyFloat_AsDouble(args[i]);
        if (v[i] == -1.0 && PyErr_Occurred())
            return NULL;
    }
    double dt = v[3], phi[3], q[4];
    for (int i = 0; i < 3; i++)
        phi[i] = v[i] - f->bias[i] * dt;
    memcpy(q, f->q, sizeof q);
    if (rotate(q, phi, f->small_angle) < 0 || reserve_step(f) < 0)
        return NULL;
    Step *step = step_of(f, f->count++);
    step->t = f->t;
    memcpy(step->q, f->q, sizeof f->q);
    memcpy(step->bias, f->bias, sizeof f->bias);
    memcpy(step->delta, v, sizeof step->delta);
    memcpy(step->phi, phi, sizeof phi);
    step->dt = dt;
    step->ready = 0.0;
    f->deferred++;
    f->t += dt;
    memcpy(f->q, q, sizeof q);
    double cutoff = f->t - f->max_latency - f->tolerance;
    while (step_of(f, 0)->t < cutoff && f->count > 1) {
        if (step_of(f, 0)->ready == 0.0 && catch_up(f) < 0)
            return NULL;
        f->head = (f->head + 1) & (f->capacity - 1);
        f->count--;
    }
    Py_RETURN_NONE;
}

static PyObject *Filter_update(Filter *f, PyObject *const *args, Py_ssize_t nargs)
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
    if (catch_up(f) < 0 || settle(f, tag) < 0)
        return NULL;
    Py_ssize_t first = f->count;
    if (tag < f->t - f->tolerance && (first = period_at(f, tag)) < 0)
        return NULL;
    const Step *at_tag = first < f->count ? step_of(f, first) : NULL;
    const double *q = at_tag ? at_tag->q : f->q;
    const double *P = at_tag ? at_tag->P : f->P;
    double inverse[4] = {-q[0], -q[1], -q[2], q[3]}, relative[4], residual[3], S[6];
    multiply(inverse, fix, relative);
    rotation_vector(relative, f->small_angle, residual);
    for (int i = 0; i < 6; i++)
        S[i] = P[i] + noise[i];
    double top[9] = {P[0], P[1], P[2], P[1], P[3], P[4], P[2], P[4], P[5]};
    double bottom[9] = {P[6], P[9], P[12], P[7], P[10], P[13], P[8], P[11], P[14]};
    if (at_tag) {
        if (reserve_correction(f) < 0)
            return NULL;
        Correction *k = &f->pending[f->npending++];
        k->tag = at_tag->t, k->until = f->t;
        memcpy(k->top, top, sizeof top);
        memcpy(k->bottom, bottom, sizeof bottom);
        memcpy(k->S, S, sizeof S);
        memcpy(k->z, residual, sizeof residual);
    }
    for (Py_ssize_t i = first; i < f->count; i++)
        carry_cross(top, bottom, step_of(f, i)->rows);
    double correction[6];
    if (joseph(f->P, top, bottom, S, residual, correction) < 0
        || reset(f, f->q, f->bias, correction) < 0)
        return NULL;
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

static PyObject *Filter_covariance(Filter *f, PyObject *unused)
{
    if (catch_up(f) < 0)
        return NULL;
    return tuple_of(f->P, 21);
}

static PyObject *Filter_record(Filter *f, PyObject *unused)
{
    if (catch_up(f) < 0)
        return NULL;
    return f->record ? PyList_GetSlice(f->record, 0, PyList_GET_SIZE(f->record)) : PyList_New(0);
}

static PyObject *Filter_oldest(Filter *f, PyObject *unused)
{
    if (f->count == 0)
        Py_RETURN_NONE;
    return PyFloat_FromDouble(step_of(f, 0)->t);
}

/* state() -> (t, q, bias, P, deferred, steps, corrections, record): acs.filter_core's layout */
static PyObject *Filter_state(Filter *f, PyObject *unused)
{
    double *steps = PyMem_Malloc((f->count + 1) * sizeof(Step));
    if (steps == NULL)
        return PyErr_NoMemory();
    for (Py_ssize_t i = 0; i < f->count; i++)
        memcpy(steps + i * STEP_DOUBLES, step_of(f, i), sizeof(Step));
    PyObject *record = f->record ? PyList_GetSlice(f->record, 0, PyList_GET_SIZE(f->record))
                                 : Py_NewRef(Py_None);
    PyObject *state = record == NULL ? NULL : Py_BuildValue(
        "(dNNNnNNN)", f->t, tuple_of(f->q, 4), tuple_of(f->bias, 3), tuple_of(f->P, 21),
        f->deferred, tuple_of(steps, f->count * STEP_DOUBLES),
        tuple_of((const double *)f->pending, f->npending * CORRECTION_DOUBLES), record);
    PyMem_Free(steps);
    return state;
}

/* Read a tuple of a whole number of records of `size` doubles into a new buffer. */
static double *read_records(PyObject *values, Py_ssize_t size, Py_ssize_t *count,
                            const char *name)
{
    Py_ssize_t n = PySequence_Size(values);
    if (n < 0)
        return NULL;
    if (n % size) {
        PyErr_Format(PyExc_ValueError, "%s must hold a multiple of %zd floats", name, size);
        return NULL;
    }
    double *out = PyMem_Malloc((n + 1) * sizeof(double));
    if (out == NULL) {
        PyErr_NoMemory();
        return NULL;
    }
    if (read_floats(values, out, n, name) < 0) {
        PyMem_Free(out);
        return NULL;
    }
    *count = n / size;
    return out;
}

/* restore(state): take the whole state of a filter of either form. */
static PyObject *Filter_restore(Filter *f, PyObject *state)
{
    PyObject *q, *bias, *P, *steps, *corrections, *record;
    double t;
    Py_ssize_t deferred, nsteps, ncorrections;
    if (!PyArg_ParseTuple(state, "dOOOnOOO", &t, &q, &bias, &P, &deferred, &steps,
                          &corrections, &record))
        return NULL;
    double nq[4], nbias[3], nP[21];
    if (read_floats(q, nq, 4, "q") || read_floats(bias, nbias, 3, "bias")
        || read_floats(P, nP, 21, "P"))
        return NULL;
    if (record != Py_None && !PyList_Check(record)) {
        PyErr_SetString(PyExc_TypeError, "record must be a list or None");
        return NULL;
    }
    double *s = read_records(steps, STEP_DOUBLES, &nsteps, "steps");
    if (s == NULL)
        return NULL;
    double *k = read_records(corrections, CORRECTION_DOUBLES, &ncorrections, "corrections");
    if (k == NULL) {
        PyMem_Free(s);
        return NULL;
    }
    if (deferred < 0 || deferred > nsteps) {
        PyMem_Free(s);
        PyMem_Free(k);
        PyErr_SetString(PyExc_ValueError, "deferred must count stored periods");
        return NULL;
    }
    Py_ssize_t capacity = 16;
    while (capacity < nsteps)
        capacity *= 2;
    Step *ring = PyMem_Malloc(capacity * sizeof(Step));
    PyObject *copy = record == Py_None ? NULL : PyList_GetSlice(record, 0,
                                                                PyList_GET_SIZE(record));
    if (ring == NULL || (record != Py_None && copy == NULL)) {
        PyMem_Free(ring);
        PyMem_Free(s);
        PyMem_Free(k);
        return ring == NULL ? PyErr_NoMemory() : NULL;
    }
    memcpy(ring, s, nsteps * sizeof(Step));
    PyMem_Free(s);
    PyMem_Free(f->steps);
    PyMem_Free(f->pending);
    f->steps = ring, f->capacity = capacity, f->head = 0, f->count = nsteps;
    f->pending = (Correction *)k, f->npending = f->cpending = ncorrections;
    f->deferred = deferred;
    f->t = t;
    memcpy(f->q, nq, sizeof nq);
    memcpy(f->bias, nbias, sizeof nbias);
    memcpy(f->P, nP, sizeof nP);
    Py_XSETREF(f->record, copy);
    Py_RETURN_NONE;
}

static PyObject *Filter_get_t(Filter *f, void *closure) { return PyFloat_FromDouble(f->t); }
static PyObject *Filter_get_q(Filter *f, void *closure) { return tuple_of(f->q, 4); }
static PyObject *Filter_get_bias(Filter *f, void *closure) { return tuple_of(f->bias, 3); }

static int Filter_init(Filter *f, PyObject *args, PyObject *kwargs)
{
    PyObject *q, *bias, *P;
    double t0, arw, rrw, max_latency, tolerance, series_below, small_angle;
    int record;
    static char *names[] = {"t0", "q", "bias", "P", "arw", "rrw", "max_latency", "record",
                            "time_tolerance", "series_below", "small_angle", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "$dOOOdddpddd", names, &t0, &q, &bias, &P,
                                     &arw, &rrw, &max_latency, &record, &tolerance,
                                     &series_below, &small_angle))
        return -1;
    if (read_floats(q, f->q, 4, "q") || read_floats(bias, f->bias, 3, "bias")
        || read_floats(P, f->P, 21, "P"))
        return -1;
    f->t = t0, f->arw = arw, f->rrw = rrw, f->max_latency = max_latency;
    f->tolerance = tolerance, f->series_below = series_below, f->small_angle = small_angle;
    f->head = f->count = f->deferred = f->npending = 0;
    Py_CLEAR(f->record);
    if (record && (f->record = PyList_New(0)) == NULL)
        return -1;
    return 0;
}

static void Filter_dealloc(Filter *f)
{
    PyMem_Free(f->steps);
    PyMem_Free(f->pending);
    Py_XDECREF(f->record);
    Py_TYPE(f)->tp_free((PyObject *)f);
}

static PyMethodDef Filter_methods[] = {
    {"propagate", (PyCFunction)(void (*)(void))Filter_propagate, METH_FASTCALL,
     "propagate(dx, dy, dz, dt): one gyro period."},
    {"update", (PyCFunction)(void (*)(void))Filter_update, METH_FASTCALL,
     "update(fix, noise, tag) -> (residual, S): one star tracker fix."},
    {"covariance", (PyCFunction)Filter_covariance, METH_NOARGS, "The current covariance."},
    {"record", (PyCFunction)Filter_record, METH_NOARGS,
     "The covariance at the start of every step so far."},
    {"oldest", (PyCFunction)Filter_oldest, METH_NOARGS,
     "Start of the oldest stored gyro period, or None."},
    {"state", (PyCFunction)Filter_state, METH_NOARGS,
     "The whole state (acs.filter_core.DelayedStateFilter.state's layout)."},
    {"restore", (PyCFunction)Filter_restore, METH_O, "restore(state): take a whole state."},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef Filter_getset[] = {
    {"t", (getter)Filter_get_t, NULL, "time of the estimate [s]", NULL},
    {"q", (getter)Filter_get_q, NULL, "attitude quaternion (x, y, z, w)", NULL},
    {"bias", (getter)Filter_get_bias, NULL, "gyro bias [rad/s]", NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject FilterType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "acs._mekf.DelayedStateFilter",
    .tp_doc = "DelayedStateFilter(*, t0, q, bias, P, arw, rrw, max_latency, record, "
              "time_tolerance, series_below, small_angle): acs.filter_core.DelayedStateFilter, "
              "compiled.",
    .tp_basicsize = sizeof(Filter),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Filter_init,
    .tp_dealloc = (destructor)Filter_dealloc,
    .tp_methods = Filter_methods,
    .tp_getset = Filter_getset,
};

static PyMethodDef methods[] = {
    {"rotated_by", (PyCFunction)(void (*)(void))rotated_by, METH_FASTCALL,
     "rotated_by(small_angle, q, phi): acs.rotations.rotated_by, compiled."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_mekf", "The MEKF compiled (see acs/filter_core.py).", -1, methods};

PyMODINIT_FUNC PyInit__mekf(void)
{
    if (PyType_Ready(&FilterType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    if (PyModule_AddObjectRef(m, "DelayedStateFilter", (PyObject *)&FilterType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
