/* briq._speedups: the chapter-4 learner's step (briq.learner.step) in C.
 *
 * Optional.  briq.learner.step uses it when it was compiled, and falls back to the
 * reference, briq.learner.step_reference, for anything this kernel does not take
 * (it then returns None): a learner or observation of an unusual type, a value that
 * is not a finite float, a position outside the platform, time going backwards --
 * everything the reference turns into a LearnerError -- and rule bases other than the
 * thesis' two-input tables.  Where it answers, it answers exactly as the reference
 * does: the same arithmetic in the same order (the build turns floating-point
 * contraction off), math.hypot itself for the distances, the generator's own
 * next_double for every draw, under the generator's lock (so the stream stays in
 * step, and threads sharing a generator are as safe as with Generator.random), and the same Python
 * types back.  tests/property/test_speedups.py checks that bit for bit.
 *
 * Pure: no I/O, no global state beyond the module's interned strings.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* numpy/random/bitgen.h, a stable struct (numpy >= 1.17, 2.x): the capsule of a
 * BitGenerator points at one. */
typedef struct {
    void *state;
    uint64_t (*next_uint64)(void *st);
    uint32_t (*next_uint32)(void *st);
    double (*next_double)(void *st);
    uint64_t (*next_raw)(void *st);
} bitgen_t;

#define N_STATES 64
#define N_ACTIONS 8
#define MAX_TERMS 16
#define MAX_OUT 16

static const double PI = 3.14159265358979323846; /* Py_MATH_PI */

typedef struct {
    double lo, hi;
    int n_xs;       /* breakpoints; intervals 0..n_xs */
    double *xs;     /* n_xs */
    double *xa, *d; /* n_xs + 1 */
    int *n_active;  /* per interval */
    int *act_j;     /* (n_xs + 1) * MAX_TERMS */
    double *act_ya, *act_dy;
} Fuzzifier;

typedef struct {
    int n_sub;
    int *sub; /* indices into levels */
    int n_pieces;
    double *pc; /* n_pieces * 10 */
} Subset;

typedef struct {
    PyObject_HEAD
    PyObject *config;
    PyObject *t_learner, *t_decision, *t_pending, *t_snapshot, *hypot;
    /* arena */
    double w, h;
    long nx, ny;
    unsigned char *cells; /* nx * ny: 0 free, 1 restricted, 2 goal */
    int n_trans;
    long *tr_from, *tr_to;
    int *tr_axis, *tr_op;
    double *tr_value;
    int n_sub_goals;
    long *sg_area;
    PyObject **sg_x, **sg_y; /* the floats of arena.subgoals */
    /* reward */
    int fuzzy;
    double threshold;
    Fuzzifier fz[2];
    int n_out;
    int *table_n; /* n0 * n1 */
    int *table_o; /* n0 * n1 * MAX_OUT */
    int n0, n1;
    int n_subsets;
    Subset *subsets;
    double f_default, shift, out_lo, out_hi;
    /* learning */
    double sch[9]; /* alpha, gamma, epsilon: start, delta, floor */
    long max_iterations;
    int has_max_seconds;
    double max_seconds;
    double standoff;
    double unit8[16];
} Kernel;

static PyObject *S_success, *S_failure, *S_goal, *S_restricted, *S_max_iterations,
    *S_max_seconds, *S_bit_generator, *S_capsule, *S_lock, *S_acquire, *S_release;

/* ------------------------------------------------------------------ helpers */

static int as_double(PyObject *o, double *out) {
    double v = PyFloat_AsDouble(o);
    if (v == -1.0 && PyErr_Occurred()) return -1;
    *out = v;
    return 0;
}

static int as_long(PyObject *o, long *out) {
    long v = PyLong_AsLong(o);
    if (v == -1 && PyErr_Occurred()) return -1;
    *out = v;
    return 0;
}

static int seq_doubles(PyObject *seq, double **out, Py_ssize_t *n) {
    PyObject *fast = PySequence_Fast(seq, "expected a sequence of numbers");
    if (!fast) return -1;
    Py_ssize_t k = PySequence_Fast_GET_SIZE(fast);
    double *a = PyMem_Calloc(k > 0 ? k : 1, sizeof(double));
    if (!a) { Py_DECREF(fast); PyErr_NoMemory(); return -1; }
    for (Py_ssize_t i = 0; i < k; i++) {
        if (as_double(PySequence_Fast_GET_ITEM(fast, i), &a[i]) < 0) {
            PyMem_Free(a); Py_DECREF(fast); return -1;
        }
    }
    Py_DECREF(fast);
    *out = a;
    *n = k;
    return 0;
}

/* An exact float's value; 0 when o is not an exact, finite float. */
static inline int fin(PyObject *o, double *v) {
    if (!PyFloat_CheckExact(o)) return 0;
    *v = PyFloat_AS_DOUBLE(o);
    return isfinite(*v) && fabs(*v) < 1e300; /* the reference's fsum must stay finite */
}

/* A tuple of exactly n finite floats. */
static inline int fin_tuple(PyObject *o, Py_ssize_t n, double *v) {
    if (!PyTuple_CheckExact(o) || PyTuple_GET_SIZE(o) != n) return 0;
    for (Py_ssize_t i = 0; i < n; i++)
        if (!fin(PyTuple_GET_ITEM(o, i), &v[i])) return 0;
    return 1;
}

static inline int small_int(PyObject *o, long *v) {
    if (!PyLong_CheckExact(o)) return 0;
    int overflow = 0;
    *v = PyLong_AsLongAndOverflow(o, &overflow);
    if (overflow || (*v == -1 && PyErr_Occurred())) { PyErr_Clear(); return 0; }
    return 1;
}

