/*
 * pitchstab_ros.physics._native: compiled kernels of the monitor's forecast tick.
 *
 * What it computes (the numpy functions are the specification; these files replicate them,
 * operation for operation, and the tests compare the results bit for bit). Here, the window
 * fits; in _native_envelopes.c, the envelopes (np.interp, coasting, general, constant
 * acceleration):
 *   moment_sums    the 7 moment sums of one input's window segment, as the numpy path of
 *                  pitchstab_ros.monitor.filter.window_fits (its moment_sums_numpy: the
 *                  products, then np.add.reduceat, i.e. the first element + numpy's
 *                  pairwise summation of the rest, numpy/_core/src/umath/loops_utils.h.src).
 *   window_fits    filter.window_fits: window_fit of each channel (its name, xtb and ts).
 *   window_fit     one input's whole fit in window_fits: the window (bisect on the stamps, as
 *                  Python's bisect module), those sums and filter._solve (its _cofactors and
 *                  _apply, the same expressions evaluated left to right).
 *   coasting_path  the array part of pitchstab_ros.monitor.forecast.envelope_coasting (the
 *                  numpy reference: coasting_path_numpy): exp, the cumulative trapezoid,
 *                  np.interp (numpy's arr_interp and binary_search_with_guess,
 *                  numpy/_core/src/multiarray/compiled_base.c), the hold at the ground, Q,
 *                  the WKB validity test and ln E = k1 x - log(Q)/4 - (its first value), or
 *                  where that test fails its _held_where_invalid.
 *   bc_rows        the ufunc tail of forecast._bc_unclamped (b, c along the trajectory from the
 *                  rows of its np.dot, which stays numpy's: BLAS's sums are not replicated).
 *   constant_acceleration  the arrays of forecast.envelope_constant_acceleration (Eq 29 and
 *                  kernels.coulomb_amplitude_wkb; pow is libm's, as numpy's on AVX2).
 *   wkb_general    the rest of forecast.envelope_general: the first c <= 0, the Liouville
 *                  Omega^2 by differences, the choice of form, kernels.wkb_log_envelope.
 *
 * Compile flags (setup.py): -O2 -ffp-contract=off: no fused multiply-add contraction (it would
 * round a*b+c once instead of twice, unlike numpy's separate ufunc passes) and no -ffast-math
 * (no reassociation of the sums, NaN and inf handled as IEEE 754 says). exp and log are libm's,
 * as numpy's float64 exp/log on machines without AVX512F.
 *
 * Arrays come through the buffer protocol (1-D or 2-D C-contiguous float64, checked; any other
 * raises TypeError or ValueError); results go into caller-provided buffers (or a tuple of
 * floats). No numpy C API.
 */
#include "_native.h"

#define NATIVE_ABI 2
#define PW_BLOCKSIZE 128

/* ---------------------------------------------------------------- buffers */

/* A C-contiguous float64 buffer of ndim dimensions (1 or 2); writable when asked. */
int
get_f64(PyObject *obj, Py_buffer *view, int ndim, int writable, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError,
                     "%s: a C-contiguous%s float64 array expected, got %.100s", what,
                     writable ? " writable" : "", Py_TYPE(obj)->tp_name);
        return -1;
    }
    if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0 ||
        view->ndim != ndim) {
        PyErr_Format(PyExc_TypeError, "%s: a %d-D float64 array expected (format %s, ndim %d)",
                     what, ndim, view->format ? view->format : "?", view->ndim);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

int
get_double(PyObject *obj, double *out, const char *what)
{
    double v = PyFloat_AsDouble(obj);
    if (v == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "%s: a float expected, got %.100s", what,
                     Py_TYPE(obj)->tp_name);
        return -1;
    }
    *out = v;
    return 0;
}

int
get_doubles(PyObject *const *args, int count, double *out, const char *what)
{
    for (int k = 0; k < count; k++) {
        if (get_double(args[k], &out[k], what) < 0) return -1;
    }
    return 0;
}

