r"""Expression tapes: the kernels of large models as data run by one compiled interpreter.

A straight-line kernel (:mod:`dynsys.core.compile`) is the fastest code for a small model, but
the time LLVM takes to optimise one function grows faster than its length: a Lorenz-96
right-hand side of 250 sites written out takes tens of seconds to compile and one of 1000 sites
does not finish in minutes.  A large model is therefore compiled to a *tape*: its
common-subexpression-eliminated expressions flattened to a list of instructions on a small
register file,

.. code-block:: text

    op[i]  a[i]  b[i]  dst[i]        r[dst] = r[a] (op) r[b],  r[dst] = f(r[a]),
                                     r[dst] = y[a] | p[a] | t | consts[a],  out[a] = r[b]

evaluated by :func:`run_tape`, whose code is the same for every model: the cost of compiling a
model no longer depends on its size, and evaluating the tape costs a few nanoseconds an
instruction, linear in the size of the expressions.  Registers are reused once their value is
dead (linear scan over the last uses), so the register file stays small (tens of doubles for a
lattice model of any size).

Semantics follow the straight-line printer (:class:`dynsys.core.codegen._KernelPrinter`):
``x**2 .. x**4`` are products, ``x**-1`` a division, ``x**(1/2)`` :func:`math.sqrt`; ``sign``,
``Heaviside`` (:math:`H(0)` its second argument, default 1/2), ``Min``/``Max`` as Python's
``min``/``max``.

A tape is numbers only: no text of the model reaches it.  :func:`check_tape` bounds every
index before a tape is run.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numba
import numpy as np
import sympy as sp
from numba import types

__all__ = ["TAPE_SIG", "Tape", "build_tape", "check_tape", "run_tape", "tape_kernel"]

# op codes: loads, arithmetic, functions, output
(CONST, LOAD_Y, LOAD_P, LOAD_T, ADD, SUB, MUL, DIV, NEG, POW, SQRT, SIN, COS, TAN, ASIN, ACOS,
 ATAN, SINH, COSH, TANH, EXP, LOG, ABS, SIGN, HEAVISIDE, ATAN2, MIN, MAX, OUT) = range(29)
N_OPS = 29
#: inlined into each kernel that runs a tape (no signature, no cache of its own)
_INLINE = {"inline": "always", "error_model": "numpy", "nogil": True}

_UNARY = {
    sp.sin: SIN, sp.cos: COS, sp.tan: TAN, sp.asin: ASIN, sp.acos: ACOS, sp.atan: ATAN,
    sp.sinh: SINH, sp.cosh: COSH, sp.tanh: TANH, sp.exp: EXP, sp.log: LOG, sp.Abs: ABS,
    sp.sign: SIGN,
}
_BINARY = {sp.atan2: ATAN2, sp.Min: MIN, sp.Max: MAX}
_BINARY_OPS = (ADD, SUB, MUL, DIV, POW, ATAN2, MIN, MAX, HEAVISIDE)


@dataclass(frozen=True)
class Tape:
    """One kernel as instructions: int64 arrays ``op, a, b, dst``, float64 ``consts``, and
    the sizes ``n_reg`` (registers), ``n_out`` (outputs written by index ``a`` of ``OUT``)."""

    op: np.ndarray
    a: np.ndarray
    b: np.ndarray
    dst: np.ndarray
    consts: np.ndarray
    n_reg: int
    n_out: int

    def as_tuple(self) -> tuple:
        """Plain Python numbers, as written into a kernel module."""
        return (tuple(int(v) for v in self.op), tuple(int(v) for v in self.a),
                tuple(int(v) for v in self.b), tuple(int(v) for v in self.dst),
                tuple(float(v) for v in self.consts), (self.n_reg, self.n_out))


class _Emitter:
    """SSA instructions from SymPy expressions (values numbered in order of definition)."""

    def __init__(self, states: dict[sp.Symbol, int], params: dict[sp.Symbol, int],
                 time: sp.Symbol) -> None:
        self.code: list[tuple[int, int, int]] = []  # (op, a, b): a, b values or indices
        self.consts: list[float] = []
        self.memo: dict[sp.Basic, int] = {}
        self.defs: dict[sp.Symbol, sp.Expr] = {}  # common subexpressions, evaluated on first use
        self.states, self.params, self.time = states, params, time

    def _push(self, op: int, a: int = -1, b: int = -1) -> int:
        self.code.append((op, a, b))
        return len(self.code) - 1

    def const(self, value: float) -> int:
        key = ("const", float(value))
        if key not in self.memo:
            self.consts.append(float(value))
            self.memo[key] = self._push(CONST, len(self.consts) - 1)
        return self.memo[key]

    def value(self, e: sp.Basic) -> int:
        if e in self.memo:
            return self.memo[e]
        v = self._value(e)
        self.memo[e] = v
        return v

    def _fold(self, op: int, args: list[sp.Basic]) -> int:
        """``args[0] op args[1] op ...``, each argument evaluated just before it is combined
        (so that a long sum keeps two values live, not all of its terms)."""
        acc = self.value(args[0])
        for x in args[1:]:
            acc = self._push(op, acc, self.value(x))
        return acc

    def _value(self, e: sp.Basic) -> int:
        if e.is_Number or e is sp.pi or e is sp.E:
            return self.const(float(e))
        if isinstance(e, sp.Symbol):
            if e in self.defs:
                return self.value(self.defs[e])
            if e in self.states:
                return self._push(LOAD_Y, self.states[e])
            if e in self.params:
                return self._push(LOAD_P, self.params[e])
            if e == self.time:
                return self._push(LOAD_T)
            raise ValueError(f"unknown symbol {e.name[:80]!r} in a kernel")
        if isinstance(e, sp.Add):
            return self._fold(ADD, list(e.args))
        if isinstance(e, sp.Mul):
            args = list(e.args)
            if args[0] == -1:
                return self._push(NEG, self.value(sp.Mul(*args[1:])))
            num = [x for x in args if not (x.is_Pow and x.exp.is_Integer and x.exp < 0)]
            den = [x.base ** -x.exp for x in args if x not in num]
            top = self._fold(MUL, num) if num else self.const(1.0)
            if not den:
                return top
            return self._push(DIV, top, self._fold(MUL, den))
        if isinstance(e, sp.Pow):
            base, ex = e.as_base_exp()
            if ex.is_Integer and 2 <= abs(int(ex)) <= 4:
                prod = self._fold(MUL, [base] * abs(int(ex)))
                return prod if ex > 0 else self._push(DIV, self.const(1.0), prod)
            if ex == -1:
                return self._push(DIV, self.const(1.0), self.value(base))
            if ex == sp.Rational(1, 2):
                return self._push(SQRT, self.value(base))
            if ex == -sp.Rational(1, 2):
                return self._push(DIV, self.const(1.0), self._push(SQRT, self.value(base)))
            return self._push(POW, self.value(base), self.value(ex))
        if isinstance(e, sp.Heaviside):
            h0 = e.args[1] if len(e.args) > 1 else sp.Rational(1, 2)
            return self._push(HEAVISIDE, self.value(e.args[0]), self.value(h0))
        if e.func in _UNARY and len(e.args) == 1:
            return self._push(_UNARY[e.func], self.value(e.args[0]))
        if e.func in _BINARY and len(e.args) >= 2:
            return self._fold(_BINARY[e.func], list(e.args))
        raise ValueError(f"cannot put {type(e).__name__} into a kernel tape")


def build_tape(reps: list[tuple[sp.Symbol, sp.Expr]], outputs: list[tuple[int, sp.Expr]],
               n_out: int, states: dict[sp.Symbol, int], params: dict[sp.Symbol, int],
               time: sp.Symbol) -> Tape:
    """The tape of a kernel from its common subexpressions ``reps`` (as :func:`sympy.cse`
    returns them, each defined before use) and its ``(output index, expression)`` pairs.

    ``states`` and ``params`` map symbols to their indices in ``y`` and ``p``.
    """
    em = _Emitter(states, params, time)
    # a subexpression is computed where it is first needed, not all before the outputs: its
    # register then lives from its first to its last use only
    em.defs = dict(reps)
    for k, expr in outputs:
        if not 0 <= k < n_out:
            raise ValueError(f"output index {k} outside 0..{n_out - 1}")
        em._push(OUT, k, em.value(expr))
    # linear-scan register allocation over the SSA values: a value's register is freed after
    # its last use, before the instruction's own result takes one
    code = em.code
    last = {}
    for i, (op, a, b) in enumerate(code):
        for v in _operands(op, a, b):
            last[v] = i
    reg: dict[int, int] = {}
    free: list[int] = []
    n_reg = 0
    rows = []
    for i, (op, a, b) in enumerate(code):
        ra, rb = (reg[a] if a >= 0 and op >= ADD and op != OUT else a,
                  reg[b] if b >= 0 and (op >= ADD) else b)
        for v in set(_operands(op, a, b)):
            if last[v] == i:
                free.append(reg[v])
        if op == OUT:
            rows.append((op, a, rb, 0))
            continue
        if i in last:
            if free:
                r = free.pop()
            else:
                r, n_reg = n_reg, n_reg + 1
            reg[i] = r
        else:  # a value never used (cannot happen for a well-formed tape): scratch register
            r, n_reg = n_reg, n_reg + 1
            free.append(r)
        rows.append((op, ra, rb, r))
    arr = np.array(rows, dtype=np.int64).reshape(-1, 4)
    return Tape(op=arr[:, 0].copy(), a=arr[:, 1].copy(), b=arr[:, 2].copy(),
                dst=arr[:, 3].copy(), consts=np.array(em.consts, dtype=np.float64),
                n_reg=max(n_reg, 1), n_out=n_out)


def _operands(op: int, a: int, b: int) -> tuple[int, ...]:
    """The SSA values an instruction reads."""
    if op <= LOAD_T:
        return ()
    if op == OUT:
        return (b,)
    if op in _BINARY_OPS:
        return (a, b)
    return (a,)


def check_tape(op, a, b, dst, consts, n_reg: int, n_out: int, n_y: int, n_p: int) -> None:
    """Raise ``ValueError`` unless every instruction of a tape is a known op whose indices lie
    inside the register file, ``consts``, ``y`` (``n_y``), ``p`` (``n_p``) and the output
    (``n_out``): what makes :func:`run_tape` safe on a tape read from disk."""
    op, a, b, dst = (np.asarray(x, dtype=np.int64) for x in (op, a, b, dst))
    if not (op.shape == a.shape == b.shape == dst.shape and op.ndim == 1):
        raise ValueError("tape arrays of different lengths")
    if op.size and (op.min() < 0 or op.max() >= N_OPS):
        raise ValueError("unknown tape instruction")
    reads = (op >= ADD) & (op != OUT)
    binary = np.isin(op, _BINARY_OPS)
    ok = ((op == OUT) | ((dst >= 0) & (dst < n_reg)))
    ok &= ~reads | ((a >= 0) & (a < n_reg))
    ok &= ~(binary | (op == OUT)) | ((b >= 0) & (b < n_reg))
    ok &= (op != CONST) | ((a >= 0) & (a < len(consts)))
    ok &= (op != LOAD_Y) | ((a >= 0) & (a < n_y))
    ok &= (op != LOAD_P) | ((a >= 0) & (a < n_p))
    ok &= (op != OUT) | ((a >= 0) & (a < n_out))
    if not ok.all():
        raise ValueError(f"tape instruction {int(np.argmin(ok))} has an index out of range")


@numba.njit(**_INLINE)
def run_tape(op, a, b, dst, consts, n_reg, t, y, p, out):  # pragma: no cover - compiled
    r"""Evaluate a tape: every ``OUT`` instruction writes ``out[a] = r[b]`` (``out`` 1-D)."""
    r = np.empty(n_reg)
    for i in range(op.size):
        o = op[i]
        if o == MUL:
            r[dst[i]] = r[a[i]] * r[b[i]]
        elif o == ADD:
            r[dst[i]] = r[a[i]] + r[b[i]]
        elif o == LOAD_Y:
            r[dst[i]] = y[a[i]]
        elif o == OUT:
            out[a[i]] = r[b[i]]
        elif o == CONST:
            r[dst[i]] = consts[a[i]]
        elif o == LOAD_P:
            r[dst[i]] = p[a[i]]
        elif o == NEG:
            r[dst[i]] = -r[a[i]]
        elif o == SUB:
            r[dst[i]] = r[a[i]] - r[b[i]]
        elif o == DIV:
            r[dst[i]] = r[a[i]] / r[b[i]]
        elif o == LOAD_T:
            r[dst[i]] = t
        elif o == POW:
            r[dst[i]] = r[a[i]] ** r[b[i]]
        elif o == SQRT:
            r[dst[i]] = math.sqrt(r[a[i]])
        elif o == EXP:
            r[dst[i]] = math.exp(r[a[i]])
        elif o == SIN:
            r[dst[i]] = math.sin(r[a[i]])
        elif o == COS:
            r[dst[i]] = math.cos(r[a[i]])
        elif o == TANH:
            r[dst[i]] = math.tanh(r[a[i]])
        elif o == LOG:
            r[dst[i]] = math.log(r[a[i]])
        elif o == TAN:
            r[dst[i]] = math.tan(r[a[i]])
        elif o == ASIN:
            r[dst[i]] = math.asin(r[a[i]])
        elif o == ACOS:
            r[dst[i]] = math.acos(r[a[i]])
        elif o == ATAN:
            r[dst[i]] = math.atan(r[a[i]])
        elif o == SINH:
            r[dst[i]] = math.sinh(r[a[i]])
        elif o == COSH:
            r[dst[i]] = math.cosh(r[a[i]])
        elif o == ABS:
            r[dst[i]] = abs(r[a[i]])
        elif o == SIGN:
            x = r[a[i]]
            r[dst[i]] = 0.0 if x == 0 else math.copysign(1.0, x)
        elif o == HEAVISIDE:
            x = r[a[i]]
            r[dst[i]] = 0.0 if x < 0 else (r[b[i]] if x == 0 else 1.0)
        elif o == ATAN2:
            r[dst[i]] = math.atan2(r[a[i]], r[b[i]])
        elif o == MIN:
            x = r[a[i]]
            z = r[b[i]]
            r[dst[i]] = z if z < x else x
        elif o == MAX:
            x = r[a[i]]
            z = r[b[i]]
            r[dst[i]] = z if z > x else x


_I1 = types.Array(types.int64, 1, "C", readonly=True)
_C1 = types.Array(types.float64, 1, "C", readonly=True)
_F1 = types.float64[::1]
#: ``(op, a, b, dst, consts, n_reg, t, y, p, out)``: the signature of :func:`tape_kernel` (the
#: tape read-only, as the constant arrays of a kernel module are)
TAPE_SIG = types.void(_I1, _I1, _I1, _I1, _C1, types.int64, types.float64, _F1, _F1, _F1)
_kernel_lock = threading.Lock()
_kernel: list = []


def _tape_eval(op, a, b, dst, consts, n_reg, t, y, p, out):  # pragma: no cover - compiled
    run_tape(op, a, b, dst, consts, n_reg, t, y, p, out)


def tape_kernel() -> object:
    """The compiled interpreter :func:`run_tape` as a C-callable function of :data:`TAPE_SIG`:
    compiled once (on first use, not at import) and cached on disk, the same for every model;
    the kernels of a tape model call it through its pointer."""
    with _kernel_lock:
        if not _kernel:
            _kernel.append(numba.cfunc(TAPE_SIG, cache=True, error_model="numpy")(_tape_eval))
        return _kernel[0]