/* A namedtuple instance built the way tuple.__new__ builds one for a subclass. */
static PyObject *make_tuple(PyObject *type, Py_ssize_t n, PyObject **items) {
    PyTypeObject *tp = (PyTypeObject *)type;
    PyObject *obj = tp->tp_alloc(tp, n);
    if (!obj) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        Py_INCREF(items[i]);
        PyTuple_SET_ITEM(obj, i, items[i]);
    }
    return obj;
}

static double hypot_py(PyObject *hypot, double a, double b, int *err) {
    PyObject *args[2];
    args[0] = PyFloat_FromDouble(a);
    args[1] = PyFloat_FromDouble(b);
    if (!args[0] || !args[1]) { Py_XDECREF(args[0]); Py_XDECREF(args[1]); *err = 1; return 0.0; }
    PyObject *r = PyObject_Vectorcall(hypot, args, 2, NULL);
    Py_DECREF(args[0]);
    Py_DECREF(args[1]);
    if (!r) { *err = 1; return 0.0; }
    double v = PyFloat_AsDouble(r);
    Py_DECREF(r);
    if (v == -1.0 && PyErr_Occurred()) *err = 1;
    return v;
}

/* briq.geometry.angles.wrap_angle and sector8 (the angle is finite). */
static double wrap_angle(double a) {
    a = fmod(a, 360.0);
    if (a < 0.0) a += 360.0;
    return a >= 360.0 ? 0.0 : a;
}

static long sector8(double angle) {
    double a = wrap_angle(angle);
    long k = (long)ceil((a - 22.5) / 45.0) + 1;
    return (k == 1 || k == 9) ? 1 : k;
}

/* CPython's m_atan2 for finite arguments. */
static double py_atan2(double y, double x) {
    if (y == 0.0) return copysign(1.0, x) == 1.0 ? copysign(0.0, y) : copysign(PI, y);
    return atan2(y, x);
}

static double value_at(const double *s, long episode) {
    double v = s[0] - s[1] * (double)episode;
    double fl = s[2];
    double m = fabs(fl) > 1.0 ? fabs(fl) : 1.0;
    return v <= fl + 1e-12 * m ? fl : v;
}

/* _Fuzzifier.scalar: (term, mu) pairs with mu > 0; returns their count. */
static int fuzzify(const Fuzzifier *f, double u, int *js, double *mus) {
    u = u < f->lo ? f->lo : (u > f->hi ? f->hi : u);
    int m = 0; /* bisect_left */
    int lo = 0, hi = f->n_xs;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (f->xs[mid] < u) lo = mid + 1; else hi = mid;
    }
    m = lo;
    double t = (u - f->xa[m]) / f->d[m];
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    int n = 0;
    int base = m * MAX_TERMS;
    for (int k = 0; k < f->n_active[m]; k++) {
        double v = f->act_ya[base + k] + f->act_dy[base + k] * t;
        if (v > 0.0) {
            js[n] = f->act_j[base + k];
            mus[n] = v < 1.0 ? v : 1.0;
            n++;
        }
    }
    return n;
}

static double fuzzy_reward(const Kernel *k, double dd, double de) {
    int j0[MAX_TERMS], j1[MAX_TERMS];
    double m0[MAX_TERMS], m1[MAX_TERMS], lv[MAX_OUT];
    int n0 = fuzzify(&k->fz[0], dd, j0, m0);
    int n1 = fuzzify(&k->fz[1], de, j1, m1);
    for (int o = 0; o < k->n_out; o++) lv[o] = 0.0;
    for (int a = 0; a < n0; a++) {
        for (int b = 0; b < n1; b++) {
            int cell = j0[a] * k->n1 + j1[b];
            double v0 = m0[a], v1 = m1[b];
            double w = v0 < v1 ? v0 : v1;
            for (int q = 0; q < k->table_n[cell]; q++) {
                int o = k->table_o[cell * MAX_OUT + q];
                if (w > lv[o]) lv[o] = w;
            }
        }
    }
    double den = 0.0, num = 0.0;
    for (int s = 0; s < k->n_subsets; s++) {
        const Subset *sb = &k->subsets[s];
        double l = lv[sb->sub[0]];
        for (int q = 1; q < sb->n_sub; q++)
            if (lv[sb->sub[q]] < l) l = lv[sb->sub[q]];
        if (l <= 0.0) continue;
        for (int p = 0; p < sb->n_pieces; p++) {
            const double *c = &sb->pc[p * 10];
            double x0 = c[0], x1 = c[1], w = c[2], y0 = c[3], hy0 = c[4], hb = c[5], tb = c[6],
                   ib = c[7], sg = c[8], ms = c[9];
            double hh = (l - y0) * ib;
            hh = hh < 0.0 ? 0.0 : (hh > w ? w : hh);
            double a_line = hh * (y0 + hb * hh);
            double r = w - hh;
            double a_flat = l * r;
            den += sg * (a_line + a_flat);
            num += ms * ((x0 * a_line + (hh * hh) * (hy0 + tb * hh)) + a_flat * (x1 - 0.5 * r));
        }
    }
    if (!(den > 0.0)) return k->f_default;
    double c = k->shift + num / den;
    return c < k->out_lo ? k->out_lo : (c > k->out_hi ? k->out_hi : c);
}

/* ------------------------------------------------------------------ construction */

