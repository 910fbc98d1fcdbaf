/* CPython binding of the generated core: batched calls and the simulation driver.
 *
 * Buffers are taken through the buffer protocol (C-contiguous float64); the Python layer
 * checks shapes and values and turns error codes into messages. The GIL is released while
 * C runs, so threads can run scenarios in parallel. */
#define PY_SSIZE_T_CLEAN
#include <Python.h> /* first: its _GNU_SOURCE gives link.h's dl_iterate_phdr */
#include <dlfcn.h>
#include <link.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "amcg_registry.h"
#include "lanes.h"
#include "simulate.h"

#ifndef AMCG_CODE_HASH
#error "AMCG_CODE_HASH: setup.py defines it as the hash of the C sources"
#endif

#define MAX_ARGS 8

typedef struct {
  Py_buffer views[2 * MAX_ARGS];
  int count;
} buffers;

static void release(buffers *b) {
  int i;
  for (i = 0; i < b->count; ++i) PyBuffer_Release(&b->views[i]);
  b->count = 0;
}

static double *get_doubles(buffers *b, PyObject *obj, int writable, Py_ssize_t *n) {
  Py_buffer *view = &b->views[b->count];
  int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
  if (PyObject_GetBuffer(obj, view, flags) != 0) return NULL;
  b->count++;
  if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0) {
    PyErr_SetString(PyExc_TypeError, "expected a contiguous float64 buffer");
    return NULL;
  }
  *n = view->len / 8;
  return (double *)view->buf;
}

/* The pairs loaded at run time (load_pair), after the compiled ones: a library stays loaded for
 * the life of the process, so that no function pointer handed out goes stale. Loading happens
 * with the GIL held, and a pair is added only once complete. */
#define AMCG_MAX_LOADED_PAIRS 256
static const amcg_pair_export *loaded_pairs[AMCG_MAX_LOADED_PAIRS];
static int n_loaded_pairs;

static int n_pairs(void) { return amcg_n_pairs + n_loaded_pairs; }

/* Pair a: the compiled ones first, then the loaded ones in the order they were loaded. */
static const amcg_pair_info *pair_at(int a) {
  return a < amcg_n_pairs ? &amcg_pairs[a] : &loaded_pairs[a - amcg_n_pairs]->pair;
}

/* Every pair's functions, numbered in order: pair 0's first. A loaded pair's come after all
 * others, so the numbers already given out stay valid. */
static int n_all_functions(void) {
  int a, n = 0;
  for (a = 0; a < n_pairs(); ++a) n += *pair_at(a)->n_functions;
  return n;
}

/* Function `index` of that numbering (NULL out of range), and its pair. */
static const amcg_function *function_at(int index, const amcg_pair_info **pair) {
  int a;
  if (index < 0) return NULL;
  for (a = 0; a < n_pairs(); ++a) {
    const amcg_pair_info *p = pair_at(a);
    if (index < *p->n_functions) {
      if (pair) *pair = p;
      return &p->functions[index];
    }
    index -= *p->n_functions;
  }
  return NULL;
}

/* Whether "arm/controller/name" names the pair's function `name`; *name_out points into it. */
static int names_pair(const char *qualified, const char *arm, const char *controller, const char **name_out) {
  size_t na = strlen(arm), nc = strlen(controller);
  if (strncmp(qualified, arm, na) != 0 || qualified[na] != '/') return 0;
  if (strncmp(qualified + na + 1, controller, nc) != 0 || qualified[na + 1 + nc] != '/') return 0;
  *name_out = qualified + na + nc + 2;
  return 1;
}

/* The scalar function "arm/controller/name", or NULL. */
static const amcg_function *function_named(const char *qualified) {
  int a, i;
  const char *name;
  for (a = 0; a < n_pairs(); ++a) {
    const amcg_pair_info *pair = pair_at(a);
    if (!names_pair(qualified, pair->arm->name, pair->controller->name, &name)) continue;
    for (i = 0; i < *pair->n_functions; ++i)
      if (strcmp(pair->functions[i].name, name) == 0) return &pair->functions[i];
  }
  return NULL;
}

/* functions() -> [(arm/controller/name, input sizes, output sizes)], in the numbering call() takes. */
static PyObject *py_functions(PyObject *self, PyObject *unused) {
  int k, i, n = n_all_functions();
  PyObject *out = PyList_New(n);
  (void)self; (void)unused;
  if (!out) return NULL;
  for (k = 0; k < n; ++k) {
    const amcg_pair_info *pair = NULL;
    const amcg_function *f = function_at(k, &pair);
    PyObject *ins = PyTuple_New(f->n_in), *outs = PyTuple_New(f->n_out);
    for (i = 0; i < f->n_in; ++i) PyTuple_SET_ITEM(ins, i, PyLong_FromLong(f->in_sizes[i]));
    for (i = 0; i < f->n_out; ++i) PyTuple_SET_ITEM(outs, i, PyLong_FromLong(f->out_sizes[i]));
    PyList_SET_ITEM(out, k,
                    Py_BuildValue("(NNN)",
                                  PyUnicode_FromFormat("%s/%s/%s", pair->arm->name, pair->controller->name, f->name),
                                  ins, outs));
  }
  return out;
}

static PyObject *rows3(const double (*v)[3]) {
  return Py_BuildValue("((ddd)(ddd)(ddd))", v[0][0], v[0][1], v[0][2], v[1][0], v[1][1], v[1][2], v[2][0], v[2][1],
                       v[2][2]);
}

static PyObject *arm_dict(const amcg_arm_info *arm) {
  return Py_BuildValue("{s:s,s:s,s:N,s:N,s:(sss),s:(ddd)}", "name", arm->name, "description", arm->description, "axes",
                       rows3(arm->axes), "directions", rows3(arm->directions), "lengths", arm->lengths[0],
                       arm->lengths[1], arm->lengths[2], "seed", arm->seed[0], arm->seed[1], arm->seed[2]);
}

/* {name, description, gains: ({name, unit, doc, default, low, high, low_closed}, ...),
 * states: ({name, unit, limit, doc}, ...)}, amcg_registry.h. */
static PyObject *controller_dict(const amcg_controller_info *ctrl) {
  int i;
  PyObject *gains = PyTuple_New(ctrl->n_gains), *states = PyTuple_New(ctrl->n_states);
  if (!gains || !states) { Py_XDECREF(gains); Py_XDECREF(states); return NULL; }
  for (i = 0; i < ctrl->n_gains; ++i) {
    const amcg_gain_info *g = &ctrl->gains[i];
    PyTuple_SET_ITEM(gains, i,
                     Py_BuildValue("{s:s,s:s,s:s,s:d,s:d,s:d,s:O}", "name", g->name, "unit", g->unit, "doc", g->doc,
                                   "default", g->value, "low", g->low, "high", g->high, "low_closed",
                                   g->low_closed ? Py_True : Py_False));
  }
  for (i = 0; i < ctrl->n_states; ++i) {
    const amcg_state_info *st = &ctrl->states[i];
    PyTuple_SET_ITEM(states, i,
                     Py_BuildValue("{s:s,s:s,s:s,s:s}", "name", st->name, "unit", st->unit, "limit", st->limit, "doc",
                                   st->doc));
  }
  return Py_BuildValue("{s:s,s:s,s:N,s:N}", "name", ctrl->name, "description", ctrl->description, "gains", gains,
                       "states", states);
}

