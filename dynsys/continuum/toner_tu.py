r"""The Toner–Tu equations of the paper's collective section, in a periodic box.

The coarse-grained density :math:`\rho(\mathbf r, t)` and velocity :math:`\mathbf v(\mathbf r, t)`
of a flock obey (Tarama, Itino, Menzel & Ohta, sec. 2; Toner & Tu 1998 [1]_)

.. math::

    \partial_t\rho + \nabla\cdot(\rho\mathbf v) &= 0,\\
    \partial_t\mathbf v + \lambda_1(\mathbf v\cdot\nabla)\mathbf v
      + \lambda_2(\nabla\cdot\mathbf v)\mathbf v + \lambda_3\nabla\mathbf v^2
    &= \alpha(\rho)\mathbf v - \beta\mathbf v^2\mathbf v - \nabla P(\rho)
      + D_B\nabla(\nabla\cdot\mathbf v) + D_T\nabla^2\mathbf v
      + D_2(\mathbf v\cdot\nabla)^2\mathbf v + \mathbf f,

with :math:`(\mathbf v\cdot\nabla)^2\mathbf v = v_i v_j\,\partial_i\partial_j\mathbf v` and a
Gaussian white noise :math:`\langle f_i(\mathbf r,t) f_j(\mathbf r',t')\rangle =
2\Delta\,\delta_{ij}\,\delta(\mathbf r-\mathbf r')\,\delta(t-t')`.

The coefficient :math:`\alpha` may depend on the density.  With a constant :math:`\alpha`
the ordered state is linearly stable and there are no bands; the Bertin–Droz–Grégoire
form [2]_ :math:`\alpha(\rho) = \alpha'(\rho - \rho_c)`, ordered above :math:`\rho_c`, gives
the banding instability near onset and travelling bands [3]_ [4]_
(:mod:`dynsys.continuum.dispersion`, :mod:`dynsys.continuum.traveling_wave`).

In one dimension the equations reduce to

.. math::

    \partial_t\rho + \partial_x(\rho v) &= 0,\\
    \partial_t v + \lambda\, v\,\partial_x v &= \alpha(\rho) v - \beta v^3 - \partial_x P(\rho)
      + D\,\partial_x^2 v + D_2 v^2\partial_x^2 v + f,

with :math:`\lambda = \lambda_1 + \lambda_2 + 2\lambda_3` and :math:`D = D_B + D_T`.

:class:`TonerTu` holds the parameters (the paper's names) and the equations as SymPy
expressions, the single source from which the dispersion relation and the travelling-wave
ODE are derived; the integrator (:mod:`dynsys.continuum.spectral`) evaluates the same
terms with FFTs and is tested against these expressions.

References
----------
.. [1] J. Toner and Y. Tu, Phys. Rev. E 58, 4828 (1998).
.. [2] E. Bertin, M. Droz and G. Grégoire, J. Phys. A 42, 445001 (2009).
.. [3] J.-B. Caussin, A. Solon, A. Peshkov, H. Chaté, T. Dauxois, J. Tailleur, V. Vitelli
   and D. Bartolo, Phys. Rev. Lett. 112, 148102 (2014).
.. [4] A. P. Solon, J.-B. Caussin, D. Bartolo, H. Chaté and J. Tailleur, Phys. Rev. E 92,
   062111 (2015).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any

import numpy as np
import sympy as sp

__all__ = ["RHO", "TonerTu", "X", "Y", "T"]

#: The density as the argument of :math:`\alpha(\rho)` and :math:`P(\rho)`.
RHO = sp.Symbol("rho", positive=True)
#: Space and time coordinates of the symbolic equations.
X, Y, T = sp.symbols("x y t", real=True)

_FLOATS = ("lambda1", "lambda2", "lambda3", "beta", "D_B", "D_T", "D_2", "noise")


def _density_function(value: Any, what: str) -> sp.Expr:
    """A SymPy expression in :data:`RHO` from a number, an expression or a string."""
    if isinstance(value, str):
        from dynsys.core.modelfile import parse_expression

        expr = parse_expression(value, {"rho": RHO}, what)
    elif isinstance(value, bool) or not isinstance(value, sp.Basic | int | float):
        raise TypeError(f"{what} must be a number, a SymPy expression or a string in rho, "
                        f"got {type(value).__name__}")
    else:
        expr = sp.sympify(value)
        rename = {s: RHO for s in expr.free_symbols if s.name == "rho" and s != RHO}
        expr = expr.xreplace(rename)
    extra = expr.free_symbols - {RHO}
    if extra:
        raise ValueError(f"{what} may depend on rho only, got {sorted(map(str, extra))}")
    if expr.has(sp.I, sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise ValueError(f"{what} must be a finite real function of rho, got {expr}")
    return expr


@dataclass(frozen=True)
class TonerTu:
    r"""Parameters of the Toner–Tu equations (module text), with the paper's names.

    Parameters
    ----------
    lambda1, lambda2, lambda3
        Advection coefficients :math:`\lambda_{1,2,3}` (no Galilean invariance: any values).
    alpha
        :math:`\alpha(\rho)`: a number, a SymPy expression in :data:`RHO` or a string in
        ``rho`` (restricted parser, never ``eval``).  Default ``rho - 1``: the
        Bertin–Droz–Grégoire form with :math:`\rho_c = 1`.
    beta
        :math:`\beta > 0`, saturation of the speed.
    P
        The pressure :math:`P(\rho)`, as ``alpha``; default ``rho``
        (:math:`P'(\rho) = 1`).
    D_B, D_T, D_2
        Bulk, transverse and anisotropic viscosities (:math:`D_B + D_T > 0`, :math:`D_T > 0`
        in 2D, :math:`D_2 \ge 0`).
    noise
        :math:`\Delta \ge 0`, strength of the noise :math:`\mathbf f`.

    Examples
    --------
    >>> m = TonerTu(alpha="2*(rho - 1)")
    >>> m.alpha_of(1.5), m.lam, m.D
    (1.0, 1.0, 1.0)
    """

    lambda1: float = 1.0
    lambda2: float = 0.0
    lambda3: float = 0.0
    alpha: Any = "rho - 1"
    beta: float = 1.0
    P: Any = "rho"
    D_B: float = 0.0
    D_T: float = 1.0
    D_2: float = 0.0
    noise: float = 0.0
    _exprs: tuple[sp.Expr, sp.Expr] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in _FLOATS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating
                                                         | np.integer):
                raise TypeError(f"{name} must be a real number, got {value!r:.60}")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        if self.beta <= 0:
            raise ValueError(f"beta must be > 0, got {self.beta:g}")
        if self.D_B + self.D_T <= 0 or self.D_T < 0:
            raise ValueError("the viscosities need D_T >= 0 and D_B + D_T > 0, got "
                             f"D_B={self.D_B:g}, D_T={self.D_T:g}")
        if self.D_2 < 0 or self.noise < 0:
            raise ValueError(f"D_2 and noise must be >= 0, got {self.D_2:g}, {self.noise:g}")
        object.__setattr__(self, "_exprs", (_density_function(self.alpha, "alpha"),
                                            _density_function(self.P, "P")))

    # ------------------------------------------------------------------ coefficients
    @property
    def alpha_expr(self) -> sp.Expr:
        r""":math:`\alpha(\rho)` as a SymPy expression in :data:`RHO`."""
        return self._exprs[0]

    @property
    def P_expr(self) -> sp.Expr:
        r""":math:`P(\rho)` as a SymPy expression in :data:`RHO`."""
        return self._exprs[1]

    @property
    def lam(self) -> float:
        r"""The 1D advection coefficient :math:`\lambda = \lambda_1 + \lambda_2 + 2\lambda_3`."""
        return self.lambda1 + self.lambda2 + 2.0 * self.lambda3

    @property
    def D(self) -> float:
        r"""The 1D viscosity :math:`D = D_B + D_T`."""
        return self.D_B + self.D_T

    @cached_property
    def _numeric(self) -> tuple[Callable[..., Any], Callable[..., Any], Callable[..., Any]]:
        a, p = self.alpha_expr, self.P_expr
        return tuple(sp.lambdify(RHO, e + 0 * RHO, "numpy")  # + 0*rho: broadcast constants
                     for e in (a, p, sp.diff(a, RHO)))

    def alpha_of(self, rho: Any) -> Any:
        r""":math:`\alpha(\rho)`, elementwise (a float for a scalar)."""
        out = self._numeric[0](np.asarray(rho, dtype=float))
        return float(out) if np.ndim(out) == 0 else out

    def P_of(self, rho: Any) -> Any:
        r""":math:`P(\rho)`, elementwise."""
        out = self._numeric[1](np.asarray(rho, dtype=float))
        return float(out) if np.ndim(out) == 0 else out

    def dalpha_of(self, rho: Any) -> Any:
        r""":math:`\alpha'(\rho)`, elementwise."""
        out = self._numeric[2](np.asarray(rho, dtype=float))
        return float(out) if np.ndim(out) == 0 else out

    def replace(self, **changes: Any) -> TonerTu:
        """A copy with some parameters changed."""
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        values.update(changes)
        return TonerTu(**values)

    # ------------------------------------------------------------------ ordered state
    def ordered_speed(self, rho0: float) -> float:
        r"""Speed :math:`v_0 = \sqrt{\alpha(\rho_0)/\beta}` of the ordered homogeneous state.

        Raises
        ------
        ValueError
            If :math:`\alpha(\rho_0) \le 0`: only the disordered state :math:`v = 0` exists.
        """
        a = self.alpha_of(float(rho0))
        if not a > 0:
            raise ValueError(f"alpha(rho0={rho0:g}) = {a:g} <= 0: no ordered state")
        return math.sqrt(a / self.beta)

    # ------------------------------------------------------------------ equations
    def field_functions(self, dim: int) -> tuple[sp.Function, ...]:
        r"""The unknown fields :math:`(\rho, v_x[, v_y])` as applied SymPy functions."""
        coords = (X, T) if dim == 1 else (X, Y, T)
        names = ("rho", "vx") if dim == 1 else ("rho", "vx", "vy")
        _check_dim(dim)
        return tuple(sp.Function(n, real=True)(*coords) for n in names)

    def pde(self, dim: int, *, noise: bool = False) -> tuple[sp.Expr, ...]:
        r"""Right-hand sides :math:`\partial_t(\rho, v_x[, v_y])` as SymPy expressions.

        The terms are written as in the module text (the paper's form) in ``dim``
        dimensions; with ``noise`` the components of :math:`\mathbf f` appear as the
        functions ``fx``, ``fy``.
        """
        _check_dim(dim)
        rho, *v = self.field_functions(dim)
        xs = (X,) if dim == 1 else (X, Y)

        def grad(s: sp.Expr) -> list[sp.Expr]:
            return [sp.diff(s, c) for c in xs]

        div_v = sum(sp.diff(v[i], xs[i]) for i in range(dim))
        v2 = sum(vi**2 for vi in v)
        alpha = self.alpha_expr.subs(RHO, rho)
        pressure = self.P_expr.subs(RHO, rho)
        out = [-sum(sp.diff(rho * v[i], xs[i]) for i in range(dim))]
        for a in range(dim):
            adv = sum(v[j] * sp.diff(v[a], xs[j]) for j in range(dim))
            d2 = sum(v[i] * v[j] * sp.diff(v[a], xs[i], xs[j])
                     for i in range(dim) for j in range(dim))
            lap = sum(sp.diff(v[a], c, 2) for c in xs)
            rhs = (-self.lambda1 * adv - self.lambda2 * div_v * v[a]
                   - self.lambda3 * grad(v2)[a] + alpha * v[a] - self.beta * v2 * v[a]
                   - grad(pressure)[a] + self.D_B * grad(div_v)[a] + self.D_T * lap
                   + self.D_2 * d2)
            if noise:
                rhs += sp.Function("f" + "xy"[a], real=True)(*xs, T)
            out.append(rhs)
        return tuple(out)

    def to_dict(self) -> dict[str, Any]:
        """The parameters as plain values (``alpha`` and ``P`` as strings)."""
        d: dict[str, Any] = {name: getattr(self, name) for name in _FLOATS}
        d["alpha"], d["P"] = str(self.alpha_expr), str(self.P_expr)
        return d


def _check_dim(dim: Any) -> None:
    if dim not in (1, 2) or isinstance(dim, bool):
        raise ValueError(f"dim must be 1 or 2, got {dim!r}")
