r"""SymPy → numba: compiled kernels for a :class:`~dynsys.core.model.Model`, cached on disk.

Every model compiles to the same four C-callable kernels with fixed signatures,

.. code-block:: text

    rhs (t, y[::1], p[::1], out[::1])       out = f(t, y; p)
    jac (t, y[::1], p[::1], out[:, ::1])    out = ∂f/∂y
    dfdp(t, y[::1], p[::1], out[:, ::1])    out = ∂f/∂p
    obs (t, y[::1], p[::1], out[::1])       out = observables(t, y; p)

Because the signatures are the same for every model, the integrators and
analyses that receive them as first-class functions
(:data:`RHS_TYPE`, :data:`MAT_TYPE`) are compiled **once** for all models and
cached by numba; only the few-line kernels themselves are generated per model.
Parameters are an argument, so changing them never recompiles.

One exception, for speed: every module also holds ``rk4_step``, one classical RK4 step of
its ``rhs`` written out straight-line (:func:`_step_source`: the stages in registers, the
arithmetic of the shared RK4 step to the last bit), declares its dimension (``_DIM = n``),
and ends with a fixed template (``_TEMPLATE``, the same text for every model) holding an RK4
loop and a Benettin/QR Lyapunov loop by RK4 that inline that step; they are compiled lazily,
on the first RK4 spectrum of the model, and cached by numba beside the module.

The generated source (common-subexpression eliminated) is written to
``$DYNSYS_CACHE_DIR`` (default ``~/.cache/dynsys/kernels``) under a name keyed by
a hash of the expressions; numba's own cache beside it means that a second
process neither regenerates nor recompiles.

No user text reaches the generated code: it is printed from the expressions alone,
with states, parameters and common subexpressions renamed ``_y0, _p0, _c0, ...``
(model names and descriptions are not written, not even in comments).  Before a
module is written, and before a cached one is executed, its source is checked
against a whitelist of the fixed layout (:func:`verify_kernel_source`); anything
else — a poisoned cache file, say — raises :class:`UnsafeKernelError` and is not run.
A cached module is read only as a regular file of at most
:data:`~dynsys.core.limits.MAX_KERNEL_MODULE_BYTES`, opened without blocking
(:func:`~dynsys.core.safe_read.read_regular_file`), from a cache directory that is the
user's own and not writable by others (:func:`cache_dir`).  numba's cache files beside the
modules are not checked: the directory is trusted like the code (``docs/security.md``).
"""

from __future__ import annotations

import ast
import hashlib
import math
import os
import re
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, NamedTuple

import numba
import numpy as np
import sympy as sp
from numba import types
from sympy.printing.pycode import PythonCodePrinter

from dynsys.core import limits
from dynsys.core.model import ModelError
from dynsys.core.outputs import remove_dead, write_atomic
from dynsys.core.progress import compile_notice
from dynsys.core.safe_read import read_regular_file
from dynsys.core.tape import build_tape, check_tape

if TYPE_CHECKING:
    from dynsys.core.model import Model

__all__ = [
    "CODEGEN_VERSION",
    "CompiledModel",
    "MAT_SIG",
    "MAT_TYPE",
    "RHS_SIG",
    "RHS_TYPE",
    "RUNTIME_TANGENT_MIN_DIM",
    "UnsafeKernelError",
    "build_count",
    "cache_dir",
    "compile_model",
    "load_generated_module",
    "verify_kernel_source",
]

#: Bump when the generated code changes, to invalidate disk caches.
CODEGEN_VERSION = "7"

RHS_SIG = types.void(types.float64, types.float64[::1], types.float64[::1], types.float64[::1])
MAT_SIG = types.void(types.float64, types.float64[::1], types.float64[::1], types.float64[:, ::1])
#: numba types of the kernels, for signatures of functions that take them.
RHS_TYPE = types.FunctionType(RHS_SIG)
MAT_TYPE = types.FunctionType(MAT_SIG)

_lock = threading.Lock()
_loaded: dict[str, CompiledModel] = {}
_builds = 0


def build_count() -> int:
    """Number of kernel modules built or loaded in this process (for tests and diagnostics)."""
    return _builds


def cache_dir() -> Path:
    """Directory holding generated kernel sources and numba's cache of them.

    ``$DYNSYS_CACHE_DIR/kernels``, else ``$XDG_CACHE_HOME/dynsys/kernels`` (by default
    ``~/.cache/dynsys/kernels``); created private (mode 0700) if absent.

    Raises
    ------
    UnsafeKernelError
        If the directory (a symbolic link to one is followed) is not owned by the current
        user or is writable by group or others: the code loaded from it would be theirs.
    """
    root = os.environ.get("DYNSYS_CACHE_DIR")
    if root:
        path = Path(root)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        path = Path(base) / "dynsys"
    path = path / "kernels"
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    if hasattr(os, "geteuid"):  # POSIX owners and modes
        info = path.stat()
        if info.st_uid != os.geteuid() or info.st_mode & 0o022:
            who = (f"owned by uid {info.st_uid}, not by you (uid {os.geteuid()})"
                   if info.st_uid != os.geteuid()
                   else f"writable by group or others (mode {info.st_mode & 0o7777:o})")
            raise UnsafeKernelError(
                f"refusing to use the kernel cache {path}: it is {who}, and whoever can write "
                "there can run code as you; make it yours and private (chmod 700) or set "
                "DYNSYS_CACHE_DIR to a private directory")
    return path


class UnsafeKernelError(ValueError):
    """A kernel module, or the cache directory holding it, is not trusted; nothing from it
    was executed."""