/* arms() -> ({name, description, axes, directions, lengths, seed}, ...): the compiled arms. */
static PyObject *py_arms(PyObject *self, PyObject *unused) {
  int a;
  PyObject *out = PyTuple_New(amcg_n_arms);
  (void)self; (void)unused;
  if (!out) return NULL;
  for (a = 0; a < amcg_n_arms; ++a) {
    PyObject *entry = arm_dict(&amcg_arms[a]);
    if (!entry) { Py_DECREF(out); return NULL; }
    PyTuple_SET_ITEM(out, a, entry);
  }
  return out;
}

/* controllers() -> (controller_dict, ...): the compiled controllers. */
static PyObject *py_controllers(PyObject *self, PyObject *unused) {
  int c;
  PyObject *out = PyTuple_New(amcg_n_controllers);
  (void)self; (void)unused;
  if (!out) return NULL;
  for (c = 0; c < amcg_n_controllers; ++c) {
    PyObject *entry = controller_dict(&amcg_controllers[c]);
    if (!entry) { Py_DECREF(out); return NULL; }
    PyTuple_SET_ITEM(out, c, entry);
  }
  return out;
}

/* The loaded image of one library: its PT_LOAD segments, to hold every pointer of its export to. */
#define AMCG_MAX_SEGMENTS 16
typedef struct {
  uintptr_t start[AMCG_MAX_SEGMENTS], end[AMCG_MAX_SEGMENTS];
  int n;
  const void *probe; /* an address in the library: its export */
} image;

static int collect_segments(struct dl_phdr_info *info, size_t size, void *data) {
  image *im = data;
  int k, n = 0, mine = 0;
  uintptr_t start[AMCG_MAX_SEGMENTS], end[AMCG_MAX_SEGMENTS];
  (void)size;
  for (k = 0; k < info->dlpi_phnum && n < AMCG_MAX_SEGMENTS; ++k) {
    const ElfW(Phdr) *ph = &info->dlpi_phdr[k];
    if (ph->p_type != PT_LOAD) continue;
    start[n] = info->dlpi_addr + ph->p_vaddr;
    end[n] = start[n] + ph->p_memsz;
    mine |= (uintptr_t)im->probe >= start[n] && (uintptr_t)im->probe < end[n];
    ++n;
  }
  if (!mine) return 0;
  memcpy(im->start, start, sizeof start);
  memcpy(im->end, end, sizeof end);
  im->n = n;
  return 1;
}

/* Whether [p, p + n) lies in one segment of the image. */
static int in_image(const image *im, const void *p, size_t n) {
  int k;
  uintptr_t a = (uintptr_t)p;
  for (k = 0; k < im->n; ++k)
    if (a >= im->start[k] && a < im->end[k] && n <= im->end[k] - a) return 1;
  return 0;
}

/* Whether s is a NUL-terminated string in the image. */
static int string_in_image(const image *im, const char *s) {
  int k;
  uintptr_t a = (uintptr_t)s;
  for (k = 0; k < im->n; ++k)
    if (a >= im->start[k] && a < im->end[k]) return memchr(s, 0, im->end[k] - a) != NULL;
  return 0;
}

#define AMCG_MAX_FUNCTION_ARGS 64
#define AMCG_MAX_TABLE 4096

/* NULL when every pointer of the export (whose abi is this core's), every string and every table it reaches lies in the
 * library's own image, with counts in range; else the first field that does not. The library's
 * bytes match their recorded SHA-256, but the record is a file too: nothing it points to is read
 * before it is checked here. */
static const char *check_export(const image *im, const amcg_pair_export *e) {
  const amcg_pair_info *p = &e->pair;
  const amcg_controller_info *c;
  int i, k;
  if (!in_image(im, p->arm, sizeof *p->arm)) return "pair.arm";
  if (!string_in_image(im, p->arm->name) || !string_in_image(im, p->arm->description)) return "the arm's name";
  for (i = 0; i < 3; ++i)
    if (!string_in_image(im, p->arm->lengths[i])) return "the arm's lengths";
  c = p->controller;
  if (!in_image(im, c, sizeof *c)) return "pair.controller";
  if (!string_in_image(im, c->name) || !string_in_image(im, c->description)) return "the controller's name";
  if (c->n_gains < 0 || c->n_gains > AMCG_MAX_TABLE || c->n_states < 0 || c->n_states > AMCG_MAX_TABLE)
    return "the controller's counts";
  if (c->n_gains && !in_image(im, c->gains, (size_t)c->n_gains * sizeof *c->gains)) return "the controller's gains";
  for (i = 0; i < c->n_gains; ++i)
    if (!string_in_image(im, c->gains[i].name) || !string_in_image(im, c->gains[i].unit) ||
        !string_in_image(im, c->gains[i].doc))
      return "a gain's text";
  if (c->n_states && !in_image(im, c->states, (size_t)c->n_states * sizeof *c->states)) return "the controller's states";
  for (i = 0; i < c->n_states; ++i)
    if (!string_in_image(im, c->states[i].name) || !string_in_image(im, c->states[i].unit) ||
        !string_in_image(im, c->states[i].limit) || !string_in_image(im, c->states[i].doc))
      return "a state's text";
  if (!in_image(im, p->n_functions, sizeof *p->n_functions) || *p->n_functions < 0 ||
      *p->n_functions > AMCG_MAX_TABLE)
    return "n_functions";
  if (*p->n_functions && !in_image(im, p->functions, (size_t)*p->n_functions * sizeof *p->functions))
    return "functions";
  for (i = 0; i < *p->n_functions; ++i) {
    const amcg_function *f = &p->functions[i];
    if (!string_in_image(im, f->name) || !in_image(im, (const void *)(uintptr_t)f->entry, 1)) return "a function";
    if (f->n_in < 0 || f->n_in > AMCG_MAX_FUNCTION_ARGS || f->n_out < 0 || f->n_out > AMCG_MAX_FUNCTION_ARGS)
      return "a function's argument counts";
    if ((f->n_in && !in_image(im, f->in_sizes, (size_t)f->n_in * sizeof(int))) ||
        (f->n_out && !in_image(im, f->out_sizes, (size_t)f->n_out * sizeof(int))))
      return "a function's argument sizes";
    for (k = 0; k < f->n_in; ++k)
      if (f->in_sizes[k] < 0) return "a function's argument sizes";
    for (k = 0; k < f->n_out; ++k)
      if (f->out_sizes[k] < 0) return "a function's argument sizes";
  }
  {
    const amcg_lane_function *tables[2] = {e->lanes_avx512, e->lanes_avx2};
    const int *counts[2] = {e->n_lanes_avx512, e->n_lanes_avx2};
    for (k = 0; k < 2; ++k) {
      if (!tables[k] && !counts[k]) continue;
      if (!in_image(im, counts[k], sizeof(int)) || *counts[k] < 0 || *counts[k] > AMCG_MAX_TABLE) return "a lane table";
      if (*counts[k] && !in_image(im, tables[k], (size_t)*counts[k] * sizeof *tables[k])) return "a lane table";
      for (i = 0; i < *counts[k]; ++i)
        if (!string_in_image(im, tables[k][i].name) || !in_image(im, (const void *)(uintptr_t)tables[k][i].entry, 1))
          return "a lane function";
    }
  }
  return NULL;
}

