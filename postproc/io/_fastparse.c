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
 * Numbers: one parser, parse_number() (body parse_number_), converts every field. Its fast path
 * reads a plain decimal ([+-]digits[.digits][e|E[+-]digits], digit runs of at most 16 and at
 * most 19 mantissa digits in all; with 40 bytes left in the buffer the digit runs are loaded 8
 * characters at a time (SWAR, little-endian GCC/Clang builds) without bounds checks, the last
 * fields of the buffer one character at a time) and, when the mantissa is at most 2^53 and
 * |exponent| <= 22, converts it exactly (Clinger's fast path: one correctly rounded
 * multiplication or division by an exact power of ten). Anything else (longer mantissas, larger
 * exponents, nan/inf, hex, malformed text) is handed whole to the C library's strtod, which is
 * correctly rounded and decides what is valid. Both give the correctly rounded double, which is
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

static inline int is_sep(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
static inline int is_digit(char c) { return (unsigned)(c - '0') < 10u; }

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__ && defined(__GNUC__)
#define HAVE_SWAR 1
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
#endif

/* Append the digit run at *ps to *mant and return its length, or -1 when the run is longer than
 * 16 digits or the mantissa would exceed 19 digits (the field is then left to strtod). Unbounded,
 * it loads 8 characters at a time (reading at most 24 bytes from *ps); bounded, it reads one
 * character at a time and not past end. */
static inline __attribute__((always_inline)) int
digit_run(const char **ps, const char *end, uint64_t *mant, int *ndig, const int bounded) {
    const char *s = *ps;
#ifdef HAVE_SWAR
    if (!bounded) {
        int total = 0;
        for (int part = 0; part < 2; part++) {  /* unrolled: most runs end in the first word */
            uint64_t w = load8(s);
            int k = digit_count8(w);
            if (k == 0) break;
            if (*ndig + k > 19) return -1;
            *mant = *mant * POW10U[k] + digits_value(w, k);
            *ndig += k;
            s += k;
            total += k;
            if (k < 8) break;
            if (part == 1 && digit_count8(load8(s)) != 0) return -1;
        }
        *ps = s;
        return total;
    }
#endif
    while ((!bounded || s < end) && is_digit(*s)) {
        if (*ndig >= 19 || s - *ps >= 16) return -1;
        *mant = *mant * 10u + (uint64_t)(*s - '0');
        ++*ndig;
        s++;
    }
    int n = (int)(s - *ps);
    *ps = s;
    return n;
}

/* The number parser: converts the field starting at s (s < end, not a separator or newline),
 * which runs to the next separator, newline or end. Returns the field's end, or NULL if the field
 * is not a number; adds 1 to *nnan when the value is a NaN (only strtod produces those).
 * parse_number() below picks the variant: with 40 bytes left (more than the fast path reads) the
 * compiler drops the bounds checks (bounded = 0); the buffer's last fields keep them (bounded = 1). */
static inline __attribute__((always_inline)) const char *
parse_number_(const char *s, const char *end, double *out, Py_ssize_t *nnan, const int bounded) {
#define ROOM (!bounded || s < end)
    const char *p = s;
    int neg = (*s == '-');
    s += neg | (*s == '+');
    uint64_t mant = 0;
    int ndig = 0, exp10 = 0, any;
    int k = digit_run(&s, end, &mant, &ndig, bounded);
    if (k < 0) goto slow;
    any = k;
    if (ROOM && *s == '.') {
        s++;
        k = digit_run(&s, end, &mant, &ndig, bounded);
        if (k < 0) goto slow;
        exp10 = -k;
        any |= k;
    }
    if (!any) goto slow;
    if (ROOM && (*s | 0x20) == 'e') {
        s++;
        int eneg = 0, e = 0, edig = 0;
        if (ROOM && (*s == '-' || *s == '+')) { eneg = (*s == '-'); s++; }
        while (ROOM && is_digit(*s) && edig < 6) { e = e * 10 + (*s - '0'); edig++; s++; }
        if (!edig) goto slow;
        exp10 += eneg ? -e : e;
    }
    if (ROOM && !is_sep(*s) && *s != '\n') goto slow;
#undef ROOM
    if (mant == 0) { *out = neg ? -0.0 : 0.0; return s; }
    if (__builtin_expect(mant <= (1ULL << 53) && exp10 >= -22 && exp10 <= 22, 1)) {
        /* exact; the sign goes in first: round-to-nearest is symmetric, so (-m)/10^k == -(m/10^k) */
        double v = (double)(neg ? -(int64_t)mant : (int64_t)mant);
        *out = exp10 < 0 ? v / POW10[-exp10] : v * POW10[exp10];
        return s;
    }
slow: __attribute__((cold));
    {  /* the whole field, NUL-terminated, through strtod */
        const char *f = p;
        while (f < end && !is_sep(*f) && *f != '\n') f++;
        char small[128];
        size_t n = (size_t)(f - p);
        char *tmp = n < sizeof small ? small : malloc(n + 1);  /* e.g. 1e300 written in full */
        if (!tmp) return NULL;
        memcpy(tmp, p, n);
        tmp[n] = '\0';
        char *stop;
        double v = strtod(tmp, &stop);
        int ok = (stop == tmp + n);
        if (tmp != small) free(tmp);
        if (!ok) return NULL;
        *out = v;
        *nnan += (v != v);
        return f;
    }
}

static inline const char *parse_number(const char *s, const char *end, double *out, Py_ssize_t *nnan) {
    return end - s >= 40 ? parse_number_(s, end, out, nnan, 0) : parse_number_(s, end, out, nnan, 1);
}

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
            const char *e = parse_number(q, end, r + c, &nbad);
            if (e == NULL) { err = 2; break; }
            q = e;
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
