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
"""

from __future__ import annotations

import ast
import hashlib
import os
import re
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numba
import numpy as np
import sympy as sp
from numba import types
from sympy.printing.pycode import PythonCodePrinter

from dynsys.core import limits
from dynsys.core.model import ModelError

if TYPE_CHECKING:
    from dynsys.core.model import Model

__all__ = [
    "CODEGEN_VERSION",
    "CompiledModel",
    "MAT_SIG",
    "MAT_TYPE",
    "RHS_SIG",
    "RHS_TYPE",
    "UnsafeKernelError",
    "build_count",
    "cache_dir",
    "compile_model",
    "load_generated_module",
    "verify_kernel_source",
]

#: Bump when the generated code changes, to invalidate disk caches.
CODEGEN_VERSION = "5"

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
    """Directory holding generated kernel sources and numba's cache of them."""
    root = os.environ.get("DYNSYS_CACHE_DIR")
    if root:
        path = Path(root)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        path = Path(base) / "dynsys"
    path = path / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path


class UnsafeKernelError(ValueError):
    """A kernel module's source is not of the fixed generated form; it was not executed."""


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
_KERNELS = ("rhs", "jac", "dfdp", "obs")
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
from numba import njit

from dynsys.analysis.renormalisation import _renormalise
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
        _renormalise(Y, n, j, stride, log_r, total, cum)
    for i in range(n):
        y_end[i] = Y[i]
    info_i[0] = SUCCESS
    info_i[1] = int(ctl[2])
    info_f[0] = acc
    info_f[1] = t - t_start
    return True
'''


_HEAD = _dumps(_IMPORTS)
_TAIL = _dumps(_TEMPLATE)
_TEMPLATE_HASH = hashlib.sha256(_TEMPLATE.encode()).hexdigest()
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


def verify_kernel_source(source: str) -> None:
    """Check that ``source`` has exactly the layout of a generated kernel module.

    Allowed: a docstring; ``import math``, ``from numba import cfunc``, ``from
    dynsys.core.compile import MAT_SIG, RHS_SIG``; then the functions ``rhs, jac, dfdp,
    obs``, each ``@cfunc(RHS_SIG|MAT_SIG, cache=True, error_model='numpy')`` with the
    arguments ``(t, y, p, out)``, whose statements are ``pass`` or assignments to
    ``_c<k>``, ``_y<k>``, ``_p<k>`` or ``out[...]`` of arithmetic (``+ - * / **``,
    comparisons and conditional expressions) on numbers, ``t``, the locals,
    ``y[<k>]``, ``p[<k>]``, ``math.<function or constant>`` and ``abs``/``min``/``max``;
    then the undecorated ``rk4_step(t, h, y, p, out)`` of the same statements, with ``h``
    and the stage locals ``_k<s>_<i>``, ``_a<s>_<i>``, ``_c<s>_<k>``, ``_t1``, ``_t3``,
    ``_h2``, ``_h6`` besides; then ``_DIM = <the state dimension>`` (an integer literal,
    1 to ``_MAX_DIM``); then the fixed template
    ``_TEMPLATE`` of this module, statement for statement (compared as AST dumps, so only
    comments and layout may differ).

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
        kernels = body[len(_HEAD):len(_HEAD) + len(_KERNELS) + 1]
        rest = body[len(_HEAD) + len(_KERNELS) + 1:]
        if not rest or _dimension(rest[0]) is None:
            raise ValueError("the kernels must be followed by '_DIM = <dimension>'")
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


def _function_source(name: str, sig: str, outputs: list[sp.Expr], shape: tuple[int, ...],
                     subs: dict[sp.Symbol, sp.Symbol], unpack: list[str]) -> str:
    printer = _KernelPrinter({"fully_qualified_modules": True, "standard": "python3",
                              "strict": True})
    exprs = [e.xreplace(subs) for e in outputs]
    nonzero = [(k, e) for k, e in enumerate(exprs) if e != 0]
    reps, reduced = sp.cse([e for _, e in nonzero], symbols=sp.numbered_symbols("_c"))
    lines = [f"@cfunc({sig}, cache=True, error_model='numpy')", f"def {name}(t, y, p, out):"]
    body = []
    if len(nonzero) < len(exprs):
        body.append("out[:, :] = 0.0" if len(shape) == 2 else "out[:] = 0.0")
    for sym, val in reps:
        body.append(f"{sym} = {printer.doprint(val)}")
    for (k, _), val in zip(nonzero, reduced):
        idx = f"{k}" if len(shape) == 1 else f"{k // shape[1]}, {k % shape[1]}"
        body.append(f"out[{idx}] = {printer.doprint(val)}")
    used = set(re.findall(r"\b_[yp]\d+\b", "\n".join(body)))
    body = [u for u in unpack if u.split(" = ")[0] in used] + body
    lines += ["    " + b for b in (body or ["pass"])]
    return "\n".join(lines) + "\n"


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
    header = f'"""Kernels generated by dynsys (codegen v{CODEGEN_VERSION}); key {key}."""\n'
    header += _IMPORTS + "\n"
    rhs = _function_source("rhs", "RHS_SIG", list(model.equations), (n,), subs, unpack)
    funcs = [
        rhs,
        _function_source("jac", "MAT_SIG", list(model.jacobian), (n, n), subs, unpack),
        _function_source("dfdp", "MAT_SIG", list(model.param_jacobian), (n, m), subs, unpack),
        _function_source("obs", "RHS_SIG", obs, (len(obs),), subs, unpack),
        _step_source(rhs, n),
    ]
    return header + "\n\n".join(funcs) + f"\n\n_DIM = {n}\n\n" + _TEMPLATE


def load_generated_module(key: str, make_source: Callable[[], str]) -> ModuleType:
    """Import the generated module ``key`` from the cache, writing it first if absent.

    ``make_source()`` is only called on a cache miss.  Files are written
    atomically, so concurrent processes may share the cache.  The source is checked
    with :func:`verify_kernel_source` before it is written and, read back from the
    cache, before it is executed; what runs is the checked text itself (no bytecode
    cache is used).

    Raises
    ------
    UnsafeKernelError
        If the source, new or cached, is not of the generated form; the message names
        the file (delete it to regenerate).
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
            source = path.read_text(encoding="utf-8")
            verify_kernel_source(source)
        except (UnsafeKernelError, OSError, UnicodeDecodeError) as exc:
            raise UnsafeKernelError(
                f"refusing to load the cached kernel module {path}: {exc}; it was not written "
                "by this version of dynsys or has been modified (delete it to regenerate)"
            ) from None
    else:
        source = make_source()
        verify_kernel_source(source)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source, encoding="utf-8")
        os.replace(tmp, path)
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
        Benettin/QR loop by RK4; used by :func:`dynsys.analysis.lyapunov.lyapunov_spectrum`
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
            _loaded[key] = CompiledModel(
                rhs=mod.rhs, jac=mod.jac, dfdp=mod.dfdp, obs=mod.obs,
                dim=model.dim, n_params=len(model.parameters),
                n_obs=len(model.observables), key=key, rk4_run=mod.rk4_run,
                lyapunov_rk4=mod.lyapunov_rk4,
            )
        return _loaded[key]
