"""Compiled kernels: equal to the NumPy path, exact derivatives, caching, no recompiles."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

import dynsys
from dynsys import ODE
from dynsys.core import compile
from dynsys.models import CATALOGUE


def _models():
    return [dynsys.models.CATALOGUE[k]() for k in sorted(CATALOGUE)]


@pytest.mark.parametrize("model", _models(), ids=sorted(CATALOGUE))
def test_compiled_rhs_and_jacobian_equal_numpy(model):
    """Compiled and NumPy evaluate the same expressions in double precision, so they agree to
    a few ulps (rtol 1e-13 allows for different operation order after CSE)."""
    rng = np.random.default_rng(42)
    ys = rng.uniform(-2, 2, (50, model.dim))
    p = model.param_vector()
    c = model.compiled
    f_np, j_np = model.numpy_rhs(p), model.numpy_jac(p)
    np.testing.assert_allclose(c.eval_rhs(0.7, ys, p), f_np(0.7, ys.T).T, rtol=1e-13, atol=1e-13)
    for yv, jc in zip(ys, c.eval_jac(0.7, ys, p)):
        np.testing.assert_allclose(jc, j_np(0.7, yv), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("model", _models(), ids=sorted(CATALOGUE))
def test_jacobians_equal_central_finite_differences(model):
    """Central differences with h = 1e-6 have truncation error O(h^2 f''') ~ 1e-11 and
    rounding error O(eps |f| / h) ~ 1e-9 for |f| ~ 10; we allow 1e-6 (relative to scale)."""
    rng = np.random.default_rng(7)
    c = model.compiled
    p = model.param_vector()
    h = 1e-6
    for yv in rng.uniform(-1.5, 1.5, (5, model.dim)):
        J = c.eval_jac(0.0, yv, p)
        fd = np.empty_like(J)
        for j in range(model.dim):
            e = np.zeros(model.dim)
            e[j] = h
            fd[:, j] = (c.eval_rhs(0.0, yv + e, p) - c.eval_rhs(0.0, yv - e, p)) / (2 * h)
        np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6)
        if len(p):
            D = c.eval_dfdp(0.0, yv, p)
            fdp = np.empty_like(D)
            for k in range(len(p)):
                e = np.zeros(len(p))
                e[k] = h
                fdp[:, k] = (c.eval_rhs(0.0, yv, p + e) - c.eval_rhs(0.0, yv, p - e)) / (2 * h)
            np.testing.assert_allclose(D, fdp, rtol=1e-6, atol=1e-6)


def test_parameter_change_does_not_recompile():
    m = dynsys.models.lorenz()
    c = m.compiled
    n = compile.build_count()
    y = np.array([1.0, 2.0, 3.0])
    f1 = c.eval_rhs(0.0, y, m.param_vector(rho=10.0))
    f2 = c.eval_rhs(0.0, y, m.param_vector(rho=20.0))
    assert f1[1] != f2[1]
    assert m.with_defaults(rho=5.0).compiled is c  # same expressions -> same kernels
    assert compile.build_count() == n
    # the Python-side evaluator is compiled once, for all models and parameter values
    assert len(compile._eval_vec.signatures) == 1


def test_observables_compiled():
    m = dynsys.models.henon_heiles()
    yv = np.array([0.1, 0.2, 0.3, 0.4])
    (energy,) = m.compiled.eval_obs(0.0, yv, m.param_vector())
    assert energy == pytest.approx(0.5 * (0.09 + 0.16) + 0.5 * (0.01 + 0.04) + 0.002 - 0.008 / 3)


def test_time_dependent_and_special_functions():
    t = dynsys.TIME
    u, w = sp.symbols("u w", real=True)
    m = ODE("forced", [u], [sp.sin(w * t) * sp.exp(-u) + sp.sqrt(u**2 + 1) + u**-2 + sp.Abs(u)],
            {w: 2.0})
    uu = 0.7
    expected = np.sin(2 * 1.3) * np.exp(-uu) + np.sqrt(uu**2 + 1) + uu**-2 + abs(uu)
    assert m.compiled.eval_rhs(1.3, np.array([uu]), m.param_vector())[0] == pytest.approx(
        expected, rel=1e-14)


def test_second_process_loads_kernels_from_disk_cache(tmp_path):
    """A fresh process with a warm cache neither regenerates nor recompiles (numba cache hits)."""
    code = (
        "import dynsys.models as m; c = m.rossler().compiled; "
        "print(c.rhs.cache_hits, c.jac.cache_hits)"
    )
    env = {**os.environ, "DYNSYS_CACHE_DIR": str(tmp_path)}
    cold = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True)
    warm = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True)
    assert cold.stdout.split() == ["0", "0"]
    assert warm.stdout.split() == ["1", "1"]
    assert len(list((tmp_path / "kernels").glob("*.py"))) == 1


def test_wrong_shapes_rejected_before_the_kernel():
    m = dynsys.models.lorenz()
    c, p = m.compiled, m.param_vector()
    with pytest.raises(ValueError, match=r"shape \(3,\) or \(k, 3\)"):
        c.eval_rhs(0.0, np.zeros(2), p)
    with pytest.raises(ValueError, match=r"parameters must have shape \(3,\)"):
        c.eval_jac(0.0, np.zeros(3), p[:2])


def test_negative_integer_powers_in_products_are_parenthesised():
    """``-2/u**3`` was printed ``-2/u*u*u`` (= -2u); the Jacobian of ``u**-2`` was wrong."""
    u, w = sp.symbols("u w", real=True)
    m = ODE("powers", [u, w], [u**-2 + 0.25 * w / u**3, w**4 / (u**2 * w**3) - u / w**2])
    yv = np.array([0.7, 1.3])
    p = m.param_vector()
    np.testing.assert_allclose(m.compiled.eval_jac(0.0, yv, p), m.numpy_jac(p)(0.0, yv),
                               rtol=1e-14)


def test_integers_beyond_int64_compile_as_floats():
    """A model file may hold integers up to 10**30; numba's int64 literals stop at ~9.2e18."""
    u = sp.Symbol("u", real=True)
    m = ODE("big", [u], [u * sp.Integer(10) ** 29 + sp.Rational(1, 3 * 10**20)])
    out = m.compiled.eval_rhs(0.0, np.array([2.0]), m.param_vector())
    assert out[0] == pytest.approx(2e29 + 1 / 3e20, rel=1e-15)


def test_fused_lyapunov_loop_is_in_the_module_lazy_and_cached_on_disk(tmp_path):
    """Every generated module ends with the fixed template (``compile._TEMPLATE``); its
    Lyapunov loop is not compiled when the kernels load (no signature yet: lazily, on the
    first RK4 spectrum), and a second process loads it from numba's disk cache (a cache hit,
    no recompile): it is a function of the module file, keyed like the kernels."""
    m = dynsys.models.rossler()
    source = compile._model_source(m, compile._model_key(m))
    assert source.endswith(compile._TEMPLATE)
    code = (
        "import dynsys.models as m; from dynsys.analysis.lyapunov.spectrum import tangent_system;"
        "ts = tangent_system(m.rossler()); f = ts.kernels.lyapunov_rk4;"
        "n0 = len(f.signatures);"
        "r = ts.spectrum([1.0, 1.0, 1.0], T=2.0, dt=0.01);"
        "print(n0, len(f.signatures), sum(f.stats.cache_hits.values()), r.success[0])"
    )
    env = {**os.environ, "DYNSYS_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, check=True).stdout.split() for _ in range(2)]
    assert runs == [["0", "1", "0", "True"], ["0", "1", "1", "True"]]


def test_template_loops_refuse_arrays_that_do_not_match_the_module_dimension():
    """The template's loops index by the module's ``_DIM`` (a constant) and the kernels do no
    bounds checks, so each loop first compares every state-sized array it is given with
    ``_DIM`` and returns False, untouched, on a mismatch; with matching arrays ``rk4_run``
    integrates (x' = -x: x(1) = e^-1 to RK4's global error at dt = 0.01, 8.4e-11 relative,
    checked at 1e-10)."""
    u = sp.Symbol("u", real=True)
    c = ODE("decay", [u], [-u]).compiled
    p, ctl = np.empty(0), np.zeros(6)
    y = np.array([1.0])
    assert c.rk4_run(0.0, 1.0, y, p, 0.01, ctl, 10**6)
    assert y[0] == pytest.approx(math.exp(-1.0), rel=1e-10)
    assert y[0] != math.exp(-1.0)  # it is RK4, not the exact solution
    assert ctl[4] == 1.0 and ctl[2] == 400.0  # 100 steps, 4 evaluations each
    assert not c.rk4_run(0.0, 1.0, y, p, 0.01, ctl, 99)  # the step limit
    for yy in (np.ones(2), np.ones(0)):
        before = yy.copy()
        assert not c.rk4_run(0.0, 1.0, yy, p, 0.01, ctl, 10**6)
        np.testing.assert_array_equal(yy, before)
    # u' = -u is not variational equations with accumulator (_DIM = 1 is not n + n*n + 1)
    z = np.zeros(1)
    assert not c.lyapunov_rk4(0.0, np.ones(1), p, 1, 0.1, 0.01, 10, 1, np.zeros((1, 1)),
                              z, z.copy(), np.zeros(2, np.int64), np.zeros(2), np.empty(1),
                              np.empty(1), ctl)


def test_generated_rk4_step_equals_the_shared_rk4_step_bit_for_bit():
    """Each module's straight-line ``rk4_step`` (the stages of its ``rhs`` renamed, not
    re-derived) does the arithmetic of ``dynsys.integration.steps.rk4_step`` on the compiled
    ``rhs`` exactly: equal to the last bit (no tolerance), here on a model with the time, a
    parameter, math functions, common subexpressions and an identically zero component (the
    kernel's ``out[:] = 0.0``), over 50 chained steps, with ``out`` a separate array and ``y``
    itself (in place)."""
    from dynsys.integration import steps

    u, v, w = sp.symbols("u v w", real=True)
    a = sp.Symbol("a", real=True)
    t = dynsys.TIME
    m = ODE("mixed", [u, v, w], [v * sp.cos(t) + a * sp.exp(-u**2), sp.Integer(0),
                                 -sp.exp(-u**2) * w + abs(v) - sp.sqrt(1 + u**2)], {"a": 0.3})
    c = m.compiled
    source = compile._model_source(m, c.key)
    assert "out[:] = 0.0" in source and "_c0 = " in source and "_k3_1 = 0.0" in source
    step = sys.modules[f"dynsys_kernels_{c.key}"]._rk4_step_inline
    p = m.param_vector()
    y_ref, y_gen, y_in = (np.array([0.4, -1.2, 2.0]) for _ in range(3))
    k, out, y_out = np.empty((5, 3)), np.empty(3), np.empty(3)
    tt, h = 0.7, 0.013
    for _ in range(50):
        k[0] = c.eval_rhs(tt, y_ref, p)
        steps.rk4_step(m, tt, y_ref, h, p, k, y_out)
        y_ref[:] = y_out
        step(tt, h, y_gen, p, out)
        y_gen[:] = out
        step(tt, h, y_in, p, y_in)
        tt += h
    np.testing.assert_array_equal(y_gen, y_ref)
    np.testing.assert_array_equal(y_in, y_ref)
    assert y_ref[1] == -1.2 and abs(y_ref[0] - 0.4) > 0.1  # v constant, u moved
