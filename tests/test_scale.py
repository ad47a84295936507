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
import dynsys.analysis.lyapunov.spectrum as lyap
import dynsys.core.compile as comp
from dynsys.core import limits
from dynsys.core.compile import _eval_vec
from dynsys.core.modelfile import load_model
from dynsys.core.tape import build_tape, check_tape, run_tape
from dynsys.models.classic import henon_map, van_der_pol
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


# ------------------------------------------------------------- sparse Newton and continuation
def _turing_thresholds(n: int, L: float, A: float = 2.0, Du: float = 1.0,
                       Dv: float = 8.0) -> list[float]:
    r"""Every discrete Turing threshold :math:`B_m = (1 + D_u\mu_m)(A^2 + D_v\mu_m)/(D_v\mu_m)`,
    :math:`\mu_m = (4/h^2)\sin^2(m\pi/2n)`, :math:`m = 1 \dots n-1`, sorted."""
    h = L / n
    mus = [4 / h**2 * math.sin(k * math.pi / (2 * n)) ** 2 for k in range(1, n)]
    return sorted((1 + Du * mu) * (A**2 + Dv * mu) / (Dv * mu) for mu in mus)


def _brusselator_branch(n: int, L: float, stop: float, **kw):
    m = brusselator_1d(n=n, L=L, B=2.0)
    x0 = np.concatenate([np.full(n, 2.0), np.full(n, 1.0)])
    return dynsys.continue_equilibrium(m, "B", stop, x0=x0, params={"B": 2.0}, **kw)


def test_lu_determinant_sign_equals_slogdet_on_random_sparse_matrices():
    """The sign and log-modulus of det A from SuperLU's factors (permutation parities times the
    signs of diag U) equal NumPy's dense ``slogdet`` (LAPACK getrf: independent code) on random
    sparse matrices of either sign, with and without a structurally awkward pattern; the
    permutation parity equals the sign of the permutation matrix's dense determinant."""
    from scipy import sparse

    from dynsys.core import sparse_linear as sl

    rng = np.random.default_rng(3)
    signs = set()
    for n in (1, 2, 7, 40, 300):
        for _ in range(4):
            a = sparse.random(n, n, density=min(1.0, 4.0 / n), random_state=rng, format="csc")
            a = a + sparse.diags(rng.standard_normal(n))
            a = a[rng.permutation(n)]  # rows shuffled: pivoting needed
            sign, logdet = sl.lu_sign_logdet(sl.lu(a))
            ref = np.linalg.slogdet(a.toarray())
            assert sign == ref.sign
            assert logdet == pytest.approx(ref.logabsdet, rel=1e-12, abs=1e-10)
            signs.add(sign)
    assert signs == {1.0, -1.0}
    for _ in range(20):
        perm = rng.permutation(9)
        assert sl.permutation_parity(perm) == round(np.linalg.det(np.eye(9)[perm]))
    singular = sparse.csc_matrix(np.array([[1.0, 2.0], [2.0, 4.0]]))
    assert sl.lu(singular) is None
    with pytest.raises(ValueError, match="permutation"):
        sl.permutation_parity(np.array([0, 0, 1]))
    with pytest.raises(TypeError, match="SuperLU"):
        sl.lu_sign_logdet(np.eye(2))
    with pytest.raises(TypeError, match="scipy.sparse"):
        sl.lu(np.eye(3))
    with pytest.raises(ValueError, match="linear_algebra"):
        sl.choose_sparse(10, 10, "fast")


