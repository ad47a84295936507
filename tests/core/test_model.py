"""The model layer: definitions, validation, symbolic derivatives, derived models."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsys
from dynsys import ODE, Map, ModelError, Parameter
from dynsys.core.limits import LimitError
from dynsys.models import CATALOGUE, henon_map, lorenz

x, y, z, a, b = sp.symbols("x y z a b", real=True)


def test_ode_from_sequence_and_mapping_agree():
    m1 = ODE("m", [x, y], [a * y, -x], {a: 2.0})
    m2 = ODE("m", ["x", "y"], {"y": -x, "x": a * y}, {"a": 2.0})
    assert m1.equations == m2.equations
    assert m1.defaults == {"a": 2.0}
    assert m1.dim == 2 and m1.kind == "ode" and m1.is_autonomous


def test_wrong_number_of_equations_is_reported():
    with pytest.raises(ModelError, match="1 equations for 2 states"):
        ODE("m", [x, y], [a * y], {a: 1.0})


def test_missing_equation_in_mapping_is_named():
    with pytest.raises(ModelError, match=r"missing \['y'\]"):
        ODE("m", [x, y], {x: y}, {})


def test_unknown_symbol_in_equation_is_named():
    with pytest.raises(ModelError, match=r"unknown symbol\(s\) \['z'\] in equation for 'y'"):
        ODE("m", [x, y], [y, z], {})


def test_duplicate_names_rejected():
    with pytest.raises(ModelError, match="duplicate"):
        ODE("m", [x, y], [y, x], {"x": 1.0})


def test_param_vector_validation():
    m = lorenz()
    np.testing.assert_array_equal(m.param_vector(), [10.0, 28.0, 8 / 3])
    assert m.param_vector(rho=20)[1] == 20.0
    assert m.param_vector({"rho": 21})[1] == 21.0
    with pytest.raises(ModelError, match=r"unknown parameter\(s\) \['gamma'\].*valid: sigma, rho"):
        m.param_vector(gamma=1.0)
    with pytest.raises(ModelError, match="must be finite"):
        m.param_vector(rho=float("nan"))
    with pytest.raises(ModelError, match="must be finite"):
        m.param_vector(rho=np.inf)
    with pytest.raises(ModelError, match="real number"):
        m.param_vector(rho="abc")
    with pytest.raises(ModelError, match="outside its range"):
        m.param_vector(beta=-1.0)
    with pytest.raises(ModelError, match="vector of length 2"):
        m.param_vector([1.0, 2.0])


def test_bounds_checked_on_defaults():
    with pytest.raises(ModelError, match="outside its range"):
        ODE("m", [x], [-a * x], [Parameter(a, -1.0, bounds=(0.0, None))])


def test_state_vector_validation():
    m = lorenz()
    np.testing.assert_array_equal(m.state_vector({"x": 1, "y": 2, "z": 3}), [1, 2, 3])
    with pytest.raises(ModelError, match="3 components"):
        m.state_vector([1.0, 2.0])
    with pytest.raises(ModelError, match="NaN or inf"):
        m.state_vector([1.0, np.nan, 0.0])
    with pytest.raises(ModelError, match="missing"):
        m.state_vector({"x": 1.0})


def test_symbolic_jacobian_and_divergence_of_lorenz():
    m = lorenz()
    s, r, bb = m.param_symbols
    X, Y, Z = m.state_symbols
    expected = sp.Matrix([[-s, s, 0], [r - Z, -1, -X], [Y, X, -bb]])
    assert sp.simplify(m.jacobian - expected) == sp.zeros(3, 3)
    assert sp.simplify(m.divergence - (-s - 1 - bb)) == 0
    assert m.param_jacobian.shape == (3, 3)


def test_tangent_model_is_a_model_with_JQ():
    m = henon_map()
    tm = m.tangent()
    assert tm.kind == "map" and tm.dim == 2 + 4
    p = m.param_vector()
    rng = np.random.default_rng(1)
    yq = rng.normal(size=6)
    out = tm.compiled.eval_rhs(0.0, yq, p)
    J = m.compiled.eval_jac(0.0, yq[:2], p)
    np.testing.assert_allclose(out[:2], m.compiled.eval_rhs(0.0, yq[:2], p), rtol=1e-14)
    np.testing.assert_allclose(out[2:].reshape(2, 2), J @ yq[2:].reshape(2, 2), rtol=1e-14)


def test_with_defaults_validates_and_keeps_equations():
    m = lorenz().with_defaults(rho=99.0)
    assert m.defaults["rho"] == 99.0
    assert m.equations == lorenz().equations
    with pytest.raises(ModelError):
        lorenz().with_defaults(nope=1.0)


def test_latex_and_repr():
    m = Map("h", [x, y], [1 - a * x**2 + y, b * x], {a: 1.4, b: 0.3})
    assert r"x_{n+1}" in m.latex()
    assert "MAP" in repr(m) and "a=1.4" in repr(m)


@pytest.mark.parametrize("key", sorted(CATALOGUE))
def test_numpy_rhs_matches_sympy_substitution(key):
    """The NumPy reference callable equals exact SymPy evaluation (to rounding, 1e-12)."""
    m = dynsys.models.CATALOGUE[key]()
    rng = np.random.default_rng(0)
    yv = rng.uniform(-1, 1, m.dim)
    p = m.param_vector()
    values = dict(zip(m.state_symbols, yv)) | dict(zip(m.param_symbols, p)) | {m.time: 0.3}
    subs = {k: sp.Float(v, 30) for k, v in values.items()}
    exact = np.array([float(e.xreplace(subs)) for e in m.equations])
    np.testing.assert_allclose(m.numpy_rhs()(0.3, yv), exact, rtol=1e-12, atol=1e-14)
    ys = rng.uniform(-1, 1, (m.dim, 7))
    assert m.numpy_rhs()(0.0, ys).shape == (m.dim, 7)


def test_exclusive_bounds():
    m = ODE("decay", [x], [-a * x], [Parameter(a, 1.0, bounds=(0.0, None), exclusive=True)])
    assert m.param_vector(a=1e-9)[0] == 1e-9
    with pytest.raises(ModelError, match=r"outside its range \(0, inf\)"):
        m.param_vector(a=0.0)
    from dynsys.models.particle import spinning_particle

    with pytest.raises(ModelError, match="'kappa'=0 is outside"):
        spinning_particle().param_vector(kappa=0.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bounds": (np.nan, np.nan)}, "a bound of parameter 'a' must be a finite number, got nan"),
        ({"bounds": (0.0, np.inf)}, "must be a finite number, got inf"),
        ({"bounds": ("lo", 2.0)}, "must be a finite number, got 'lo'"),
        ({"bounds": (True, 2.0)}, "must be a finite number, got True"),
        ({"bounds": (2.0, 1.0)}, r"low <= high .*got \(2, 1\)"),
        ({"bounds": (1.0, 1.0), "exclusive": True}, "low < high if exclusive"),
        ({"bounds": (1.0,)}, r"must be \(low, high\)"),
        ({"bounds": "ab"}, r"must be \(low, high\)"),
        ({"default": np.nan}, "must be finite, got nan"),
        ({"default": np.inf}, "must be finite, got inf"),
        ({"default": 5.0, "bounds": (0.0, 1.0)}, r"outside its range \[0, 1\]"),
        ({"latex": 5}, "latex of parameter 'a' must be a string"),
    ],
)
def test_parameter_validated_when_created(kwargs, message):
    args = {"default": 0.5} | kwargs
    with pytest.raises(ModelError, match=message):
        Parameter(a, **args)


def test_parameter_values_are_normalised():
    p = Parameter(a, 1, bounds=[0, None])
    assert p.bounds == (0.0, None) and isinstance(p.default, float)


@pytest.mark.parametrize(
    ("states", "error", "message"),
    [
        (["lambda"], ModelError, "state name 'lambda' is not a valid identifier"),
        (["x y"], ModelError, "'x y' is not a valid identifier"),
        ([5], ModelError, "state name must be a string, got 5"),
        (["x" * 65], LimitError, r"\(65\) exceeds the limit of 64 .*MAX_NAME_LENGTH"),
        ([sp.Symbol("None")], ModelError, "state name 'None' is not a valid identifier"),
    ],
)
def test_names_are_short_identifiers(states, error, message):
    with pytest.raises(error, match=message):
        ODE("m", states, ["1"])


def test_observable_time_and_text_fields_validated():
    with pytest.raises(ModelError, match="observable name 'o o' is not a valid identifier"):
        ODE("m", [x], [x], observables={"o o": x})
    with pytest.raises(ModelError, match="time name 'class' is not a valid identifier"):
        ODE("m", [x], [x], time=sp.Symbol("class", real=True))
    with pytest.raises(ModelError, match="model name must be a string"):
        ODE(5, [x], [x])
    with pytest.raises(LimitError, match="MAX_NAME_LENGTH"):
        ODE("m" * 65, [x], [x])
    with pytest.raises(LimitError, match="description of model 'm'.*MAX_TEXT_LENGTH"):
        ODE("m", [x], [x], description="d" * 10_001)
    with pytest.raises(ModelError, match="citation of model 'm' must be a string"):
        ODE("m", [x], [x], citation=None)
    with pytest.raises(ModelError, match="period of state 'x' must be > 0"):
        dynsys.State(x, period=0.0)
    with pytest.raises(ModelError, match="period of state 'x' must be a finite number"):
        dynsys.State(x, period=float("nan"))


def test_tangent_of_a_model_at_the_state_limit_is_not_limited(monkeypatch):
    """Limits bound what users give; derived models (n + n*n states) are bounded by them."""
    monkeypatch.setattr(dynsys.core.limits, "MAX_STATES", 200)
    states = sp.symbols("s0:15", real=True)
    m = ODE("m", states, [-s for s in states])
    assert m.tangent().dim == 15 + 225 > dynsys.core.limits.MAX_STATES
