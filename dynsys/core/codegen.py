r"""Printing a model's expressions as the functions of a kernel module.

The right-hand side, Jacobian (its structural non-zeros), parameter derivatives and
observables are printed after common-subexpression elimination (:func:`sympy.cse`, so the
text grows linearly with the expression size) by :class:`_KernelPrinter`, which knows only
arithmetic, ``math`` functions and the locals ``_c<i>``, ``_y<i>``, ``_p<i>``.  For small
flows a straight-line RK4 step (:func:`_step_source`) is written out as well.  The printed
module is checked by :func:`dynsys.core.kernel_source.verify_kernel_source` before use.
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING, NamedTuple

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from dynsys.core.kernel_source import (
    _LOCAL,
)
from dynsys.core.validate import ModelError

if TYPE_CHECKING:
    pass

__all__: list[str] = []


class _KernelPrinter(PythonCodePrinter):
    """Python printer tuned for numba: small integer powers become products.

    It prints only the renamed symbols ``t, _y0, _p0, _c0, ...`` and raises
    :class:`~dynsys.core.validate.ModelError` for anything it cannot print (never a comment).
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