#: The names a kernel may use besides its arguments: locals ``_c0 _y0 _p0 ...``,
#: ``math`` functions and constants, and three builtins.
_LOCAL = re.compile(r"_[cyp][0-9]+")
#: ... and in the RK4 step: stage locals ``_k<s>_<i>`` (slopes), ``_a<s>_<i>`` (stage states),
#: ``_c<s>_<k>`` (the rhs's subexpressions at stage s), stage times and step fractions.
_STEP_LOCAL = re.compile(r"_[cyp][0-9]+|_[cak][0-3]_[0-9]+|_t[13]|_h[26]")
_MATH = frozenset({
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "exp",
    "log", "sqrt", "copysign", "pi", "e", "inf", "nan",
})
_BUILTINS = frozenset({"abs", "min", "max"})
_KERNELS = ("rhs", "jac", "dfdp", "obs", "jsp")
#: smallest dimension whose tangent dynamics (Lyapunov spectra, Poincaré-map Jacobians) runs on
#: the run-time kernel :attr:`CompiledModel.tangent` (``k`` vectors, J applied from its
#: structural non-zeros) instead of a generated variational system of ``n + n^2 + 1``
#: equations, whose code and compile time grow as ``n^3``.  Measured on Lorenz-96, full
#: spectrum, T = 200, RK4, warm: the generated system with its fused straight-line loops is
#: faster up to n = 6 (Lorenz, T = 1000: 7.3 vs 49 ms; n = 4: 4.6 vs 26 ms; n = 6: 9.3 vs
#: 47 ms), the run-time kernel above, where the generated system ran in the generic loop
#: (n = 7: 38 vs 138 ms; n = 10: 64 vs 253 ms), and it compiles in a fraction of the time.
RUNTIME_TANGENT_MIN_DIM = 7
#: largest state dimension whose module carries a straight-line ``rk4_step`` (larger ones get
#: ``pass``: its text grows as 4 n lines and only the fused Lyapunov loops of flows of at most
#: :data:`dynsys.analysis.lyapunov.spectrum._FUSED_MAX_DIM` = 6 states and of their variational
#: systems
#: use it)
STRAIGHT_LINE_MAX_DIM = 6 + 6 * 6 + 1  # a flow of 6 states with its variational system
#: largest kernel (statements after common-subexpression elimination) written out
#: straight-line; a model of more than :data:`STRAIGHT_LINE_MAX_DIM` states with a larger one
#: runs every kernel on a tape (:mod:`dynsys.core.tape`), whose compile time does not depend on
#: the model's size.  Smaller models (and the variational systems of flows of up to 6 states,
#: which the fused Lyapunov loops need straight-line) are always written out.
#: Straight-line compile time grows faster than linearly (Lorenz-96 right-hand sides: 250
#: statements 44 s, 500 statements 138 s), see ``benchmarks/bench_scale.py``
STRAIGHT_LINE_MAX_STATEMENTS = 200
#: largest ``_DIM`` a module may declare: a variational system of limits.MAX_STATES states
_MAX_DIM = limits.MAX_STATES * (limits.MAX_STATES + 1) + 1
_IMPORTS = ("import math\n\nfrom numba import cfunc\n\n"
            "from dynsys.core.compile import MAT_SIG, RHS_SIG\n")
_EXPR_NODES = (
    ast.BinOp, ast.UnaryOp, ast.IfExp, ast.Compare, ast.Load, ast.Add, ast.Sub, ast.Mult,
    ast.Div, ast.Pow, ast.USub, ast.UAdd, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE,
)


def _dumps(source: str) -> list[str]:
    return [ast.dump(node) for node in ast.parse(source).body]


#: The fixed template appended to every generated module, the same text for every model (no
#: text of the model is in it): a Benettin/QR Lyapunov loop by RK4 that calls the module's own
#: ``rhs`` as a plain ``njit`` function (inlined; the loop is compiled lazily, on its first
#: call, and cached by numba beside the module).  :func:`verify_kernel_source` requires it
#: statement for statement (AST dump).
_TEMPLATE = r'''# ---- the fixed template dynsys.core.compile._TEMPLATE (no text of the model) ----
import numpy as np
from numba import njit

from dynsys.core.linalg import _renormalise
from dynsys.integration.steps import SUCCESS, _fixed_steps, check_state

_rk4_step_inline = njit(error_model='numpy', nogil=True, _nrt=False)(rk4_step)
# n of variational equations with accumulator, whose state is [y (n), Q (n * n), s]
_N_BASE = (math.isqrt(4 * _DIM - 3) - 1) // 2


@njit(error_model='numpy', nogil=True, _nrt=False, inline='always')
def _step(f, data, t, h, y, p):
    _rk4_step_inline(t, h, y, p, y)


@njit(cache=True, error_model='numpy', nogil=True, _nrt=False)
def rk4_run(t, t_end, y, p, dt, ctl, max_steps):
    """RK4 of this module's equations in place from t to t_end, unchecked (ctl[2] the
    evaluations, ctl[4] the time reached), as the generic transient of the Lyapunov kernel;
    True if t_end was reached with a finite state."""
    if y.size != _DIM or ctl.size < 6:
        return False
    for i in range(6):
        ctl[i] = 0.0
    if not _fixed_steps(_step, 0, 0, t, t_end, y, p, dt, ctl, max_steps):
        return False
    return check_state(y, math.inf) == SUCCESS


@njit(cache=True, error_model='numpy', nogil=True, _nrt=False)
def lyapunov_rk4(t, y0, p, n_int, renorm, dt, max_steps, stride, cum, total, y_end, info_i,
                 info_f, Y, log_r, ctl):
    """Benettin/QR spectrum by RK4 from (t, y0), this module being the variational equations
    with accumulator (dimension _DIM = n + n * n + 1), its straight-line rk4_step inlined.

    Returns False, the outputs then unusable, where the generic kernel would stop early."""
    n = _N_BASE
    if (n + n * n + 1 != _DIM or y0.size != n or Y.size != _DIM or total.size != n
            or y_end.size != n or log_r.size != n or cum.shape[1] != n or ctl.size < 6):
        return False
    for i in range(n):
        total[i] = 0.0
    for i in range(_DIM):
        Y[i] = 0.0
    for i in range(n):
        Y[i] = y0[i]
        Y[n + i * n + i] = 1.0
    for i in range(6):
        ctl[i] = 0.0
    t_start = t
    acc = 0.0
    j = 0
    while j < n_int:
        if not _fixed_steps(_step, 0, 0, t, t_start + (j + 1) * renorm, Y, p, dt, ctl,
                            max_steps):
            return False
        if check_state(Y, math.inf) != SUCCESS:
            return False
        t = ctl[4]
        acc += Y[_DIM - 1]
        Y[_DIM - 1] = 0.0
        j += 1
        _renormalise(Y, n, n, j, stride, log_r, total, cum)
    for i in range(n):
        y_end[i] = Y[i]
    info_i[0] = SUCCESS
    info_i[1] = int(ctl[2])
    info_f[0] = acc
    info_f[1] = t - t_start
    return True


# the structural non-zeros of the Jacobian, in the order jsp writes them
_ROWS = np.array(_JAC_ROWS, dtype=np.int64)
_COLS = np.array(_JAC_COLS, dtype=np.int64)
_DIAG = np.flatnonzero(_ROWS == _COLS)


@njit(error_model='numpy', nogil=True, _nrt=False)
def _jacobian_times(vals, Y, out, n, k):
    """out[n:n + n k] = J Q for Q = Y[n:n + n k] (n x k, row-major), J given by its structural
    non-zeros vals (the order of _ROWS, _COLS)."""
    for i in range(n, n + n * k):
        out[i] = 0.0
    for e in range(_ROWS.size):
        v = vals[e]
        r = n + _ROWS[e] * k
        c = n + _COLS[e] * k
        for j in range(k):
            out[r + j] += v * Y[c + j]


def tangent(t, Y, p, out):
    """The tangent dynamics with k vectors at run time, Y = [y (n), Q (n x k, row-major), s?]:
    out = [f(t, y), J(t, y) Q, tr J(t, y)], J applied from its structural non-zeros (the
    accumulator s present when Y.size - n is n k + 1).  Compiled on first use, in each process
    (it calls the kernels through their pointers, which numba does not cache; a fraction of a
    second whatever the model's size)."""
    n = _DIM
    m = Y.size - n
    k = m // n if n > 1 else 1
    rhs(t, Y, p, out)
    vals = np.empty(_ROWS.size)
    jsp(t, Y, p, vals)
    _jacobian_times(vals, Y, out, n, k)
    if m > n * k:
        acc = 0.0
        for e in _DIAG:
            acc += vals[e]
        out[n + n * k] = acc


def sensitivity(t, Y, p, out):
    """The tangent dynamics with a parameter direction, Y = [y (n), Q (n x k, row-major)] and
    p = [p (m), e (m)]: out = [f(t, y; p), J Q + (f_p e) u_k^T], i.e. every column of Q obeys
    Q' = J Q and the last one is forced by the derivative of f along the parameter direction
    e, w' = J w + f_p e.  Compiled on first use, in each process, like tangent."""
    n = _DIM
    k = (Y.size - n) // n
    m = p.size // 2
    rhs(t, Y, p, out)
    vals = np.empty(_ROWS.size)
    jsp(t, Y, p, vals)
    _jacobian_times(vals, Y, out, n, k)
    fp = np.empty((n, m))
    dfdp(t, Y, p, fp)
    for i in range(n):
        acc = 0.0
        for j in range(m):
            acc += fp[i, j] * p[m + j]
        out[n + i * k + k - 1] += acc
'''


