r"""The particle's tensor equations (1.1)-(1.4) in any dimension :math:`d`, written once in SymPy.

Velocity :math:`\mathbf v\in\mathbb R^d`, symmetric traceless deformation tensor
:math:`\mathsf S` (:math:`d(d+1)/2 - 1` components) and antisymmetric spin tensor
:math:`\mathsf\Omega` (:math:`d(d-1)/2` components) obey, with the coefficients of
Tarama, Itino, Menzel & Ohta (2014) [1]_,

.. math::

    \dot{\mathbf v} &= \gamma\mathbf v - |\mathbf v|^2\mathbf v - a_1\mathsf S\mathbf v
                       - a_2\mathsf\Omega\mathbf v, \\
    \dot{\mathsf S} &= -\kappa\mathsf S
        + b_1\Bigl(\mathbf v\mathbf v^{\mathsf T} - \frac{|\mathbf v|^2}{d}\mathsf I\Bigr)
        + b_2(\mathsf S\mathsf\Omega - \mathsf\Omega\mathsf S)
        + b_3\Bigl(\mathsf\Omega\mathsf S\mathsf\Omega
            - \tfrac1d\operatorname{tr}(\mathsf\Omega\mathsf S\mathsf\Omega)\,\mathsf I\Bigr), \\
    \dot{\mathsf\Omega} &= -\frac{\partial G}{\partial\mathsf\Omega}
        + 4c_2\,\mathsf S\mathsf\Omega\mathsf S
        \;[+\,c_1(\mathsf S\mathsf\Omega + \mathsf\Omega\mathsf S)],\qquad
    G = \frac\zeta2\operatorname{tr}\mathsf\Omega^2 + \frac14\operatorname{tr}\mathsf\Omega^4 .

The traceless projections are the general-:math:`d` form of the paper's
:math:`\tfrac12\delta_{\alpha\beta}`; in :math:`d = 2` the trace of
:math:`\mathsf\Omega\mathsf S\mathsf\Omega = \omega^2\mathsf S` vanishes, so the
projection changes nothing there, while in :math:`d = 3`
:math:`\operatorname{tr}(\mathsf\Omega\mathsf S\mathsf\Omega) =
\boldsymbol\omega\cdot\mathsf S\boldsymbol\omega` does not vanish and the projection keeps
:math:`\mathsf S` traceless.  :math:`\partial G/\partial\Omega_{\alpha\beta}` is taken entry
by entry with all :math:`d^2` entries independent, as for the 2D model
(:func:`dynsys.models.particle.omega_equation`), which gives
:math:`-\partial G/\partial\mathsf\Omega = \zeta\mathsf\Omega + \mathsf\Omega^3`; in
:math:`d = 3`, :math:`\mathsf\Omega^3 = -|\boldsymbol\omega|^2\mathsf\Omega`.  The term
:math:`c_1(\mathsf S\mathsf\Omega + \mathsf\Omega\mathsf S)` vanishes identically in
:math:`d = 2` (the paper's remark after eq. 1.4) but not in :math:`d = 3`; it is not part of
the paper's model and is included only on request (``c1=True``).

Components and names.  :math:`v_\alpha` are ``v_x, v_y, v_z`` (``v_1, v_2, ...`` for
:math:`d > 3`); the independent entries of :math:`\mathsf S` are the first :math:`d - 1`
diagonal ones and the upper triangle, :math:`S_{dd} = -\sum_{\alpha<d} S_{\alpha\alpha}`
(``S_xx, S_xy`` in 2D; ``S_xx, S_yy, S_xy, S_xz, S_yz`` in 3D); the spin is
:math:`\Omega_{12} = \omega` in 2D (``omega``, as in
:mod:`dynsys.models.particle.equations`) and the vector
:math:`\Omega_{\alpha\beta} = \varepsilon_{\alpha\beta\gamma}\omega_\gamma` in 3D
(``omega_x = Omega_yz, omega_y = Omega_zx, omega_z = Omega_xy``), so that
:math:`\mathsf\Omega\mathbf v = \mathbf v\times\boldsymbol\omega` and the 2D spin is
:math:`\omega_z`; ``Omega_ij`` (:math:`i<j`) for :math:`d > 3`.

References
----------
.. [1] M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, "Individual and collective dynamics of
   self-propelled soft particles", Eur. Phys. J. Special Topics 223(1) (2014), arXiv:1309.5438,
   eqs. (1.1)-(1.4).
.. [2] T. Ohta, T. Ohkuma, Phys. Rev. Lett. 102, 154101 (2009).
.. [3] T. Hiraiwa, D. Shitara, T. Ohta, "Dynamics of a deformable self-propelled particle in
   three dimensions", Soft Matter 7, 3083 (2011).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from dynsys.core.validate import ModelError

__all__ = [
    "PARAMETERS",
    "TensorFields",
    "component_symbols",
    "tensor_equations",
    "tensor_fields",
]

_R = {"real": True}

#: The coefficients of eqs. (1.1)-(1.4), as SymPy symbols (the same symbols, by name and
#: assumptions, as those of :mod:`dynsys.models.particle.equations`).
PARAMETERS: dict[str, sp.Symbol] = {
    n: sp.Symbol(n, **_R) for n in ("gamma", "kappa", "a1", "a2", "b1", "b2", "b3", "zeta", "c2")
}
_C1 = sp.Symbol("c1", **_R)
_AXES = "xyz"


def _axis(i: int, d: int) -> str:
    return _AXES[i] if d <= 3 else str(i + 1)


@dataclass(frozen=True)
class TensorFields:
    r"""The fields of eqs. (1.1)-(1.4) in dimension :math:`d` and their rates.

    Attributes
    ----------
    d
        The dimension.
    v, S, Omega
        The :math:`d`-vector and the :math:`d\times d` matrices built from the component
        symbols (:math:`S_{dd}` eliminated by the trace, :math:`\Omega` from its upper triangle).
    dv, dS, dOmega
        Right-hand sides :math:`\dot{\mathbf v}`, :math:`\dot{\mathsf S}`,
        :math:`\dot{\mathsf\Omega}` as SymPy matrices (expanded).
    symbols
        The independent state components in the model's order: ``v``, then ``S``
        (diagonal, then the upper triangle row by row), then the spin.
    """

    d: int
    v: sp.Matrix
    S: sp.Matrix
    Omega: sp.Matrix
    dv: sp.Matrix
    dS: sp.Matrix
    dOmega: sp.Matrix
    symbols: tuple[sp.Symbol, ...]


def component_symbols(d: int, *, spin: bool = True) -> tuple[sp.Symbol, ...]:
    r"""The independent state components in dimension ``d``: ``v``, ``S``, then the spin.

    Parameters
    ----------
    d
        Dimension, at least 2.
    spin
        Include the components of :math:`\mathsf\Omega`.

    Returns
    -------
    tuple of sympy.Symbol
        E.g. ``(v_x, v_y, S_xx, S_xy, omega)`` for ``d = 2``; ``(v_x, v_y, v_z, S_xx, S_yy,
        S_xy, S_xz, S_yz, omega_x, omega_y, omega_z)`` for ``d = 3``.
    """
    return _build(_check_d(d), spin, False).symbols


def _check_d(d: int) -> int:
    if isinstance(d, bool) or not isinstance(d, int) or d < 2:
        raise ModelError(f"the dimension d must be an integer >= 2, got {d!r}")
    if d > 6:
        raise ModelError(f"the dimension d is limited to 6 (symbolic cost), got {d}")
    return d


def _fields(d: int, spin: bool) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix, list[sp.Symbol]]:
    ax = [_axis(i, d) for i in range(d)]
    v_syms = [sp.Symbol(f"v_{a}", **_R) for a in ax]
    diag = [sp.Symbol(f"S_{a}{a}", **_R) for a in ax[:-1]]
    off = {(i, j): sp.Symbol(f"S_{ax[i]}{ax[j]}", **_R)
           for i in range(d) for j in range(i + 1, d)}
    s = sp.zeros(d, d)
    for i in range(d - 1):
        s[i, i] = diag[i]
    s[d - 1, d - 1] = -sum(diag)
    for (i, j), sym in off.items():
        s[i, j] = s[j, i] = sym
    om = sp.zeros(d, d)
    spin_syms: list[sp.Symbol] = []
    if spin:
        if d == 2:
            w = sp.Symbol("omega", **_R)
            om[0, 1], om[1, 0] = w, -w
            spin_syms = [w]
        elif d == 3:
            wx, wy, wz = (sp.Symbol(f"omega_{a}", **_R) for a in _AXES)
            om = sp.Matrix([[0, wz, -wy], [-wz, 0, wx], [wy, -wx, 0]])
            spin_syms = [wx, wy, wz]
        else:
            for i in range(d):
                for j in range(i + 1, d):
                    w = sp.Symbol(f"Omega_{ax[i]}{ax[j]}", **_R)
                    om[i, j], om[j, i] = w, -w
                    spin_syms.append(w)
    return sp.Matrix(v_syms), s, om, [*v_syms, *diag, *off.values(), *spin_syms]


@cache
def _build(d: int, spin: bool, c1: bool) -> TensorFields:
    p = PARAMETERS
    v, s, om, syms = _fields(d, spin)
    eye = sp.eye(d)
    v2 = (v.T * v)[0]
    dv = p["gamma"] * v - v2 * v - p["a1"] * s * v - p["a2"] * om * v
    oso = om * s * om
    ds = (-p["kappa"] * s + p["b1"] * (v * v.T - v2 / d * eye)
          + p["b2"] * (s * om - om * s) + p["b3"] * (oso - oso.trace() / d * eye))
    ds = ds.applyfunc(sp.expand)
    if ds != ds.T or sp.expand(ds.trace()) != 0:
        raise ModelError("derived dS/dt is not symmetric traceless")
    if spin:
        entries = sp.Matrix(d, d, lambda i, j: sp.Dummy(f"E{i}{j}", **_R))
        g = p["zeta"] / 2 * (entries**2).trace() + sp.Rational(1, 4) * (entries**4).trace()
        on_shell = {entries[i, j]: om[i, j] for i in range(d) for j in range(d)}
        grad = sp.Matrix(d, d, lambda i, j: sp.diff(g, entries[i, j]).xreplace(on_shell))
        dom = -grad + 4 * p["c2"] * s * om * s
        if c1:
            dom += _C1 * (s * om + om * s)
        dom = dom.applyfunc(sp.expand)
        if dom != -dom.T:
            raise ModelError("derived dOmega/dt is not antisymmetric")
    else:
        dom = sp.zeros(d, d)
    return TensorFields(d, v, s, om, dv.applyfunc(sp.expand), ds, dom, tuple(syms))


def tensor_fields(d: int, *, spin: bool = True, c1: bool = False) -> TensorFields:
    r"""Fields and rates of eqs. (1.1)-(1.4) in dimension ``d`` (cached).

    Parameters
    ----------
    d
        Dimension (2 to 6).
    spin
        Include :math:`\mathsf\Omega` (``False``: eqs. 1.1-1.2 with :math:`\mathsf\Omega = 0`,
        the Ohta-Ohkuma particle [2]_, studied in 3D by Hiraiwa, Shitara & Ohta [3]_).
    c1
        Add :math:`c_1(\mathsf S\mathsf\Omega + \mathsf\Omega\mathsf S)` to
        :math:`\dot{\mathsf\Omega}` (not in the paper; zero in 2D).

    Returns
    -------
    TensorFields

    Raises
    ------
    ModelError
        For a bad ``d``, or if a derived rate breaks the symmetry of its field (a check of the
        derivation).
    """
    return _build(_check_d(d), bool(spin), bool(c1) and bool(spin))


def tensor_equations(d: int, *, spin: bool = True, c1: bool = False) -> dict[sp.Symbol, sp.Expr]:
    r"""Right-hand sides of eqs. (1.1)-(1.4) for the independent components, dimension ``d``.

    Parameters
    ----------
    d, spin, c1
        As :func:`tensor_fields`.

    Returns
    -------
    dict
        Component symbol → expanded right-hand side, in the order of
        :func:`component_symbols`.  For ``d = 2`` this is
        :func:`dynsys.models.particle.cartesian_equations` (same symbols, same
        expressions).

    Examples
    --------
    >>> eqs = tensor_equations(3)
    >>> [s.name for s in eqs][:4]
    ['v_x', 'v_y', 'v_z', 'S_xx']
    """
    f = tensor_fields(d, spin=spin, c1=c1)
    out: dict[sp.Symbol, sp.Expr] = {}
    for i in range(d):
        out[f.v[i]] = f.dv[i]
    for i in range(d - 1):
        out[f.S[i, i]] = f.dS[i, i]
    for i in range(d):
        for j in range(i + 1, d):
            out[f.S[i, j]] = f.dS[i, j]
    if spin:
        if d == 3:
            # omega_x = Omega_yz, omega_y = Omega_zx, omega_z = Omega_xy
            for sym, (i, j) in zip(f.symbols[-3:], ((1, 2), (2, 0), (0, 1)), strict=True):
                out[sym] = f.dOmega[i, j]
        else:
            k = len(f.symbols) - d * (d - 1) // 2
            pairs = [(i, j) for i in range(d) for j in range(i + 1, d)]
            for sym, (i, j) in zip(f.symbols[k:], pairs, strict=True):
                out[sym] = f.dOmega[i, j]
    if tuple(out) != f.symbols:
        raise ModelError("internal: component order of the tensor equations")
    return out