static int load_fuzzifier(Fuzzifier *f, PyObject *spec) {
    /* (lo, hi, xs, xa, d, active) with active[m] = ((j, ya, dy), ...) */
    PyObject *xs, *xa, *d, *active;
    if (!PyArg_ParseTuple(spec, "ddOOOO", &f->lo, &f->hi, &xs, &xa, &d, &active)) return -1;
    Py_ssize_t n, na, nd;
    if (seq_doubles(xs, &f->xs, &n) < 0) return -1;
    if (seq_doubles(xa, &f->xa, &na) < 0) return -1;
    if (seq_doubles(d, &f->d, &nd) < 0) return -1;
    f->n_xs = (int)n;
    if (na != n + 1 || nd != n + 1 || !PyTuple_Check(active) || PyTuple_GET_SIZE(active) != n + 1) {
        PyErr_SetString(PyExc_ValueError, "fuzzifier: inconsistent interval tables");
        return -1;
    }
    f->n_active = PyMem_Calloc(n + 1, sizeof(int));
    f->act_j = PyMem_Calloc((n + 1) * MAX_TERMS, sizeof(int));
    f->act_ya = PyMem_Calloc((n + 1) * MAX_TERMS, sizeof(double));
    f->act_dy = PyMem_Calloc((n + 1) * MAX_TERMS, sizeof(double));
    if (!f->n_active || !f->act_j || !f->act_ya || !f->act_dy) { PyErr_NoMemory(); return -1; }
    for (Py_ssize_t m = 0; m <= n; m++) {
        PyObject *row = PyTuple_GET_ITEM(active, m);
        if (!PyTuple_Check(row) || PyTuple_GET_SIZE(row) > MAX_TERMS) {
            PyErr_SetString(PyExc_ValueError, "fuzzifier: too many terms");
            return -1;
        }
        f->n_active[m] = (int)PyTuple_GET_SIZE(row);
        for (Py_ssize_t q = 0; q < PyTuple_GET_SIZE(row); q++) {
            int j;
            double ya, dy;
            if (!PyArg_ParseTuple(PyTuple_GET_ITEM(row, q), "idd", &j, &ya, &dy)) return -1;
            f->act_j[m * MAX_TERMS + q] = j;
            f->act_ya[m * MAX_TERMS + q] = ya;
            f->act_dy[m * MAX_TERMS + q] = dy;
        }
    }
    return 0;
}

static int load_fuzzy(Kernel *k, PyObject *spec) {
    /* (fz0, fz1, table, n_out, subsets, default, shift, lo, hi) */
    PyObject *fz0, *fz1, *table, *subsets;
    if (!PyArg_ParseTuple(spec, "OOOiOdddd", &fz0, &fz1, &table, &k->n_out, &subsets,
                          &k->f_default, &k->shift, &k->out_lo, &k->out_hi))
        return -1;
    if (k->n_out < 1 || k->n_out > MAX_OUT) {
        PyErr_SetString(PyExc_ValueError, "rule base: too many output terms");
        return -1;
    }
    if (load_fuzzifier(&k->fz[0], fz0) < 0 || load_fuzzifier(&k->fz[1], fz1) < 0) return -1;
    if (!PyTuple_Check(table)) { PyErr_SetString(PyExc_ValueError, "table"); return -1; }
    k->n0 = (int)PyTuple_GET_SIZE(table);
    k->n1 = k->n0 ? (int)PyTuple_GET_SIZE(PyTuple_GET_ITEM(table, 0)) : 0;
    if (k->n0 > MAX_TERMS || k->n1 > MAX_TERMS) {
        PyErr_SetString(PyExc_ValueError, "rule base: too many input terms");
        return -1;
    }
    k->table_n = PyMem_Calloc(k->n0 * k->n1 + 1, sizeof(int));
    k->table_o = PyMem_Calloc(k->n0 * k->n1 * MAX_OUT + 1, sizeof(int));
    if (!k->table_n || !k->table_o) { PyErr_NoMemory(); return -1; }
    for (int a = 0; a < k->n0; a++) {
        PyObject *row = PyTuple_GET_ITEM(table, a);
        if (!PyTuple_Check(row) || PyTuple_GET_SIZE(row) != k->n1) {
            PyErr_SetString(PyExc_ValueError, "rule table is not rectangular");
            return -1;
        }
        for (int b = 0; b < k->n1; b++) {
            PyObject *outs = PyTuple_GET_ITEM(row, b);
            if (!PyTuple_Check(outs) || PyTuple_GET_SIZE(outs) > MAX_OUT) {
                PyErr_SetString(PyExc_ValueError, "rule table cell");
                return -1;
            }
            int cell = a * k->n1 + b;
            k->table_n[cell] = (int)PyTuple_GET_SIZE(outs);
            for (Py_ssize_t q = 0; q < PyTuple_GET_SIZE(outs); q++) {
                long o;
                if (as_long(PyTuple_GET_ITEM(outs, q), &o) < 0) return -1;
                if (o < 0 || o >= k->n_out) {
                    PyErr_SetString(PyExc_ValueError, "rule output out of range");
                    return -1;
                }
                k->table_o[cell * MAX_OUT + q] = (int)o;
            }
        }
    }
    for (int i = 0; i < 2; i++) {
        for (int m = 0; m <= k->fz[i].n_xs; m++)
            for (int q = 0; q < k->fz[i].n_active[m]; q++) {
                int j = k->fz[i].act_j[m * MAX_TERMS + q];
                if (j < 0 || j >= (i == 0 ? k->n0 : k->n1)) {
                    PyErr_SetString(PyExc_ValueError, "term index out of range");
                    return -1;
                }
            }
    }
    if (!PyTuple_Check(subsets)) { PyErr_SetString(PyExc_ValueError, "subsets"); return -1; }
    k->n_subsets = (int)PyTuple_GET_SIZE(subsets);
    k->subsets = PyMem_Calloc(k->n_subsets + 1, sizeof(Subset));
    if (!k->subsets) { PyErr_NoMemory(); return -1; }
    for (int s = 0; s < k->n_subsets; s++) {
        PyObject *sub, *pieces;
        if (!PyArg_ParseTuple(PyTuple_GET_ITEM(subsets, s), "OO", &sub, &pieces)) return -1;
        Subset *sb = &k->subsets[s];
        Py_ssize_t ns = PySequence_Size(sub), np_ = PySequence_Size(pieces);
        if (ns < 1 || np_ < 0) { PyErr_SetString(PyExc_ValueError, "subset"); return -1; }
        sb->n_sub = (int)ns;
        sb->sub = PyMem_Calloc(ns, sizeof(int));
        sb->n_pieces = (int)np_;
        sb->pc = PyMem_Calloc(np_ * 10 + 1, sizeof(double));
        if (!sb->sub || !sb->pc) { PyErr_NoMemory(); return -1; }
        for (Py_ssize_t q = 0; q < ns; q++) {
            PyObject *it = PySequence_GetItem(sub, q);
            long o;
            int bad = !it || as_long(it, &o) < 0;
            Py_XDECREF(it);
            if (bad) return -1;
            if (o < 0 || o >= k->n_out) {
                PyErr_SetString(PyExc_ValueError, "subset index out of range");
                return -1;
            }
            sb->sub[q] = (int)o;
        }
        for (Py_ssize_t p = 0; p < np_; p++) {
            PyObject *pc = PySequence_GetItem(pieces, p);
            if (!pc) return -1;
            double *v;
            Py_ssize_t n;
            int bad = seq_doubles(pc, &v, &n) < 0;
            Py_DECREF(pc);
            if (bad) return -1;
            if (n != 10) {
                PyMem_Free(v);
                PyErr_SetString(PyExc_ValueError, "a piece has ten constants");
                return -1;
            }
            memcpy(&sb->pc[p * 10], v, 10 * sizeof(double));
            PyMem_Free(v);
        }
    }
    return 0;
}