#: The kernels of a large model (the module then holds ``_TAPES`` instead of straight-line
#: kernels): each runs its tape (:func:`dynsys.core.tape.run_tape`) from constant arrays; the
#: same text for every model.  ``rk4_step`` is a stub: the fused loops serve small flows only.
_TAPE_TEMPLATE = r'''# ---- the fixed tape kernels, dynsys.core.compile._TAPE_TEMPLATE ----
import numpy as np

from dynsys.core.tape import tape_kernel

# the one compiled tape interpreter of dynsys (dynsys.core.tape, cached on disk), called through
# its pointer by kernels compiled in each process
_run = tape_kernel()


def _tape_arrays(tape):
    op, a, b, dst, consts, sizes = tape
    return (np.array(op, dtype=np.int64), np.array(a, dtype=np.int64),
            np.array(b, dtype=np.int64), np.array(dst, dtype=np.int64),
            np.array(consts, dtype=np.float64), sizes[0])


_R0, _R1, _R2, _R3, _R4, _R5 = _tape_arrays(_TAPES[0])
_J0, _J1, _J2, _J3, _J4, _J5 = _tape_arrays(_TAPES[1])
_F0, _F1, _F2, _F3, _F4, _F5 = _tape_arrays(_TAPES[2])
_O0, _O1, _O2, _O3, _O4, _O5 = _tape_arrays(_TAPES[3])
_S0, _S1, _S2, _S3, _S4, _S5 = _tape_arrays(_TAPES[4])


@cfunc(RHS_SIG, error_model='numpy')
def rhs(t, y, p, out):
    _run(_R0, _R1, _R2, _R3, _R4, _R5, t, y, p, out)


@cfunc(MAT_SIG, error_model='numpy')
def jac(t, y, p, out):
    out[:, :] = 0.0
    _run(_J0, _J1, _J2, _J3, _J4, _J5, t, y, p, out.reshape(out.size))


@cfunc(MAT_SIG, error_model='numpy')
def dfdp(t, y, p, out):
    out[:, :] = 0.0
    _run(_F0, _F1, _F2, _F3, _F4, _F5, t, y, p, out.reshape(out.size))


@cfunc(RHS_SIG, error_model='numpy')
def obs(t, y, p, out):
    _run(_O0, _O1, _O2, _O3, _O4, _O5, t, y, p, out)


@cfunc(RHS_SIG, error_model='numpy')
def jsp(t, y, p, out):
    _run(_S0, _S1, _S2, _S3, _S4, _S5, t, y, p, out)


def rk4_step(t, h, y, p, out):
    pass
'''

_HEAD = _dumps(_IMPORTS)
_TAIL = _dumps(_TEMPLATE)
_TAPE_TAIL = _dumps(_TAPE_TEMPLATE) + _TAIL
_TEMPLATE_HASH = hashlib.sha256((_TAPE_TEMPLATE + _TEMPLATE).encode()).hexdigest()
_DECORATORS = {
    ast.dump(ast.parse(f"cfunc({sig}, cache=True, error_model='numpy')", mode="eval").body)
    for sig in ("RHS_SIG", "MAT_SIG")
}
_ARGS = ast.dump(ast.parse("def f(t, y, p, out): pass").body[0].args)
_STEP_ARGS = ast.dump(ast.parse("def f(t, h, y, p, out): pass").body[0].args)


def _verify_value(value: ast.expr, local: re.Pattern = _LOCAL,
                  args: frozenset[str] = frozenset({"t", "y", "p"})) -> None:
    """Raise ``ValueError`` unless ``value`` is arithmetic on the allowed names: ``args``,
    the ``local`` names, ``math`` and the builtins."""
    for node in ast.walk(value):
        if isinstance(node, _EXPR_NODES):
            ok = True
        elif isinstance(node, ast.Constant):
            ok = type(node.value) in (int, float)
        elif isinstance(node, ast.Name):
            ok = isinstance(node.ctx, ast.Load) and (
                node.id in {*args, "math", *_BUILTINS} or local.fullmatch(node.id))
        elif isinstance(node, ast.Attribute):
            ok = (isinstance(node.value, ast.Name) and node.value.id == "math"
                  and node.attr in _MATH and isinstance(node.ctx, ast.Load))
        elif isinstance(node, ast.Call):
            ok = not node.keywords and (
                isinstance(node.func, ast.Attribute)
                or (isinstance(node.func, ast.Name) and node.func.id in _BUILTINS))
        elif isinstance(node, ast.Subscript):
            ok = (isinstance(node.value, ast.Name) and node.value.id in ("y", "p")
                  and isinstance(node.slice, ast.Constant) and type(node.slice.value) is int)
        else:
            ok = False
        if not ok:
            raise ValueError(f"{type(node).__name__} {ast.unparse(node)[:80]!r} not allowed")


