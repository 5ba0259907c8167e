/*
 * pitchstab_ros.physics._native, the envelopes: np.interp, the coasting path, the general and
 * the constant-acceleration envelope of pitchstab_ros.monitor.forecast (the numpy functions
 * there are the specification; see _native.c for what each computes and the compile flags).
 */
#include "_native.h"

#define LIKELY_IN_CACHE_SIZE 8

/* ---------------------------------------------------------------- np.interp */

static inline Py_ssize_t
linear_search(double key, const double *arr, Py_ssize_t len, Py_ssize_t i0)
{
    Py_ssize_t i;
    for (i = i0; i < len && key >= arr[i]; i++)
        ;
    return i - 1;
}

/* numpy's binary_search_with_guess, unchanged. */
static Py_ssize_t
binary_search_with_guess(double key, const double *arr, Py_ssize_t len, Py_ssize_t guess)
{
    Py_ssize_t imin = 0, imax = len;
    if (key > arr[len - 1]) return len;
    else if (key < arr[0]) return -1;
    if (len <= 4) return linear_search(key, arr, len, 1);
    if (guess > len - 3) guess = len - 3;
    if (guess < 1) guess = 1;
    if (key < arr[guess]) {
        if (key < arr[guess - 1]) {
            imax = guess - 1;
            if (guess > LIKELY_IN_CACHE_SIZE && key >= arr[guess - LIKELY_IN_CACHE_SIZE]) {
                imin = guess - LIKELY_IN_CACHE_SIZE;
            }
        }
        else {
            return guess - 1;
        }
    }
    else {
        if (key < arr[guess + 1]) return guess;
        else if (key < arr[guess + 2]) return guess + 1;
        else {
            imin = guess + 2;
            if (guess < len - LIKELY_IN_CACHE_SIZE - 1 &&
                key < arr[guess + LIKELY_IN_CACHE_SIZE]) {
                imax = guess + LIKELY_IN_CACHE_SIZE;
            }
        }
    }
    while (imin < imax) {
        const Py_ssize_t imid = imin + ((imax - imin) >> 1);
        if (key >= arr[imid]) imin = imid + 1;
        else imax = imid;
    }
    return imin - 1;
}

/* np.interp(z, dx, dy) into res (lenz points; lenxp >= 1 sample points; left/right = the end
 * values), numpy's arr_interp. The slopes are computed as there (precomputed or not, the same
 * expression). */
static void
interp(const double *dz, Py_ssize_t lenz, const double *dx, const double *dy, Py_ssize_t lenxp,
       double *res)
{
    const double lval = dy[0], rval = dy[lenxp - 1];
    Py_ssize_t i, j = 0;
    if (lenxp == 1) {
        for (i = 0; i < lenz; ++i) {
            const double x_val = dz[i];
            res[i] = (x_val < dx[0]) ? lval : ((x_val > dx[0]) ? rval : dy[0]);
        }
        return;
    }
    for (i = 0; i < lenz; ++i) {
        const double x_val = dz[i];
        if (isnan(x_val)) {
            res[i] = x_val;
            continue;
        }
        j = binary_search_with_guess(x_val, dx, lenxp, j);
        if (j == -1) res[i] = lval;
        else if (j == lenxp) res[i] = rval;
        else if (j == lenxp - 1) res[i] = dy[j];
        else if (dx[j] == x_val) res[i] = dy[j];
        else {
            const double slope = (dy[j + 1] - dy[j]) / (dx[j + 1] - dx[j]);
            res[i] = slope * (x_val - dx[j]) + dy[j];
            if (isnan(res[i])) {
                res[i] = slope * (x_val - dx[j + 1]) + dy[j + 1];
                if (isnan(res[i]) && dy[j] == dy[j + 1]) res[i] = dy[j];
            }
        }
    }
}

/* ---------------------------------------------------------------- coasting envelope */

/* forecast._wkb_valid_on_path on the end points x0, x1 of a monotonic path. */
static int
wkb_valid_on_path(double x0, double x1, double a, double s, double x_min)
{
    const double tol = 1e-9;
    double lo = x0, hi = x1;
    if (!(x0 <= x1)) {
        lo = x1;
        hi = x0;
    }
    return lo > 0.0 && lo >= x_min * (1.0 + tol) && s + a * lo > tol * (fabs(s) + fabs(a) * lo) &&
           s + a * hi > tol * (fabs(s) + fabs(a) * hi);
}