/* load_pair(path) -> (arm dict, controller dict): dlopen a pair library of the build cache and
 * serve its functions and lane steps with the compiled pairs'. The caller checks the file's hash
 * first (aerialmanip_cg/pairs.py); here the library must export AMCG_PAIR_EXPORT_SYMBOL with this
 * core's AMCG_PAIR_ABI, a pair not yet served, and sizes within the drivers' buffers. */
static PyObject *py_load_pair(PyObject *self, PyObject *args) {
  const char *path;
  void *handle;
  const amcg_pair_export *export;
  const amcg_pair_info *pair;
  image im = {{0}, {0}, 0, NULL};
  const char *bad;
  int a;
  (void)self;
  if (!PyArg_ParseTuple(args, "s", &path)) return NULL;
  if (n_loaded_pairs == AMCG_MAX_LOADED_PAIRS)
    return PyErr_Format(PyExc_RuntimeError, "%d pairs are loaded already: the most one process serves",
                        AMCG_MAX_LOADED_PAIRS);
  handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
  if (!handle) return PyErr_Format(PyExc_OSError, "cannot load %s: %s", path, dlerror());
  export = (const amcg_pair_export *)dlsym(handle, AMCG_PAIR_EXPORT_SYMBOL);
  if (!export) {
    dlclose(handle);
    return PyErr_Format(PyExc_ValueError, "%s is not a pair library (no %s)", path, AMCG_PAIR_EXPORT_SYMBOL);
  }
  im.probe = export;
  dl_iterate_phdr(collect_segments, &im);
  if (!in_image(&im, export, sizeof *export) || !string_in_image(&im, export->abi)) {
    PyErr_Format(PyExc_ValueError, "%s is not a pair library this core can trust: its export's abi is not a string in it",
                 path);
    dlclose(handle);
    return NULL;
  }
  if (strcmp(export->abi, AMCG_PAIR_ABI) != 0) {
    PyErr_Format(PyExc_ValueError, "%s was built for another core (types %.40s; this core's %s)", path, export->abi,
                 AMCG_PAIR_ABI);
    dlclose(handle);
    return NULL;
  }
  bad = check_export(&im, export);
  if (bad) {
    PyErr_Format(PyExc_ValueError, "%s is not a pair library this core can trust: %s points outside it", path, bad);
    dlclose(handle);
    return NULL;
  }
  pair = &export->pair;
  /* A pair may come in pieces (the truth plant's apart), but no function twice. */
  for (a = 0; a < *pair->n_functions; ++a) {
    char qualified[512];
    snprintf(qualified, sizeof qualified, "%s/%s/%s", pair->arm->name, pair->controller->name, pair->functions[a].name);
    if (function_named(qualified)) {
      PyErr_Format(PyExc_ValueError, "%s: %s is served already", path, qualified);
      dlclose(handle);
      return NULL;
    }
  }
  if (pair->controller->n_states > AMCG_MAX_CONTROLLER_STATE ||
      AMCG_CLOSED_LOOP_GAINS_OFFSET + pair->controller->n_gains > AMCG_MAX_CLOSED_LOOP_PARAMS) {
    PyErr_Format(PyExc_ValueError, "%s: controller '%s' has %d states and %d gains; the core takes at most %d and %d",
                 path, pair->controller->name, pair->controller->n_states, pair->controller->n_gains,
                 AMCG_MAX_CONTROLLER_STATE, AMCG_MAX_CLOSED_LOOP_PARAMS - AMCG_CLOSED_LOOP_GAINS_OFFSET);
    dlclose(handle);
    return NULL;
  }
  loaded_pairs[n_loaded_pairs++] = export;
  return Py_BuildValue("(NN)", arm_dict(pair->arm), controller_dict(pair->controller));
}

static PyObject *py_layouts(PyObject *self, PyObject *unused) {
  int k, i;
  PyObject *out = PyDict_New();
  (void)self; (void)unused;
  for (k = 0; k < amcg_n_layouts; ++k) {
    PyObject *names = PyTuple_New(amcg_layouts[k].size);
    for (i = 0; i < amcg_layouts[k].size; ++i)
      PyTuple_SET_ITEM(names, i, PyUnicode_FromString(amcg_layouts[k].names[i]));
    PyDict_SetItemString(out, amcg_layouts[k].block, names);
    Py_DECREF(names);
  }
  return out;
}

#define MAX_CHECKS 8

typedef struct {
  int output, entry;
  double lower, upper;
} bound_check;

/* call(index, n, inputs, outputs[, checks[, n_checked]]) -> first bad row, or -1.
 * checks: bytes of packed bound_check records (core.py packs them once, so no parsing per call).
 * A row is bad when one of the first n_checked inputs (all by default; parameters, validated
 * when they were made, may hold infinite limits) or an output is not finite, or an output fails a check
 * (output, entry, lower, upper): lower <= value <= upper. Inputs are checked before the math
 * because fmin and fmax (saturations, thrust limit) would turn a NaN into a number.
 * An input holding exactly one row is shared by all n rows. */