def _verify_target(target: ast.expr, local: re.Pattern = _LOCAL) -> None:
    """Raise ``ValueError`` unless ``target`` is a ``local`` name or an element of ``out``."""
    if isinstance(target, ast.Name) and local.fullmatch(target.id):
        return
    if isinstance(target, ast.Subscript) and ast.dump(target.value) == ast.dump(
            ast.Name("out", ast.Load())):
        index = target.slice.elts if isinstance(target.slice, ast.Tuple) else [target.slice]
        if all((isinstance(i, ast.Constant) and type(i.value) is int)
               or ast.dump(i) == ast.dump(ast.Slice()) for i in index):
            return
    raise ValueError(f"assignment to {ast.unparse(target)[:80]!r} not allowed")


def _dimension(stmt: ast.stmt) -> int | None:
    """The dimension of ``_DIM = <int>`` (1 to :data:`_MAX_DIM`), else None."""
    if (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1
            and isinstance(stmt.targets[0], ast.Name) and stmt.targets[0].id == "_DIM"
            and isinstance(stmt.value, ast.Constant) and type(stmt.value.value) is int
            and 1 <= stmt.value.value <= _MAX_DIM):
        return stmt.value.value
    return None


def _int_tuple(stmt: ast.stmt, name: str, dim: int) -> bool:
    """Whether ``stmt`` is ``name = (<int in [0, dim)>, ...)``."""
    return (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1
            and isinstance(stmt.targets[0], ast.Name) and stmt.targets[0].id == name
            and isinstance(stmt.value, ast.Tuple)
            and all(isinstance(e, ast.Constant) and type(e.value) is int and 0 <= e.value < dim
                    for e in stmt.value.elts))


def _verify_pattern(rest: list[ast.stmt]) -> None:
    """Raise ``ValueError`` unless ``rest`` starts with ``_DIM = n``, ``_JAC_ROWS = (...)``,
    ``_JAC_COLS = (...)``: index tuples of one length, entries in ``[0, n)``."""
    if not rest or _dimension(rest[0]) is None:
        raise ValueError("the kernels must be followed by '_DIM = <dimension>'")
    dim = rest[0].value.value
    if not (len(rest) >= 3 and _int_tuple(rest[1], "_JAC_ROWS", dim)
            and _int_tuple(rest[2], "_JAC_COLS", dim)
            and len(rest[1].value.elts) == len(rest[2].value.elts)):
        raise ValueError("'_DIM' must be followed by the Jacobian's pattern '_JAC_ROWS = "
                         "(<indices>)' and '_JAC_COLS = (<indices>)' of one length")


def _numeric_literal(node: ast.expr) -> bool:
    """Whether ``node`` is nested tuples of int and float literals (signed)."""
    for sub in ast.walk(node):
        if isinstance(sub, ast.Tuple | ast.Load | ast.USub):
            continue
        if isinstance(sub, ast.UnaryOp):
            if not (isinstance(sub.op, ast.USub) and isinstance(sub.operand, ast.Constant)):
                return False
            continue
        if not (isinstance(sub, ast.Constant) and type(sub.value) in (int, float)):
            return False
    return True


def verify_kernel_source(source: str) -> None:
    """Check that ``source`` has exactly the layout of a generated kernel module.

    Allowed: a docstring; ``import math``, ``from numba import cfunc``, ``from
    dynsys.core.compile import MAT_SIG, RHS_SIG``; then the functions ``rhs, jac, dfdp,
    obs, jsp``, each ``@cfunc(RHS_SIG|MAT_SIG, cache=True, error_model='numpy')`` with the
    arguments ``(t, y, p, out)``, whose statements are ``pass`` or assignments to
    ``_c<k>``, ``_y<k>``, ``_p<k>`` or ``out[...]`` of arithmetic (``+ - * / **``,
    comparisons and conditional expressions) on numbers, ``t``, the locals,
    ``y[<k>]``, ``p[<k>]``, ``math.<function or constant>`` and ``abs``/``min``/``max``;
    then the undecorated ``rk4_step(t, h, y, p, out)`` of the same statements, with ``h``
    and the stage locals ``_k<s>_<i>``, ``_a<s>_<i>``, ``_c<s>_<k>``, ``_t1``, ``_t3``,
    ``_h2``, ``_h6`` besides (or ``pass``); then ``_DIM = <the state dimension>`` (an integer
    literal, 1 to ``_MAX_DIM``); then the Jacobian's sparsity pattern ``_JAC_ROWS = (...)``,
    ``_JAC_COLS = (...)`` (tuples of one length of integers in ``[0, _DIM)``); then the fixed
    template ``_TEMPLATE`` of this module, statement for statement (compared as AST dumps, so
    only comments and layout may differ).

    Or, for a large model, the tape layout: after the imports ``_DIM``, the pattern,
    ``_TAPES = <nested tuples of numbers>``, then ``_TAPE_TEMPLATE`` and ``_TEMPLATE``
    statement for statement.  The tapes' indices are checked against the model's sizes by
    :func:`compile_model` (:func:`dynsys.core.tape.check_tape`) before any kernel runs.

    Raises
    ------
    UnsafeKernelError
        Naming the first construct outside this whitelist.
    """
    try:
        tree = ast.parse(source)
        body = tree.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                and isinstance(body[0].value.value, str):
            body = body[1:]
        if [ast.dump(node) for node in body[:len(_HEAD)]] != _HEAD:
            raise ValueError("the module must start with the three fixed imports")
        if len(body) > len(_HEAD) and _dimension(body[len(_HEAD)]) is not None:
            # the tape layout: _DIM, the pattern, _TAPES, the fixed tape kernels, the template
            rest = body[len(_HEAD):]
            _verify_pattern(rest)
            if not (len(rest) > 3 and isinstance(rest[3], ast.Assign)
                    and len(rest[3].targets) == 1 and isinstance(rest[3].targets[0], ast.Name)
                    and rest[3].targets[0].id == "_TAPES" and _numeric_literal(rest[3].value)):
                raise ValueError("the pattern must be followed by '_TAPES = (<numbers>)'")
            if [ast.dump(node) for node in rest[4:]] != _TAPE_TAIL:
                raise ValueError("the module must end with the fixed tape kernels and "
                                 "template, unchanged")
            return
        kernels = body[len(_HEAD):len(_HEAD) + len(_KERNELS) + 1]
        rest = body[len(_HEAD) + len(_KERNELS) + 1:]
        if not rest or _dimension(rest[0]) is None:
            raise ValueError("the kernels must be followed by '_DIM = <dimension>'")
        _verify_pattern(rest)
        rest = rest[2:]
        if [ast.dump(node) for node in rest[1:]] != _TAIL:
            raise ValueError("the module must end with the fixed template, unchanged")
        if [getattr(f, "name", None) for f in kernels] != [*_KERNELS, "rk4_step"]:
            raise ValueError(f"the module must define exactly the functions {_KERNELS} and "
                             "rk4_step")
        for f in kernels:
            step = f.name == "rk4_step"
            if not (isinstance(f, ast.FunctionDef) and f.returns is None and (
                    (not step and len(f.decorator_list) == 1
                     and ast.dump(f.decorator_list[0]) in _DECORATORS
                     and ast.dump(f.args) == _ARGS)
                    or (step and not f.decorator_list and ast.dump(f.args) == _STEP_ARGS))):
                raise ValueError(f"function {f.name!r} has a wrong signature or decorator")
            local, args = ((_STEP_LOCAL, frozenset({"t", "h", "y", "p"})) if step
                           else (_LOCAL, frozenset({"t", "y", "p"})))
            for stmt in f.body:
                if isinstance(stmt, ast.Pass):
                    continue
                if not (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1):
                    raise ValueError(f"statement {ast.unparse(stmt)[:80]!r} not allowed")
                _verify_target(stmt.targets[0], local)
                _verify_value(stmt.value, local, args)
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        raise UnsafeKernelError(f"not a dynsys kernel module: {exc}") from None