static int load_arena(Kernel *k, PyObject *spec) {
    /* (w, h, nx, ny, cells bytes, transitions, subgoals) */
    PyObject *cells, *trans, *subgoals;
    if (!PyArg_ParseTuple(spec, "ddllSOO", &k->w, &k->h, &k->nx, &k->ny, &cells, &trans,
                          &subgoals))
        return -1;
    if (k->nx < 1 || k->ny < 1 || PyBytes_GET_SIZE(cells) != k->nx * k->ny) {
        PyErr_SetString(PyExc_ValueError, "arena: cells do not match the grid");
        return -1;
    }
    k->cells = PyMem_Malloc(k->nx * k->ny);
    if (!k->cells) { PyErr_NoMemory(); return -1; }
    memcpy(k->cells, PyBytes_AS_STRING(cells), k->nx * k->ny);
    if (!PyTuple_Check(trans) || !PyTuple_Check(subgoals)) {
        PyErr_SetString(PyExc_ValueError, "arena: transitions and subgoals are tuples");
        return -1;
    }
    k->n_trans = (int)PyTuple_GET_SIZE(trans);
    int nt = k->n_trans + 1;
    k->tr_from = PyMem_Calloc(nt, sizeof(long));
    k->tr_to = PyMem_Calloc(nt, sizeof(long));
    k->tr_axis = PyMem_Calloc(nt, sizeof(int));
    k->tr_op = PyMem_Calloc(nt, sizeof(int));
    k->tr_value = PyMem_Calloc(nt, sizeof(double));
    if (!k->tr_from || !k->tr_to || !k->tr_axis || !k->tr_op || !k->tr_value) {
        PyErr_NoMemory();
        return -1;
    }
    for (int i = 0; i < k->n_trans; i++) {
        if (!PyArg_ParseTuple(PyTuple_GET_ITEM(trans, i), "llppd", &k->tr_from[i], &k->tr_to[i],
                              &k->tr_axis[i], &k->tr_op[i], &k->tr_value[i]))
            return -1;
    }
    k->n_sub_goals = (int)PyTuple_GET_SIZE(subgoals);
    int ng = k->n_sub_goals + 1;
    k->sg_area = PyMem_Calloc(ng, sizeof(long));
    k->sg_x = PyMem_Calloc(ng, sizeof(PyObject *));
    k->sg_y = PyMem_Calloc(ng, sizeof(PyObject *));
    if (!k->sg_area || !k->sg_x || !k->sg_y) { PyErr_NoMemory(); return -1; }
    for (int i = 0; i < k->n_sub_goals; i++) {
        PyObject *x, *y;
        if (!PyArg_ParseTuple(PyTuple_GET_ITEM(subgoals, i), "lOO", &k->sg_area[i], &x, &y))
            return -1;
        if (!PyFloat_CheckExact(x) || !PyFloat_CheckExact(y)) {
            PyErr_SetString(PyExc_ValueError, "arena: sub-goal coordinates are floats");
            return -1;
        }
        Py_INCREF(x);
        Py_INCREF(y);
        k->sg_x[i] = x;
        k->sg_y[i] = y;
    }
    return 0;
}

static void free_fuzzifier(Fuzzifier *f) {
    PyMem_Free(f->xs); PyMem_Free(f->xa); PyMem_Free(f->d); PyMem_Free(f->n_active);
    PyMem_Free(f->act_j); PyMem_Free(f->act_ya); PyMem_Free(f->act_dy);
}

static void Kernel_dealloc(Kernel *k) {
    Py_XDECREF(k->config);
    Py_XDECREF(k->t_learner); Py_XDECREF(k->t_decision); Py_XDECREF(k->t_pending);
    Py_XDECREF(k->t_snapshot); Py_XDECREF(k->hypot);
    PyMem_Free(k->cells);
    PyMem_Free(k->tr_from); PyMem_Free(k->tr_to); PyMem_Free(k->tr_axis); PyMem_Free(k->tr_op);
    PyMem_Free(k->tr_value);
    for (int i = 0; i < k->n_sub_goals; i++) {
        if (k->sg_x) Py_XDECREF(k->sg_x[i]);
        if (k->sg_y) Py_XDECREF(k->sg_y[i]);
    }
    PyMem_Free(k->sg_area); PyMem_Free(k->sg_x); PyMem_Free(k->sg_y);
    free_fuzzifier(&k->fz[0]);
    free_fuzzifier(&k->fz[1]);
    PyMem_Free(k->table_n); PyMem_Free(k->table_o);
    if (k->subsets) {
        for (int s = 0; s < k->n_subsets; s++) {
            PyMem_Free(k->subsets[s].sub);
            PyMem_Free(k->subsets[s].pc);
        }
        PyMem_Free(k->subsets);
    }
    Py_TYPE(k)->tp_free((PyObject *)k);
}