static PyObject *py_call(PyObject *self, PyObject *args) {
  int index, i;
  Py_ssize_t n, row, bad = -1;
  PyObject *ins, *outs;
  buffers b;
  const double *in_base[MAX_ARGS];
  double *out_base[MAX_ARGS];
  Py_ssize_t in_stride[MAX_ARGS];
  const amcg_function *f;
  PyObject *checks_obj = NULL;
  bound_check checks[MAX_CHECKS];
  Py_ssize_t n_checks = 0, c;
  int n_checked = MAX_ARGS;
  (void)self;
  b.count = 0;
  if (!PyArg_ParseTuple(args, "inO!O!|O!i", &index, &n, &PyTuple_Type, &ins, &PyTuple_Type, &outs, &PyBytes_Type,
                        &checks_obj, &n_checked))
    return NULL;
  if (checks_obj) {
    Py_ssize_t size = PyBytes_GET_SIZE(checks_obj);
    if (size % (Py_ssize_t)sizeof(bound_check) != 0 || size / (Py_ssize_t)sizeof(bound_check) > MAX_CHECKS)
      return PyErr_Format(PyExc_ValueError, "checks must pack at most %d records", MAX_CHECKS);
    n_checks = size / (Py_ssize_t)sizeof(bound_check);
    memcpy(checks, PyBytes_AS_STRING(checks_obj), (size_t)size);
  }
  f = function_at(index, NULL);
  if (!f) return PyErr_Format(PyExc_IndexError, "no function %d", index);
  if (PyTuple_GET_SIZE(ins) != f->n_in || PyTuple_GET_SIZE(outs) != f->n_out)
    return PyErr_Format(PyExc_TypeError, "%s takes %d inputs and %d outputs", f->name, f->n_in, f->n_out);
  for (i = 0; i < f->n_in; ++i) {
    Py_ssize_t len;
    in_base[i] = get_doubles(&b, PyTuple_GET_ITEM(ins, i), 0, &len);
    if (!in_base[i]) goto fail;
    if (len == f->in_sizes[i]) in_stride[i] = 0;
    else if (len == n * f->in_sizes[i]) in_stride[i] = f->in_sizes[i];
    else { PyErr_Format(PyExc_ValueError, "%s: input %d has %zd values", f->name, i, len); goto fail; }
  }
  for (c = 0; c < n_checks; ++c)
    if (checks[c].output < 0 || checks[c].output >= f->n_out || checks[c].entry < 0 ||
        checks[c].entry >= f->out_sizes[checks[c].output]) {
      PyErr_SetString(PyExc_IndexError, "check out of range");
      goto fail;
    }
  for (i = 0; i < f->n_out; ++i) {
    Py_ssize_t len;
    out_base[i] = get_doubles(&b, PyTuple_GET_ITEM(outs, i), 1, &len);
    if (!out_base[i]) goto fail;
    if (len != n * f->out_sizes[i]) { PyErr_Format(PyExc_ValueError, "%s: output %d has %zd values", f->name, i, len); goto fail; }
  }
  Py_BEGIN_ALLOW_THREADS
  for (row = 0; row < n; ++row) {
    const double *a[MAX_ARGS];
    double *r[MAX_ARGS];
    int j, k;
    for (j = 0; j < f->n_in; ++j) a[j] = in_base[j] + row * in_stride[j];
    for (j = 0; j < f->n_out; ++j) r[j] = out_base[j] + row * f->out_sizes[j];
    if (bad < 0)
      for (j = 0; j < f->n_in && j < n_checked && bad < 0; ++j)
        for (k = 0; k < f->in_sizes[j]; ++k)
          if (!isfinite(a[j][k])) { bad = row; break; }
    f->entry(a, r);
    if (bad < 0) {
      for (j = 0; j < f->n_out && bad < 0; ++j)
        for (k = 0; k < f->out_sizes[j]; ++k)
          if (!isfinite(r[j][k])) { bad = row; break; }
      for (c = 0; c < n_checks && bad < 0; ++c) {
        double v = r[checks[c].output][checks[c].entry];
        if (!(v >= checks[c].lower && v <= checks[c].upper)) bad = row;
      }
    }
  }
  Py_END_ALLOW_THREADS
  release(&b);
  return PyLong_FromSsize_t(bad);
fail:
  release(&b);
  return NULL;
}

static double *optional_out(buffers *b, PyObject *obj, Py_ssize_t need, int *ok) {
  Py_ssize_t len;
  double *p;
  if (obj == Py_None) return NULL;
  p = get_doubles(b, obj, 1, &len);
  if (!p) { *ok = 0; return NULL; }
  if (len < need) { PyErr_SetString(PyExc_ValueError, "output buffer too small"); *ok = 0; return NULL; }
  return p;
}

/* The driver's structs cross the boundary as dicts, field by field: a name the struct does not
 * have, or a field left out, is an error, so the two sides cannot drift by position. */
typedef struct {
  const char *name;
  char type; /* 'i' int, 'l' long, 'd' double */
  size_t offset;
} field;

#define CONFIG_FIELD(name, type) {#name, type, offsetof(amcg_sim_config, name)}
static const field config_fields[] = {
    CONFIG_FIELD(method, 'i'),       CONFIG_FIELD(t_origin, 'd'), CONFIG_FIELD(n_steps, 'l'),
    CONFIG_FIELD(t_end, 'd'),        CONFIG_FIELD(h, 'd'),        CONFIG_FIELD(h_max, 'd'),
    CONFIG_FIELD(h_min, 'd'),        CONFIG_FIELD(rtol, 'd'),     CONFIG_FIELD(atol, 'd'),
    CONFIG_FIELD(output_every, 'l'), CONFIG_FIELD(visit_budget, 'l'), CONFIG_FIELD(max_pitch, 'd'),
    CONFIG_FIELD(transient, 'd'),    {NULL, 0, 0}};

#define STATE_FIELD(name, type) {#name, type, offsetof(amcg_sim_state, name)}
#define METRIC_FIELD(name, type) {#name, type, offsetof(amcg_sim_state, metrics) + offsetof(amcg_sim_metrics, name)}
#define METRIC_FIELD_AS(name, member) {#name, 'd', offsetof(amcg_sim_state, metrics) + offsetof(amcg_sim_metrics, member)}
static const field state_fields[] = {
    STATE_FIELD(code, 'i'),     STATE_FIELD(step, 'l'),       STATE_FIELD(t, 'd'),
    STATE_FIELD(h, 'd'),        STATE_FIELD(rows, 'l'),       STATE_FIELD(visits, 'l'),
    STATE_FIELD(thrust_saturated, 'l'), STATE_FIELD(rotor_saturated, 'l'), STATE_FIELD(rejected, 'l'),
    STATE_FIELD(pending, 'i'),
    METRIC_FIELD(count, 'l'),   METRIC_FIELD(ee_error_max, 'd'), METRIC_FIELD(ee_error_sumsq, 'd'),
    METRIC_FIELD(uav_error_max, 'd'), METRIC_FIELD(uav_error_sumsq, 'd'), METRIC_FIELD(thrust_max, 'd'),
    METRIC_FIELD(cond_J_max, 'd'), METRIC_FIELD(v_c_min, 'd'),
    /* One per guard, named by its status (amcg_guard_status). */
    METRIC_FIELD_AS(margin_left_q, guard_margins[AMCG_GUARD_Q]), METRIC_FIELD_AS(margin_vc_low, guard_margins[AMCG_GUARD_VC_LOW]),
    METRIC_FIELD_AS(margin_pitch, guard_margins[AMCG_GUARD_PITCH]),
    METRIC_FIELD_AS(margin_vc_down, guard_margins[AMCG_GUARD_VC_DOWN]), {NULL, 0, 0}};

static int n_fields(const field *f) {
  int n = 0;
  while (f[n].name) ++n;
  return n;
}

static int fill_struct(PyObject *dict, const field *fields, void *base, const char *what) {
  int i, n = n_fields(fields);
  if (!PyDict_Check(dict)) { PyErr_Format(PyExc_TypeError, "%s must be a dict", what); return 0; }
  if (PyDict_Size(dict) != n) {
    PyErr_Format(PyExc_KeyError, "%s takes exactly %d fields, got %zd", what, n, PyDict_Size(dict));
    return 0;
  }
  for (i = 0; i < n; ++i) {
    PyObject *v = PyDict_GetItemString(dict, fields[i].name);
    char *p = (char *)base + fields[i].offset;
    if (!v) { PyErr_Format(PyExc_KeyError, "%s: missing field '%s'", what, fields[i].name); return 0; }
    if (fields[i].type == 'd') {
      double d = PyFloat_AsDouble(v);
      if (d == -1.0 && PyErr_Occurred()) return 0;
      memcpy(p, &d, sizeof d);
    } else {
      long l = PyLong_AsLong(v);
      if (l == -1 && PyErr_Occurred()) return 0;
      if (fields[i].type == 'i') {
        int k = (int)l;
        if ((long)k != l) { PyErr_Format(PyExc_OverflowError, "%s: '%s' out of range", what, fields[i].name); return 0; }
        memcpy(p, &k, sizeof k);
      } else {
        memcpy(p, &l, sizeof l);
      }
    }
  }
  return 1;
}