def test_rightmost_eigenvalues_are_the_closed_form_brusselator_spectrum():
    r"""On the 1D Brusselator's homogeneous state every eigenvalue is one of the 2 × 2 mode
    matrices :math:`\begin{pmatrix} B - 1 - D_u\mu_m & A^2 \\ -B & -A^2 - D_v\mu_m\end{pmatrix}`
    (closed form); ARPACK's shift-invert set is their rightmost ones, to 1e-10, and contains at
    least the Bendixson radius (so the count of unstable ones is complete)."""
    from dynsys.core import sparse_linear as sl

    n, L, A, B = 128, 64.0, 2.0, 3.1
    m = brusselator_1d(n=n, L=L, B=B)
    x = np.concatenate([np.full(n, A), np.full(n, B / A)])
    ev = sl.rightmost_eigenvalues(m.compiled.eval_jac_sparse(0.0, x, m.param_vector()))
    h = L / n
    exact = []
    for k in range(n):
        mu = 4 / h**2 * math.sin(k * math.pi / (2 * n)) ** 2
        exact += list(np.linalg.eigvals([[B - 1 - mu, A**2], [-B, -A**2 - 8 * mu]]))
    exact = np.array(exact, dtype=complex)
    exact = exact[np.lexsort((-exact.imag, -exact.real))]
    assert np.max(np.abs(ev)) >= sl.bendixson_radius(
        m.compiled.eval_jac_sparse(0.0, x, m.param_vector()))[1] and ev.size >= sl.K_MIN
    np.testing.assert_allclose(ev, exact[:ev.size], atol=1e-10)
    assert np.count_nonzero(ev.real > 0) == np.count_nonzero(exact.real > 0) > 0


def test_brusselator_256_states_sparse_continuation_finds_every_turing_threshold():
    r"""The 1D Brusselator with 128 cells (256 states, L = 64; above the crossover: the sparse
    path is chosen) continued in B from 2 to 3.5: all 16 branch points equal the exact discrete
    Turing thresholds to 1e-8.  The tolerance: each is located to ``locate_tol = 1e-11`` in
    arclength by the secant on the LU determinant (the parameter moves by at most that), and the
    homogeneous branch is exact (u = A, v = B/A), so only rounding in the corrected point adds
    to it; measured errors are about 1e-12."""
    br = _brusselator_branch(128, 64.0, 3.5)
    assert br.meta["method"].endswith("sparse LU")
    bps = sorted(s.param for s in br.special_points if s.type == "branch_point")
    inside = [b for b in _turing_thresholds(128, 64.0) if b < 3.5]
    assert len(inside) == 16 and len(bps) == 16
    np.testing.assert_allclose(bps, inside, atol=1e-8)
    assert bps[0] == pytest.approx(brusselator_turing_threshold(n=128, L=64.0)[0], abs=1e-8)
    # stability from the rightmost eigenvalues: stable below the first threshold only
    below = br.param_values < inside[0] - 1e-9
    assert np.all(br.stable[below]) and not np.any(br.stable[br.param_values > inside[0] + 1e-9])
    assert br.eigenvalues.shape[1] < 256  # the rightmost ones, not the spectrum


def test_brusselator_512_states_sparse_continuation_finds_every_turing_threshold():
    """256 cells (512 states, h = 0.5, L = 128), B from 2 to 3.2: 22 thresholds, the closest
    two 1.3e-4 apart, each located to 1e-8 (tolerance as for 256 states)."""
    br = _brusselator_branch(256, 128.0, 3.2)
    bps = sorted(s.param for s in br.special_points if s.type == "branch_point")
    inside = [b for b in _turing_thresholds(256, 128.0) if b < 3.2]
    assert len(inside) == 22 and len(bps) == 22
    np.testing.assert_allclose(bps, inside, atol=1e-8)


@pytest.mark.slow
def test_brusselator_2048_states_sparse_continuation_finds_every_turing_threshold():
    """1024 cells of the same line (L = 64, h = 1/16: the PDE refined, 2048 states), B from 2
    to 3.5: its 15 thresholds to 1e-8 (compiling the model takes about half a minute)."""
    br = _brusselator_branch(1024, 64.0, 3.5)
    bps = sorted(s.param for s in br.special_points if s.type == "branch_point")
    inside = [b for b in _turing_thresholds(1024, 64.0) if b < 3.5]
    assert len(bps) == len(inside) == 15
    np.testing.assert_allclose(bps, inside, atol=1e-8)