static int Kernel_init(Kernel *k, PyObject *args, PyObject *kwds) {
    /* Kernel(config, types=(Learner, Decision, Pending, Snapshot), hypot, arena, reward,
     *        schedules(9 floats), max_iterations, max_seconds|None, standoff, unit8(16)) */
    PyObject *config, *types, *hypot, *arena, *reward, *sched, *max_s, *unit8;
    long max_it;
    double standoff;
    if (k->config) {
        PyErr_SetString(PyExc_RuntimeError, "Kernel is initialised once");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "OO!OO!O!O!lOdO!", &config, &PyTuple_Type, &types, &hypot,
                          &PyTuple_Type, &arena, &PyTuple_Type, &reward, &PyTuple_Type, &sched,
                          &max_it, &max_s, &standoff, &PyTuple_Type, &unit8))
        return -1;
    if (!PyArg_ParseTuple(types, "OOOO", &k->t_learner, &k->t_decision, &k->t_pending,
                          &k->t_snapshot))
        return -1;
    PyObject *tps[4] = {k->t_learner, k->t_decision, k->t_pending, k->t_snapshot};
    for (int i = 0; i < 4; i++) {
        if (!PyType_Check(tps[i]) || !PyType_IsSubtype((PyTypeObject *)tps[i], &PyTuple_Type)) {
            k->t_learner = k->t_decision = k->t_pending = k->t_snapshot = NULL;
            PyErr_SetString(PyExc_TypeError, "types must be tuple subclasses");
            return -1;
        }
    }
    for (int i = 0; i < 4; i++) Py_INCREF(tps[i]);
    Py_INCREF(config);
    k->config = config;
    Py_INCREF(hypot);
    k->hypot = hypot;
    if (load_arena(k, arena) < 0) return -1;
    PyObject *fz;
    if (!PyArg_ParseTuple(reward, "pdO", &k->fuzzy, &k->threshold, &fz)) return -1;
    if (k->fuzzy && load_fuzzy(k, fz) < 0) return -1;
    if (PyTuple_GET_SIZE(sched) != 9 || PyTuple_GET_SIZE(unit8) != 16) {
        PyErr_SetString(PyExc_ValueError, "schedules: 9 numbers, unit8: 16 numbers");
        return -1;
    }
    for (int i = 0; i < 9; i++)
        if (as_double(PyTuple_GET_ITEM(sched, i), &k->sch[i]) < 0) return -1;
    for (int i = 0; i < 16; i++)
        if (as_double(PyTuple_GET_ITEM(unit8, i), &k->unit8[i]) < 0) return -1;
    k->max_iterations = max_it;
    k->has_max_seconds = max_s != Py_None;
    if (k->has_max_seconds && as_double(max_s, &k->max_seconds) < 0) return -1;
    k->standoff = standoff;
    return 0;
}

/* ------------------------------------------------------------------ the step */

/* max() of a Q row as the builtin computes it: the first item, replaced by any later
 * one that is greater.  0 when the row is not 8 finite exact floats. */
static int q_row(PyObject *row, double *v) {
    if (!PyTuple_CheckExact(row) || PyTuple_GET_SIZE(row) != N_ACTIONS) return 0;
    for (int a = 0; a < N_ACTIONS; a++) {
        PyObject *o = PyTuple_GET_ITEM(row, a);
        if (!PyFloat_CheckExact(o)) return 0;
        v[a] = PyFloat_AS_DOUBLE(o);
        if (!isfinite(v[a])) return 0;
    }
    return 1;
}

static double row_max(const double *v) {
    double top = v[0];
    for (int a = 1; a < N_ACTIONS; a++)
        if (v[a] > top) top = v[a];
    return top;
}

static long pick(bitgen_t *bg, long n) {
    double u = bg->next_double(bg->state);
    long k = (long)(u * (double)n);
    return k < n - 1 ? k : n - 1;
}

#define FALLBACK() do { result = Py_None; Py_INCREF(Py_None); goto done; } while (0)