static PyObject *struct_dict(const field *fields, const void *base) {
  int i;
  PyObject *out = PyDict_New();
  if (!out) return NULL;
  for (i = 0; fields[i].name; ++i) {
    const char *p = (const char *)base + fields[i].offset;
    PyObject *v;
    if (fields[i].type == 'd') {
      double d;
      memcpy(&d, p, sizeof d);
      v = PyFloat_FromDouble(d);
    } else if (fields[i].type == 'i') {
      int k;
      memcpy(&k, p, sizeof k);
      v = PyLong_FromLong(k);
    } else {
      long l;
      memcpy(&l, p, sizeof l);
      v = PyLong_FromLong(l);
    }
    if (!v || PyDict_SetItemString(out, fields[i].name, v) != 0) { Py_XDECREF(v); Py_DECREF(out); return NULL; }
    Py_DECREF(v);
  }
  return out;
}

/* simulate(rk4_index, rhs_index, config, params, x, state, capacity, outputs, sensing) -> state
 * config: a dict of the fields of amcg_sim_config; state: a dict of the fields of amcg_sim_state
 * (start_state() gives a fresh one), x the state vector (the step function's size), updated in
 * place. outputs = (t, x, u, w, r, diag, rotors, rotor_command, y, c) with the row capacity, each None
 * to skip it; t None records nothing (metrics only). sensing: None, or (noise, first, history)
 * for a step function that takes a measurement (amcg_sim_sensing; the delay is history's rows - 1);
 * None there means the controller sees the state.
 * Returns the new state dict. */
static PyObject *py_simulate(PyObject *self, PyObject *args) {
  int rk4_index, rhs_index, ok = 1, measured;
  PyObject *config_obj, *state_obj, *params_obj, *x_obj, *outs, *sensing_obj, *air_obj = Py_None;
  amcg_sim_config cfg;
  amcg_sim_state st;
  amcg_sim_output out;
  amcg_sim_sensing sensing;
  const double *air = NULL;
  buffers b;
  const double *params;
  const amcg_function *rk4, *rhs;
  const amcg_pair_info *pair = NULL, *rhs_pair = NULL;
  double *x;
  Py_ssize_t len, cap, n_state, n_c;
  (void)self;
  b.count = 0;
  memset(&cfg, 0, sizeof cfg);
  memset(&st, 0, sizeof st);
  memset(&sensing, 0, sizeof sensing);
  if (!PyArg_ParseTuple(args, "iiOOOOnO!O|O", &rk4_index, &rhs_index, &config_obj, &params_obj, &x_obj, &state_obj,
                        &cap, &PyTuple_Type, &outs, &sensing_obj, &air_obj))
    return NULL;
  if (!fill_struct(config_obj, config_fields, &cfg, "config") || !fill_struct(state_obj, state_fields, &st, "state"))
    return NULL;
  rk4 = function_at(rk4_index, &pair);
  rhs = function_at(rhs_index, &rhs_pair);
  if (!rk4 || !rhs) return PyErr_Format(PyExc_IndexError, "no such function");
  /* Names, not tables: a pair from the build cache comes in pieces (its truth plant apart). */
  if (strcmp(pair->arm->name, rhs_pair->arm->name) != 0 || strcmp(pair->controller->name, rhs_pair->controller->name) != 0)
    return PyErr_Format(PyExc_ValueError, "%s and %s are of different (arm, controller) pairs", rk4->name, rhs->name);
  n_state = rk4->n_in >= 4 ? rk4->in_sizes[2] : 0;
  n_c = n_state - (rk4->n_out == 7 ? AMCG_N_TRUTH_STATE : AMCG_N_STATE);
  measured = rk4->n_in == 5;
  if ((rk4->n_out != 5 && rk4->n_out != 7) || n_c < 0 || n_c > AMCG_MAX_CONTROLLER_STATE ||
      rhs->n_in != 3 || rhs->in_sizes[1] != AMCG_N_STATE + n_c)
    return PyErr_Format(PyExc_ValueError, "%s is not an RK4 step function", rk4->name);
  if (cfg.method < 0 || cfg.method >= AMCG_N_METHODS)
    return PyErr_Format(PyExc_ValueError, "unknown integrator %d", cfg.method);
  if (cfg.method != AMCG_RK4 && rk4->n_out != 5)
    return PyErr_Format(PyExc_ValueError, "the truth plant runs with RK4 only");
  if (cfg.output_every < 1) return PyErr_Format(PyExc_ValueError, "output_every must be at least 1");
  if (cfg.visit_budget < 0) return PyErr_Format(PyExc_ValueError, "visit_budget must be non-negative");
  if (cap < 0) return PyErr_Format(PyExc_ValueError, "negative capacity");
  if (PyTuple_GET_SIZE(outs) != 10) return PyErr_Format(PyExc_TypeError, "ten output buffers expected");
  if (!measured && sensing_obj != Py_None)
    return PyErr_Format(PyExc_ValueError, "%s takes no measurement: sensing must be None", rk4->name);
  params = get_doubles(&b, params_obj, 0, &len);
  if (!params) goto fail;
  if (len != rk4->in_sizes[rk4->n_in - 1]) {
    PyErr_SetString(PyExc_ValueError, "wrong parameter count");
    goto fail;
  }
  x = get_doubles(&b, x_obj, 1, &len);
  if (!x) goto fail;
  if (len != n_state) { PyErr_Format(PyExc_ValueError, "state must have %zd values", n_state); goto fail; }
  if (sensing_obj != Py_None) {
    PyObject *noise_obj, *history_obj;
    Py_ssize_t first;
    if (!PyArg_ParseTuple(sensing_obj, "OnO", &noise_obj, &first, &history_obj)) goto fail;
    sensing.noise = get_doubles(&b, noise_obj, 0, &len);
    if (!sensing.noise) goto fail;
    if (len % AMCG_N_STATE != 0 || first < 0) { PyErr_SetString(PyExc_ValueError, "noise rows of 18"); goto fail; }
    sensing.rows = (long)(len / AMCG_N_STATE);
    sensing.first = (long)first;
    sensing.history = get_doubles(&b, history_obj, 1, &len);
    if (!sensing.history) goto fail;
    if (len == 0 || len % AMCG_N_STATE != 0) { PyErr_SetString(PyExc_ValueError, "history rows of 18"); goto fail; }
    sensing.delay = (long)(len / AMCG_N_STATE) - 1;
  }
  if (air_obj != Py_None) {
    /* The air's rows: one per step of the run, the last step's included. */
    if (cfg.method != AMCG_RK4) { PyErr_SetString(PyExc_ValueError, "the air is held over RK4 steps only"); goto fail; }
    air = get_doubles(&b, air_obj, 0, &len);
    if (!air) goto fail;
    if (len % 3 != 0 || len / 3 < cfg.n_steps + 1) {
      PyErr_Format(PyExc_ValueError, "air must hold %ld rows of 3 (a row per step)", cfg.n_steps + 1);
      goto fail;
    }
  }
  out.capacity = (long)cap;
  out.t = optional_out(&b, PyTuple_GET_ITEM(outs, 0), cap, &ok);
  out.x = optional_out(&b, PyTuple_GET_ITEM(outs, 1), cap * AMCG_N_STATE, &ok);
  out.u = optional_out(&b, PyTuple_GET_ITEM(outs, 2), cap * AMCG_N_INPUT, &ok);
  out.w = optional_out(&b, PyTuple_GET_ITEM(outs, 3), cap * AMCG_N_DISTURBANCE, &ok);
  out.r = optional_out(&b, PyTuple_GET_ITEM(outs, 4), cap * AMCG_N_REFERENCE, &ok);
  out.diag = optional_out(&b, PyTuple_GET_ITEM(outs, 5), cap * AMCG_N_DIAGNOSTICS, &ok);
  out.rotors = optional_out(&b, PyTuple_GET_ITEM(outs, 6), cap * AMCG_N_ROTOR_STATE, &ok);
  out.rotor_command = optional_out(&b, PyTuple_GET_ITEM(outs, 7), cap * AMCG_N_ROTOR_STATE, &ok);
  out.y = optional_out(&b, PyTuple_GET_ITEM(outs, 8), cap * AMCG_N_STATE, &ok);
  out.c = optional_out(&b, PyTuple_GET_ITEM(outs, 9), cap * n_c, &ok);
  if (!ok) goto fail;
  memcpy(st.x, x, sizeof(double) * (size_t)n_state);
  Py_BEGIN_ALLOW_THREADS
  amcg_simulate(rk4, rhs, &cfg, params, sensing_obj != Py_None ? &sensing : NULL, air, &st,
                &out);
  Py_END_ALLOW_THREADS
  memcpy(x, st.x, sizeof(double) * (size_t)n_state);
  release(&b);
  return struct_dict(state_fields, &st);
fail:
  release(&b);
  return NULL;
}

