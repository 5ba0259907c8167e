/* Shared declarations of pitchstab_ros.physics._native (_native.c, _native_envelopes.c). */
#ifndef PITCHSTAB_NATIVE_H
#define PITCHSTAB_NATIVE_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

/* A C-contiguous float64 buffer of ndim dimensions, writable when asked (TypeError if not). */
int get_f64(PyObject *obj, Py_buffer *view, int ndim, int writable, const char *what);
/* A float argument (TypeError if not). */
int get_double(PyObject *obj, double *out, const char *what);
/* count float arguments into out (TypeError if one is not). */
int get_doubles(PyObject *const *args, int count, double *out, const char *what);
/* TypeError unless nargs == want; usage names the function and its arguments. */
int check_nargs(Py_ssize_t nargs, Py_ssize_t want, const char *usage);
/* count 1-D float64 buffers of one length (>= min_n), writable from first_writable on; on
 * failure none is held (TypeError, ValueError). release_all releases them. */
int get_vectors(PyObject *const *args, int count, int first_writable, const char *const *names,
                Py_buffer *views, Py_ssize_t min_n);
void release_all(Py_buffer *views, int count);

/* The envelopes (_native_envelopes.c): METH_FASTCALL functions and their docstrings. */
PyObject *coasting_path(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *bc_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *wkb_general(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *constant_acceleration(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
extern const char coasting_path_doc[], bc_rows_doc[], wkb_general_doc[],
    constant_acceleration_doc[];

#endif
