"""SX functions compiled to C that runs one jump per SIMD lane.

CasADi's own code evaluates an SX function for one set of inputs at a time, so a batch
of jumps mapped over it spends its time in the scalar ``libm`` calls of the force law
(eleven transcendental functions a right-hand side, measured at 200 ns a law). Every
jump of a batch runs the same instructions on its own numbers, so the instructions can
run on vectors of jumps instead (:func:`target` chooses how many): GCC's vector
extensions for the arithmetic and glibc's vector maths library (``libmvec``, the
``_ZGV*`` functions of the x86-64 vector ABI) for the transcendental functions. The
force law then takes 19 ns a jump with 8 lanes (AVX-512), measured on this machine.

:func:`lane_library` writes such C for a list of SX functions, compiles it once into
the per-user cache (:func:`tmpopt.numerics.compiled_cache.cache_dir`) and returns
:class:`LaneFunction` objects that take and return arrays of one column per jump.

The arithmetic is C's, operation for operation, as in CasADi's generated code and
compiled with the same rule against contracted multiply-adds; only the transcendental
functions differ: ``libmvec`` is accurate to 4 units in the last place, where ``libm``
rounds correctly almost always. A jump's numbers therefore move at the level of
rounding (``tests/test_batch_simulate.py`` bounds them against the jump-by-jump
simulator). Where no such code can be made (no x86-64 AVX2, no compiler, no
``libmvec``, or ``TMPOPT_NO_SIMD`` set), :func:`lane_library` returns None.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import json
import math
import os
import platform
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from tmpopt.numerics.compiled_cache import (
    atomic_text,
    cache_dir,
    compile_library,
    compiler,
    package_digest,
)

#: The transcendental functions of one argument, by CasADi operation.
_UNARY = {
    ca.OP_SIN: "sin", ca.OP_COS: "cos", ca.OP_TAN: "tan", ca.OP_ASIN: "asin",
    ca.OP_ACOS: "acos", ca.OP_ATAN: "atan", ca.OP_EXP: "exp", ca.OP_LOG: "log",
    ca.OP_TANH: "tanh",
}  # fmt: skip
_BINARY = {ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_ATAN2: "atan2"}
#: The rest, as C expressions over vectors (``B`` turns a comparison's mask into 1.0/0.0,
#: ``SEL`` selects by a mask; a truth value is "not zero", NaN included, as in C).
_ARITHMETIC = {
    ca.OP_ADD: "{0}+{1}", ca.OP_SUB: "{0}-{1}", ca.OP_MUL: "{0}*{1}", ca.OP_DIV: "{0}/{1}",
    ca.OP_NEG: "-{0}", ca.OP_SQ: "{0}*{0}", ca.OP_TWICE: "{0}+{0}", ca.OP_INV: "ONE/{0}",
    ca.OP_SQRT: "vsqrt({0})", ca.OP_FABS: "vabs({0})",
    ca.OP_FMIN: "vfmin({0},{1})", ca.OP_FMAX: "vfmax({0},{1})",
    ca.OP_LT: "B({0}<{1})", ca.OP_LE: "B({0}<={1})", ca.OP_EQ: "B({0}=={1})",
    ca.OP_NE: "B({0}!={1})", ca.OP_NOT: "B({0}==ZERO)",
    ca.OP_AND: "B(({0}!=ZERO)&({1}!=ZERO))", ca.OP_OR: "B(({0}!=ZERO)|({1}!=ZERO))",
    ca.OP_IF_ELSE_ZERO: "SEL({0}!=ZERO,{1},ZERO)",
    ca.OP_SIGN: "SEL({0}<ZERO,-ONE,SEL({0}>ZERO,ONE,{0}))",
}  # fmt: skip

_PRELUDE = r"""
#include <math.h>
#define W {width}
typedef double V __attribute__((vector_size(8 * W)));
typedef long long M __attribute__((vector_size(8 * W)));
static const V ZERO = {{0}};
#define ONE (ZERO + 1.0)
#define B(m) ((V)((M)(m) & (M)ONE))
#define SEL(m, a, b) ((V)(((M)(m) & (M)(a)) | (~(M)(m) & (M)(b))))
static inline V vsqrt(V x) {{
  V r; for (int i = 0; i < W; ++i) r[i] = __builtin_sqrt(x[i]); return r;
}}
static inline V vabs(V x) {{ return (V)((M)x & ~(M)(-ZERO)); }}
/* C's fmin/fmax: the other argument where one is NaN. */
static inline V vfmin(V a, V b) {{ return SEL(a != a, b, SEL(b < a, b, a)); }}
static inline V vfmax(V a, V b) {{ return SEL(a != a, b, SEL(b > a, b, a)); }}
static inline V load(const double* p) {{ V v; __builtin_memcpy(&v, p, sizeof v); return v; }}
static inline void store(double* p, V v) {{ __builtin_memcpy(p, &v, sizeof v); }}
static inline V splat(double c) {{ return ZERO + c; }}
"""
#: Vector widths by instruction set: (lanes, libmvec's name prefix, compiler flags).
_TARGETS = {
    "avx512f": (8, "_ZGVeN8", ("-mavx512f", "-mavx512dq", "-mavx2", "-mfma")),
    "avx2": (4, "_ZGVdN4", ("-mavx2", "-mfma")),
}
#: Optimised, position independent, no contracted multiply-adds (the scalar code's rule),
#: no errno from maths (so that the square root is one instruction). -O3 rather than -O2:
#: 1-2 % more jumps a second, the same air-times to the bit (bench_throughput's cases,
#: alternating processes, two rounds each: Monte Carlo 3004 and 3000 jumps/s against 2949
#: and 2968); without -ffast-math GCC reorders no floating-point operation at either level.
_CFLAGS = ("-O3", "-fPIC", "-shared", "-ffp-contract=off", "-fno-math-errno")


@functools.lru_cache(maxsize=1)
def target() -> tuple[int, str, tuple[str, ...]] | None:
    """``(lanes, prefix, flags)`` of this machine's widest supported vectors, or None."""
    if os.environ.get("TMPOPT_NO_SIMD", "").strip() not in ("", "0"):
        return None
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        return None
    try:
        flags = Path("/proc/cpuinfo").read_text().split("flags", 2)[1].split("\n", 1)[0].split()
    except (OSError, IndexError):
        return None
    for name, chosen in _TARGETS.items():
        if name in flags:
            return chosen
    return None


