/* Compiled parser of the data lines of one LIGGGHTS text dump frame (postproc/io/dump.py).
 *
 * parse_into(buf, out, ncol) -> (n_rows, n_bad)
 *   buf  : bytes-like, the frame's data lines ("v v v ... \n" rows, blank lines skipped)
 *   out  : writable C-contiguous float64 buffer of capacity rows * ncol (a numpy array)
 *   ncol : values kept per row (the first ncol fields; later fields are ignored, as
 *          pandas.read_csv(usecols=range(ncol)) does)
 * Returns the number of rows written and the number of NaN values produced. Raises
 * ValueError naming the row for a short row, an unparsable field, or more rows than out holds.
 *
 * Numbers: a decimal mantissa of at most 15 significant digits with |exponent| <= 22 is converted
 * exactly (Clinger's fast path: one correctly rounded multiplication or division by an exact
 * power of ten); anything else (longer mantissas, larger exponents, nan/inf) goes through the C
 * library's strtod, which is correctly rounded. Both give the correctly rounded double, which is
 * also what pandas' and numpy's parsers give for the dumps' at most 10 significant digits
 * (tests/test_perf_paths.py compares the two paths bit for bit).
 *
 * Only the Python buffer protocol is used (no numpy headers): the module builds with the
 * project's own `pip install -e .` without extra build requirements.
 */