/* visit(config, params, state, x, u, r, diag, saturated, unit_status, last, truth) -> (state, stopped)
 * One point of a run driven from outside the driver (aerialmanip_cg/pil/loop.py, a firmware unit in
 * the loop), judged and counted as the driver does it: the guard (amcg_sim_guard) on the state x and
 * the signals u, r, diag; where it passes, unit_status unless it is AMCG_COMPLETED (0: the unit's own
 * refusal, as a status the caller has named); then what the point adds to the run (amcg_sim_settle),
 * the run stopped at a verdict or at the last point, its status then in state["code"]. state["t"]
 * is the point's time; x holds at least the 18 plant states. */
static PyObject *py_visit(PyObject *self, PyObject *args) {
  PyObject *config_obj, *params_obj, *state_obj, *x_obj, *u_obj, *r_obj, *diag_obj;
  double saturated;
  int unit_status, last, truth, verdict, stop;
  PyObject *state;
  amcg_sim_config cfg;
  amcg_sim_state st;
  amcg_sim_signals s;
  buffers b;
  const double *params, *x, *u, *r, *diag;
  Py_ssize_t n_params, n_x, n_u, n_r, n_diag;
  (void)self;
  b.count = 0;
  memset(&cfg, 0, sizeof cfg);
  memset(&st, 0, sizeof st);
  memset(&s, 0, sizeof s);
  if (!PyArg_ParseTuple(args, "OOOOOOOdiii", &config_obj, &params_obj, &state_obj, &x_obj, &u_obj, &r_obj,
                        &diag_obj, &saturated, &unit_status, &last, &truth))
    return NULL;
  if (!fill_struct(config_obj, config_fields, &cfg, "config") || !fill_struct(state_obj, state_fields, &st, "state"))
    return NULL;
  params = get_doubles(&b, params_obj, 0, &n_params);
  x = params ? get_doubles(&b, x_obj, 0, &n_x) : NULL;
  u = x ? get_doubles(&b, u_obj, 0, &n_u) : NULL;
  r = u ? get_doubles(&b, r_obj, 0, &n_r) : NULL;
  diag = r ? get_doubles(&b, diag_obj, 0, &n_diag) : NULL;
  if (!diag) goto fail;
  if (n_params <= AMCG_CLOSED_LOOP_LIMITS_OFFSET + AMCG_N_LIMITS || n_x < AMCG_N_STATE || n_x > AMCG_MAX_STATE ||
      n_u != AMCG_N_INPUT || n_r != AMCG_N_REFERENCE || n_diag != AMCG_N_DIAGNOSTICS) {
    PyErr_SetString(PyExc_ValueError, "visit: wrong sizes of params, x, u, r or diag");
    goto fail;
  }
  if (unit_status < AMCG_COMPLETED || unit_status >= AMCG_N_STATUSES) {
    PyErr_SetString(PyExc_ValueError, "visit: unit_status is not a status");
    goto fail;
  }
  memcpy(st.x, x, sizeof(double) * (size_t)n_x);
  memcpy(s.u, u, sizeof s.u);
  memcpy(s.r, r, sizeof s.r);
  memcpy(s.diag, diag, sizeof s.diag);
  s.saturated = saturated;
  verdict = amcg_sim_guard(params, &cfg, st.x, &s);
  if (verdict == AMCG_RUNNING && unit_status != AMCG_COMPLETED) verdict = unit_status;
  stop = verdict != AMCG_RUNNING || last;
  amcg_sim_settle(&cfg, params, &st, &s, verdict, stop, truth);
  release(&b);
  state = struct_dict(state_fields, &st);
  return state ? Py_BuildValue("(Ni)", state, stop) : NULL;
fail:
  release(&b);
  return NULL;
}

/* The lane cores this build has and this CPU runs, widest first. */
static int lane_cores(amcg_lane_core *cores) {
  int n = 0;
#ifdef AMCG_LANE_BUILD
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq")) {
    amcg_lane_core c = {"avx512", 8, amcg_simulate_lanes_avx512, amcg_lane_pairs_avx512, &amcg_n_lane_pairs_avx512};
    cores[n++] = c;
  }
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    amcg_lane_core c = {"avx2", 4, amcg_simulate_lanes_avx2, amcg_lane_pairs_avx2, &amcg_n_lane_pairs_avx2};
    cores[n++] = c;
  }
#else
  (void)cores;
#endif
  return n;
}

/* A core's lane pairs: the compiled ones, then those loaded pairs that have this core's lane form. */
static const int no_functions = 0;

static int n_lane_pairs(const amcg_lane_core *core) { return *core->n_pairs + n_loaded_pairs; }

static amcg_lane_pair lane_pair_at(const amcg_lane_core *core, int a) {
  const amcg_pair_export *e;
  amcg_lane_pair pair;
  if (a < *core->n_pairs) return core->pairs[a];
  e = loaded_pairs[a - *core->n_pairs];
  pair.arm = e->pair.arm->name;
  pair.controller = e->pair.controller->name;
  pair.functions = strcmp(core->isa, "avx512") == 0 ? e->lanes_avx512 : e->lanes_avx2;
  pair.n_functions = strcmp(core->isa, "avx512") == 0 ? e->n_lanes_avx512 : e->n_lanes_avx2;
  if (!pair.functions || !pair.n_functions) pair.n_functions = &no_functions;
  return pair;
}