def test_sparse_path_equals_dense_path_on_a_64_state_brusselator():
    """32 cells (64 states), forced onto each path: the same points (the same corrector
    iteration; only the LU's rounding differs) to 1e-9, the same stability, the same branch
    points to 1e-9, and the rightmost eigenvalues stored by the sparse path equal the leading
    ones of the dense spectrum.  (The dense path also reports neutral saddles, which the
    sparse tests do not look for.)"""
    dense = _brusselator_branch(32, 16.0, 3.2, linear_algebra="dense")
    sparse_ = _brusselator_branch(32, 16.0, 3.2, linear_algebra="sparse")
    assert len(dense) == len(sparse_)
    np.testing.assert_allclose(sparse_.states, dense.states, atol=1e-9)
    np.testing.assert_allclose(sparse_.param_values, dense.param_values, atol=1e-9)
    np.testing.assert_array_equal(sparse_.stable, dense.stable)

    def points(br):
        return [(s.type, s.param) for s in br.special_points if s.type != "neutral_saddle"]

    assert [t for t, _ in points(sparse_)] == [t for t, _ in points(dense)] == \
        ["branch_point", "branch_point"]
    np.testing.assert_allclose([p for _, p in points(sparse_)], [p for _, p in points(dense)],
                               atol=1e-9)
    k = sparse_.eigenvalues.shape[1]
    np.testing.assert_allclose(sparse_.eigenvalues[:, :8], dense.eigenvalues[:, :8], atol=1e-9)
    assert k < 64


def _bratu(n: int) -> dynsys.Model:
    r"""Bratu's problem :math:`u'' + \lambda e^u = 0` on (0, 1), u(0) = u(1) = 0, as the flow
    :math:`\dot u_i = (u_{i-1} - 2u_i + u_{i+1})/h^2 + \lambda e^{u_i}` of its ``n`` interior
    grid values, :math:`h = 1/(n + 1)`."""
    u = sp.symbols(f"u0:{n}", real=True)
    lam = sp.Symbol("lam", real=True)
    pad = [sp.Integer(0), *u, sp.Integer(0)]
    h2 = sp.Integer(n + 1) ** 2
    eqs = [(pad[i] - 2 * pad[i + 1] + pad[i + 2]) * h2 + lam * sp.exp(pad[i + 1])
           for i in range(n)]
    return dynsys.ODE(f"Bratu {n}", list(u), eqs, {"lam": 0.0})


def test_bratu_fold_on_the_sparse_path_is_the_continuum_fold_by_richardson():
    r"""The Bratu lattice with 127 (sparse path by default) and 63 interior points, continued in
    λ from u = 0: one fold each.  The discrete folds converge as :math:`h^2` (the centred
    Laplacian), and Richardson's extrapolation :math:`(4\lambda_h - \lambda_{2h})/3` equals the
    continuum fold :math:`\lambda^* = 8z^2/\cosh^2 z` with :math:`z = \coth z`, the maximum
    of :math:`\lambda = \theta^2/(2\cosh^2(\theta/4))`, :math:`z = \theta/4` (Bratu's
    closed-form solution :math:`u = -2\ln[\cosh((x - 1/2)\theta/2)/\cosh(\theta/4)]`;
    :math:`z` from a SciPy root here) to 1e-7 (the O(h⁴) remainder).  The fold is where the
    sign of det H_x from the LU factors changes: it differs at the two computed points around
    it, and the fold's eigenvector is a null vector of H_x there."""
    from scipy.optimize import brentq

    from dynsys.analysis.continuation.curve import ArclengthOptions
    from dynsys.core import sparse_linear as sl

    q = brentq(lambda z: z - 1.0 / math.tanh(z), 0.5, 3.0)
    lam_star = 8.0 * q**2 / math.cosh(q) ** 2
    assert lam_star == pytest.approx(3.513830719, abs=1e-9)
    opts = ArclengthOptions(ds=0.05, ds_max=0.5, max_points=40)
    folds = {}
    for n in (63, 127):
        m = _bratu(n)
        br = dynsys.continue_equilibrium(m, "lam", 4.0, x0=np.zeros(n), params={"lam": 0.0},
                                         options=opts, linear_algebra="auto" if n > 96
                                         else "sparse")
        (fold,) = br.special_points
        assert fold.type == "fold" and br.meta["method"].endswith("sparse LU")
        folds[n] = fold.param
        i = fold.index
        signs = [sl.lu_sign_logdet(sl.lu(m.compiled.eval_jac_sparse(
            0.0, br.states[j], m.param_vector({"lam": br.param_values[j]}))))[0]
            for j in (i, i + 1)]
        assert signs[0] == -signs[1]
        q_vec = np.asarray(fold.data["eigenvector"])
        jf = m.compiled.eval_jac_sparse(0.0, fold.state, m.param_vector({"lam": fold.param}))
        assert np.linalg.norm(jf @ q_vec) < 1e-6 * abs(jf).max()  # the null vector
    assert folds[63] < folds[127] < lam_star
    assert (4 * folds[127] - folds[63]) / 3 == pytest.approx(lam_star, abs=1e-7)


