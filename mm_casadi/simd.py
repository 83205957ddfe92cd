"""Four-wide (AVX2) copies of generated CasADi functions: one state per lane, bitwise the scalar results."""
from __future__ import annotations

import re

__all__ = ["WIDTH", "vector_function", "simd_section"]

#: Lanes per call: four doubles in an AVX2 register.
WIDTH = 4

_NUMBER = r"-?(?:\d+\.?\d*(?:e[+-]?\d+)?|\.\d+(?:e[+-]?\d+)?)"
_VAR = r"a\d+"
_RULES = [  # (pattern of one statement of CasADi's scalar code, its vector form)
    (re.compile(rf"^(casadi_real) ({_VAR}(?:, {_VAR})*);$"), lambda m: f"mm_v4 {m.group(2)};"),
    (re.compile(rf"^({_VAR})=({_NUMBER});$"), lambda m: f"{m.group(1)}=MM_V4({m.group(2)});"),
    (re.compile(rf"^({_VAR})=arg\[(\d+)\]\? arg\[\2\]\[(\d+)\] : 0;$"),
     lambda m: f"{m.group(1)}=MM_LOAD({m.group(2)}, {m.group(3)});"),
    (re.compile(rf"^({_VAR})=\(({_VAR}|{_NUMBER})([-+*/])({_VAR}|{_NUMBER})\);$"), lambda m: m.group(0)),
    (re.compile(rf"^({_VAR})=\(-({_VAR})\);$"), lambda m: m.group(0)),
    (re.compile(rf"^({_VAR})=(sin|cos|sqrt|casadi_sq|casadi_fabs|casadi_sign)\(({_VAR})\);$"),
     lambda m: f"{m.group(1)}=mm_v4_{m.group(2).replace('casadi_', '')}({m.group(3)});"),
    (re.compile(rf"^if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=({_VAR});$"),
     lambda m: f"MM_STORE({m.group(1)}, {m.group(2)}, {m.group(3)});"),
    (re.compile(r"^return 0;$"), lambda m: ""),
]


def _body(source: str, function: str) -> list | None:
    """Statements of the CasADi function exported as ``function`` in ``source``, or None."""
    wrapper = re.search(rf"int {re.escape(function)}\(const casadi_real\*\* arg[^{{]*\{{\s*return (casadi_f\d+)\(",
                        source)
    if not wrapper:
        return None
    body = re.search(rf"static int {wrapper.group(1)}\([^)]*\) \{{\n(.*?)\n\}}\n", source, re.S)
    return None if body is None else [line.strip() for line in body.group(1).splitlines() if line.strip()]


def vector_function(source: str, function: str, vector_name: str, libmvec: bool = False) -> str | None:
    """C text of ``static void vector_name(arg, stride, res, res_stride)``: ``function`` of the
    CasADi-generated ``source`` on :data:`WIDTH` states at once (lane r reads ``arg[i] + r *
    stride[i]`` and writes ``res[j] + r * res_stride[j]``), or None when it holds a statement
    this translation does not know (calls of other functions, branches, other operations).
    ``libmvec``: glibc's vector sin and cos (a few ulp from libm's) instead of libm's per lane."""
    lines = _body(source, function)
    if lines is None:
        return None
    out = []
    for line in lines:
        for pattern, vector in _RULES:
            m = pattern.match(line)
            if m:
                text = vector(m)
                if libmvec:
                    text = re.sub(r"mm_v4_(sin|cos)\(", r"mm_v4_v\1(", text)
                if text:
                    out.append("  " + text)
                break
        else:
            return None
    return (f"MM_SIMD_TARGET static void {vector_name}(const double* const* arg, const long* stride, "
            f"double* const* res, const long* res_stride) {{\n" + "\n".join(out) + "\n}\n")