/* lane_cores() -> ((isa, lanes, (arm/controller/name...)), ...): what simulate_lanes can run here. */
static PyObject *py_lane_cores(PyObject *self, PyObject *unused) {
  amcg_lane_core cores[2];
  int n = lane_cores(cores), k, a, i;
  PyObject *out = PyTuple_New(n);
  (void)self; (void)unused;
  if (!out) return NULL;
  for (k = 0; k < n; ++k) {
    PyObject *names = PyList_New(0), *entry;
    if (!names) { Py_DECREF(out); return NULL; }
    for (a = 0; a < n_lane_pairs(&cores[k]); ++a) {
      amcg_lane_pair pair = lane_pair_at(&cores[k], a);
      for (i = 0; i < *pair.n_functions; ++i) {
        PyObject *name = PyUnicode_FromFormat("%s/%s/%s", pair.arm, pair.controller, pair.functions[i].name);
        if (!name || PyList_Append(names, name) != 0) {
          Py_XDECREF(name);
          Py_DECREF(names);
          Py_DECREF(out);
          return NULL;
        }
        Py_DECREF(name);
      }
    }
    /* "N" with a NULL tuple (PyList_AsTuple failed) makes Py_BuildValue return NULL. */
    entry = Py_BuildValue("(siN)", cores[k].isa, cores[k].lanes, PyList_AsTuple(names));
    Py_DECREF(names);
    if (!entry) { Py_DECREF(out); return NULL; }
    PyTuple_SET_ITEM(out, k, entry);
  }
  return out;
}

/* The lane entry of "arm/controller/name" on a core, or NULL. */
static amcg_entry lane_entry(const amcg_lane_core *core, const char *qualified) {
  int a, i;
  const char *name;
  for (a = 0; a < n_lane_pairs(core); ++a) {
    amcg_lane_pair pair = lane_pair_at(core, a);
    if (!names_pair(qualified, pair.arm, pair.controller, &name)) continue;
    for (i = 0; i < *pair.n_functions; ++i)
      if (strcmp(pair.functions[i].name, name) == 0) return pair.functions[i].entry;
  }
  return NULL;
}

/* simulate_lanes(lanes, name, config, params, x0, x_out[, stop]) -> [state dict per run]
 * params (n x the pair's parameters), x0 and x_out (n x its states), C-contiguous float64: n RK4 runs
 * of the lane function `name` for their metrics (lanes.h); x_out receives each run's last state.
 * stop: a float64 array of one entry that another thread sets nonzero to end the call (lanes.h). */
static PyObject *py_simulate_lanes(PyObject *self, PyObject *args) {
  int lanes, k, n_cores;
  const char *name;
  PyObject *config_obj, *params_obj, *x0_obj, *x_out_obj, *stop_obj = NULL, *air_obj = NULL, *out = NULL;
  amcg_sim_config cfg;
  amcg_lane_core cores[2], *core = NULL;
  amcg_entry entry = NULL;
  const amcg_function *scalar;
  int n_x, n_p;
  amcg_sim_state *states;
  buffers b;
  const double *params, *x0, *air = NULL;
  double *x_out, *stop = NULL;
  Py_ssize_t n_params, n_x0, n_x_out, n, n_stop, n_air = 0;
  (void)self;
  b.count = 0;
  memset(&cfg, 0, sizeof cfg);
  if (!PyArg_ParseTuple(args, "isOOOO|OO", &lanes, &name, &config_obj, &params_obj, &x0_obj, &x_out_obj, &stop_obj,
                        &air_obj))
    return NULL;
  if (!fill_struct(config_obj, config_fields, &cfg, "config")) return NULL;
  if (cfg.method != AMCG_RK4) return PyErr_Format(PyExc_ValueError, "the lane core runs RK4 only");
  n_cores = lane_cores(cores);
  for (k = 0; k < n_cores; ++k)
    if (cores[k].lanes == lanes) core = &cores[k];
  if (!core) return PyErr_Format(PyExc_ValueError, "no %d-lane core on this machine", lanes);
  entry = lane_entry(core, name);
  scalar = function_named(name);
  if (!entry || !scalar) return PyErr_Format(PyExc_ValueError, "no lane form of %s", name);
  n_x = scalar->in_sizes[2];
  n_p = scalar->in_sizes[3];
  params = get_doubles(&b, params_obj, 0, &n_params);
  x0 = params ? get_doubles(&b, x0_obj, 0, &n_x0) : NULL;
  x_out = x0 ? get_doubles(&b, x_out_obj, 1, &n_x_out) : NULL;
  if (!x_out) goto done;
  if (stop_obj && stop_obj != Py_None) {
    stop = get_doubles(&b, stop_obj, 1, &n_stop);
    if (!stop) goto done;
    if (n_stop != 1) { PyErr_SetString(PyExc_ValueError, "stop must hold one value"); goto done; }
  }
  n = n_x0 / n_x;
  if (n_x0 % n_x != 0 || n_params != n * n_p || n_x_out != n_x0) {
    PyErr_SetString(PyExc_ValueError, "params and x0 must hold the same runs");
    goto done;
  }
  if (air_obj && air_obj != Py_None) {
    air = get_doubles(&b, air_obj, 0, &n_air);
    if (!air) goto done;
    if (n_air != n * 3 * (cfg.n_steps + 1)) {
      PyErr_Format(PyExc_ValueError, "air must hold %ld rows of 3 per run (a row per step)", cfg.n_steps + 1);
      goto done;
    }
  }
  states = PyMem_Calloc((size_t)(n > 0 ? n : 1), sizeof *states);
  if (!states) { PyErr_NoMemory(); goto done; }
  Py_BEGIN_ALLOW_THREADS
  core->run(entry, n_x, n_p, &cfg, (long)n, params, x0, air, states, stop);
  Py_END_ALLOW_THREADS
  out = PyList_New(n);
  for (k = 0; out && k < n; ++k) {
    PyObject *d = struct_dict(state_fields, &states[k]);
    memcpy(x_out + k * n_x, states[k].x, sizeof(double) * (size_t)n_x);
    if (!d) { Py_CLEAR(out); break; }
    PyList_SET_ITEM(out, k, d);
  }
  PyMem_Free(states);
done:
  release(&b);
  return out;
}

/* linear_recursion(F, G, x, noise, out): x_{k+1} = F x_k + G e_k over the rows e_k of noise (n
 * values each), out's row k set to x_k and x left at the last x_{k+1}: the forming filters of
 * the air's turbulence (aerialmanip_cg/air.py), F and G row-major n x n, n at most 8. */