def test_bratu_fold_sparse_equals_dense():
    """31 interior points, both paths forced: the same fold to 1e-9."""
    from dynsys.analysis.continuation.curve import ArclengthOptions

    m = _bratu(31)
    opts = ArclengthOptions(ds=0.05, ds_max=0.5, max_points=40)
    folds = [dynsys.continue_equilibrium(m, "lam", 4.0, x0=np.zeros(31), params={"lam": 0.0},
                                         options=opts, linear_algebra=la).points_of("fold")
             for la in ("dense", "sparse")]
    assert len(folds[0]) == len(folds[1]) == 1
    assert folds[1][0].param == pytest.approx(folds[0][0].param, abs=1e-9)


def test_homogeneous_hopf_of_the_diffusive_brusselator_on_the_sparse_path():
    r"""The Brusselator with :math:`D_u = D_v = 1` (no Turing instability) on 64 cells (128
    states, sparse path): mode :math:`m` of the Laplacian has the Jacobian
    :math:`\begin{pmatrix} B - 1 - \mu_m & A^2 \\ -B & -A^2 - \mu_m\end{pmatrix}`, whose trace
    vanishes with a positive determinant at :math:`B = 1 + A^2 + 2\mu_m`: the homogeneous
    Hopf :math:`B = 1 + A^2 = 5` (:math:`\mu_0 = 0`, as without diffusion, frequency
    :math:`A = 2`) and three more below 5.2, each located to 1e-8 (measured about 1e-14: the
    secant on the real part of the crossing pair, which is linear in B).  The first Lyapunov
    coefficient of the homogeneous Hopf (sparse eigenvectors, central differences of the
    sparse Jacobian) is that of the 2-state Brusselator divided by the number of cells: on the
    invariant homogeneous subspace the normalised :math:`q, p` are the 2-state ones over
    :math:`\sqrt n`, and the cubic form of the invariant formula scales as :math:`1/n`; the
    2-state value comes from SymPy's exact derivatives (-1/6 at A = 2), to 1e-5 (finite
    differences of step 1e-4)."""
    n, L = 64, 32.0
    m = brusselator_1d(n=n, L=L, A=2.0, B=4.5, Du=1.0, Dv=1.0)
    x0 = np.concatenate([np.full(n, 2.0), np.full(n, 2.25)])
    br = dynsys.continue_equilibrium(m, "B", 5.2, x0=x0, params={"B": 4.5})
    assert br.meta["method"].endswith("sparse LU")
    h = L / n
    exact = sorted(5.0 + 2 * 4 / h**2 * math.sin(k * math.pi / (2 * n)) ** 2 for k in range(n))
    exact = [b for b in exact if b < 5.2]
    hopfs = br.points_of("hopf")
    assert [s.type for s in br.special_points] == ["hopf"] * len(exact) == ["hopf"] * 4
    np.testing.assert_allclose([s.param for s in hopfs], exact, atol=1e-8)
    assert hopfs[0].data["frequency"] == pytest.approx(2.0, abs=1e-8)
    u, v = sp.symbols("u v", real=True)
    a_, b_ = sp.symbols("A B", real=True)
    two = dynsys.ODE("Brusselator", [u, v], [a_ - (b_ + 1) * u + u**2 * v, b_ * u - u**2 * v],
                     {"A": 2.0, "B": 5.0})
    _, l1_two = dynsys.analysis.continuation.normal_forms.first_lyapunov_coefficient(
        two, [2.0, 2.5], method="symbolic")
    assert l1_two == pytest.approx(-1 / 6, rel=1e-12)
    assert hopfs[0].data["criticality"] == "supercritical"
    assert n * hopfs[0].data["first_lyapunov"] == pytest.approx(l1_two, rel=1e-5)
    assert np.all(br.stable[br.param_values < 5.0 - 1e-9])
    assert not np.any(br.stable[br.param_values > 5.0 + 1e-9])


