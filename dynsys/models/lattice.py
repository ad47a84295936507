r"""Models on a one-dimensional lattice, built from a stencil: Lorenz-96 and discretised PDEs.

A lattice model has ``n`` sites, each with the same fields (``u``, ``v``, ...) and the same
local rule: the right-hand side at site :math:`i` is an expression in the fields at sites
:math:`i + o` for a few offsets :math:`o` and in the parameters.  :func:`lattice_ode` writes the
``n * len(fields)`` equations from that rule, so a thousand-site model takes one line of rule,
not a thousand equation strings; the states are named ``<field><site>`` (``u0 … u127``), field
by field.  Every equation involves a few neighbours only, so the Jacobian is sparse
(:attr:`dynsys.core.model.Model.jacobian_entries`) and large lattices compile to tapes
(:mod:`dynsys.core.tape`).

Boundaries: ``"periodic"`` (site :math:`i + o` taken modulo ``n``) or ``"neumann"``, zero flux
on a cell-centred grid: the ghost cells mirror the edge cells, :math:`u_{-1-j} = u_j`,
:math:`u_{n+j} = u_{n-1-j}`; the discrete Laplacian
:math:`(u_{i-1} - 2u_i + u_{i+1})/h^2` then has the eigenvalues
:math:`-\mu_m = -(4/h^2)\sin^2(m\pi/2n)`, :math:`m = 0, \dots, n-1`, with eigenvectors
:math:`\cos(m\pi(i + 1/2)/n)` [LeVeque 2007, sec. 2.12].

References
----------
E. N. Lorenz, "Predictability — a problem partly solved", *Proc. Seminar on Predictability*,
ECMWF, Reading, 1-18 (1996).

I. Prigogine and R. Lefever, "Symmetry breaking instabilities in dissipative systems. II",
*J. Chem. Phys.* 48, 1695-1700 (1968) (the Brusselator).

R. J. LeVeque, *Finite Difference Methods for Ordinary and Partial Differential Equations*,
SIAM (2007).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from dynsys.core import limits
from dynsys.core.model import ODE, Model, Parameter
from dynsys.core.validate import ModelError

__all__ = ["Site", "brusselator_1d", "brusselator_turing_threshold", "lattice_ode", "lorenz96"]

_BOUNDARIES = ("periodic", "neumann")


@dataclass(frozen=True)
class Site:
    """Site ``i`` of a lattice of ``n`` sites, as the rule of :func:`lattice_ode` sees it.

    ``site("u", -1)`` is the state symbol of field ``u`` at site :math:`i - 1` (wrapped or
    mirrored by the boundary); ``site.p["D"]`` the symbol of parameter ``D``.
    """

    i: int
    n: int
    boundary: str
    fields: Mapping[str, tuple[sp.Symbol, ...]]
    p: Mapping[str, sp.Symbol]

    def __call__(self, field: str, offset: int = 0) -> sp.Symbol:
        if field not in self.fields:
            raise ModelError(f"unknown field {field!r}; the fields are {list(self.fields)}")
        if isinstance(offset, bool) or not isinstance(offset, int) or abs(offset) > self.n:
            raise ModelError(f"a stencil offset is an integer of at most n = {self.n} in "
                             f"magnitude, got {offset!r}")
        j = self.i + offset
        if self.boundary == "periodic":
            j %= self.n
        elif j < 0:
            j = -j - 1
        elif j >= self.n:
            j = 2 * self.n - 1 - j
        return self.fields[field][j]


def lattice_ode(name: str, fields: Sequence[str], n: int,
                rule: Callable[[Site], Mapping[str, sp.Expr]],
                params: Mapping[str, float | Parameter], *, boundary: str = "periodic",
                citation: str = "", description: str = "") -> Model:
    r"""The flow of ``n`` lattice sites whose equations at every site come from ``rule``.

    Parameters
    ----------
    name, citation, description
        As for :func:`dynsys.ODE`.
    fields
        Field names; the states are ``<field><i>``, all sites of the first field first.
    n
        Number of sites (``n * len(fields)`` states, at most
        :data:`~dynsys.core.limits.MAX_STATES`).
    rule
        ``rule(site) -> {field: expression}``: the right-hand side of every field at
        :class:`Site` ``site``, written with ``site(field, offset)`` and ``site.p[name]``.
    params
        Parameter defaults (or :class:`~dynsys.core.model.Parameter` objects) by name.
    boundary
        ``"periodic"`` or ``"neumann"`` (zero flux, mirrored ghost cells).

    Examples
    --------
    Lorenz-96, :math:`\dot x_i = (x_{i+1} - x_{i-2})\,x_{i-1} - x_i + F`:

    >>> m = lattice_ode("L96", ["x"], 40, lambda s: {"x": (s("x", 1) - s("x", -2))
    ...                 * s("x", -1) - s("x") + s.p["F"]}, {"F": 8.0})
    >>> m.dim
    40
    """
    n = limits.check_count("lattice sites", n, limits.MAX_STATES, minimum=1)
    fields = tuple(fields)
    if not fields or len(set(fields)) != len(fields) or not all(isinstance(f, str)
                                                               for f in fields):
        raise ModelError(f"fields must be distinct names, got {fields!r}")
    limits.check_limit(f"model {name!r}: number of states", n * len(fields), "MAX_STATES")
    if boundary not in _BOUNDARIES:
        raise ValueError(f"boundary must be one of {_BOUNDARIES}, got {boundary!r}")
    symbols = {f: tuple(sp.Symbol(f"{f}{i}", real=True) for i in range(n)) for f in fields}
    psym = {str(k): sp.Symbol(str(k), real=True) for k in params}
    equations = {}
    for i in range(n):
        out = rule(Site(i, n, boundary, symbols, psym))
        if not isinstance(out, Mapping) or set(out) != set(fields):
            raise ModelError(f"the rule must return an expression for each of the fields "
                             f"{list(fields)}")
        for f in fields:
            equations[symbols[f][i]] = out[f]
    states = [s for f in fields for s in symbols[f]]
    return ODE(name, states, {s: equations[s] for s in states}, dict(params),
               citation=citation, description=description)


def lorenz96(n: int = 40, F: float = 8.0) -> Model:
    r"""Lorenz-96 on ``n`` sites, :math:`\dot x_i = (x_{i+1} - x_{i-2})\,x_{i-1} - x_i + F`,
    periodic; chaotic at :math:`F = 8` for :math:`n \ge 5` (Lorenz 1996).  Its divergence is
    :math:`-n`, so the exponents sum to :math:`-n`."""
    return lattice_ode(
        f"Lorenz-96 (n = {n})", ["x"], n,
        lambda s: {"x": (s("x", 1) - s("x", -2)) * s("x", -1) - s("x") + s.p["F"]},
        {"F": F}, citation="E. N. Lorenz, Predictability - a problem partly solved, Proc. "
        "Seminar on Predictability, ECMWF (1996)",
        description="Lorenz-96 model: advection, damping and forcing on a ring of sites.")


def brusselator_1d(n: int = 128, L: float = 64.0, A: float = 2.0, B: float = 2.0,
                   Du: float = 1.0, Dv: float = 8.0) -> Model:
    r"""The Brusselator reaction–diffusion system on ``n`` cells of a line of length ``L``,
    zero flux at both ends (``2 n`` states ``u0 … v{n-1}``):

    .. math::

        \dot u_i = A - (B + 1)\,u_i + u_i^2 v_i + D_u \Delta_h u_i,\qquad
        \dot v_i = B u_i - u_i^2 v_i + D_v \Delta_h v_i,

    :math:`\Delta_h u_i = (u_{i-1} - 2u_i + u_{i+1})/h^2`, :math:`h = L/n`.  The homogeneous
    state :math:`(A, B/A)` loses stability to a Turing pattern at
    :func:`brusselator_turing_threshold` (Prigogine & Lefever 1968).
    """
    def rule(s: Site) -> dict[str, sp.Expr]:
        u, v, p = s("u"), s("v"), s.p
        inv_h2 = sp.Integer(n) ** 2 / p["L"] ** 2
        lap_u = (s("u", -1) - 2 * u + s("u", 1)) * inv_h2
        lap_v = (s("v", -1) - 2 * v + s("v", 1)) * inv_h2
        return {"u": p["A"] - (p["B"] + 1) * u + u**2 * v + p["Du"] * lap_u,
                "v": p["B"] * u - u**2 * v + p["Dv"] * lap_v}

    return lattice_ode(
        f"Brusselator 1D (n = {n})", ["u", "v"], n, rule,
        {"A": A, "B": B, "Du": Du, "Dv": Dv,
         "L": Parameter(sp.Symbol("L", real=True), L, bounds=(0.0, None), exclusive=True)},
        boundary="neumann",
        citation="I. Prigogine and R. Lefever, J. Chem. Phys. 48, 1695 (1968)",
        description="Brusselator reaction-diffusion on a line, cell-centred, zero flux.")


def brusselator_turing_threshold(n: int = 128, L: float = 64.0, A: float = 2.0,
                                 Du: float = 1.0, Dv: float = 8.0) -> tuple[float, int]:
    r"""The exact Turing threshold of :func:`brusselator_1d`'s homogeneous state and its mode.

    Mode :math:`m` of the discrete Laplacian (:math:`\mu_m = (4/h^2)\sin^2(m\pi/2n)`) has the
    Jacobian :math:`\begin{pmatrix} B - 1 - D_u\mu & A^2 \\ -B & -A^2 - D_v\mu\end{pmatrix}`,
    whose determinant vanishes at :math:`B_m = (1 + D_u\mu_m)(A^2 + D_v\mu_m)/(D_v\mu_m)`;
    the threshold is :math:`\min_{m \ge 1} B_m`.  Returns ``(B_c, m)``.
    """
    import math

    h = L / n
    best = (math.inf, 0)
    for m in range(1, n):
        mu = 4.0 / h**2 * math.sin(m * math.pi / (2 * n)) ** 2
        best = min(best, ((1 + Du * mu) * (A**2 + Dv * mu) / (Dv * mu), m))
    return best