class _KernelPrinter(PythonCodePrinter):
    """Python printer tuned for numba: small integer powers become products.

    It prints only the renamed symbols ``t, _y0, _p0, _c0, ...`` and raises
    :class:`~dynsys.core.model.ModelError` for anything it cannot print (never a comment).
    """

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        if expr.name != "t" and not _LOCAL.fullmatch(expr.name):
            raise ModelError(f"cannot compile the symbol {expr.name[:80]!r} into a kernel")
        return expr.name

    def _print_not_supported(self, expr: sp.Basic) -> str:
        raise ModelError(f"cannot compile {type(expr).__name__} ({sp.sstr(expr)[:80]}) into a "
                         "kernel")

    def _print_Integer(self, expr: sp.Integer) -> str:
        # Integers beyond 2**53 (up to 10**30 in a model file) would overflow numba's int64
        # literals; the kernels compute in double precision anyway.
        return str(expr.p) if abs(expr.p) < 2**53 else repr(float(expr.p))

    def _print_Rational(self, expr: sp.Rational) -> str:
        if max(abs(expr.p), expr.q) < 2**53:
            return super()._print_Rational(expr)
        return repr(float(expr))

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
            b = self.parenthesize(base, 100)
            prod = "*".join([b] * abs(int(exp)))
            return f"({prod})" if exp > 0 else f"(1.0/({prod}))"
        if exp == -1:
            return f"(1.0/{self.parenthesize(base, 100)})"
        if exp == sp.Rational(1, 2):
            return f"math.sqrt({self._print(base)})"
        if exp == -sp.Rational(1, 2):
            return f"(1.0/math.sqrt({self._print(base)}))"
        return super()._print_Pow(expr, rational=rational)


class _Kernel(NamedTuple):
    """One kernel's expressions after common-subexpression elimination (symbols renamed)."""

    name: str
    sig: str
    shape: tuple[int, ...]
    reps: list[tuple[sp.Symbol, sp.Expr]]
    outputs: list[tuple[int, sp.Expr]]  # (flat index, reduced expression), non-zero only

    @property
    def statements(self) -> int:
        return len(self.reps) + len(self.outputs)


def _eliminate(name: str, sig: str, items: list[tuple[int, sp.Expr]], shape: tuple[int, ...],
               subs: dict[sp.Symbol, sp.Symbol]) -> _Kernel:
    """The kernel ``name`` writing ``out[index] = expr`` for the ``(flat index, expr)`` items,
    common subexpressions eliminated (entries not listed or zero are 0)."""
    nonzero = [(k, e.xreplace(subs)) for k, e in items]
    nonzero = [(k, e) for k, e in nonzero if e != 0]
    reps, reduced = sp.cse([e for _, e in nonzero], symbols=sp.numbered_symbols("_c"))
    return _Kernel(name, sig, shape, reps, [(k, e) for (k, _), e in zip(nonzero, reduced)])


def _function_source(kernel: _Kernel, unpack: list[str]) -> str:
    """The straight-line source of ``kernel``: its subexpressions and outputs, one statement
    each, after zeroing an output it does not fill."""
    printer = _KernelPrinter({"fully_qualified_modules": True, "standard": "python3",
                              "strict": True})
    name, shape = kernel.name, kernel.shape
    lines = [f"@cfunc({kernel.sig}, cache=True, error_model='numpy')",
             f"def {name}(t, y, p, out):"]
    body = []
    if len(kernel.outputs) < math.prod(shape):
        body.append("out[:, :] = 0.0" if len(shape) == 2 else "out[:] = 0.0")
    for sym, val in kernel.reps:
        body.append(f"{sym} = {printer.doprint(val)}")
    for k, val in kernel.outputs:
        idx = f"{k}" if len(shape) == 1 else f"{k // shape[1]}, {k % shape[1]}"
        body.append(f"out[{idx}] = {printer.doprint(val)}")
    used = set(re.findall(r"\b_[yp]\d+\b", "\n".join(body)))
    body = [u for u in unpack if u.split(" = ")[0] in used] + body
    lines += ["    " + b for b in (body or ["pass"])]
    return "\n".join(lines) + "\n"


def _dense_source(jsp: str, rows: list[int], cols: list[int], n: int) -> str:
    """The dense Jacobian ``jac`` printed from the sparse one ``jsp`` (the same statements,
    ``out[e]`` becoming ``out[rows[e], cols[e]]`` after the whole matrix is zeroed): one
    elimination of common subexpressions serves both."""
    lines = jsp.splitlines()
    body = [line for line in lines[2:] if line.strip() not in ("out[:] = 0.0", "pass")]
    body = [re.sub(r"^    out\[(\d+)\]",
                   lambda mt: f"    out[{rows[int(mt[1])]}, {cols[int(mt[1])]}]", line)
            for line in body]
    head = ["@cfunc(MAT_SIG, cache=True, error_model='numpy')", "def jac(t, y, p, out):"]
    zero = ["    out[:, :] = 0.0"] if len(rows) < n * n else []
    return "\n".join(head + zero + body) + "\n"