const char coasting_path_doc[] = (
"coasting_path(unit, tau, e, f, t, x, q, -dY, -kappa, scale, x_now, descent, cap, a, s, x_min,\n"
"              k1) -> 0, or 1 where the WKB form fails somewhere (then held)\n\n"
"The array part of forecast.envelope_coasting (its coasting_path_numpy): unit, tau the grid\n"
"(n points), e, f, t, q work buffers, x the result, ln E (n float64 each); then its 10\n"
"scalars.");

enum { P_MDY, P_MKAPPA, P_SCALE, P_XNOW, P_DESCENT, P_CAP, P_A, P_S, P_XMIN, P_K1, P_COUNT };
#define N_ARRAYS 7

/* forecast._held_where_invalid into x: ln E where Q > 0 and x >= x_min, held at the last such
 * value after it, 0 before the first one (and everywhere when there is none), minus the first. */
static void
held_where_invalid(double *x, const double *q, Py_ssize_t n, double k1, double x_min)
{
    int have = 0;
    double ref = 0.0, cur = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) {
        if ((q[i] > 0.0) & (x[i] >= x_min)) {
            double v = k1 * x[i] - 0.25 * log(q[i]);  /* §7 */
            if (!have) {
                ref = v;
                have = 1;
            }
            cur = v - ref;
        }
        x[i] = have ? cur : 0.0;
    }
}

static int
coasting_compute(const double *unit, const double *tau, double *e, double *f, double *t,
                 double *x, double *q, Py_ssize_t n, const double *p)
{
    Py_ssize_t i;
    int monotonic, all_valid = 1;
    double x0;
    for (i = 0; i < n; i++) e[i] = exp(unit[i] * p[P_MDY]);  /* e = e^{-ΔY} */
    for (i = 0; i < n; i++) f[i] = exp(e[i] * p[P_MKAPPA]);  /* dt/dY up to a constant */
    t[0] = 0.0;
    for (i = 1; i < n; i++) t[i] = f[i] + f[i - 1];  /* the trapezoid's terms */
    for (i = 1; i < n; i++) t[i] = t[i - 1] + t[i];  /* np.add.accumulate */
    for (i = 0; i < n; i++) t[i] = t[i] * p[P_SCALE];
    interp(tau, n, t, e, n, x);
    for (i = 0; i < n; i++) x[i] = x[i] * p[P_XNOW];
    monotonic = isfinite(t[n - 1]);
    if (p[P_DESCENT] != 0.0) {
        const double cap = p[P_CAP];
        if (!(monotonic && x[n - 1] < cap * (1.0 - 1e-9))) {
            for (i = 0; i < n; i++) {
                if (x[i] > cap) x[i] = cap;  /* np.minimum (NaN kept) */
            }
        }
    }
    for (i = 0; i < n; i++) {
        double v = x[i] * p[P_A];
        v = v + p[P_S];
        q[i] = v * x[i];
        all_valid &= (q[i] > 0.0) & (x[i] >= p[P_XMIN]);
    }
    if (!(monotonic && wkb_valid_on_path(x[0], x[n - 1], p[P_A], p[P_S], p[P_XMIN])) &&
        !all_valid) {
        held_where_invalid(x, q, n, p[P_K1], p[P_XMIN]);
        return 1;
    }
    for (i = 0; i < n; i++) x[i] = x[i] * p[P_K1] - log(q[i]) * 0.25;  /* ln E = k1 x - ¼ ln Q */
    x0 = x[0];
    for (i = 0; i < n; i++) x[i] = x[i] - x0;
    return 0;
}

PyObject *
coasting_path(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *const names[N_ARRAYS] = {"unit", "tau", "e", "f", "t", "x", "q"};
    Py_buffer v[N_ARRAYS];
    double p[P_COUNT];
    int rc;
    (void)self;
    if (check_nargs(nargs, N_ARRAYS + P_COUNT, "coasting_path(7 arrays, 10 floats)") < 0 ||
        get_doubles(args + N_ARRAYS, P_COUNT, p, "coasting_path") < 0 ||
        get_vectors(args, N_ARRAYS, 2, names, v, 1) < 0)
        return NULL;
    rc = coasting_compute((const double *)v[0].buf, (const double *)v[1].buf, (double *)v[2].buf,
                          (double *)v[3].buf, (double *)v[4].buf, (double *)v[5].buf,
                          (double *)v[6].buf, v[0].shape[0], p);
    release_all(v, N_ARRAYS);
    return PyLong_FromLong(rc);
}