_PRELUDE = r"""#if defined(__GNUC__) && defined(__x86_64__) && defined(__GLIBC__) && !defined(MM_NO_SIMD)
#define MM_SIMD 1
/* Four states per call (AVX2, chosen at run time). Only AVX2, no FMA: the arithmetic rounds as the
 * scalar code does. sin and cos: libm's lane by lane (mm_v4_sin: bitwise the scalar results), or
 * glibc's vector ones (mm_v4_vsin: libmvec, in libm's link script; within 4 ulp, ~5x cheaper). */
#define MM_SIMD_TARGET __attribute__((target("avx2")))
typedef double mm_v4 __attribute__((vector_size(32)));
typedef long long mm_m4 __attribute__((vector_size(32)));
extern mm_v4 _ZGVdN4v_sin(mm_v4);
extern mm_v4 _ZGVdN4v_cos(mm_v4);
MM_SIMD_TARGET static inline mm_v4 mm_v4_vsin(mm_v4 x) { return _ZGVdN4v_sin(x); }
MM_SIMD_TARGET static inline mm_v4 mm_v4_vcos(mm_v4 x) { return _ZGVdN4v_cos(x); }
#define MM_V4(c) ((mm_v4){(c), (c), (c), (c)})
#define MM_LOAD(i, k) \
  ((mm_v4){arg[i][k], arg[i][(k) + stride[i]], arg[i][(k) + 2 * stride[i]], arg[i][(k) + 3 * stride[i]]})
#define MM_STORE(j, k, v) \
  do { if (res[j]) { double* r_ = res[j] + (k); const long s_ = res_stride[j]; \
       r_[0] = (v)[0]; r_[s_] = (v)[1]; r_[2 * s_] = (v)[2]; r_[3 * s_] = (v)[3]; } } while (0)
MM_SIMD_TARGET static inline mm_v4 mm_v4_sin(mm_v4 x) { return (mm_v4){sin(x[0]), sin(x[1]), sin(x[2]), sin(x[3])}; }
MM_SIMD_TARGET static inline mm_v4 mm_v4_cos(mm_v4 x) { return (mm_v4){cos(x[0]), cos(x[1]), cos(x[2]), cos(x[3])}; }
MM_SIMD_TARGET static inline mm_v4 mm_v4_sq(mm_v4 x) { return x * x; }
MM_SIMD_TARGET static inline mm_v4 mm_v4_sqrt(mm_v4 x) {
  return (mm_v4){sqrt(x[0]), sqrt(x[1]), sqrt(x[2]), sqrt(x[3])};
}
MM_SIMD_TARGET static inline mm_v4 mm_v4_fabs(mm_v4 x) {
  return (mm_v4)((mm_m4)x & ~(mm_m4)MM_V4(-0.0));
}
MM_SIMD_TARGET static inline mm_v4 mm_v4_sign(mm_v4 x) { /* as casadi_sign: -1, 0, 1, NaN */
  return (mm_v4){x[0] < 0 ? -1 : x[0] > 0 ? 1 : x[0], x[1] < 0 ? -1 : x[1] > 0 ? 1 : x[1],
                 x[2] < 0 ? -1 : x[2] > 0 ? 1 : x[2], x[3] < 0 ? -1 : x[3] > 0 ? 1 : x[3]};
}
static inline int mm_simd_available(void) { /* the CPU has AVX2 (a benign race: every thread finds the same) */
  static int available = -1;
  if (available < 0) available = __builtin_cpu_supports("avx2") ? 1 : 0;
  return available;
}
"""


def simd_section(source: str, functions: dict) -> str:
    """The C text of the vector copies of ``functions`` (key → ``(exported name, libmvec)``) of
    ``source``: ``#define SIMD_<KEY> 1`` and ``static void simd_<key>(...)`` for each that
    translates, ``#define SIMD_<KEY> 0`` for the others and on other platforms."""
    vectors = {key: vector_function(source, exported, f"simd_{key}", libmvec)
               for key, (exported, libmvec) in functions.items()}
    off = "".join(f"#define SIMD_{key.upper()} 0\n" for key in functions)
    on = "".join(f"#define SIMD_{key.upper()} {int(v is not None)}\n" for key, v in vectors.items())
    return (_PRELUDE + on + "\n".join(v for v in vectors.values() if v) + "#else\n#define MM_SIMD 0\n" + off
            + "#endif\n")