def _step_source(rhs: str, n: int) -> str:
    r"""``rk4_step(t, h, y, p, out)``: one classical RK4 step of the printed kernel ``rhs``
    (``n`` states), straight-line, so that the stages live in registers.

    .. math::

        k_0 = f(t, y),\ k_1 = f(t + \tfrac h2, y + \tfrac h2 k_0),\
        k_2 = f(t + \tfrac h2, y + \tfrac h2 k_1),\ k_3 = f(t + h, y + h k_2),\quad
        y_{out} = y + \tfrac h6 (k_0 + 2 (k_1 + k_2) + k_3),

    each stage the statements of ``rhs`` with its names renamed (``_y<i>`` to the stage state
    ``_a<s>_<i>``, ``_c<k>`` to ``_c<s>_<k>``, ``out[<i>]`` to ``_k<s>_<i>``, ``t`` to the stage
    time), so the arithmetic is that of :func:`dynsys.integration.steps._rk4_step` on ``rhs``
    to the last bit.  ``y`` is read before ``out`` is written: ``out`` may be ``y``.  Printed
    from the generated ``rhs`` alone (no text of the model); checked by
    :func:`verify_kernel_source` like the kernels.
    """
    lines = [line.strip() for line in rhs.splitlines()[2:]]
    params = [line for line in lines if re.fullmatch(r"_p\d+ = p\[\d+\]", line)]
    body = [line for line in lines
            if line != "pass" and not re.fullmatch(r"_[yp]\d+ = [yp]\[\d+\]", line)]
    step = [f"_y{i} = y[{i}]" for i in range(n)] + params
    step += ["_h2 = 0.5 * h", "_t1 = t + _h2", "_t3 = t + h"]
    for s, (frac, time) in enumerate([(None, "t"), ("_h2", "_t1"), ("_h2", "_t1"),
                                      ("h", "_t3")]):
        state = "_y" if s == 0 else f"_a{s}_"
        if s:
            step += [f"{state}{i} = _y{i} + {frac} * _k{s - 1}_{i}" for i in range(n)]
        for line in body:
            if line == "out[:] = 0.0":
                step += [f"_k{s}_{i} = 0.0" for i in range(n)]
                continue
            line = re.sub(r"\bout\[(\d+)\]", rf"_k{s}_\1", line)
            line = re.sub(r"\b_c(\d+)\b", rf"_c{s}_\1", line)
            line = re.sub(r"\b_y(\d+)\b", rf"{state}\1", line)
            step.append(re.sub(r"\bt\b", time, line))
    step.append("_h6 = h / 6.0")
    step += [f"out[{i}] = _y{i} + _h6 * (_k0_{i} + 2.0 * (_k1_{i} + _k2_{i}) + _k3_{i})"
             for i in range(n)]
    return "def rk4_step(t, h, y, p, out):\n" + "".join(f"    {line}\n" for line in step)


def _model_key(model: Model) -> str:
    parts = [
        CODEGEN_VERSION,
        _TEMPLATE_HASH,  # a changed template gets a new file, never a refusal of the old one
        f"{STRAIGHT_LINE_MAX_STATEMENTS} {STRAIGHT_LINE_MAX_DIM}",  # which of the two layouts
        model.kind,
        sp.srepr(model.time),
        sp.srepr(tuple(model.state_symbols)),
        sp.srepr(tuple(model.param_symbols)),
        sp.srepr(tuple(model.equations)),
        sp.srepr(tuple(e for _, e in model.observables)),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:24]


def _model_source(model: Model, key: str) -> str:
    n, m = model.dim, len(model.parameters)
    subs: dict[sp.Symbol, sp.Symbol] = {model.time: sp.Symbol("t")}
    unpack = []
    for i, s in enumerate(model.state_symbols):
        subs[s] = sp.Symbol(f"_y{i}")
        unpack.append(f"_y{i} = y[{i}]")
    for k, s in enumerate(model.param_symbols):
        subs[s] = sp.Symbol(f"_p{k}")
        unpack.append(f"_p{k} = p[{k}]")
    obs = [e for _, e in model.observables]
    entries = model.jacobian_entries
    rows = [i for i, _, _ in entries]
    cols = [j for _, j, _ in entries]
    rhs = _eliminate("rhs", "RHS_SIG", list(enumerate(model.equations)), (n,), subs)
    jsp = _eliminate("jsp", "RHS_SIG", [(e, d) for e, (_, _, d) in enumerate(entries)],
                     (len(entries),), subs)
    dfdp = _eliminate("dfdp", "MAT_SIG", [(i * m + k, d) for i, k, d in
                                          model.param_jacobian_entries], (n, m), subs)
    ob = _eliminate("obs", "RHS_SIG", list(enumerate(obs)), (len(obs),), subs)
    header = f'"""Kernels generated by dynsys (codegen v{CODEGEN_VERSION}); key {key}."""\n'
    header += _IMPORTS + "\n"
    pattern = (f"_JAC_ROWS = ({''.join(f'{r}, ' for r in rows)})\n"
               f"_JAC_COLS = ({''.join(f'{c}, ' for c in cols)})\n")
    if (n > STRAIGHT_LINE_MAX_DIM
            and max(k.statements for k in (rhs, jsp, dfdp, ob)) > STRAIGHT_LINE_MAX_STATEMENTS):
        syms = {sp.Symbol(f"_y{i}"): i for i in range(n)}
        pars = {sp.Symbol(f"_p{k}"): k for k in range(m)}
        jac = _Kernel("jac", "MAT_SIG", (n, n), jsp.reps,
                      [(rows[e] * n + cols[e], d) for e, d in jsp.outputs])
        tapes = tuple(build_tape(k.reps, k.outputs, math.prod(k.shape), syms, pars,
                                 sp.Symbol("t")).as_tuple() for k in (rhs, jac, dfdp, ob, jsp))
        return (header + f"_DIM = {n}\n" + pattern + f"_TAPES = {tapes!r}\n\n"
                + _TAPE_TEMPLATE + "\n\n" + _TEMPLATE)
    sparse = _function_source(jsp, unpack)
    straight = _function_source(rhs, unpack)
    funcs = [
        straight,
        _dense_source(sparse, rows, cols, n),
        _function_source(dfdp, unpack),
        _function_source(ob, unpack),
        sparse,
        _step_source(straight, n) if n <= STRAIGHT_LINE_MAX_DIM
        else "def rk4_step(t, h, y, p, out):\n    pass\n",
    ]
    return header + "\n\n".join(funcs) + f"\n\n_DIM = {n}\n" + pattern + "\n" + _TEMPLATE