/* ---------------------------------------------------------------- general envelope */

const char bc_rows_doc[] = (
"bc_rows(tau, rows, l1, k) -> None\n\n"
"The ufunc tail of forecast._bc_unclamped in place on rows = (V, P, Q, B1 rho0 V, T/m) along\n"
"tau (5 x n): rows[3] becomes b(tau) (Eq 5), rows[1] c(tau) (Eq 6); E = exp(l1 tau),\n"
"k = (T' V - T V')/m.");

PyObject *
bc_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer vt, vr;
    double d[2];  /* l1, k */
    Py_ssize_t n;
    (void)self;
    if (check_nargs(nargs, 4, "bc_rows(tau, rows, l1, k)") < 0 ||
        get_doubles(args + 2, 2, d, "bc_rows") < 0 || get_f64(args[0], &vt, 1, 0, "tau") < 0)
        return NULL;
    if (get_f64(args[1], &vr, 2, 1, "rows") < 0) {
        PyBuffer_Release(&vt);
        return NULL;
    }
    n = vt.shape[0];
    if (vr.shape[0] != 5 || vr.shape[1] != n) {
        PyErr_Format(PyExc_ValueError, "bc_rows: rows must be 5 x %zd (got %zd x %zd)", n,
                     vr.shape[0], vr.shape[1]);
        PyBuffer_Release(&vr);
        PyBuffer_Release(&vt);
        return NULL;
    }
    {
        const double *tau = (const double *)vt.buf;
        double *V = (double *)vr.buf, *P = V + n, *Q = P + n, *b = Q + n, *Tm = b + n;
        const double l1 = d[0], kc = d[1];
        for (Py_ssize_t i = 0; i < n; i++) {
            double E = exp(tau[i] * l1);
            double c;
            b[i] = b[i] * E;
            P[i] = P[i] * E;
            E = E * E;
            Q[i] = Q[i] * E;
            c = P[i] - Q[i];
            Tm[i] = Tm[i] / V[i];
            b[i] = b[i] + Tm[i];  /* Eq 5, + T/(mV) */
            Q[i] = V[i] * V[i];
            Q[i] = kc / Q[i];
            P[i] = c + Q[i];  /* Eq 6, + (T' V - T V')/(m V^2) */
        }
    }
    PyBuffer_Release(&vr);
    PyBuffer_Release(&vt);
    Py_RETURN_NONE;
}

const char wkb_general_doc[] = (
"wkb_general(b, c, out, work1, work2, dt, half_over_dt, m_quarter_dt) -> n\n\n"
"The envelope of forecast.envelope_general from b(tau), c(tau) on the uniform grid of step dt:\n"
"n the points before the first c <= 0 (or NaN; all of them when none), out the ln envelope on\n"
"them (Liouville, or simple where its Omega^2 <= 0 somewhere), NaN after them (0 on the first\n"
"n when n < 2). work1, work2: n-point buffers.");

