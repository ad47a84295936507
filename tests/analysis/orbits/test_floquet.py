"""Floquet multipliers by the periodic QR algorithm (dynsys.analysis.orbits.floquet) and the
compiled segment blocks of multiple shooting (dynsys.analysis.orbits.shooting)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

from dynsys.analysis.orbits.floquet import periodic_schur, product_multipliers
from dynsys.analysis.orbits.shooting import MultipleShooting, sensitivity_model
from dynsys.core.model import ODE


def _product(blocks):
    p = np.eye(blocks[0].shape[0])
    for b in blocks:
        p = b @ p
    return p


def _match(mu, ref):
    """Largest relative error after pairing each reference value with its nearest estimate."""
    mu = list(mu)
    worst = 0.0
    for r in ref:
        k = int(np.argmin([abs(m - r) for m in mu]))
        worst = max(worst, abs(mu.pop(k) - r) / abs(r))
    return worst


@pytest.mark.parametrize("m", [1, 2, 7])
@pytest.mark.parametrize("n", [2, 3, 5])
def test_periodic_schur_matches_eig_of_product_on_benign_blocks(m, n):
    """Random O(1) blocks: the product is well conditioned, so eig of the formed product is a
    valid second method; both agree to rounding (1e-10 relative, products of up to 7 blocks)."""
    rng = np.random.default_rng(10 * m + n)
    blocks = [np.eye(n) + 0.3 * rng.normal(size=(n, n)) for _ in range(m)]
    mu, factors, ok = periodic_schur(blocks)
    assert ok
    # the factors are triangular: the Schur form, not an approximation of it
    assert all(np.allclose(np.tril(f, -1), 0) for f in factors)
    ref = np.linalg.eigvals(_product(blocks))
    assert _match(mu, ref) < 1e-10


def _spread_blocks(m=10, tau=1.0, seed=3):
    """Blocks exp(A tau) of a linear flow with rates +1.8, -1.8 and a focus 0.05 +- 1i, mixed by
    a random rotation: over T = m tau = 10 the multipliers are e^18 = 6.6e7, e^-18 = 1.5e-8 and
    e^{(0.05 +- i) 10} (closed form)."""
    rng = np.random.default_rng(seed)
    q = np.linalg.qr(rng.normal(size=(4, 4)))[0]
    a = np.zeros((4, 4))
    a[0, 0], a[1, 1] = 1.8, -1.8
    a[2:, 2:] = [[0.05, 1.0], [-1.0, 0.05]]
    a = q @ a @ q.T
    blocks = [sl.expm(a * tau) for _ in range(m)]
    T = m * tau
    exact = np.exp(T * np.array([1.8, -1.8, 0.05 + 1j, 0.05 - 1j]))
    return a, blocks, exact


def test_multipliers_of_size_1e8_and_1em8_are_both_accurate():
    """Closed form e^{±18}: the periodic Schur form gets every multiplier to 1e-12 relative,
    while eig of the formed product loses the small one (its error is eps * e^18 ~ 1e-8, as
    large as the multiplier itself) — the reason for the periodic QR."""
    _, blocks, exact = _spread_blocks()
    mu = product_multipliers(blocks)
    assert _match(mu, exact) < 1e-12
    naive = np.linalg.eigvals(_product(blocks))
    assert _match(naive, exact) > 1e-3  # the test can tell the two methods apart


def test_sorted_by_decreasing_modulus_and_conjugate_pairs():
    _, blocks, exact = _spread_blocks()
    mu = product_multipliers(blocks)
    assert np.all(np.diff(np.abs(mu)) <= 1e-9 * np.abs(mu[:-1]))
    pair = mu[1:3]
    assert abs(pair[0] - np.conj(pair[1])) < 1e-12 * abs(pair[0])


def test_integrated_segment_blocks_of_a_linear_flow_give_the_closed_form():
    """The compiled variational integration (MultipleShooting, 10 segments over T = 10) of the
    same linear flow: blocks equal exp(A tau) to the integration tolerance (rtol 1e-11), and
    the multipliers e^{±18} come out to 1e-8 relative (10 blocks of relative error ~1e-10)."""
    a, _, exact = _spread_blocks()
    names = ["x0", "x1", "x2", "x3"]
    eqs = [" + ".join(f"({float(a[i, j])!r})*{names[j]}" for j in range(4)) + " + 0*k"
           for i in range(4)]
    model = ODE("linear4", names, eqs, {"k": 0.0})
    sh = MultipleShooting(model, "k", model.param_vector(None), 10, 0, rtol=1e-11, atol=1e-14)
    u = np.concatenate([np.tile([0.3, -0.2, 0.1, 0.4], 10), [10.0, 0.0]])
    ev = sh.evaluate(u)
    assert ev.status >= 0
    for b in ev.blocks:
        assert np.max(np.abs(b - sl.expm(a))) < 1e-8
    assert _match(product_multipliers(list(ev.blocks)), exact) < 1e-8


def test_jacobian_is_exact_against_finite_differences():
    """H_u (state-transition blocks, f/m column, parameter sensitivity, phase row) against
    central differences (step 1e-6: truncation ~1e-12, integration noise ~1e-10/1e-6)."""
    model = ODE("hopf_nf_fd", ["x", "y"], ["p*x - y - x*(x**2+y**2)",
                                           "x + p*y - y*(x**2+y**2)"], {"p": 0.25})
    sh = MultipleShooting(model, "p", model.param_vector(None), 3, 0, rtol=1e-12, atol=1e-14)
    u = sh.initial_unknowns(np.array([0.45, 0.05]), 6.0, 0.25)
    jac = sh.jacobian(u)
    fd = np.empty_like(jac)
    for k in range(u.size):
        e = np.zeros(u.size)
        e[k] = 1e-6
        fd[:, k] = (sh.residual(u + e) - sh.residual(u - e)) / 2e-6
    assert np.max(np.abs(jac - fd)) < 1e-6


def test_sensitivity_model_shape_and_bad_parameter():
    model = ODE("sens_nf", ["x", "y"], ["p*x - y", "x + p*y"], {"p": 0.1})
    s = sensitivity_model(model, "p")
    assert s.dim == 2 + 4 + 2
    with pytest.raises(ValueError, match="unknown parameter"):
        sensitivity_model(model, "q")


def test_bad_blocks():
    with pytest.raises(ValueError, match="at least one"):
        periodic_schur([])
    with pytest.raises(ValueError, match="same shape"):
        periodic_schur([np.eye(2), np.eye(3)])
    with pytest.raises(ValueError, match="finite"):
        periodic_schur([np.array([[1.0, np.nan], [0.0, 1.0]])])


def test_one_by_one_and_rotation():
    """1x1 blocks multiply; one rotation block by 0.3 has e^{±0.3i} (closed form)."""
    mu, _, ok = periodic_schur([np.array([[2.0]]), np.array([[-0.25]])])
    assert ok and mu[0] == pytest.approx(-0.5)
    c, s = np.cos(0.3), np.sin(0.3)
    mu = product_multipliers([np.array([[c, -s], [s, c]])])
    assert _match(mu, [np.exp(0.3j), np.exp(-0.3j)]) < 1e-14


def _rotation(rng, n):
    return np.linalg.qr(rng.normal(size=(n, n)))[0]


def _similar_blocks(d, m, seed):
    """Blocks Q_{i+1} D Q_i^T (Q_{m+1} = Q_1, random orthogonal Q_i): the product is
    Q_1 D^m Q_1^T, whose eigenvalues are those of D^m (closed form), and each block is as well
    conditioned as D."""
    rng = np.random.default_rng(seed)
    qs = [_rotation(rng, d.shape[0]) for _ in range(m)]
    return [qs[(i + 1) % m] @ d @ qs[i].T for i in range(m)]


@pytest.mark.parametrize("seed", range(4))
def test_compiled_periodic_schur_matches_closed_form_and_eig_to_1e12(seed):
    """A normal product with a real multiplier 0.7 and a pair 1.3 e^{±0.9i} over 6 blocks: the
    compiled periodic QR gives the closed form, and eig of the formed product (well
    conditioned here), to 1e-12 relative; the factors are triangular."""
    m = 6
    a, r, th = 0.7, 1.3, 0.9
    d = np.zeros((3, 3))
    d[0, 0] = a ** (1 / m)
    c, s = np.cos(th / m), np.sin(th / m)
    d[1:, 1:] = r ** (1 / m) * np.array([[c, -s], [s, c]])
    blocks = _similar_blocks(d, m, seed)
    mu, factors, ok = periodic_schur(blocks)
    assert ok
    assert all(np.max(np.abs(np.tril(f, -1))) == 0.0 for f in factors)
    exact = [a, r * np.exp(1j * th), r * np.exp(-1j * th)]
    assert _match(mu, exact) < 1e-12
    assert _match(mu, np.linalg.eigvals(_product(blocks))) < 1e-12


def test_a_1e6_conditioned_product_keeps_every_digit_the_formed_product_does_not():
    """Multipliers 1e3, 1 and 1e-3 (condition 1e6) over 5 blocks, 10 random bases: the periodic
    QR gets all three to 1e-12 relative each time; eig of the formed product has an absolute
    error ~eps * 1e3, i.e. up to ~1e-10 relative on the multiplier 1e-3 (closed form)."""
    lam = np.array([1e3, 1.0, 1e-3])
    d = np.diag(lam ** (1 / 5))
    naive = 0.0
    for seed in range(10):
        blocks = _similar_blocks(d, 5, seed)
        mu = product_multipliers(blocks)
        assert np.max(np.abs(mu - lam) / lam) < 1e-12
        ev = np.sort(np.abs(np.linalg.eigvals(_product(blocks))))[::-1]
        naive = max(naive, float(np.max(np.abs(ev - lam) / lam)))
    assert naive > 1e-11


def test_shooting_amplitude_is_the_range_of_the_segments():
    r"""Evaluation.amplitude (the cycle amplitude of continue_cycle) is max - min of the first
    state over the segments, from their dense output.  On the cycle of the Hopf normal form at
    p = 0.25 (radius 1/2, x = cos t / 2, period 2 pi; the segment starts on it) it is the
    diameter 1: the samples contain t = 0 and t = T/2, where x is extremal, and the DOPRI5
    error at rtol 1e-10 is below 1e-9.  Off the cycle (starts that do not join up) it equals
    the range of integrate() from each segment start sampled at the same times, which steps
    the 2-state system, not the shooting's 8-state one: tolerance 1e-8 (both rtol 1e-10)."""
    from dynsys.integration.drivers import integrate

    model = ODE("sr_nf", ["x", "y"], ["p*x - y - x*(x**2+y**2)", "x + p*y - y*(x**2+y**2)"],
                {"p": 0.25})
    p = model.param_vector(None)
    sh = MultipleShooting(model, "p", p, 4, 0, rtol=1e-10, atol=1e-12)
    T = 2 * np.pi
    angles = np.arange(4) * T / 4
    on = np.r_[np.column_stack([0.5 * np.cos(angles), 0.5 * np.sin(angles)]).ravel(), T, 0.25]
    ev = sh.evaluate(on)
    assert np.max(np.abs(ev.residual)) < 1e-9
    assert ev.amplitude == pytest.approx(1.0, abs=1e-9)
    starts = np.array([[0.3, 0.1], [0.0, 0.6], [-0.7, 0.0], [0.1, -0.2]])
    off = np.r_[starts.ravel(), 5.0, 0.25]
    ys = []
    for x0 in starts:
        tr = integrate(model, x0, (0.0, 1.25), p, t_eval=np.linspace(0.0, 1.25, sh.samples),
                       rtol=1e-10, atol=1e-12)
        ys.append(tr.y[0, :, 0])
    ys = np.concatenate(ys)
    assert sh.samples == 51
    assert sh.evaluate(off).amplitude == pytest.approx(float(ys.max() - ys.min()), abs=1e-8)
