"""Large models: sparse Jacobians, tape kernels, the run-time tangent with ``k`` vectors, lattice
models and the limits expressed in work.

Every number is checked against something independent of the code under test: SymPy's own
dense Jacobian, NumPy evaluation of the expressions (``lambdify``), the straight-line kernels,
closed-form eigenvalues of circulant and Neumann-Laplacian matrices, the sum rule
Σλ = ⟨tr J⟩, and the generated symbolic tangent system.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import dynsys
import dynsys.analysis.lyapunov as lyap
import dynsys.core.compile as comp
from dynsys.core import limits
from dynsys.core.compile import _eval_vec
from dynsys.core.modelfile import load_model
from dynsys.core.tape import build_tape, check_tape, run_tape
from dynsys.models.classic import van_der_pol
from dynsys.models.lattice import (
    brusselator_1d,
    brusselator_turing_threshold,
    lattice_ode,
    lorenz96,
)


def _all_functions_model(name: str) -> dynsys.Model:
    """Three states, two parameters, every function a model may use (``Heaviside`` and
    ``sign`` in an observable: their derivatives are Dirac deltas)."""
    x, y, z = sp.symbols("x y z", real=True)
    a, b = sp.symbols("a b", real=True)
    eqs = [
        a * x * y - z / b + sp.sin(x) ** 2 + sp.exp(-y) * sp.sqrt(z) + x ** sp.Rational(1, 3),
        sp.Max(x, y, z) - sp.Min(x, 2) + sp.Abs(y - 3) + sp.atan2(y, x) + z ** y
        + sp.tanh(x) * sp.cosh(y) - sp.sinh(z) / (x ** 2 * y ** 3) + sp.log(z + 1),
        sp.tan(x / 4) + sp.asin(x / 3)
        + sp.acos(y / 5) + sp.atan(z) + sp.cos(a * z) * b ** 4 - 1 / (x * x),
    ]
    return dynsys.ODE(name, [x, y, z], eqs, {"a": 1.3, "b": 0.7},
                      observables={"r": sp.sqrt(x**2 + y**2), "s": a * z,
                                   "h": sp.Heaviside(x - 0.5) + sp.sign(y - 1)
                                   + sp.Heaviside(z - 0.4)})


def test_sparse_jacobian_entries_are_the_nonzeros_of_sympys_jacobian():
    """``jacobian_entries`` differentiates only the symbols an equation contains; its pattern
    and values must equal the non-zeros of SymPy's dense ``Matrix.jacobian`` (independent)."""
    m = lorenz96(12)
    dense = sp.Matrix(m.equations).jacobian(sp.Matrix(m.state_symbols))
    expected = [(i, j, dense[i, j]) for i in range(12) for j in range(12) if dense[i, j] != 0]
    assert [(i, j) for i, j, _ in m.jacobian_entries] == [(i, j) for i, j, _ in expected]
    assert all(sp.simplify(d - e) == 0 for (_, _, d), (_, _, e) in
               zip(m.jacobian_entries, expected))
    assert len(m.jacobian_entries) == 4 * 12  # x_{i+1}, x_{i-2}, x_{i-1}, x_i
    assert sp.simplify(m.divergence + 12) == 0
    rows, cols = m.jacobian_sparsity
    assert rows.tolist() == [i for i, _, _ in expected] and cols.dtype == np.int64


@pytest.fixture
def tape_only(monkeypatch):
    """Every model compiled in the test goes to the tape layout."""
    monkeypatch.setattr(comp, "STRAIGHT_LINE_MAX_STATEMENTS", 0)
    monkeypatch.setattr(comp, "STRAIGHT_LINE_MAX_DIM", 0)