def test_newton_and_find_equilibria_on_a_sparse_brusselator():
    """384 states (Newton's sparse path by default): every seed near the homogeneous state
    converges to (A, B/A) (closed form) to 1e-12, as with the compiled dense Newton (the same
    iteration, to one step where rounding meets the tolerance); find_equilibria returns it,
    with its rightmost eigenvalues and eigenvectors and its type (a saddle above the Turing
    threshold: the closed-form count of unstable modes)."""
    from dynsys.analysis.orbits.equilibria import newton_batch
    from dynsys.core import sparse_linear as sl

    n, B = 192, 3.0
    m = brusselator_1d(n=n, L=96.0, B=B)
    p = m.param_vector()
    assert sl.choose_sparse(2 * n, m.compiled.nnz, min_dim=sl.NEWTON_SPARSE_MIN_DIM)
    exact = np.concatenate([np.full(n, 2.0), np.full(n, B / 2.0)])
    seeds = exact + 0.01 * np.random.default_rng(1).standard_normal((6, 2 * n))
    x, status, its, resid = newton_batch(m, seeds, p)
    xd, status_d, its_d, _ = newton_batch(m, seeds, p, linear_algebra="dense")
    assert np.all(status == 0) and np.all(status_d == 0)
    np.testing.assert_allclose(x, np.broadcast_to(exact, x.shape), atol=1e-12)
    np.testing.assert_allclose(x, xd, atol=1e-12)
    assert np.all(np.abs(its - its_d) <= 1)  # the last step may meet the tolerance or not
    res = dynsys.find_equilibria(m, seeds=seeds)
    (eq,) = res.equilibria
    np.testing.assert_allclose(eq.point, exact, atol=1e-12)
    unstable = sum(b < B for b in _turing_thresholds(n, 96.0))
    assert eq.type == "saddle" and np.count_nonzero(eq.eigenvalues.real > 0) == unstable
    assert eq.eigenvectors.shape == (2 * n, eq.eigenvalues.size)
    jac = m.compiled.eval_jac_sparse(0.0, eq.point, p)
    np.testing.assert_allclose(jac @ eq.eigenvectors, eq.eigenvectors * eq.eigenvalues,
                               atol=1e-9)
    ds = res.to_xarray()
    assert ds["eigenvalues"].shape == (1, eq.eigenvalues.size)
    with pytest.raises(ValueError, match="linear_algebra"):
        newton_batch(m, seeds, p, linear_algebra="banded")
    with pytest.raises(ValueError, match="linear_algebra"):
        dynsys.continue_equilibrium(m, "B", 3.1, x0=exact, linear_algebra=None)
    with pytest.raises(ValueError, match="for flows"):
        dynsys.continue_equilibrium(henon_map(), "a", 1.0, linear_algebra="sparse")