#define _GNU_SOURCE
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const double POW10[23] = {
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11,
    1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

static inline int is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/* Parse one field in [p, end) (no whitespace or newline inside). Returns 0 on success. */
static int parse_field(const char *p, const char *end, double *out) {
    const char *s = p;
    int neg = 0;
    if (s < end && (*s == '-' || *s == '+')) { neg = (*s == '-'); s++; }
    uint64_t mant = 0;
    int ndig = 0;      /* significant digits accumulated (leading zeros skipped) */
    int exp10 = 0;     /* decimal exponent correction */
    int any = 0;       /* at least one digit seen */
    int overflow = 0;
    while (s < end && (unsigned)(*s - '0') < 10u) {
        any = 1;
        if (mant == 0 && *s == '0') { s++; continue; }
        if (ndig < 19) { mant = mant * 10u + (uint64_t)(*s - '0'); ndig++; }
        else { overflow = 1; exp10++; }
        s++;
    }
    if (s < end && *s == '.') {
        s++;
        while (s < end && (unsigned)(*s - '0') < 10u) {
            any = 1;
            if (mant == 0 && *s == '0') { exp10--; s++; continue; }
            if (ndig < 19) { mant = mant * 10u + (uint64_t)(*s - '0'); ndig++; exp10--; }
            else overflow = 1;
            s++;
        }
    }
    if (!any) goto slow;
    if (s < end && (*s == 'e' || *s == 'E')) {
        s++;
        int eneg = 0, e = 0, edig = 0;
        if (s < end && (*s == '-' || *s == '+')) { eneg = (*s == '-'); s++; }
        while (s < end && (unsigned)(*s - '0') < 10u) {
            if (e < 100000) e = e * 10 + (*s - '0');
            edig++;
            s++;
        }
        if (!edig) goto slow;
        exp10 += eneg ? -e : e;
    }
    if (s != end) goto slow;
    if (mant == 0) { *out = neg ? -0.0 : 0.0; return 0; }
    if (!overflow && ndig <= 15 && exp10 >= -22 && exp10 <= 22) {
        double v = (double)mant;  /* exact: mant < 10^15 < 2^53 */
        v = exp10 < 0 ? v / POW10[-exp10] : v * POW10[exp10];
        *out = neg ? -v : v;
        return 0;
    }
slow: {
        char small[128];
        size_t n = (size_t)(end - p);
        if (n == 0) return -1;
        char *tmp = n < sizeof small ? small : malloc(n + 1);  /* e.g. 1e300 written in full */
        if (!tmp) return -1;
        memcpy(tmp, p, n);
        tmp[n] = '\0';
        char *stop;
        double v = strtod(tmp, &stop);
        int ok = (stop == tmp + n);
        if (tmp != small) free(tmp);
        if (!ok) return -1;
        *out = v;
        return 0;
    }
}

static inline int is_sep(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/* Fast inline parse of a plain decimal at s (sign, digits, '.', digits, exponent) that ends at a
 * separator or eol; returns the end pointer, or NULL if the field needs the general parser. */
static inline const char *fast_number(const char *s, const char *eol, double *out) {
    int neg = 0;
    if (*s == '-') { neg = 1; s++; } else if (*s == '+') s++;
    uint64_t mant = 0;
    int ndig = 0, exp10 = 0, any = 0;
    while (s < eol && *s == '0') { s++; any = 1; }
    while (s < eol && (unsigned)(*s - '0') < 10u) { mant = mant * 10u + (uint64_t)(*s - '0'); ndig++; s++; }
    any |= ndig;
    if (s < eol && *s == '.') {
        s++;
        if (mant == 0) while (s < eol && *s == '0') { exp10--; s++; any = 1; }
        while (s < eol && (unsigned)(*s - '0') < 10u) { mant = mant * 10u + (uint64_t)(*s - '0'); ndig++; exp10--; s++; any = 1; }
    }
    if (!any || ndig > 15) return NULL;
    if (s < eol && (*s == 'e' || *s == 'E')) {
        s++;
        int eneg = 0, e = 0, edig = 0;
        if (s < eol && (*s == '-' || *s == '+')) { eneg = (*s == '-'); s++; }
        while (s < eol && (unsigned)(*s - '0') < 10u && edig < 6) { e = e * 10 + (*s - '0'); edig++; s++; }
        if (!edig) return NULL;
        exp10 += eneg ? -e : e;
    }
    if (s < eol && !is_sep(*s) && *s != '\n') return NULL;
    double v;
    if (mant == 0) v = 0.0;
    else if (exp10 >= -22 && exp10 <= 22) {
        v = (double)mant;  /* exact: mant < 10^15 < 2^53 */
        v = exp10 < 0 ? v / POW10[-exp10] : v * POW10[exp10];
    } else return NULL;
    *out = neg ? -v : v;
    return s;
}

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__ && defined(__GNUC__)
#define HAVE_SWAR 1
/* SWAR (8 characters per 64-bit word) digit runs, little-endian only. */
static const uint64_t POW10U[9] = {1u, 10u, 100u, 1000u, 10000u, 100000u, 1000000u, 10000000u, 100000000u};

static inline uint64_t load8(const char *p) { uint64_t v; memcpy(&v, p, 8); return v; }

/* number of leading ASCII digits among the 8 characters of v */
static inline int digit_count8(uint64_t v) {
    uint64_t t = (v & 0x0F0F0F0F0F0F0F0FULL) + 0x0606060606060606ULL;  /* no carry between bytes */
    uint64_t bad = ((v & 0xF0F0F0F0F0F0F0F0ULL) ^ 0x3030303030303030ULL) | (t & 0xF0F0F0F0F0F0F0F0ULL);
    return bad ? (__builtin_ctzll(bad) >> 3) : 8;
}

/* value of the k (1..8) leading digits of v */
static inline uint64_t digits_value(uint64_t v, int k) {
    v = (v & 0x0F0F0F0F0F0F0F0FULL) << (8 * (8 - k));
    v = (v * 2561) >> 8;
    v = ((v & 0x00FF00FF00FF00FFULL) * 6553601) >> 16;
    return ((v & 0x0000FFFF0000FFFFULL) * 42949672960001ULL) >> 32;
}

/* Append the digit run at *s (at most 16 digits) to mant; NULL-safe: returns -1 if the run is
 * longer than 16 digits or would exceed 19 significant digits in total. */
static inline int digit_run(const char **s, uint64_t *mant, int *ndig) {
    int total = 0;
    for (int part = 0; part < 2; part++) {
        uint64_t w = load8(*s);
        int k = digit_count8(w);
        if (k == 0) return total;
        if (*ndig + k > 19) return -1;
        *mant = *mant * POW10U[k] + digits_value(w, k);
        *ndig += k;
        *s += k;
        total += k;
        if (k < 8) return total;
    }
    return (digit_count8(load8(*s)) == 0) ? total : -1;
}

/* As fast_number, 8 digits at a time; needs 40 readable bytes from s. */
static inline const char *swar_number(const char *s, double *out) {
    int neg = (*s == '-');
    s += neg | (*s == '+');
    uint64_t mant = 0;
    int ndig = 0, exp10 = 0;
    int k = digit_run(&s, &mant, &ndig);
    if (k < 0) return NULL;
    int any = k;
    if (*s == '.') {
        s++;
        k = digit_run(&s, &mant, &ndig);
        if (k < 0) return NULL;
        exp10 -= k;
        any += k;
    }
    if (!any) return NULL;
    if ((*s | 0x20) == 'e') {
        s++;
        int eneg = 0, e = 0, edig = 0;
        if (*s == '-' || *s == '+') { eneg = (*s == '-'); s++; }
        while ((unsigned)(*s - '0') < 10u && edig < 6) { e = e * 10 + (*s - '0'); edig++; s++; }
        if (!edig) return NULL;
        exp10 += eneg ? -e : e;
    }
    if (!is_sep(*s) && *s != '\n') return NULL;
    double v;
    if (mant == 0) v = 0.0;
    else if (mant <= (1ULL << 53) && exp10 >= -22 && exp10 <= 22) {
        v = (double)mant;  /* exact */
        v = exp10 < 0 ? v / POW10[-exp10] : v * POW10[exp10];
    } else return NULL;
    *out = neg ? -v : v;
    return s;
}
#endif

static PyObject *parse_into(PyObject *self, PyObject *args) {
    Py_buffer in, out;
    Py_ssize_t ncol;
    if (!PyArg_ParseTuple(args, "y*w*n", &in, &out, &ncol)) return NULL;
    PyObject *result = NULL;
    if (ncol <= 0 || out.len % (Py_ssize_t)(ncol * sizeof(double)) != 0) {
        PyErr_SetString(PyExc_ValueError, "output buffer is not rows * ncol float64");
        goto done;
    }
    Py_ssize_t cap = out.len / (Py_ssize_t)(ncol * sizeof(double));
    double *dst = (double *)out.buf;
    const char *p = (const char *)in.buf;
    const char *end = p + in.len;
    Py_ssize_t row = 0, nbad = 0;
    int err = 0;  /* 1 short row, 2 bad field, 3 too many rows */
    Py_BEGIN_ALLOW_THREADS
    while (p < end) {
        const char *q = p;
        while (q < end && is_sep(*q)) q++;
        if (q == end) break;
        if (*q == '\n') { p = q + 1; continue; }  /* blank line */
        if (row >= cap) { err = 3; break; }
        double *r = dst + row * ncol;
        Py_ssize_t c = 0;
        for (; c < ncol; c++) {
            while (q < end && is_sep(*q)) q++;
            if (q == end || *q == '\n') break;
#ifdef HAVE_SWAR
            const char *e = (end - q >= 40) ? swar_number(q, r + c) : fast_number(q, end, r + c);
#else
            const char *e = fast_number(q, end, r + c);
#endif
            if (e == NULL) {  /* general path: the token up to the next separator */
                const char *f = q;
                while (q < end && !is_sep(*q) && *q != '\n') q++;
                if (parse_field(f, q, r + c) != 0) { err = 2; break; }
                if (r[c] != r[c]) nbad++;
            } else q = e;
        }
        if (err) break;
        if (c < ncol) { err = 1; break; }
        row++;
        const char *eol = memchr(q, '\n', (size_t)(end - q));
        p = eol ? eol + 1 : end;
    }
    Py_END_ALLOW_THREADS
    if (err == 1) PyErr_Format(PyExc_ValueError, "data row %zd has fewer than %zd values", row + 1, ncol);
    else if (err == 2) PyErr_Format(PyExc_ValueError, "data row %zd has an unparsable value", row + 1);
    else if (err == 3) PyErr_Format(PyExc_ValueError, "more than %zd data rows", cap);
    else result = Py_BuildValue("nn", row, nbad);
done:
    PyBuffer_Release(&in);
    PyBuffer_Release(&out);
    return result;
}

/* scan_markers(buf) -> list of offsets i where buf[i-1] == '\n' and buf[i:] starts with
 * "ITEM: TIMESTEP" (i >= 1; the caller checks offset 0). */
static PyObject *scan_markers(PyObject *self, PyObject *args) {
    Py_buffer in;
    if (!PyArg_ParseTuple(args, "y*", &in)) return NULL;
    static const char mark[] = "\nITEM: TIMESTEP";
    const size_t m = sizeof mark - 1;
    PyObject *list = PyList_New(0);
    const char *base = (const char *)in.buf, *p = base, *end = base + in.len;
    while (list && (size_t)(end - p) >= m) {
        const char *hit = memmem(p, (size_t)(end - p), mark, m);
        if (!hit) break;
        PyObject *v = PyLong_FromSsize_t((Py_ssize_t)(hit - base) + 1);
        if (!v || PyList_Append(list, v) < 0) { Py_XDECREF(v); Py_CLEAR(list); break; }
        Py_DECREF(v);
        p = hit + 1;
    }
    PyBuffer_Release(&in);
    return list;
}

static PyMethodDef methods[] = {
    {"parse_into", parse_into, METH_VARARGS,
     "parse_into(buf, out, ncol) -> (n_rows, n_nan): parse whitespace-separated rows into a "
     "C-contiguous float64 buffer."},
    {"scan_markers", scan_markers, METH_VARARGS,
     "scan_markers(buf) -> offsets of 'ITEM: TIMESTEP' lines that follow a newline."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fastparse",
                                    "Compiled parser of LIGGGHTS text dump rows.", -1, methods};

PyMODINIT_FUNC PyInit__fastparse(void) { return PyModule_Create(&module); }
