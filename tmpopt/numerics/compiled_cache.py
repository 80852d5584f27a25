"""CasADi functions compiled to C once and kept in a per-user cache.

CasADi evaluates an SX function in its virtual machine; the same function compiled to C
runs two to three times faster, which matters for the integrator's step, called
thousands of times a jump. :func:`native` generates the C code, compiles it with the
system's C compiler (``$CC``, else ``cc``) into ``$TMPOPT_CACHE_DIR`` (default
``~/.cache/tmpopt``, or ``$XDG_CACHE_HOME/tmpopt``), keyed by a hash of the code and the
CasADi version, and loads it back; the first run of a process pays a fraction of a
second per function, later runs and processes none. Without a compiler, or when the
compilation fails, the function is used as it is: the same numbers, only slower (the C
code is compiled without floating-point contraction, so it computes what the virtual
machine computes). ``TMPOPT_NO_COMPILE=1`` switches compilation off.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

#: C compiler flags: optimised, position independent, no fused multiply-add contraction
#: (so that the compiled code's rounding is the virtual machine's).
CFLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off")
#: The same at -O1 for a function compiled with its derivatives: its code is five times
#: larger, and -O1 compiles it in 0.37 s instead of 0.55 s at the same speed (measured on
#: a fit's Runge-Kutta step: 2.5 and 2.7 us a forward-over-adjoint call). The simulator's
#: steppers stay at -O2 (4-6 % faster there).
CFLAGS_DERIVATIVES = ("-O1", *CFLAGS[1:])


def cache_dir() -> Path:
    """Where compiled functions are kept."""
    if os.environ.get("TMPOPT_CACHE_DIR"):
        return Path(os.environ["TMPOPT_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "tmpopt"


@functools.lru_cache(maxsize=1)
def package_digest() -> str:
    """A hash of the ``tmpopt`` package's own code (every ``.py`` and ``.c`` file in it,
    by path and content): what a cached artefact made by the package's code depends on
    besides its arguments and CasADi. Read once per process (4 ms, measured)."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".c")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def atomic_text(path: Path, text: str) -> None:
    """Write ``text`` to the cache file ``path`` through a temporary sibling, so that a
    reader never sees half of it; a cache that cannot be written is left as it is."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial.write_text(text)
        os.replace(partial, path)
    except OSError:
        partial.unlink(missing_ok=True)


@functools.lru_cache(maxsize=1)
def compiler() -> str | None:
    """The C compiler to use, or None (compilation off or none installed)."""
    if os.environ.get("TMPOPT_NO_COMPILE", "").strip() not in ("", "0"):
        return None
    return shutil.which(os.environ.get("CC", "cc"))


def _with_derivatives(function: ca.Function) -> list[ca.Function]:
    """``function`` and the derivatives an exact Hessian of an MX graph calling it asks for.

    CasADi looks them up in the compiled function's library by name (``fwd1_F``,
    ``adj1_F``, ``fwd1_adj1_F``) and calls the one-direction ones once per direction;
    without them a compiled function cannot be differentiated. More directions per call
    were tried: with 1-64 the code of a fit's Runge-Kutta step did not compile in 5 min.
    """
    adjoint = function.reverse(1)
    return [function, function.forward(1), adjoint, adjoint.forward(1)]


def native(function: ca.Function, derivatives: bool = False) -> ca.Function:
    """``function`` compiled to C (from the cache when it is there), or itself.

    Parameters
    ----------
    function : casadi.Function
        An SX function.
    derivatives : bool
        Compile its first and second derivatives too (forward, adjoint and
        forward-over-adjoint, one direction each), so that an NLP calling it has
        compiled gradients, Jacobians and exact Hessians.

    Returns
    -------
    casadi.Function
        The same function: a loaded shared library, or the original when no compiler is
        available or compiling failed.
    """
    return native_all([function], derivatives)[0]


def native_all(functions, derivatives: bool = False, flags=None) -> list[ca.Function]:
    """:func:`native` of several functions, the ones not in the cache compiled at the same
    time (one compiler process each: the simulator's six functions were ready in 3.0 s
    instead of 4.1 s one after another, on two cores, measured). ``flags`` replaces the
    default compiler flags (:data:`CFLAGS`, or :data:`CFLAGS_DERIVATIVES` with the
    derivatives)."""
    cc = compiler()
    if cc is None:
        return list(functions)
    if flags is None:
        flags = CFLAGS_DERIVATIVES if derivatives else CFLAGS
    with tempfile.TemporaryDirectory() as work:
        targets, running = [], []
        for function in functions:
            target = cache_dir() / f"{function.name()}-{_key(function, derivatives, flags)}.so"
            targets.append(target)
            if not target.exists():
                source = _generate(function, derivatives, Path(work))
                running.append((*_start_compiling(cc, flags, source, target), target))
        for process, partial, target in running:
            _finish_compiling(process, partial, target)
    return [_load(f, target) for f, target in zip(functions, targets, strict=True)]


def _key(function: ca.Function, derivatives: bool, flags) -> str:
    """The cache key of a compiled function: a hash of its serialised expression graph, the
    CasADi version, the flags and whether its derivatives are compiled with it. (Hashing
    the generated C instead cost every process 24 ms of code generation for the design
    NLP's six pointwise functions, measured, compiled or not.)"""
    text = function.serialize() + ca.__version__ + " ".join(flags) + str(derivatives)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _generate(function: ca.Function, derivatives: bool, work: Path) -> Path:
    """Write ``function``'s C code (with its derivatives) into ``work``; returns the file."""
    source = work / f"{function.name()}.c"
    generator = ca.CodeGenerator(source.name, {"with_header": False})
    for part in _with_derivatives(function) if derivatives else [function]:
        generator.add(part)
    generator.generate(str(work) + os.sep)
    return source


def compile_library(cc: str, flags, source: Path, target: Path, libraries=("-lm",)) -> bool:
    """Compile the C file ``source`` into the shared library ``target``, atomically (a
    failed or stopped compilation leaves nothing there); whether ``target`` exists now."""
    _finish_compiling(*_start_compiling(cc, flags, source, target, libraries), target)
    return target.exists()


def _start_compiling(cc: str, flags, source: Path, target: Path, libraries=("-lm",)):
    """``(process, partial)``: a compiler process writing ``target``'s temporary file
    ``partial`` (None as the process if it cannot start), linked with ``libraries``."""
    partial = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        command = [cc, *flags, str(source), "-o", str(partial), *libraries]
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None, partial
    return process, partial


def _finish_compiling(process, partial: Path, target: Path) -> None:
    """Wait for ``process`` (at most 300 s) and move its library ``partial`` into place;
    a failed or stopped compilation leaves nothing behind in the cache."""
    if process is None:
        return
    try:
        if process.wait(timeout=300) == 0:
            os.replace(partial, target)  # another process may race us: same file
    except (OSError, subprocess.SubprocessError):
        process.kill()
        process.wait()
    finally:
        partial.unlink(missing_ok=True)  # a compiler's partial output, never loaded


def _load(function: ca.Function, target: Path) -> ca.Function:
    """The compiled ``function`` from ``target``, or ``function`` itself if it is not there."""
    if not target.exists():
        return function
    try:
        return ca.external(function.name(), str(target))
    except RuntimeError:
        return function