static Py_ssize_t
wkb_general_compute(const double *b, const double *c, double *out, double *bdot, double *om2,
                    Py_ssize_t N, double dt, double half, double mqdt)
{
    Py_ssize_t n = N, i;
    int liouville = 1;
    const double *w;
    double q0, acc;
    for (i = 0; i < N; i++) {
        if (!(c[i] > 0.0)) {
            n = i;
            break;
        }
    }
    if (n < 2) {
        for (i = 0; i < N; i++) out[i] = i < n ? 0.0 : NAN;
        return n;
    }
    /* Liouville Omega^2 = c - b^2/4 - b'/2 (§7), b' by differences on the uniform grid */
    for (i = 1; i < n - 1; i++) bdot[i] = (b[i + 1] - b[i - 1]) * half;
    bdot[0] = (b[1] - b[0]) / dt;
    bdot[n - 1] = (b[n - 1] - b[n - 2]) / dt;
    for (i = 0; i < n; i++) {
        double v = b[i] * b[i];
        v = v * -0.25;
        v = v + c[i];
        om2[i] = v - 0.5 * bdot[i];
        liouville &= om2[i] > 0.0;
    }
    w = liouville ? om2 : c;  /* overdamped somewhere: the simple form */
    /* kernels.wkb_log_envelope: 1/4 ln(Omega^2(t0)/Omega^2) - 1/2 int b dt (trapezoid) */
    q0 = 0.25 * log(w[0]);
    for (i = 0; i < n; i++) out[i] = log(w[i]) * -0.25 + q0;
    acc = 0.0;
    for (i = 1; i < n; i++) {
        double trap = b[i] + b[i - 1];
        acc = i == 1 ? trap : acc + trap;  /* np.add.accumulate */
        out[i] = out[i] + acc * mqdt;
    }
    for (i = n; i < N; i++) out[i] = NAN;
    return n;
}

PyObject *
wkb_general(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *const names[5] = {"b", "c", "out", "work1", "work2"};
    Py_buffer v[5];
    double d[3];  /* dt, 0.5/dt, -0.25 dt */
    Py_ssize_t n;
    (void)self;
    if (check_nargs(nargs, 8, "wkb_general(b, c, out, work1, work2, dt, half, mqdt)") < 0 ||
        get_doubles(args + 5, 3, d, "wkb_general") < 0 || get_vectors(args, 5, 2, names, v, 2) < 0)
        return NULL;
    n = wkb_general_compute((const double *)v[0].buf, (const double *)v[1].buf,
                            (double *)v[2].buf, (double *)v[3].buf, (double *)v[4].buf,
                            v[0].shape[0], d[0], d[1], d[2]);
    release_all(v, 5);
    return PyLong_FromSsize_t(n);
}

/* ---------------------------------------------------------------- constant acceleration */

const char constant_acceleration_doc[] = (
"constant_acceleration(tau, out, A_over_V, lambda0, eta0, b0) -> bool\n\n"
"The arrays of forecast.envelope_constant_acceleration into out: u = max(1 + (A/V) tau, 0.05),\n"
"Eq 29 + ln(A(p)/A(p(0))) with the Coulomb amplitude A = (1 - 2 eta0/p)^(-1/4), p = lambda0 u^2\n"
"(kernels.coulomb_amplitude_wkb); False (out undefined) where A is not finite somewhere.");

PyObject *
constant_acceleration(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *const names[2] = {"tau", "out"};
    Py_buffer v[2];
    double d[4];  /* A/V, lambda0, eta0, b0 */
    Py_ssize_t n;
    int ok = 1;
    (void)self;
    if (check_nargs(nargs, 6, "constant_acceleration(tau, out, A_over_V, lambda0, eta0, b0)") < 0 ||
        get_doubles(args + 2, 4, d, "constant_acceleration") < 0 ||
        get_vectors(args, 2, 1, names, v, 1) < 0)
        return NULL;
    n = v[0].shape[0];
    {
        const double *tau = (const double *)v[0].buf;
        double *out = (double *)v[1].buf;
        const double AV = d[0], lambda0 = d[1], two_eta0 = 2.0 * d[2], quarter_b0 = 0.25 * d[3];
        double amp0 = 0.0;
        for (Py_ssize_t i = 0; i < n; i++) {
            double u = 1.0 + AV * tau[i], p, q, amp;
            if (!(u >= 0.05 || isnan(u))) u = 0.05;  /* np.maximum(u, 0.05), V >= 5 % of now */
            p = lambda0 * u * u;  /* Eq 24, p = lambda0 u^2 */
            q = 1.0 - two_eta0 / p;  /* §6 */
            amp = q > 0.0 ? pow(q, -0.25) : NAN;  /* §6, A = (1 - 2 eta0/p)^(-1/4) */
            if (!isfinite(amp)) {
                ok = 0;
                break;
            }
            if (i == 0) amp0 = amp;
            /* Eq 29 x A(p)/A(p0) */
            out[i] = (-log(u) - (u * u - 1.0) * quarter_b0) + log(amp / amp0);
        }
    }
    release_all(v, 2);
    return PyBool_FromLong(ok);
}
