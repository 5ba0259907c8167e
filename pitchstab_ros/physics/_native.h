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

/* The envelopes (_native_envelopes.c): METH_FASTCALL functions and their docstrings. */
PyObject *coasting_path(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *bc_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *wkb_general(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *constant_acceleration(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
extern const char coasting_path_doc[], bc_rows_doc[], wkb_general_doc[],
    constant_acceleration_doc[];

#endif