#: The temporaries of writes of kernel modules: ``.dynsys_kernels_<key>.py.<pid>.tmp.py``
#: (:func:`~dynsys.core.outputs.write_atomic`) and ``dynsys_kernels_<key>.<pid>.tmp`` (as
#: earlier versions of dynsys named them).
_TEMPORARY = re.compile(r"\.dynsys_kernels_[0-9a-f]+\.py\.([0-9]{1,9})\.tmp\.py"
                        r"|dynsys_kernels_[0-9a-f]+\.([0-9]{1,9})\.tmp")


def _write_module(path: Path, source: str) -> None:
    """Write ``source`` to ``path`` atomically (a temporary renamed over it, removed if the
    write fails), after removing the temporaries that dead processes left in its directory.

    Raises
    ------
    OSError
        If the module cannot be written (a full disk, say), naming it and the remedies.
    """
    remove_dead(path.parent, _TEMPORARY)  # of every key; write_atomic removes only its own
    try:
        write_atomic(path, lambda tmp: tmp.write_text(source, encoding="utf-8"))
    except OSError as exc:
        raise OSError(exc.errno, f"cannot write the kernel module {path}: {exc.strerror or exc} "
                      "(free space there, or set DYNSYS_CACHE_DIR to another directory)"
                      ) from None


def load_generated_module(key: str, make_source: Callable[[], str]) -> ModuleType:
    """Import the generated module ``key`` from the cache, writing it first if absent.

    ``make_source()`` is only called on a cache miss.  Files are written
    atomically, so concurrent processes may share the cache.  The source is checked
    with :func:`verify_kernel_source` before it is written and, read back from the
    cache, before it is executed; what runs is the checked text itself (no bytecode
    cache is used).  A cached module is read as a regular file of at most
    :data:`~dynsys.core.limits.MAX_KERNEL_MODULE_BYTES` bytes, opened without blocking
    (:func:`~dynsys.core.safe_read.read_regular_file`; a symbolic link is followed and
    what it points at is checked).

    Raises
    ------
    UnsafeKernelError
        If the cache directory is not private (:func:`cache_dir`), or the cached file is
        not a regular file, is too large, or is not of the generated form, or a new source
        is not; the message names the file (delete it to regenerate).
    OSError
        If a new module cannot be written; no temporary file is left.
    """
    global _builds
    if not re.fullmatch(r"[0-9a-f]{8,64}", key):
        raise ValueError(f"a kernel key is a hexadecimal hash, got {key!r:.80}")
    name = f"dynsys_kernels_{key}"
    if name in sys.modules:
        return sys.modules[name]
    path = cache_dir() / f"{name}.py"
    if path.exists():
        try:
            data = read_regular_file(path, "MAX_KERNEL_MODULE_BYTES", UnsafeKernelError)
        except ValueError as exc:  # UnsafeKernelError, or a LimitError for its size
            raise UnsafeKernelError(f"refusing to load the cached kernel module {exc} (delete "
                                    "it to regenerate)") from None
        try:
            source = data.decode("utf-8")
            verify_kernel_source(source)
        except (UnsafeKernelError, UnicodeDecodeError) as exc:
            raise UnsafeKernelError(
                f"refusing to load the cached kernel module {path}: {exc}; it was not written "
                "by this version of dynsys or has been modified (delete it to regenerate)"
            ) from None
    else:
        compile_notice()  # a new model: its kernels are generated and compiled now
        source = make_source()
        verify_kernel_source(source)
        _write_module(path, source)
    module = ModuleType(name)
    module.__file__ = str(path)
    code = compile(source, str(path), "exec", dont_inherit=True)
    sys.modules[name] = module
    try:
        exec(code, module.__dict__)  # the very source that passed verify_kernel_source
    except Exception:
        del sys.modules[name]
        raise
    _builds += 1
    return module


@numba.njit(types.void(RHS_TYPE, types.float64, types.float64[:, ::1], types.float64[::1],
                       types.float64[:, ::1]), cache=True)
def _eval_vec(f, t, ys, p, out):  # pragma: no cover - compiled
    for i in range(ys.shape[0]):
        f(t, ys[i], p, out[i])


@numba.njit(types.void(MAT_TYPE, types.float64, types.float64[:, ::1], types.float64[::1],
                       types.float64[:, :, ::1]), cache=True)
def _eval_mat(f, t, ys, p, out):  # pragma: no cover - compiled
    for i in range(ys.shape[0]):
        f(t, ys[i], p, out[i])