static PyObject *py_linear_recursion(PyObject *self, PyObject *args) {
  PyObject *F_obj, *G_obj, *x_obj, *e_obj, *out_obj;
  const double *F, *G, *e;
  double *x, *out, next[8];
  Py_ssize_t nF, nG, n, ne, nout, k, rows, i, j, n_f = 0, n_g = 0;
  int f_row[64], f_col[64], g_row[64], g_col[64];
  double f_val[64], g_val[64];
  buffers b;
  (void)self;
  b.count = 0;
  if (!PyArg_ParseTuple(args, "OOOOO", &F_obj, &G_obj, &x_obj, &e_obj, &out_obj)) return NULL;
  F = get_doubles(&b, F_obj, 0, &nF);
  G = F ? get_doubles(&b, G_obj, 0, &nG) : NULL;
  x = G ? get_doubles(&b, x_obj, 1, &n) : NULL;
  e = x ? get_doubles(&b, e_obj, 0, &ne) : NULL;
  out = e ? get_doubles(&b, out_obj, 1, &nout) : NULL;
  if (!out) { release(&b); return NULL; }
  if (n < 1 || n > 8 || nF != n * n || nG != n * n || ne % n != 0 || nout != ne) {
    release(&b);
    return PyErr_Format(PyExc_ValueError, "linear_recursion: F, G n x n (n <= 8), noise and out rows of n");
  }
  rows = ne / n;
  /* The nonzero entries of F and G, once: the forming filters' are block diagonal. */
  for (i = 0; i < n * n; ++i) {
    if (F[i] != 0.0) { f_row[n_f] = (int)(i / n); f_col[n_f] = (int)(i % n); f_val[n_f++] = F[i]; }
    if (G[i] != 0.0) { g_row[n_g] = (int)(i / n); g_col[n_g] = (int)(i % n); g_val[n_g++] = G[i]; }
  }
  Py_BEGIN_ALLOW_THREADS
  for (k = 0; k < rows; ++k) {
    const double *e_k = e + k * n;
    for (i = 0; i < n; ++i) out[k * n + i] = x[i];
    for (i = 0; i < n; ++i) next[i] = 0.0;
    for (j = 0; j < n_f; ++j) next[f_row[j]] += f_val[j] * x[f_col[j]];
    for (j = 0; j < n_g; ++j) next[g_row[j]] += g_val[j] * e_k[g_col[j]];
    for (i = 0; i < n; ++i) x[i] = next[i];
  }
  Py_END_ALLOW_THREADS
  release(&b);
  Py_RETURN_NONE;
}

/* start_state(t0, h0) -> a fresh state dict (amcg_sim_start); the state vector is passed apart. */
static PyObject *py_start_state(PyObject *self, PyObject *args) {
  amcg_sim_state st;
  double t0, h0, x0[AMCG_MAX_STATE] = {0};
  (void)self;
  if (!PyArg_ParseTuple(args, "dd", &t0, &h0)) return NULL;
  amcg_sim_start(&st, t0, x0, h0);
  return struct_dict(state_fields, &st);
}

static PyObject *names_tuple(const char *const *names, int n) {
  int i;
  PyObject *out = PyTuple_New(n);
  if (!out) return NULL;
  for (i = 0; i < n; ++i) PyTuple_SET_ITEM(out, i, PyUnicode_FromString(names[i]));
  return out;
}

static PyObject *py_statuses(PyObject *self, PyObject *unused) {
  (void)self; (void)unused;
  return names_tuple(amcg_status_names, AMCG_N_STATUSES);
}

static PyObject *py_guards(PyObject *self, PyObject *unused) {
  const char *names[AMCG_N_GUARDS];
  int g;
  (void)self; (void)unused;
  for (g = 0; g < AMCG_N_GUARDS; ++g) names[g] = amcg_status_names[amcg_guard_status[g]];
  return names_tuple(names, AMCG_N_GUARDS);
}

static PyObject *py_methods(PyObject *self, PyObject *unused) {
  (void)self; (void)unused;
  return names_tuple(amcg_method_names, AMCG_N_METHODS);
}

static PyObject *py_code_hash(PyObject *self, PyObject *unused) {
  (void)self; (void)unused;
  return PyUnicode_FromString(AMCG_CODE_HASH);
}

static PyObject *py_pair_abi(PyObject *self, PyObject *unused) {
  (void)self; (void)unused;
  return PyUnicode_FromString(AMCG_PAIR_ABI);
}

static PyObject *py_lane_build(PyObject *self, PyObject *unused) {
  (void)self; (void)unused;
#ifdef AMCG_LANE_BUILD
  Py_RETURN_TRUE;
#else
  Py_RETURN_FALSE;
#endif
}

static PyObject *py_check_size(PyObject *self, PyObject *unused) {
  (void)self; (void)unused;
  return PyLong_FromSize_t(sizeof(bound_check));
}

static PyMethodDef methods[] = {
    {"check_size", py_check_size, METH_NOARGS, "sizeof(bound_check): int output, int entry, double lower, upper."},
    {"functions", py_functions, METH_NOARGS, "List of (arm/controller/name, input sizes, output sizes)."},
    {"arms", py_arms, METH_NOARGS, "The arms the core serves, with their descriptions (amcg_registry.h)."},
    {"controllers", py_controllers, METH_NOARGS, "The controllers the core serves: gains and states (amcg_registry.h)."},
    {"load_pair", py_load_pair, METH_VARARGS, "load_pair(path) -> (arm, controller): serve a pair library's functions."},
    {"pair_abi", py_pair_abi, METH_NOARGS, "The hash of the types a pair library must share with this core."},
    {"lane_build", py_lane_build, METH_NOARGS, "Whether this core was built with the lane core (a pair library is too)."},
    {"layouts", py_layouts, METH_NOARGS, "Vector layouts by block name."},
    {"call", py_call, METH_VARARGS, "call(index, n, inputs, outputs) -> first non-finite row or -1."},
    {"simulate", py_simulate, METH_VARARGS, "Advance the closed loop in C; see aerialmanip_cg/simulation.py."},
    {"start_state", py_start_state, METH_VARARGS, "start_state(t0, h0) -> a fresh driver state."},
    {"visit", py_visit, METH_VARARGS, "One point of a run driven from outside, judged and counted as the driver does."},
    {"lane_cores", py_lane_cores, METH_NOARGS, "The lane cores this build and CPU run: (isa, lanes, names)."},
    {"simulate_lanes", py_simulate_lanes, METH_VARARGS, "Many RK4 runs for their metrics on a lane core."},
    {"linear_recursion", py_linear_recursion, METH_VARARGS, "x_{k+1} = F x_k + G e_k over rows of noise."},
    {"statuses", py_statuses, METH_NOARGS, "Names of the driver's status codes, by code."},
    {"guards", py_guards, METH_NOARGS, "The status of each guard, in the order of the guard margins (margin_<status>)."},
    {"methods", py_methods, METH_NOARGS, "Names of the integrators, by code."},
    {"code_hash", py_code_hash, METH_NOARGS, "SHA-256 of the C sources this extension was built from."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef_Slot slots[] = {
#ifdef Py_mod_multiple_interpreters
    {Py_mod_multiple_interpreters, Py_MOD_PER_INTERPRETER_GIL_SUPPORTED},
#endif
    {0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_core", "Compiled core of aerialmanip-cg.", 0, methods,
                                    slots, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__core(void) { return PyModuleDef_Init(&module); }