static PyObject *Kernel_step(Kernel *k, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "step(learner, observation, rng)");
        return NULL;
    }
    PyObject *learner = args[0], *obs = args[1], *rng = args[2];
    PyObject *result = NULL;
    PyObject *o_t = NULL, *o_insect = NULL, *o_robot = NULL, *o_spray = NULL;
    PyObject *bitgen = NULL, *capsule = NULL, *lock = NULL;
    PyObject *q_new = NULL, *row_new = NULL, *reward_o = NULL, *dd_o = NULL, *de_o = NULL;
    PyObject *goal_o = NULL, *target_o = NULL, *pending_new = NULL, *snap_new = NULL;
    PyObject *new_learner = NULL, *decision = NULL, *it_o = NULL, *ep_o = NULL, *area_o = NULL;
    PyObject *s_o = NULL, *h_o = NULL, *g_o = NULL, *act_o = NULL, *total_o = NULL;

    /* --- the learner */
    if ((PyObject *)Py_TYPE(learner) != k->t_learner || PyTuple_GET_SIZE(learner) != 12) FALLBACK();
    PyObject *const *L = &PyTuple_GET_ITEM(learner, 0);
    if (L[0] != k->config || L[7] != Py_None) FALLBACK();
    PyObject *q = L[1];
    if (!PyTuple_CheckExact(q) || PyTuple_GET_SIZE(q) != N_STATES) FALLBACK();
    long ep, iteration, area_prev, total;
    if (!small_int(L[2], &ep) || ep < 0 || !small_int(L[3], &iteration) ||
        !small_int(L[4], &area_prev) || !small_int(L[11], &total))
        FALLBACK();
    PyObject *start_t_o = L[5], *pend = L[6];
    double start_t;
    if (start_t_o != Py_None && !fin(start_t_o, &start_t)) FALLBACK();

    /* --- the observation (a slotted dataclass: read its attributes) */
    o_t = PyObject_GetAttrString(obs, "t");
    o_insect = PyObject_GetAttrString(obs, "insect");
    o_robot = PyObject_GetAttrString(obs, "robot");
    o_spray = PyObject_GetAttrString(obs, "spray_start");
    if (!o_t || !o_insect || !o_robot || !o_spray) { PyErr_Clear(); FALLBACK(); }
    double t, ins[3], rob[2];
    if (!fin(o_t, &t) || !fin_tuple(o_insect, 3, ins) || !fin_tuple(o_robot, 2, rob)) FALLBACK();
    double st = 0.0, s_ins[3], s_rob[2];
    int has_spray = o_spray != Py_None;
    if (has_spray) {
        if ((PyObject *)Py_TYPE(o_spray) != k->t_snapshot || PyTuple_GET_SIZE(o_spray) != 3) FALLBACK();
        if (!fin(PyTuple_GET_ITEM(o_spray, 0), &st) ||
            !fin_tuple(PyTuple_GET_ITEM(o_spray, 1), 3, s_ins) ||
            !fin_tuple(PyTuple_GET_ITEM(o_spray, 2), 2, s_rob))
            FALLBACK();
    }
    if (!(0.0 <= ins[0] && ins[0] <= k->w && 0.0 <= ins[1] && ins[1] <= k->h)) FALLBACK();
    if (!(0.0 <= rob[0] && rob[0] <= k->w && 0.0 <= rob[1] && rob[1] <= k->h)) FALLBACK();
    if (has_spray && !(0.0 <= s_ins[0] && s_ins[0] <= k->w && 0.0 <= s_ins[1] && s_ins[1] <= k->h &&
                       0.0 <= s_rob[0] && s_rob[0] <= k->w && 0.0 <= s_rob[1] && s_rob[1] <= k->h))
        FALLBACK();

    /* --- the pending action */
    double p_t = 0.0, p_ins[3], p_rob[2], p_goal[2];
    long p_state = 0, p_action = 0;
    if (pend != Py_None) {
        if ((PyObject *)Py_TYPE(pend) != k->t_pending || PyTuple_GET_SIZE(pend) != 4) FALLBACK();
        PyObject *at = PyTuple_GET_ITEM(pend, 0);
        if ((PyObject *)Py_TYPE(at) != k->t_snapshot || PyTuple_GET_SIZE(at) != 3) FALLBACK();
        if (!fin(PyTuple_GET_ITEM(at, 0), &p_t) || !fin_tuple(PyTuple_GET_ITEM(at, 1), 3, p_ins) ||
            !fin_tuple(PyTuple_GET_ITEM(at, 2), 2, p_rob) ||
            !small_int(PyTuple_GET_ITEM(pend, 1), &p_state) ||
            !small_int(PyTuple_GET_ITEM(pend, 2), &p_action) ||
            !fin_tuple(PyTuple_GET_ITEM(pend, 3), 2, p_goal))
            FALLBACK();
        if (p_state < 0 || p_state >= N_STATES || p_action < 0 || p_action >= N_ACTIONS) FALLBACK();
        if (t < p_t) FALLBACK();
        if (has_spray && !(st >= p_t && st <= t)) FALLBACK();
    } else if (has_spray && !(st <= t)) {
        FALLBACK();
    }

    /* --- Algorithm 1: cell, area, sub-goal, state */
    long ix = (long)(ins[0] * (double)k->nx / k->w), iy = (long)(ins[1] * (double)k->ny / k->h);
    if (ix > k->nx - 1) ix = k->nx - 1;
    if (iy > k->ny - 1) iy = k->ny - 1;
    long area = area_prev;
    for (int i = 0; i < k->n_trans; i++) {
        if (k->tr_from[i] == area_prev) {
            double c = (double)(k->tr_axis[i] ? ix : iy);
            if (k->tr_op[i] ? (c < k->tr_value[i]) : (c > k->tr_value[i])) {
                area = k->tr_to[i];
                break;
            }
        }
    }
    int g = -1;
    for (int i = 0; i < k->n_sub_goals; i++)
        if (k->sg_area[i] == area) { g = i; break; }
    if (g < 0) FALLBACK(); /* the reference raises ArenaError */
    double gx = PyFloat_AS_DOUBLE(k->sg_x[g]), gy = PyFloat_AS_DOUBLE(k->sg_y[g]);
    long h_sec = sector8(ins[2]);
    long g_sec = 1;
    double dx = gx - ins[0], dy = gy - ins[1];
    if (!(dx == 0.0 && dy == 0.0)) g_sec = sector8(wrap_angle((180.0 / PI) * py_atan2(dy, dx)));
    long s_now = 8 * (h_sec - 1) + (g_sec - 1);
    double qs[N_ACTIONS];
    if (!q_row(PyTuple_GET_ITEM(q, s_now), qs)) FALLBACK();
    double qp[N_ACTIONS];
    if (pend != Py_None && !q_row(PyTuple_GET_ITEM(q, p_state), qp)) FALLBACK();

    /* --- the random stream: the generator's own next_double */
    bitgen = PyObject_GetAttr(rng, S_bit_generator);
    if (!bitgen) { PyErr_Clear(); FALLBACK(); }
    capsule = PyObject_GetAttr(bitgen, S_capsule);
    if (!capsule || !PyCapsule_IsValid(capsule, "BitGenerator")) { PyErr_Clear(); FALLBACK(); }
    bitgen_t *bg = PyCapsule_GetPointer(capsule, "BitGenerator");
    if (!bg) { PyErr_Clear(); FALLBACK(); }
    lock = PyObject_GetAttr(bitgen, S_lock);
    if (!lock) { PyErr_Clear(); FALLBACK(); }

    /* --- eq. 4.1-4.2 and the reward */
    int has_reward = pend != Py_None;
    double dd = 0.0, de = 0.0, reward = 0.0;
    if (has_reward) {
        const double *bs = has_spray ? s_ins : p_ins, *ks = has_spray ? s_rob : p_rob;
        int err = 0;
        double h1 = hypot_py(k->hypot, bs[0] - p_goal[0], bs[1] - p_goal[1], &err);
        if (err) goto done;
        double h2 = hypot_py(k->hypot, ins[0] - p_goal[0], ins[1] - p_goal[1], &err);
        if (err) goto done;
        double h3 = hypot_py(k->hypot, ks[0] - bs[0], ks[1] - bs[1], &err);
        if (err) goto done;
        double h4 = hypot_py(k->hypot, ks[0] - ins[0], ks[1] - ins[1], &err);
        if (err) goto done;
        dd = h1 - h2;
        de = h3 - h4;
        if (k->fuzzy) {
            reward = fuzzy_reward(k, dd, de);
        } else if (!(isfinite(dd) && isfinite(de) && isfinite(k->threshold))) {
            FALLBACK();
        } else {
            reward = 0.0;
            if (de > k->threshold) {
                if (dd > k->threshold) reward = 1.0;
                else if (dd < -k->threshold) reward = -1.0;
            }
        }
    }

    /* --- the episode's end */
    PyObject *outcome = Py_None, *reason = Py_None;
    unsigned char cell = k->cells[ix * k->ny + iy];
    double t0 = start_t_o == Py_None ? t : start_t;
    if (cell == 2) { outcome = S_success; reason = S_goal; }
    else if (cell == 1) { outcome = S_failure; reason = S_restricted; }
    else if (iteration >= k->max_iterations) { outcome = S_failure; reason = S_max_iterations; }
    else if (k->has_max_seconds && t - t0 >= k->max_seconds) { outcome = S_failure; reason = S_max_seconds; }

    /* --- eq. 2.5 on the one row that changes */
    if (has_reward) {
        double future = outcome != Py_None ? 0.0 : row_max(qs);
        double alpha = value_at(&k->sch[0], ep), gamma = value_at(&k->sch[3], ep);
        double old = qp[p_action];
        double nv = (1.0 - alpha) * old + alpha * (reward + gamma * future);
        PyObject *prow = PyTuple_GET_ITEM(q, p_state);
        row_new = PyTuple_New(N_ACTIONS);
        if (!row_new) goto done;
        for (int a = 0; a < N_ACTIONS; a++) {
            PyObject *it;
            if (a == p_action) {
                it = PyFloat_FromDouble(nv);
                if (!it) goto done;
            } else {
                it = PyTuple_GET_ITEM(prow, a);
                Py_INCREF(it);
            }
            PyTuple_SET_ITEM(row_new, a, it);
        }
        q_new = PyTuple_New(N_STATES);
        if (!q_new) goto done;
        for (int s = 0; s < N_STATES; s++) {
            PyObject *it = s == p_state ? row_new : PyTuple_GET_ITEM(q, s);
            Py_INCREF(it);
            PyTuple_SET_ITEM(q_new, s, it);
        }
        if (s_now == p_state) { /* choose() reads the updated row */
            for (int a = 0; a < N_ACTIONS; a++) qs[a] = PyFloat_AS_DOUBLE(PyTuple_GET_ITEM(row_new, a));
        }
    } else {
        q_new = q;
        Py_INCREF(q_new);
    }

    /* --- the next action, epsilon-greedy */
    long action = -1;
    int explored = 0;
    long it_new = iteration;
    if (outcome == Py_None) {
        /* The generator's lock, as Generator.random takes it: another thread may be
         * drawing from the same generator with the GIL released. */
        PyObject *got = PyObject_CallMethodNoArgs(lock, S_acquire);
        if (!got) goto done;
        Py_DECREF(got);
        double eps = value_at(&k->sch[6], ep);
        if (bg->next_double(bg->state) < eps) {
            action = pick(bg, N_ACTIONS);
            explored = 1;
        } else {
            double top = row_max(qs);
            long best[N_ACTIONS];
            long nb = 0;
            for (int a = 0; a < N_ACTIONS; a++)
                if (qs[a] == top) best[nb++] = a;
            action = nb == 1 ? best[0] : best[pick(bg, nb)];
        }
        PyObject *rel = PyObject_CallMethodNoArgs(lock, S_release);
        if (!rel) goto done;
        Py_DECREF(rel);
        it_new = iteration + 1;
    }

    /* --- the objects the reference returns */
    goal_o = PyTuple_Pack(2, k->sg_x[g], k->sg_y[g]);
    ep_o = PyLong_FromLong(ep);
    it_o = PyLong_FromLong(it_new);
    area_o = PyLong_FromLong(area);
    s_o = PyLong_FromLong(s_now);
    h_o = PyLong_FromLong(h_sec);
    g_o = PyLong_FromLong(g_sec);
    total_o = PyLong_FromLong(total + (action >= 0 ? 1 : 0));
    if (!goal_o || !ep_o || !it_o || !area_o || !s_o || !h_o || !g_o || !total_o) goto done;
    if (has_reward) {
        reward_o = PyFloat_FromDouble(reward);
        dd_o = PyFloat_FromDouble(dd);
        de_o = PyFloat_FromDouble(de);
        if (!reward_o || !dd_o || !de_o) goto done;
    } else {
        reward_o = Py_None; dd_o = Py_None; de_o = Py_None;
        Py_INCREF(Py_None); Py_INCREF(Py_None); Py_INCREF(Py_None);
    }
    if (action >= 0) {
        act_o = PyLong_FromLong(action);
        target_o = PyTuple_New(2);
        if (!act_o || !target_o) goto done;
        PyObject *tx = PyFloat_FromDouble(ins[0] + k->standoff * k->unit8[2 * action]);
        PyObject *ty = PyFloat_FromDouble(ins[1] + k->standoff * k->unit8[2 * action + 1]);
        if (!tx || !ty) { Py_XDECREF(tx); Py_XDECREF(ty); goto done; }
        PyTuple_SET_ITEM(target_o, 0, tx);
        PyTuple_SET_ITEM(target_o, 1, ty);
        PyObject *sn[3] = {o_t, o_insect, o_robot};
        snap_new = make_tuple(k->t_snapshot, 3, sn);
        if (!snap_new) goto done;
        PyObject *pn[4] = {snap_new, s_o, act_o, goal_o};
        pending_new = make_tuple(k->t_pending, 4, pn);
        if (!pending_new) goto done;
    } else {
        act_o = Py_None; target_o = Py_None; pending_new = Py_None;
        Py_INCREF(Py_None); Py_INCREF(Py_None); Py_INCREF(Py_None);
    }
    PyObject *ln[12] = {k->config, q_new, ep_o, it_o, area_o,
                        start_t_o == Py_None ? o_t : start_t_o,
                        pending_new, outcome, L[8], L[9], L[10], total_o};
    new_learner = make_tuple(k->t_learner, 12, ln);
    if (!new_learner) goto done;
    PyObject *dn[15] = {s_o, h_o, g_o, area_o, goal_o, act_o, target_o,
                        explored ? Py_True : Py_False, reward_o, dd_o, de_o, outcome, reason,
                        ep_o, it_o};
    decision = make_tuple(k->t_decision, 15, dn);
    if (!decision) goto done;
    result = PyTuple_Pack(2, new_learner, decision);