int
check_nargs(Py_ssize_t nargs, Py_ssize_t want, const char *usage)
{
    if (nargs == want) return 0;
    PyErr_Format(PyExc_TypeError, "%s: %zd arguments expected, got %zd", usage, want, nargs);
    return -1;
}

int
get_vectors(PyObject *const *args, int count, int first_writable, const char *const *names,
            Py_buffer *views, Py_ssize_t min_n)
{
    for (int k = 0; k < count; k++) {
        if (get_f64(args[k], &views[k], 1, k >= first_writable, names[k]) < 0) {
            release_all(views, k);
            return -1;
        }
        if (views[k].shape[0] != views[0].shape[0] || views[k].shape[0] < min_n) {
            PyErr_Format(PyExc_ValueError, "%s has %zd points, %s %zd (>= %zd points)", names[k],
                         views[k].shape[0], names[0], views[0].shape[0], min_n);
            release_all(views, k + 1);
            return -1;
        }
    }
    return 0;
}

void
release_all(Py_buffer *views, int count)
{
    while (count-- > 0) PyBuffer_Release(&views[count]);
}

/* The 2 x N buffer xt of one input (values, stamps) and its N (TypeError, ValueError if not). */
static int
get_xt(PyObject *obj, Py_buffer *view, Py_ssize_t *ncol)
{
    if (get_f64(obj, view, 2, 0, "xt") < 0) return -1;
    *ncol = view->shape[1];
    if (view->shape[0] != 2) {
        PyErr_Format(PyExc_ValueError, "xt: 2 x N expected, got %zd x %zd", view->shape[0], *ncol);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* ---------------------------------------------------------------- moment sums */

/* The 7 rows of window_fits at sample i: x, s, s², s³, s⁴, x s, x s² (the same products). */
#define ROWS 7
static inline void
rows_at(const double *x, const double *t, Py_ssize_t i, double tk, double invW, double q[ROWS])
{
    double s = (t[i] - tk) * invW;
    double s2 = s * s;
    q[0] = x[i];
    q[1] = s;
    q[2] = s2;
    q[3] = s * s2;
    q[4] = s2 * s2;
    q[5] = s * x[i];
    q[6] = s2 * x[i];
}

/* numpy's pairwise summation (DOUBLE_pairwise_sum) of each row over samples [i0, i0 + n). */
static void
pairwise7(const double *x, const double *t, Py_ssize_t i0, Py_ssize_t n, double tk,
          double invW, double res[ROWS])
{
    double q[ROWS];
    int k;
    if (n < 8) {
        for (k = 0; k < ROWS; k++) res[k] = -0.0;
        for (Py_ssize_t i = 0; i < n; i++) {
            rows_at(x, t, i0 + i, tk, invW, q);
            for (k = 0; k < ROWS; k++) res[k] += q[k];
        }
    }
    else if (n <= PW_BLOCKSIZE) {
        double r[8][ROWS];
        Py_ssize_t i;
        int j;
        for (j = 0; j < 8; j++) {
            rows_at(x, t, i0 + j, tk, invW, r[j]);
        }
        for (i = 8; i < n - (n % 8); i += 8) {
            for (j = 0; j < 8; j++) {
                rows_at(x, t, i0 + i + j, tk, invW, q);
                for (k = 0; k < ROWS; k++) r[j][k] += q[k];
            }
        }
        for (k = 0; k < ROWS; k++) {
            res[k] = ((r[0][k] + r[1][k]) + (r[2][k] + r[3][k])) +
                     ((r[4][k] + r[5][k]) + (r[6][k] + r[7][k]));
        }
        for (; i < n; i++) {
            rows_at(x, t, i0 + i, tk, invW, q);
            for (k = 0; k < ROWS; k++) res[k] += q[k];
        }
    }
    else {
        Py_ssize_t n2 = n / 2;
        double hi[ROWS];
        n2 -= n2 % 8;
        pairwise7(x, t, i0, n2, tk, invW, res);
        pairwise7(x, t, i0 + n2, n - n2, tk, invW, hi);
        for (k = 0; k < ROWS; k++) res[k] = res[k] + hi[k];
    }
}

/* np.add.reduceat over samples [lo, hi) (hi > lo) of each row: the first element, then (when
 * more) += the pairwise sum of the rest. */
static void
segment_sums(const double *x, const double *t, Py_ssize_t lo, Py_ssize_t hi, double tk,
             double invW, double sums[ROWS])
{
    double rest[ROWS];
    rows_at(x, t, lo, tk, invW, sums);
    if (hi - lo > 1) {
        pairwise7(x, t, lo + 1, hi - lo - 1, tk, invW, rest);
        for (int k = 0; k < ROWS; k++) sums[k] += rest[k];
    }
}

PyDoc_STRVAR(moment_sums_doc,
"moment_sums(xt, lo, hi, tk, invW) -> (Σx, Σs, Σs², Σs³, Σs⁴, Σxs, Σxs²)\n\n"
"Over samples [lo, hi) (hi > lo) of xt (2 x N float64: values, stamps in s), s = (t - tk) invW.");

static PyObject *
moment_sums(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer view;
    Py_ssize_t lo, hi, n;
    double tk, invW, S[ROWS];
    (void)self;
    if (check_nargs(nargs, 5, "moment_sums(xt, lo, hi, tk, invW)") < 0) return NULL;
    lo = PyLong_AsSsize_t(args[1]);
    if (lo == -1 && PyErr_Occurred()) return NULL;
    hi = PyLong_AsSsize_t(args[2]);
    if (hi == -1 && PyErr_Occurred()) return NULL;
    if (get_double(args[3], &tk, "tk") < 0 || get_double(args[4], &invW, "invW") < 0)
        return NULL;
    if (get_xt(args[0], &view, &n) < 0) return NULL;
    if (lo < 0 || hi > n || hi <= lo) {
        PyErr_Format(PyExc_ValueError, "moment_sums: 0 <= lo < hi <= %zd expected (lo %zd, hi %zd)",
                     n, lo, hi);
        PyBuffer_Release(&view);
        return NULL;
    }
    segment_sums((const double *)view.buf, (const double *)view.buf + n, lo, hi, tk, invW, S);
    PyBuffer_Release(&view);
    return Py_BuildValue("(ddddddd)", S[0], S[1], S[2], S[3], S[4], S[5], S[6]);
}

/* ---------------------------------------------------------------- the window fit */

/* Python's bisect.bisect_right / bisect_left on a[lo:hi], the same comparisons. */
static Py_ssize_t
bisect_right(const double *a, double x, Py_ssize_t lo, Py_ssize_t hi)
{
    while (lo < hi) {
        Py_ssize_t mid = (lo + hi) / 2;
        if (x < a[mid]) hi = mid;
        else lo = mid + 1;
    }
    return lo;
}

static Py_ssize_t
bisect_left(const double *a, double x, Py_ssize_t lo, Py_ssize_t hi)
{
    while (lo < hi) {
        Py_ssize_t mid = (lo + hi) / 2;
        if (a[mid] < x) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

/* filter._solve on the sums S = (Σx, Σs, Σs², Σs³, Σs⁴, Σxs, Σxs²) (its _cofactors, _apply). */
static void
solve(const double S[ROWS], double S0, long deg, double invW, double out[3])
{
    const double B0 = S[0], S1 = S[1], S2 = S[2], S3 = S[3], S4 = S[4], B1 = S[5], B2 = S[6];
    if (deg >= 2) {
        double c00 = S2 * S4 - S3 * S3;
        double c01 = S2 * S3 - S1 * S4;
        double c02 = S1 * S3 - S2 * S2;
        double det = S0 * c00 + S1 * c01 + S2 * c02;
        if (fabs(det) > 1e-9 * fabs(S0 * S2 * S4)) {
            double c11 = S0 * S4 - S2 * S2, c12 = S1 * S2 - S0 * S3, c22 = S0 * S2 - S1 * S1;
            double a0 = (c00 * B0 + c01 * B1 + c02 * B2) / det;
            double a1 = (c01 * B0 + c11 * B1 + c12 * B2) / det;
            double a2 = (c02 * B0 + c12 * B1 + c22 * B2) / det;
            out[0] = a0;
            out[1] = a1 * invW;
            out[2] = 2.0 * a2 * invW * invW;
            return;
        }
        deg = 1;
    }
    if (deg == 1) {
        double det = S0 * S2 - S1 * S1;
        if (fabs(det) > 1e-9 * fabs(S0 * S2)) {
            out[0] = (S2 * B0 - S1 * B1) / det;
            out[1] = ((S0 * B1 - S1 * B0) / det) * invW;
            out[2] = 0.0;
            return;
        }
    }
    out[0] = B0 / S0;
    out[1] = 0.0;
    out[2] = 0.0;
}

PyDoc_STRVAR(window_fit_doc,
"window_fit(xt, count, tk, W, deg) -> (x, x', x'', n, span)\n\n"
"One channel of filter.window_fits: xt its 2 x N buffer (values, stamps in s), count its\n"
"samples (len(ts) <= N), tk the tick (s), W the window (s), deg the degree.");

/* One channel's fit: (x, x', x'', n, span) of its 2 x N buffer xt with count samples. */
static PyObject *
fit_channel(PyObject *xt, Py_ssize_t count, double tk, double W, long deg)
{
    Py_buffer view;
    Py_ssize_t ncol, lo, hi, n;
    double invW, S[ROWS], res[3], span;
    const double *x, *t;
    if (get_xt(xt, &view, &ncol) < 0) return NULL;
    if (count < 0 || count > ncol || ncol < 1) {
        PyErr_Format(PyExc_ValueError, "window_fit: 0 <= count <= N, N >= 1 (count %zd, N %zd)",
                     count, ncol);
        PyBuffer_Release(&view);
        return NULL;
    }
    x = (const double *)view.buf;
    t = x + ncol;
    invW = 1.0 / W;
    hi = bisect_right(t, tk, 0, count);
    lo = bisect_left(t, tk - W, 0, hi);
    if (hi - lo < deg + 2) {
        lo = bisect_left(t, tk - 5.0 * W, 0, hi);
        if (lo < hi - (deg + 2)) lo = hi - (deg + 2);
        if (lo < 0) lo = 0;
    }
    n = hi - lo;
    if (n == 0) {
        /* nothing within 5 W: hold the last value (x[hi - 1], Python's index -1 at hi 0) */
        res[0] = x[hi > 0 ? hi - 1 : ncol - 1];
        PyBuffer_Release(&view);
        return Py_BuildValue("(dddnd)", res[0], 0.0, 0.0, (Py_ssize_t)1, 0.0);
    }
    segment_sums(x, t, lo, hi, tk, invW, S);
    solve(S, (double)n, deg < n ? deg : (long)(n - 1), invW, res);
    span = t[hi - 1] - t[lo];
    PyBuffer_Release(&view);
    return Py_BuildValue("(dddnd)", res[0], res[1], res[2], n, span);
}

/* The float tk, W and the degree (0..1000) of args[0..2]. */
static int
fit_parameters(PyObject *const *args, double *tk, double *W, long *deg)
{
    if (get_double(args[0], tk, "tk") < 0 || get_double(args[1], W, "W") < 0) return -1;
    *deg = PyLong_AsLong(args[2]);
    if (*deg == -1 && PyErr_Occurred()) return -1;
    if (*deg < 0 || *deg > 1000) {
        PyErr_Format(PyExc_ValueError, "window_fit: degree %ld out of range", *deg);
        return -1;
    }
    return 0;
}

static PyObject *
window_fit(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Py_ssize_t count;
    long deg;
    double tk, W;
    (void)self;
    if (check_nargs(nargs, 5, "window_fit(xt, count, tk, W, deg)") < 0) return NULL;
    count = PyLong_AsSsize_t(args[1]);
    if ((count == -1 && PyErr_Occurred()) || fit_parameters(args + 2, &tk, &W, &deg) < 0)
        return NULL;
    return fit_channel(args[0], count, tk, W, deg);
}

PyDoc_STRVAR(window_fits_doc,
"window_fits(channels, tk, W, deg) -> {name: (x, x', x'', n, span)}\n\n"
"filter.window_fits: window_fit of every channel (its name, xtb and len(ts)), in their order.");

static PyObject *s_name, *s_xtb, *s_ts;  /* the Channel attributes, interned at import */

static PyObject *
window_fits(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    PyObject *seq, *fits;
    long deg;
    double tk, W;
    (void)self;
    if (check_nargs(nargs, 4, "window_fits(channels, tk, W, deg)") < 0 ||
        fit_parameters(args + 1, &tk, &W, &deg) < 0)
        return NULL;
    seq = PySequence_Fast(args[0], "window_fits: channels must be a sequence");
    if (seq == NULL) return NULL;
    fits = PyDict_New();
    for (Py_ssize_t i = 0; fits != NULL && i < PySequence_Fast_GET_SIZE(seq); i++) {
        PyObject *ch = PySequence_Fast_GET_ITEM(seq, i);
        PyObject *name = PyObject_GetAttr(ch, s_name), *xtb = NULL, *ts = NULL, *fit = NULL;
        Py_ssize_t count = -1;
        if (name != NULL) xtb = PyObject_GetAttr(ch, s_xtb);
        if (xtb != NULL) ts = PyObject_GetAttr(ch, s_ts);
        if (ts != NULL) count = PyObject_Length(ts);
        if (count >= 0) fit = fit_channel(xtb, count, tk, W, deg);
        if (fit == NULL || PyDict_SetItem(fits, name, fit) < 0) Py_CLEAR(fits);
        Py_XDECREF(fit);
        Py_XDECREF(ts);
        Py_XDECREF(xtb);
        Py_XDECREF(name);
    }
    Py_DECREF(seq);
    return fits;
}

/* ---------------------------------------------------------------- module */

static PyMethodDef methods[] = {
    {"moment_sums", (PyCFunction)(void (*)(void))moment_sums, METH_FASTCALL, moment_sums_doc},
    {"window_fit", (PyCFunction)(void (*)(void))window_fit, METH_FASTCALL, window_fit_doc},
    {"window_fits", (PyCFunction)(void (*)(void))window_fits, METH_FASTCALL, window_fits_doc},
    {"coasting_path", (PyCFunction)(void (*)(void))coasting_path, METH_FASTCALL,
     coasting_path_doc},
    {"bc_rows", (PyCFunction)(void (*)(void))bc_rows, METH_FASTCALL, bc_rows_doc},
    {"wkb_general", (PyCFunction)(void (*)(void))wkb_general, METH_FASTCALL, wkb_general_doc},
    {"constant_acceleration", (PyCFunction)(void (*)(void))constant_acceleration, METH_FASTCALL,
     constant_acceleration_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_native",
    "Compiled kernels of the forecast tick (see _native.c; the numpy functions are the "
    "specification).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__native(void)
{
    PyObject *m;
    s_name = PyUnicode_InternFromString("name");
    s_xtb = PyUnicode_InternFromString("xtb");
    s_ts = PyUnicode_InternFromString("ts");
    if (s_name == NULL || s_xtb == NULL || s_ts == NULL) return NULL;
    m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    if (PyModule_AddIntConstant(m, "ABI", NATIVE_ABI) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