@dataclass(frozen=True, eq=False)
class CompiledModel:
    """The compiled kernels of a model.

    Attributes
    ----------
    rhs, jac, dfdp, obs
        numba ``cfunc`` objects with the signatures described in
        :mod:`dynsys.core.compile`; pass them to compiled code typed with
        :data:`RHS_TYPE` / :data:`MAT_TYPE`.
    dim, n_params, n_obs
        Sizes of the state, parameter and observable vectors.
    key
        Hash of the expressions that keys the disk cache.
    rk4_run, lyapunov_rk4
        The module's fixed-template loops inlining its straight-line ``rk4_step`` (compiled
        lazily on their first call, then cached on disk): RK4 integration of the system in
        place, and (meaningful for a variational system with accumulator) the
        Benettin/QR loop by RK4; used by :func:`dynsys.analysis.lyapunov.spectrum.lyapunov_spectrum`
        for the transient and the tangent phase of one trajectory.
    """

    rhs: object
    jac: object
    dfdp: object
    obs: object
    dim: int
    n_params: int
    n_obs: int
    key: str
    rk4_run: object = None
    lyapunov_rk4: object = None
    jsp: object = None
    jac_rows: np.ndarray | None = None
    jac_cols: np.ndarray | None = None
    _module: ModuleType | None = None

    @property
    def nnz(self) -> int:
        """Number of structural non-zeros of the Jacobian (the length of ``jsp``'s output)."""
        return 0 if self.jac_rows is None else int(self.jac_rows.size)

    @property
    def tangent(self) -> object:
        r"""The tangent-system kernel with ``k`` vectors at run time (a ``cfunc`` of
        :data:`RHS_SIG`, compiled on first use and cached on disk): for
        ``Y = [y, Q, s]`` with ``Q`` an ``n × k`` matrix stored row-major after ``y`` and an
        optional accumulator ``s``, ``out = [f(t, y), J(t, y) Q, tr J(t, y)]``.  ``J Q`` is
        formed from the ``nnz`` structural non-zeros, :math:`O(\mathrm{nnz}\,k)` a call;
        ``k`` is read from ``Y.size`` (``n k`` or ``n k + 1`` after ``y``).  It calls the
        kernels through their pointers, so numba compiles it in each process (about 0.3 s,
        whatever the model's size) and caches nothing."""
        return self._template_kernel("tangent")

    @property
    def sensitivity(self) -> object:
        r"""The tangent-system kernel with a parameter sensitivity (a ``cfunc`` of
        :data:`RHS_SIG`, compiled on first use in each process, like :attr:`tangent`): for
        ``Y = [y, Q]`` with ``Q`` an ``n × k`` matrix stored row-major and the parameter
        vector extended by a direction, ``p = [p (n_params), e (n_params)]``,

        .. math:: \dot y = f(y; p), \qquad \dot Q = J(y)\,Q + (f_p(y)\,e)\,u_k^{\mathsf T},

        (:math:`u_k` the last unit vector): the first ``k - 1`` columns are tangent vectors and
        the last one is :math:`w = \partial y/\partial p \cdot e`, which obeys
        :math:`\dot w = J w + f_p e` from :math:`w(0) = 0` [Hairer, Nørsett & Wanner,
        *Solving Ordinary Differential Equations I*, 2nd ed. (Springer, 1993), sec. I.14].
        ``f_p e`` is formed from the dense ``dfdp`` kernel, :math:`O(n\,n_{params})` a
        call.  The kernel trusts the sizes of ``Y`` and ``p``; its callers build them."""
        return self._template_kernel("sensitivity")

    def _template_kernel(self, name: str) -> object:
        """The module's template function ``name`` compiled to a ``cfunc`` (memoised on the
        module)."""
        mod = self._module
        if mod is None:
            raise ValueError("these kernels were built without their module")
        attr = f"_{name}_cfunc"
        with _lock:
            kernel = mod.__dict__.get(attr)
            if kernel is None:
                kernel = numba.cfunc(RHS_SIG, error_model="numpy")(getattr(mod, name))
                setattr(mod, attr, kernel)
        return kernel

    def eval_jsp(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate the structural non-zeros of ``∂f/∂y`` (order of ``jac_rows``,
        ``jac_cols``): shape ``(nnz,)`` or ``(k, nnz)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.nnz))
        _eval_vec(self.jsp, float(t), ys, pv, out)
        return out[0] if single else out

    def eval_jac_sparse(self, t: float, y: np.ndarray, p: np.ndarray) -> Any:
        """``∂f/∂y`` at one state as a :class:`scipy.sparse.csr_array` of its structural
        non-zeros (``nnz`` entries, never an ``n × n`` array)."""
        from scipy import sparse

        vals = self.eval_jsp(t, np.asarray(y, dtype=np.float64).reshape(self.dim), p)
        return sparse.csr_array((vals, (self.jac_rows, self.jac_cols)),
                                shape=(self.dim, self.dim))

    def _batch(self, y: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """Validate shapes before they reach the kernels (which do no bounds checks)."""
        ys = np.ascontiguousarray(y, dtype=np.float64)
        pv = np.ascontiguousarray(p, dtype=np.float64)
        if ys.ndim not in (1, 2) or ys.shape[-1] != self.dim:
            raise ValueError(f"states must have shape ({self.dim},) or (k, {self.dim}), "
                             f"got {ys.shape}")
        if pv.shape != (self.n_params,):
            raise ValueError(f"parameters must have shape ({self.n_params},), got {pv.shape}")
        return np.atleast_2d(ys), pv, ys.ndim == 1

    def eval_rhs(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate ``f(t, y; p)`` for one state ``(dim,)`` or a batch ``(k, dim)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.dim))
        _eval_vec(self.rhs, float(t), ys, pv, out)
        return out[0] if single else out

    def eval_jac(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate ``∂f/∂y``: shape ``(dim, dim)`` or ``(k, dim, dim)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.dim, self.dim))
        _eval_mat(self.jac, float(t), ys, pv, out)
        return out[0] if single else out

    def eval_dfdp(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate ``∂f/∂p``: shape ``(dim, n_params)`` or ``(k, dim, n_params)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.dim, self.n_params))
        _eval_mat(self.dfdp, float(t), ys, pv, out)
        return out[0] if single else out

    def eval_obs(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate the observables: shape ``(n_obs,)`` or ``(k, n_obs)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.n_obs))
        _eval_vec(self.obs, float(t), ys, pv, out)
        return out[0] if single else out


def _check_tapes(mod: ModuleType, model: Model, key: str) -> None:
    """Refuse a tape module whose tapes index outside the model's arrays (a modified cache
    file): rhs, jac, dfdp, obs, jsp write ``n``, ``n²``, ``n m``, ``n_obs`` and ``nnz``
    outputs from ``y`` (``n``) and ``p`` (``m``)."""
    n, m, nnz = model.dim, len(model.parameters), len(mod._JAC_ROWS)
    sizes = (n, n * n, n * m, len(model.observables), nnz)
    try:
        if len(mod._TAPES) != 5:
            raise ValueError("five tapes expected")
        for (op, a, b, dst, consts, (n_reg, n_out)), size in zip(mod._TAPES, sizes):
            if n_out != size:
                raise ValueError(f"a tape writes {n_out} outputs, not {size}")
            check_tape(op, a, b, dst, consts, n_reg, n_out, n, m)
    except (ValueError, TypeError) as exc:
        raise UnsafeKernelError(f"refusing the kernel module {mod.__file__}: {exc}; it was not "
                                "written by this version of dynsys or has been modified (delete "
                                "it to regenerate)") from None


def compile_model(model: Model) -> CompiledModel:
    """Compiled kernels for ``model`` (memoised in-process and cached on disk).

    Models with identical expressions share kernels, whatever their default
    parameter values or metadata.
    """
    key = _model_key(model)
    with _lock:
        if key not in _loaded:
            mod = load_generated_module(key, lambda: _model_source(model, key))
            if mod._DIM != model.dim:
                raise UnsafeKernelError(
                    f"the kernel module {mod.__file__} declares dimension {mod._DIM}, not the "
                    f"model's {model.dim}; it was not written by this version of dynsys or "
                    "has been modified (delete it to regenerate)")
            tape = hasattr(mod, "_TAPES")
            if tape:
                _check_tapes(mod, model, key)
            _loaded[key] = CompiledModel(
                rhs=mod.rhs, jac=mod.jac, dfdp=mod.dfdp, obs=mod.obs,
                dim=model.dim, n_params=len(model.parameters),
                n_obs=len(model.observables), key=key,
                # a tape module's rk4_step is a stub: its fused loops must never run
                rk4_run=None if tape else mod.rk4_run,
                lyapunov_rk4=None if tape else mod.lyapunov_rk4, jsp=mod.jsp, jac_rows=mod._ROWS,
                jac_cols=mod._COLS, _module=mod,
            )
        return _loaded[key]