def _kernels(m: dynsys.Model, y: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    c = m.compiled
    return {"rhs": c.eval_rhs(0.3, y, p), "jac": c.eval_jac(0.3, y, p),
            "dfdp": c.eval_dfdp(0.3, y, p), "obs": c.eval_obs(0.3, y, p),
            "jsp": c.eval_jsp(0.3, y, p)}


def test_tape_kernels_equal_straight_line_kernels_and_numpy(monkeypatch):
    """The tape layout of a model computes what its straight-line layout computes, to a few
    rounding errors (the two evaluate the same expressions in different association orders:
    relative 1e-13), and both equal NumPy's evaluation of the SymPy expressions."""
    m = _all_functions_model("all functions")
    y = np.array([[0.7, 1.3, 2.1], [0.2, 0.9, 0.4], [1.5, 2.5, 0.05]])
    p = m.param_vector()
    straight = _kernels(m, y, p)
    assert not hasattr(m.compiled._module, "_TAPES")
    monkeypatch.setattr(comp, "STRAIGHT_LINE_MAX_STATEMENTS", 0)
    monkeypatch.setattr(comp, "STRAIGHT_LINE_MAX_DIM", 0)
    m2 = _all_functions_model("all functions, tape")
    assert hasattr(m2.compiled._module, "_TAPES")
    tape = _kernels(m2, y, p)
    for key in straight:
        np.testing.assert_allclose(tape[key], straight[key], rtol=1e-13, atol=1e-13,
                                   err_msg=key)
    f = sp.lambdify((m.state_symbols, m.param_symbols), list(m.equations))
    for row, out in zip(y, tape["rhs"]):
        np.testing.assert_allclose(out, np.array(f(row, p), dtype=float), rtol=1e-13)
    rows, cols = m2.compiled.jac_rows, m2.compiled.jac_cols
    np.testing.assert_array_equal(tape["jac"][:, rows, cols], tape["jsp"])
    dense = sp.lambdify((m.state_symbols, m.param_symbols), m.jacobian)
    np.testing.assert_allclose(tape["jac"][0], np.array(dense(y[0], p), dtype=float),
                               rtol=1e-12)


def test_tape_interpreter_ops_and_register_reuse():
    """A long chain reuses registers (its file stays small) and every value is right."""
    x = sp.Symbol("x", real=True)
    exprs = [sum((x + k) ** 2 for k in range(50)), sp.exp(-x) * sp.cos(3 * x)]
    reps, red = sp.cse(exprs)
    tp = build_tape(reps, list(enumerate(red)), 2, {x: 0}, {}, sp.Symbol("t"))
    check_tape(tp.op, tp.a, tp.b, tp.dst, tp.consts, tp.n_reg, tp.n_out, 1, 0)
    assert tp.n_reg <= 6 < len(tp.op)
    out = np.zeros(2)

    import numba

    @numba.njit
    def ev(op, a, b, dst, consts, n_reg, t, y, out):
        run_tape(op, a, b, dst, consts, n_reg, t, y, np.zeros(0), out)

    ev(tp.op, tp.a, tp.b, tp.dst, tp.consts, tp.n_reg, 0.0, np.array([0.37]), out)
    # common subexpressions are computed where first needed: Lorenz-96's right-hand side on
    # 300 sites (about 600 subexpressions) needs a handful of registers, not one per value
    m = lorenz96(300)
    syms = {s_: i for i, s_ in enumerate(m.state_symbols)}
    reps, red = sp.cse(list(m.equations))
    big = build_tape(reps, list(enumerate(red)), 300, syms, {m.param_symbols[0]: 0},
                     sp.Symbol("t"))
    assert big.n_reg <= 16 < len(reps)
    xv = 0.37
    assert out[0] == pytest.approx(sum((xv + k) ** 2 for k in range(50)), rel=1e-15)
    assert out[1] == pytest.approx(math.exp(-xv) * math.cos(3 * xv), rel=1e-15)


def test_check_tape_refuses_every_index_out_of_range():
    x = sp.Symbol("x", real=True)
    tp = build_tape([], [(0, 2 * x + 1)], 1, {x: 0}, {}, sp.Symbol("t"))
    args = (tp.op, tp.a, tp.b, tp.dst, tp.consts, tp.n_reg, tp.n_out)
    check_tape(*args, 1, 0)
    for field, value in (("a", 99), ("dst", 99), ("op", 99), ("b", -5)):
        bad = {k: getattr(tp, k).copy() for k in ("op", "a", "b", "dst")}
        bad[field][-1 if field != "dst" else 0] = value
        with pytest.raises(ValueError):
            check_tape(bad["op"], bad["a"], bad["b"], bad["dst"], tp.consts, tp.n_reg,
                       tp.n_out, 1, 0)
    with pytest.raises(ValueError):
        check_tape(*args, 0, 0)  # reads y[0] of a model without states


def test_tape_module_is_verified_and_refused_when_modified(tape_only):
    m = _all_functions_model("verified tape")
    key = comp._model_key(m)
    source = comp._model_source(m, key)
    comp.verify_kernel_source(source)
    for bad in (source.replace("_TAPES = ((", "_TAPES = ((print('x'), ", 1),
                source.replace("def rhs(t, y, p, out):", "def rhs(t, y, p, out):\n    y[0] = 1",
                               1),
                source.replace("_JAC_ROWS = (", "_JAC_ROWS = (99, ", 1)):
        with pytest.raises(comp.UnsafeKernelError):
            comp.verify_kernel_source(bad)


def test_lattice_boundaries_give_the_closed_form_laplacian_spectra():
    r"""Diffusion :math:`u_i' = (u_{i-1} - 2u_i + u_{i+1})/h^2` on 16 sites: Neumann
    (mirrored ghost cells) has eigenvalues :math:`-(4/h^2)\sin^2(m\pi/2n)`, periodic
    :math:`-(4/h^2)\sin^2(m\pi/n)` (LeVeque 2007, sec. 2.12); from the compiled Jacobian."""
    n, h = 16, 0.5
    for boundary, arg in (("neumann", lambda k: k * math.pi / (2 * n)),
                          ("periodic", lambda k: k * math.pi / n)):
        m = lattice_ode(f"diffusion {boundary}", ["u"], n,
                        lambda s: {"u": (s("u", -1) - 2 * s("u") + s("u", 1)) / h**2}, {},
                        boundary=boundary)
        ev = np.sort(np.linalg.eigvals(m.compiled.eval_jac(0.0, np.zeros(n), np.zeros(0))).real)
        exact = np.sort([-(4 / h**2) * math.sin(arg(k)) ** 2 for k in range(n)])
        np.testing.assert_allclose(ev, exact, atol=1e-12)
    with pytest.raises(ValueError, match="boundary"):
        lattice_ode("x", ["u"], 4, lambda s: {"u": s("u")}, {}, boundary="dirichlet")
    with pytest.raises(dynsys.ModelError, match="offset"):
        lattice_ode("x", ["u"], 4, lambda s: {"u": s("u", 1.5)}, {})


def _fresh_tangents(monkeypatch, min_dim: int) -> None:
    monkeypatch.setattr(lyap, "_RUNTIME_TANGENT_MIN_DIM", min_dim)
    monkeypatch.setattr(lyap, "_tangent_cache", {})


@pytest.mark.parametrize("method", [{"dt": 0.01}, {"method": "dopri5", "rtol": 1e-10}])
def test_runtime_tangent_equals_the_generated_variational_system(monkeypatch, method):
    """Van der Pol's limit cycle (exponents 0 and negative; rounding does not grow on it):
    the run-time tangent kernel and the generated n + n² + 1 system give the same spectrum and
    trace average to 1e-9, RK4 and DOPRI5 (the same steps; only the association order of
    J·Q differs)."""
    m = van_der_pol()
    opts = dict(T=60.0, transient=20.0, **method)
    _fresh_tangents(monkeypatch, 10**9)
    symbolic = lyap.lyapunov_spectrum(m, [2.0, 0.0], **opts)
    assert not lyap.tangent_system(m).runtime
    _fresh_tangents(monkeypatch, 1)
    runtime = lyap.lyapunov_spectrum(m, [2.0, 0.0], **opts)
    assert lyap.tangent_system(m).runtime
    np.testing.assert_allclose(runtime.exponents, symbolic.exponents, atol=1e-9)
    np.testing.assert_allclose(runtime.trace_average, symbolic.trace_average, atol=1e-9)
    assert abs(runtime.exponents[0, 0]) < 2e-2


def _lorenz96_file(tmp_path, n: int) -> str:
    lines = ['name = "Lorenz-96"', 'kind = "ode"',
             "states = [" + ", ".join(f'"x{i}"' for i in range(n)) + "]",
             "[parameters]", "F = { default = 8.0 }", "[equations]"]
    lines += [f'x{i} = "(x{(i + 1) % n} - x{(i - 2) % n})*x{(i - 1) % n} - x{i} + F"'
              for i in range(n)]
    path = tmp_path / "lorenz96.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_lorenz96_40_from_a_model_file_k_vectors_and_the_sum_rule(tmp_path):
    """Lorenz-96, N = 40, F = 8, from a model file: the first 5 exponents with ``k = 5``
    (5 tangent vectors integrated) equal the first 5 of the full spectrum (Benettin's
    vectors do not depend on the later ones: to rounding), λ₁ lies in 1.6-1.8 (≈ 1.69 is the
    value commonly quoted for N = 40, F = 8; the block error bar at T = 200 is ≈ 0.02) and
    the full spectrum sums to ⟨tr J⟩ = -40 (the trace itself exactly; the exponents' sum to
    RK4's error in the volume growth, (λh)^5/120 per step and direction with local rates |λ|
    up to ~10 at h = 0.01: 1e-4)."""
    m = load_model(_lorenz96_file(tmp_path, 40))
    assert m.dim == 40 and lyap.tangent_system(m).runtime
    y0 = 8.0 + 0.01 * np.arange(40) / 40
    opts = dict(T=200.0, transient=20.0, dt=0.01)
    five = dynsys.lyapunov_spectrum(m, y0, k=5, **opts)
    full = dynsys.lyapunov_spectrum(m, y0, **opts)
    assert five.exponents.shape == (1, 5) and five.status[0] == 0
    np.testing.assert_allclose(five.exponents[0], full.exponents[0, :5], atol=1e-10)
    assert 1.6 < five.exponents[0, 0] < 1.8
    assert full.exponents[0].sum() == pytest.approx(-40.0, abs=1e-4)
    assert full.trace_average[0] == pytest.approx(-40.0, abs=1e-9)


def test_large_lattice_spectrum_is_the_neumann_closed_form_and_scipys():
    r"""Allen–Cahn-like lattice :math:`u_i' = D\Delta_h u_i + a u_i - u_i^3` on 120 cells of
    a line of length 10 (tape kernels) at its equilibrium :math:`u = 0`, where the Jacobian
    :math:`J` is constant and symmetric: the finite-time exponents of ``k = 4`` vectors started
    at :math:`E = (e_0 \dots e_3)` are exactly the Benettin sums of :math:`\ln R_{ii}/T` of
    the QR factorisations (NumPy's) of the exact propagator :math:`e^{J\Delta}` (from NumPy's
    ``eigh``) applied every :math:`\Delta = 0.1`, and tend to
    :math:`a - D\mu_{0..3}`, :math:`\mu_m = (4/h^2)\sin^2(m\pi/2n)`.  RK4 at
    :math:`4D/h^2\,dt = 2.3` (inside its stability interval, 2.78) is accurate to 1e-6 on
    the slow modes.  The SciPy backend (NumPy's dense Jacobian, DOP853: no shared code) gives
    the same finite-time exponents at T = 4 to 1e-6."""
    n, L, D, a = 120, 10.0, 1.0, 0.05
    h = L / n
    m = lattice_ode("Allen-Cahn", ["u"], n, lambda s: {
        "u": s.p["D"] * (s("u", -1) - 2 * s("u") + s("u", 1)) / h**2 + s.p["a"] * s("u")
        - s("u") ** 3}, {"D": D, "a": a}, boundary="neumann")
    assert hasattr(m.compiled._module, "_TAPES")
    T = 100.0
    res = dynsys.lyapunov_spectrum(m, np.zeros(n), T=T, dt=0.004, renorm=0.1, k=4)
    lam, vec = np.linalg.eigh(m.compiled.eval_jac(0.0, np.zeros(n), m.param_vector()))
    step = vec @ (np.exp(lam * 0.1)[:, None] * vec.T)
    q, total = np.eye(n)[:, :4], np.zeros(4)
    for _ in range(1000):
        q, r = np.linalg.qr(step @ q)
        total += np.log(np.abs(np.diag(r)))
    np.testing.assert_allclose(res.exponents[0], total / T, atol=1e-6)
    mus = np.array([4 / h**2 * math.sin(k * math.pi / (2 * n)) ** 2 for k in range(4)])
    np.testing.assert_allclose(np.sort(lam)[::-1][:4], a - D * mus, atol=1e-10)
    opts = dict(T=4.0, k=4, method="dopri5", rtol=1e-10, atol=1e-12, renorm=0.5)
    ours = dynsys.lyapunov_spectrum(m, np.zeros(n), **opts)
    ref = dynsys.lyapunov_spectrum(m, np.zeros(n), backend="scipy", **opts)
    np.testing.assert_allclose(ours.exponents, ref.exponents, atol=1e-6)


def test_brusselator_turing_points_are_the_exact_discrete_thresholds():
    r"""A 1D Brusselator (A = 2, D_u = 1, D_v = 8, h = 0.5, 32 cells, Neumann; 64 states)
    continued in B from 2 to 3.2: every branch point of the homogeneous state is a Turing
    threshold :math:`B_m = (1 + D_u\mu_m)(A^2 + D_v\mu_m)/(D_v\mu_m)`,
    :math:`\mu_m = (4/h^2)\sin^2(m\pi/2N)`, to 1e-8, and the first is their minimum; modes
    with thresholds 0.004 apart are resolved (a step is halved while the number of unstable
    eigenvalues would change by two)."""
    n, L = 32, 16.0
    m = brusselator_1d(n=n, L=L, B=2.0)
    x0 = np.concatenate([np.full(n, 2.0), np.full(n, 1.0)])
    br = dynsys.continue_equilibrium(m, "B", 3.2, x0=x0, params={"B": 2.0})
    bps = sorted(sp_.param for sp_ in br.special_points if sp_.type == "branch_point")
    h = L / n
    mus = [4 / h**2 * math.sin(k * math.pi / (2 * n)) ** 2 for k in range(1, n)]
    thresholds = sorted((1 + mu) * (4 + 8 * mu) / (8 * mu) for mu in mus)
    inside = [b for b in thresholds if b < 3.2]
    assert len(bps) == len(inside)
    np.testing.assert_allclose(bps, inside, atol=1e-8)
    assert bps[0] == pytest.approx(brusselator_turing_threshold(n=n, L=L)[0], abs=1e-8)


def test_limits_are_work_not_state_counts(monkeypatch):
    """A 300-state model is an ordinary model now; what is bounded is the total expression
    size, dense matrices and the tangent space, each with one clear error before work."""
    m = lorenz96(300)
    assert m.dim == 300 and len(m.jacobian_entries) == 1200
    monkeypatch.setattr(limits, "MAX_MODEL_NODES", 1000)
    with pytest.raises(limits.LimitError, match="MAX_MODEL_NODES"):
        lorenz96(300)
    monkeypatch.setattr(limits, "MAX_MODEL_NODES", 2_000_000)
    monkeypatch.setattr(limits, "MAX_DENSE_ENTRIES", 10_000)
    with pytest.raises(limits.LimitError, match="MAX_DENSE_ENTRIES"):
        _ = lorenz96(150).jacobian
    small = lorenz96(110)
    with pytest.raises(limits.LimitError, match="k="):
        dynsys.lyapunov_spectrum(small, np.full(110, 8.0), T=1.0, dt=0.01)
    assert dynsys.lyapunov_spectrum(small, np.full(110, 8.0), T=1.0, dt=0.01,
                                    k=2).exponents.shape == (1, 2)


def test_runtime_tangent_kernel_applies_the_sparse_jacobian():
    """``CompiledModel.tangent`` on ``[y, Q (n × k), s]`` returns ``[f, J Q, tr J]`` with J
    from the dense compiled Jacobian (independent kernel), for k = 1 and k = 3."""
    m = lorenz96(9)
    c = m.compiled
    rng = np.random.default_rng(0)
    y, p = rng.normal(size=9), m.param_vector()
    j = c.eval_jac(0.0, y, p)
    for k in (1, 3):
        q = rng.normal(size=(9, k))
        Y = np.concatenate([y, q.ravel(), [0.0]])
        out = np.empty_like(Y)
        _eval_vec(c.tangent, 0.0, Y[None], p, out[None])
        np.testing.assert_allclose(out[:9], c.eval_rhs(0.0, y, p), rtol=1e-14)
        np.testing.assert_allclose(out[9:-1].reshape(9, k), j @ q, rtol=1e-12, atol=1e-12)
        assert out[-1] == pytest.approx(np.trace(j), rel=1e-14)