# ------------------------------------------ periodic orbits and cycles on the run-time tangent
def _hopf_chain(n_extra: int = 6, mu: float = 0.5, omega: float = 1.3) -> dynsys.Model:
    r"""The planar Hopf normal form :math:`\dot x = \mu x - \omega y - x r^2`,
    :math:`\dot y = \omega x + \mu y - y r^2` with a chain of decaying states
    :math:`\dot z_i = -c_i z_i + x z_{i-1}`, :math:`c_i = 0.3 + 0.2 i`.  The cycle
    :math:`r = \sqrt\mu`, :math:`z = 0` has the period :math:`T = 2\pi/\omega`; the monodromy
    is block triangular (the plane does not see :math:`z`, the :math:`z` block is lower
    triangular), so its multipliers are :math:`1`, :math:`e^{-2\mu T}` and
    :math:`e^{-c_i T}` exactly, while :math:`J Q` couples the states."""
    x, y = sp.symbols("x y", real=True)
    zs = sp.symbols(f"z0:{n_extra}", real=True)
    mu_, om_ = sp.symbols("mu omega", real=True)
    r2 = x**2 + y**2
    eqs = [mu_ * x - om_ * y - x * r2, om_ * x + mu_ * y - y * r2]
    eqs += [-(0.3 + 0.2 * i) * z + (x * zs[i - 1] if i else 0) for i, z in enumerate(zs)]
    return dynsys.ODE(f"Hopf chain {n_extra}", [x, y, *zs], eqs, {"mu": mu, "omega": omega})


def _hopf_chain_multipliers(n_extra: int, mu: float, T: float) -> np.ndarray:
    rates = np.concatenate([[0.0, 2 * mu], 0.3 + 0.2 * np.arange(n_extra)])
    return np.sort(np.exp(-rates * T))[::-1]


def test_periodic_orbit_on_the_runtime_tangent_equals_the_generated_system(monkeypatch):
    """Eight states: find_periodic_orbit advances Φ with the run-time kernel (J Φ from the
    non-zeros, ``model.tangent()`` never built) and gives the period, point and multipliers of
    the generated n + n² system to 1e-9, and the closed forms (T = 2π/ω, r = √μ, z = 0,
    multipliers 1, e^{-2μT}, e^{-c_i T}) to 1e-8."""
    import dynsys.analysis.orbits.periodic as periodic

    m = _hopf_chain(6)
    T = 2 * np.pi / 1.3
    y0 = np.concatenate([[0.7, 0.0], np.full(6, 0.01)])

    def no_tangent(self):
        raise AssertionError("the symbolic tangent system was built")

    with monkeypatch.context() as mp:
        mp.setattr(dynsys.Model, "tangent", no_tangent)
        runtime = dynsys.find_periodic_orbit(m, y0, period=1.01 * T)
    monkeypatch.setattr(periodic, "RUNTIME_TANGENT_MIN_DIM", 10**9)
    symbolic = dynsys.find_periodic_orbit(m, y0, period=1.01 * T)
    assert runtime.status == symbolic.status == 0
    assert runtime.period == pytest.approx(symbolic.period, abs=1e-9)
    np.testing.assert_allclose(runtime.point, symbolic.point, atol=1e-9)
    np.testing.assert_allclose(runtime.multipliers, symbolic.multipliers, atol=1e-9)
    assert runtime.period == pytest.approx(T, abs=1e-8)
    assert np.hypot(*runtime.point[:2]) == pytest.approx(np.sqrt(0.5), abs=1e-8)
    np.testing.assert_allclose(runtime.point[2:], 0.0, atol=1e-8)
    np.testing.assert_allclose(np.abs(runtime.multipliers), _hopf_chain_multipliers(6, 0.5, T),
                               atol=1e-8)
    assert runtime.trivial == 0 and runtime.stability == "stable"