done:
    Py_XDECREF(o_t); Py_XDECREF(o_insect); Py_XDECREF(o_robot); Py_XDECREF(o_spray);
    Py_XDECREF(bitgen); Py_XDECREF(capsule); Py_XDECREF(lock);
    Py_XDECREF(q_new); Py_XDECREF(row_new); Py_XDECREF(reward_o); Py_XDECREF(dd_o);
    Py_XDECREF(de_o); Py_XDECREF(goal_o); Py_XDECREF(target_o); Py_XDECREF(pending_new);
    Py_XDECREF(snap_new); Py_XDECREF(new_learner); Py_XDECREF(decision); Py_XDECREF(it_o);
    Py_XDECREF(ep_o); Py_XDECREF(area_o); Py_XDECREF(s_o); Py_XDECREF(h_o); Py_XDECREF(g_o);
    Py_XDECREF(act_o); Py_XDECREF(total_o);
    return result;
}

static PyObject *Kernel_reward(Kernel *k, PyObject *args) {
    double dd, de;
    if (!PyArg_ParseTuple(args, "dd", &dd, &de)) return NULL;
    if (!k->fuzzy) {
        PyErr_SetString(PyExc_ValueError, "this kernel's reward is not fuzzy");
        return NULL;
    }
    return PyFloat_FromDouble(fuzzy_reward(k, dd, de));
}

