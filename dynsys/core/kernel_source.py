r"""The form of a generated kernel module, and its check before anything in it runs.

A kernel module (:mod:`dynsys.core.compile`) is the model's expressions printed as Python
functions ``rhs``, ``jac``, ``dfdp``, ``obs``, ``jsp`` (and for small flows ``rk4_step``)
followed by a fixed template, the same text for every model (:data:`_TEMPLATE`, or the tape
kernels :data:`_TAPE_TEMPLATE` of large models): a Benettin/QR Lyapunov loop by RK4 and the
run-time tangent and sensitivity kernels.  No text of a model reaches the module except as the
arithmetic the printer writes.

:func:`verify_kernel_source` parses a module (generated now, or read back from the cache)
and accepts it only if every statement has that form: the fixed imports, the model's
functions built from arithmetic on their arguments, locals (:data:`_LOCAL`), ``math``
functions and three builtins, and then the template statement for statement (AST dump).
Anything else is an :class:`UnsafeKernelError`, raised before the module is executed.
"""

from __future__ import annotations

import ast
import hashlib
import re
from typing import TYPE_CHECKING

from dynsys.core import limits

if TYPE_CHECKING:
    pass

__all__ = ["UnsafeKernelError", "verify_kernel_source"]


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
_TEMPLATE = r'''# ---- the fixed template dynsys.core.kernel_source._TEMPLATE (no model text) ----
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
_TAPE_TEMPLATE = r'''# ---- the fixed tape kernels, dynsys.core.kernel_source._TAPE_TEMPLATE ----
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