def test_period_two_orbit_of_a_map_on_the_runtime_tangent(monkeypatch):
    r"""Seven states: the logistic map :math:`x \mapsto r x (1 - x)` with a lower-triangular
    chain :math:`z_i \mapsto c_i z_i + x z_{i-1}`.  Its period-2 orbit is
    :math:`x_\pm = (r + 1 \pm \sqrt{(r - 3)(r + 1)})/2r`, :math:`z = 0`, with the multipliers
    :math:`4 + 2r - r^2` and :math:`c_i^2` (closed forms, to 1e-10); the run-time tangent map
    and the generated one agree to 1e-12."""
    import dynsys.analysis.orbits.periodic as periodic

    x = sp.Symbol("x", real=True)
    zs = sp.symbols("z0:6", real=True)
    r_ = sp.Symbol("r", real=True)
    c = 0.2 + 0.1 * np.arange(6)
    eqs = [r_ * x * (1 - x)] + [c[i] * z + (x * zs[i - 1] if i else 0)
                                for i, z in enumerate(zs)]
    m = dynsys.Map("logistic chain", [x, *zs], eqs, {"r": 3.2})
    r = 3.2
    lo = (r + 1 - math.sqrt((r - 3) * (r + 1))) / (2 * r)
    y0 = np.concatenate([[lo + 0.01], np.full(6, 0.01)])
    runtime = dynsys.find_periodic_orbit(m, y0, period=2, tol=1e-13)
    monkeypatch.setattr(periodic, "RUNTIME_TANGENT_MIN_DIM", 10**9)
    symbolic = dynsys.find_periodic_orbit(m, y0, period=2, tol=1e-13)
    assert runtime.status == symbolic.status == 0
    assert runtime.point[0] == pytest.approx(lo, abs=1e-10)
    np.testing.assert_allclose(runtime.point[1:], 0.0, atol=1e-10)
    exact = np.sort(np.abs(np.concatenate([[4 + 2 * r - r * r], c**2])))[::-1]
    np.testing.assert_allclose(np.abs(runtime.multipliers), exact, atol=1e-10)
    np.testing.assert_allclose(runtime.point, symbolic.point, atol=1e-12)
    np.testing.assert_allclose(runtime.multipliers, symbolic.multipliers, atol=1e-12)


def test_lorenz96_40_travelling_wave_without_any_symbolic_tangent(monkeypatch):
    r"""Lorenz-96 with 40 sites at F = 1.5 settles on a stable travelling wave.  Neither the
    n + n² tangent model nor the n + n² + n sensitivity model is built (both raise): the cycle
    is found in one call and continued over a few points in F.  Independent checks: the period
    equals the return time of a plain trajectory to a section (no tangent), and Liouville's
    formula :math:`\det\Phi(T) = e^{\int_0^T \operatorname{tr} J} = e^{-nT}` (divergence
    :math:`-n`) holds for the multipliers' product to 1e-7 relative in its logarithm; along
    the continued branch the same sum rule holds at every point."""
    import dynsys.analysis.orbits.shooting as shooting
    from dynsys.analysis.continuation.curve import ArclengthOptions

    def refuse(*args, **kwargs):
        raise AssertionError("a symbolic variational system was built")

    monkeypatch.setattr(dynsys.Model, "tangent", refuse)
    monkeypatch.setattr(shooting, "sensitivity_model", refuse)
    n, F = 40, 1.5
    m = lorenz96(n, F=F)
    x0 = F + 0.01 * np.sin(6 * np.pi * np.arange(n) / n) + 1e-3 * np.arange(n) / n
    y = dynsys.integrate(m, x0, (0.0, 1500.0), t_eval=[1500.0]).y[0, -1]
    orbit = dynsys.find_periodic_orbit(m, y)
    assert orbit.status == 0 and orbit.stability == "stable"
    section = dynsys.Hyperplane(tuple(np.eye(n)[0]), float(orbit.point[0]), direction=1)
    tr = dynsys.integrate(m, orbit.point, (0.0, 5.5 * orbit.period), events=section,
                          t_eval=[0.0])
    crossings = tr.t_events[0, 0][np.isfinite(tr.t_events[0, 0])]
    returns = np.diff(crossings[crossings > 1e-6])
    assert returns.size >= 3
    np.testing.assert_allclose(returns, orbit.period, rtol=1e-8)
    log_det = np.sum(np.log(np.abs(orbit.multipliers)))
    assert log_det == pytest.approx(-n * orbit.period, rel=1e-7)
    branch = dynsys.continue_cycle(m, orbit, "F", 1.6,
                                   options=ArclengthOptions(max_points=4, ds=0.02, ds_max=0.05))
    assert branch.param_values.size == 4 and np.all(np.diff(branch.param_values) > 0)
    log_dets = np.sum(np.log(np.abs(branch.eigenvalues)), axis=1)
    np.testing.assert_allclose(log_dets, -n * branch.period, rtol=1e-6)