static PyMethodDef Kernel_methods[] = {
    {"step", (PyCFunction)(void (*)(void))Kernel_step, METH_FASTCALL,
     "step(learner, observation, rng) -> (learner, decision), or None for the reference"},
    {"reward", (PyCFunction)Kernel_reward, METH_VARARGS,
     "reward(dd, de) -> the fuzzy reward (for tests)"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "briq._speedups.Kernel",
    .tp_basicsize = sizeof(Kernel),
    .tp_dealloc = (destructor)Kernel_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "The chapter-4 step for one LearnerConfig (built by briq.learner).",
    .tp_methods = Kernel_methods,
    .tp_init = (initproc)Kernel_init,
    .tp_new = PyType_GenericNew,
};

static struct PyModuleDef speedups_module = {
    PyModuleDef_HEAD_INIT, "briq._speedups",
    "The chapter-4 learner's step in C (optional; see briq.learner.step).", -1, NULL,
};

PyMODINIT_FUNC PyInit__speedups(void) {
    if (PyType_Ready(&KernelType) < 0) return NULL;
    S_success = PyUnicode_InternFromString("success");
    S_failure = PyUnicode_InternFromString("failure");
    S_goal = PyUnicode_InternFromString("goal");
    S_restricted = PyUnicode_InternFromString("restricted");
    S_max_iterations = PyUnicode_InternFromString("max_iterations");
    S_max_seconds = PyUnicode_InternFromString("max_seconds");
    S_bit_generator = PyUnicode_InternFromString("bit_generator");
    S_capsule = PyUnicode_InternFromString("capsule");
    S_lock = PyUnicode_InternFromString("lock");
    S_acquire = PyUnicode_InternFromString("acquire");
    S_release = PyUnicode_InternFromString("release");
    if (!S_success || !S_failure || !S_goal || !S_restricted || !S_max_iterations ||
        !S_max_seconds || !S_bit_generator || !S_capsule || !S_lock || !S_acquire || !S_release)
        return NULL;
    PyObject *m = PyModule_Create(&speedups_module);
    if (!m) return NULL;
    Py_INCREF(&KernelType);
    if (PyModule_AddObject(m, "Kernel", (PyObject *)&KernelType) < 0) {
        Py_DECREF(&KernelType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