class LaneFunction:
    """One compiled lane function: call it with one array per input, each ``(rows, n)``
    (or ``(n,)`` for a scalar input), one column per jump; it returns one ``(rows, n)``
    array per output. ``rows_in``/``rows_out``: the nonzeros of each input and output."""

    def __init__(self, name: str, rows_in, rows_out, entry, lanes: int):
        self.name = name
        self._entry, self._lanes = entry, lanes
        self.rows_in, self.rows_out = list(rows_in), list(rows_out)

    def __call__(self, *inputs) -> list[np.ndarray]:
        """The outputs for the inputs, one column per jump."""
        n = np.shape(inputs[0])[-1]
        padded = -(-max(n, 1) // self._lanes) * self._lanes
        arrays = []
        for rows, value in zip(self.rows_in, inputs, strict=True):
            value = np.asarray(value, dtype=float)
            if padded == n and value.flags.c_contiguous and value.size == rows * n:
                arrays.append(value)
                continue
            block = np.empty((rows, padded))
            block[:, :n] = value.reshape(rows, n)
            # The padding repeats the last jump, so that it computes on ordinary numbers.
            block[:, n:] = block[:, n - 1 : n] if n else 0.0
            arrays.append(block)
        outputs = [np.empty((rows, padded)) for rows in self.rows_out]
        args = (ctypes.c_void_p * len(arrays))(*(a.ctypes.data for a in arrays))
        res = (ctypes.c_void_p * len(outputs))(*(o.ctypes.data for o in outputs))
        self._entry(args, res, padded)
        if padded == n:
            return outputs
        return [o[:, :n] for o in outputs]


def lane_source(functions, lanes: int, prefix: str, repeated=None) -> str:
    """The C of ``functions`` over vectors of ``lanes`` jumps (see the module's text).

    ``repeated`` maps a function's name to how its C repeats it, feeding its first
    output back as its first input (the two must be alike), up to ``passes`` times:

    * ``("converged", entry, passes)``: each lane keeps its value from the pass in which
      entry ``entry`` of it is not zero, and a vector stops once all its lanes have;
    * ``("attempts", stop, passes)``: a lane takes the output while its second output
      (its way on) is 0, and a vector stops at the first pass in which a lane's is not
      (that lane's outputs are then the ones of that pass, its first output its input)
      or once entry ``stop`` of the first output is not 0 in every lane.
    """
    repeated = repeated or {}
    used = set()
    parts = []
    for f in functions:
        parts.append(_body_code(f, prefix, used))
        parts.append(_wrapper_code(f, repeated.get(f.name())))
    declarations = [
        f"V {prefix}{'vv' if name in ('pow', 'atan2') else 'v'}_{name}"
        f"({'V, V' if name in ('pow', 'atan2') else 'V'});"
        for name in sorted(used)
    ]
    return _PRELUDE.format(width=lanes) + "\n".join(declarations) + "\n" + "\n".join(parts)


def _body_code(f: ca.Function, prefix: str, used: set) -> str:
    """``static void name_body(const V** in, V** out)``: the function on one vector."""
    lines = []
    for k in range(f.n_instructions()):
        op, out, ins = f.instruction_id(k), f.instruction_output(k), f.instruction_input(k)
        if op == ca.OP_INPUT:
            lines.append(f"w{out[0]}=in[{ins[0]}][{ins[1]}];")
        elif op == ca.OP_OUTPUT:
            lines.append(f"out[{out[0]}][{out[1]}]=w{ins[0]};")
        elif op == ca.OP_CONST:
            lines.append(f"w{out[0]}=splat({_literal(f.instruction_constant(k))});")
        elif op in _UNARY:
            used.add(_UNARY[op])
            lines.append(f"w{out[0]}={prefix}v_{_UNARY[op]}(w{ins[0]});")
        elif op in _BINARY:
            used.add(_BINARY[op])
            lines.append(f"w{out[0]}={prefix}vv_{_BINARY[op]}(w{ins[0]},w{ins[1]});")
        elif op in _ARITHMETIC:
            lines.append(f"w{out[0]}=" + _ARITHMETIC[op].format(*(f"w{a}" for a in ins)) + ";")
        else:
            raise ValueError(f"{f.name()}: CasADi operation {op} has no lane code")
    work = ",".join(f"w{k}" for k in range(max(f.sz_w(), 1)))
    body = "\n  ".join(lines)
    return f"static void {f.name()}_body(const V** in, V** out) {{\n  V {work};\n  {body}\n}}\n"


def _wrapper_code(f: ca.Function, repeat) -> str:
    """``void name(const double** arg, double** res, long n)``: the body over ``n`` jumps,
    entry ``k`` of input ``i`` for jump ``j`` at ``arg[i][k * n + j]``."""
    n_in, n_out = f.n_in(), f.n_out()
    rows_in = [f.nnz_in(i) for i in range(n_in)]
    rows_out = [f.nnz_out(i) for i in range(n_out)]
    lines = [f"V i{i}[{max(r, 1)}]; " for i, r in enumerate(rows_in)]
    lines += [f"V o{i}[{max(r, 1)}]; " for i, r in enumerate(rows_out)]
    lines.append("const V* in[] = {" + ",".join(f"i{i}" for i in range(n_in)) + "};")
    lines.append("V* out[] = {" + ",".join(f"o{i}" for i in range(n_out)) + "};")
    for i, r in enumerate(rows_in):
        lines.append(f"for (int e = 0; e < {r}; ++e) i{i}[e] = load(arg[{i}] + e * n + j);")
    if repeat is None:
        lines.append(f"{f.name()}_body(in, out);")
    elif repeat[0] == "attempts":
        # Attempts while every lane's way on (output 1) is plain: the carry (input and
        # output 0) taken from each, the first lane to need more stopping its vector.
        _, stop, passes = repeat
        rows = rows_in[0]
        lines.append(
            f"for (int p = 0; p < {passes}; ++p) {{ M running = i0[{stop}] == ZERO; "
            "int any = 0; for (int l = 0; l < W; ++l) any |= running[l] != 0; if (!any) break; "
            f"{f.name()}_body(in, out); M plain = o1[0] == ZERO; "
            f"for (int e = 0; e < {rows}; ++e) i0[e] = SEL(plain, o0[e], i0[e]); "
            "int all = 1; for (int l = 0; l < W; ++l) all &= plain[l] != 0; if (!all) break; }"
        )
        lines.append(f"for (int e = 0; e < {rows}; ++e) o0[e] = i0[e];")
    else:
        _, entry, passes = repeat
        rows = rows_in[0]
        lines.append(
            f"for (int p = 0; p < {passes}; ++p) {{ M done = i0[{entry}] != ZERO; "
            "int all = 1; for (int l = 0; l < W; ++l) all &= done[l] != 0; if (all) break; "
            f"{f.name()}_body(in, out); "
            f"for (int e = 0; e < {rows}; ++e) i0[e] = SEL(done, i0[e], o0[e]); }}"
        )
        lines.append(f"for (int e = 0; e < {rows}; ++e) o0[e] = i0[e];")
    for i, r in enumerate(rows_out):
        lines.append(f"for (int e = 0; e < {r}; ++e) store(res[{i}] + e * n + j, o{i}[e]);")
    body = "\n    ".join(lines)
    return (
        f"void {f.name()}(const double** arg, double** res, long n) {{\n"
        f"  for (long j = 0; j < n; j += W) {{\n    {body}\n  }}\n}}\n"
    )


def _literal(value: float) -> str:
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(float(value))


@dataclass(frozen=True)
class LaneLibrary:
    """A compiled lane library: its functions by name (:class:`LaneFunction`), the
    loaded shared library (for the C of its own that was compiled with them) and its
    file."""

    functions: dict
    library: ctypes.CDLL
    path: Path


def lane_library(functions, repeated=None, appendix: str = "") -> LaneLibrary | None:
    """``functions`` (SX) compiled as lane code on first use into the per-user cache,
    with ``appendix`` (C that calls them) after them; None where this machine cannot
    run lane code. ``repeated``: see :func:`lane_source`."""
    chosen, cc = target(), compiler()
    if chosen is None or cc is None:
        return None
    lanes, prefix, flags = chosen
    source = lane_source(functions, lanes, prefix, repeated) + appendix
    key = hashlib.sha256((source + " ".join(flags + _CFLAGS)).encode()).hexdigest()[:20]
    path = cache_dir() / f"lanes-{key}.so"
    if not path.exists() and not _compile(cc, source, (*_CFLAGS, *flags), path):
        return None
    shapes = {
        f.name(): ([f.nnz_in(i) for i in range(f.n_in())],
                   [f.nnz_out(i) for i in range(f.n_out())])
        for f in functions
    }  # fmt: skip
    return _loaded(path, shapes, lanes)


def recorded_lane_library(recipe: str, make) -> LaneLibrary | None:
    """:func:`lane_library` of ``make()``'s ``(functions, repeated, appendix)``, found
    without calling ``make`` when this package's code has made it before.

    The library itself is keyed by its C, which needs the SX functions built and
    written out: 0.39 s for the batch kernel in every process that simulates (measured;
    ``tmpopt solve --method nsga2`` took 1.8 s in all). A record beside it, keyed by
    ``recipe`` (what ``make`` builds, e.g. the model variant), the source of the
    ``tmpopt`` package, the CasADi version and this machine's target, names the library
    and its functions' shapes; any edit of the package, or another CasADi, makes the
    library anew (and finds it by its C when that did not change).

    Parameters
    ----------
    recipe : str
        What ``make`` builds, as far as its arguments go.
    make : callable
        ``make() -> (functions, repeated, appendix)``, the arguments of
        :func:`lane_library`.
    """
    chosen, cc = target(), compiler()
    if chosen is None or cc is None:
        return None
    text = " ".join([recipe, package_digest(), ca.__version__, cc, repr(chosen), *_CFLAGS])
    record = cache_dir() / f"lanes-made-{hashlib.sha256(text.encode()).hexdigest()[:20]}.json"
    try:
        found = json.loads(record.read_text())
        library = record.with_name(found["library"])
        loaded = None
        if library.exists() and found["lanes"] == chosen[0]:
            loaded = _loaded(library, found["functions"], chosen[0])
        if loaded is not None:
            return loaded
    except (OSError, ValueError, KeyError, TypeError):
        pass  # no record yet, or one not readable (or its library): made again, recorded
    compiled = lane_library(*make())
    if compiled is not None:
        shapes = {name: (f.rows_in, f.rows_out) for name, f in compiled.functions.items()}
        content = {"library": compiled.path.name, "lanes": chosen[0], "functions": shapes}
        atomic_text(record, json.dumps(content))
    return compiled


def _loaded(path: Path, shapes: dict, lanes: int) -> LaneLibrary | None:
    """The lane library at ``path`` with its functions of ``shapes`` (name ->
    ``(rows_in, rows_out)``); None if it cannot be loaded."""
    try:
        loaded = ctypes.CDLL(str(path))
        pointers = ctypes.POINTER(ctypes.c_void_p)
        compiled = {}
        for name, (rows_in, rows_out) in shapes.items():
            entry = getattr(loaded, name)
            entry.argtypes = [pointers, pointers, ctypes.c_long]
            entry.restype = None
            compiled[name] = LaneFunction(name, rows_in, rows_out, entry, lanes)
    except (OSError, AttributeError):
        return None
    return LaneLibrary(compiled, loaded, path)


def _compile(cc: str, source: str, flags, library: Path) -> bool:
    """Compile ``source`` into ``library`` (atomically); False if that failed."""
    with tempfile.TemporaryDirectory() as work:
        path = Path(work) / "lanes.c"
        path.write_text(source)
        return compile_library(cc, flags, path, library, ("-lmvec", "-lm"))