def test_continue_cycle_runtime_sensitivity_equals_the_generated_system(monkeypatch):
    """Eight states, multiple shooting in μ: the run-time sensitivity kernel ([Φ | w] with the
    forcing f_p) and the generated n + n² + n system give the same branch (parameters,
    periods, states, multipliers) to 1e-8, and both the closed forms r = √μ, T = 2π/ω and
    the multipliers 1, e^{-2μT}, e^{-c_i T} to 1e-8."""
    import dynsys.analysis.orbits.shooting as shooting
    from dynsys.analysis.continuation.curve import ArclengthOptions

    m = _hopf_chain(6)
    T = 2 * np.pi / 1.3
    orbit = dynsys.find_periodic_orbit(m, np.concatenate([[0.7, 0.0], np.zeros(6)]), period=T)
    opts = ArclengthOptions(max_points=5, ds=0.05, ds_max=0.1)
    runtime = dynsys.continue_cycle(m, orbit, "mu", 0.8, options=opts)
    monkeypatch.setattr(shooting, "SENSITIVITY_RUNTIME_MIN_DIM", 10**9)
    symbolic = dynsys.continue_cycle(m, orbit, "mu", 0.8, options=opts)
    assert runtime.param_values.size == symbolic.param_values.size == 5
    for name in ("param_values", "period", "states", "eigenvalues"):
        np.testing.assert_allclose(getattr(runtime, name), getattr(symbolic, name), atol=1e-8,
                                   err_msg=name)
    mu = runtime.param_values
    assert np.ptp(mu) > 0.1
    np.testing.assert_allclose(np.hypot(runtime.states[:, 0], runtime.states[:, 1]),
                               np.sqrt(mu), atol=1e-8)
    np.testing.assert_allclose(runtime.period, T, atol=1e-8)
    for row, mu_i in zip(np.abs(runtime.eigenvalues), mu):
        np.testing.assert_allclose(np.sort(row)[::-1], _hopf_chain_multipliers(6, mu_i, T),
                                   atol=1e-8)


def test_sensitivity_kernel_is_the_jacobian_and_the_parameter_derivative():
    """``CompiledModel.sensitivity`` on ``[y, Q (n × k)]`` with ``p = [p, e]`` returns
    ``[f, J Q + (f_p e) u_k^T]``, J and f_p from the dense compiled kernels (independent), on
    straight-line and tape modules."""
    for m in (lorenz96(9), brusselator_1d(n=60, L=30.0)):
        c = m.compiled
        rng = np.random.default_rng(3)
        n = m.dim
        y, p = 1.0 + 0.1 * rng.normal(size=n), m.param_vector()
        e = rng.normal(size=p.size)
        q = rng.normal(size=(n, 4))
        Y = np.concatenate([y, q.ravel()])
        out = np.empty_like(Y)
        _eval_vec(c.sensitivity, 0.0, Y[None], np.concatenate([p, e]), out[None])
        expected = c.eval_jac(0.0, y, p) @ q
        expected[:, -1] += c.eval_dfdp(0.0, y, p) @ e
        np.testing.assert_allclose(out[:n], c.eval_rhs(0.0, y, p), rtol=1e-14)
        np.testing.assert_allclose(out[n:].reshape(n, 4), expected, rtol=1e-12, atol=1e-11)
