"""The restricted model-file parser: loads TOML/YAML, rejects anything but arithmetic."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
import sympy as sp

from dynsys.core.limits import LimitError
from dynsys.core.modelfile import ModelFileError, load_model, model_from_dict, parse_expression
from dynsys.models import lorenz

SYMS = {n: sp.Symbol(n, real=True) for n in ("x", "y", "a")}

LORENZ_TOML = """
name = "Lorenz"
states = ["x", "y", "z"]
[parameters]
sigma = 10.0
rho = 28.0
beta = { default = 2.6666666666666665, latex = "\\\\beta" }
[equations]
x = "sigma*(y - x)"
y = "x*(rho - z) - y"
z = "x*y - beta*z"
"""


def test_toml_model_equals_catalogue(tmp_path):
    path = tmp_path / "lorenz.toml"
    path.write_text(LORENZ_TOML)
    m = load_model(path)
    assert m.equations == lorenz().equations
    assert m.parameters[2].latex == r"\beta"
    yv = np.array([1.0, 2.0, 3.0])
    ref = lorenz()
    np.testing.assert_array_equal(
        m.compiled.eval_rhs(0, yv, m.param_vector()),
        ref.compiled.eval_rhs(0, yv, ref.param_vector()),
    )


def test_yaml_model(tmp_path):
    pytest.importorskip("yaml")
    path = tmp_path / "m.yaml"
    path.write_text(textwrap.dedent("""
        name: decay
        kind: map
        states: [u]
        parameters: {k: 0.5}
        equations: ["k*u"]
    """))
    m = load_model(path)
    assert m.kind == "map" and m.compiled.eval_rhs(0, np.array([2.0]), m.param_vector())[0] == 1.0


def test_whitelisted_functions_and_constants():
    e = parse_expression("sin(x)**2 + exp(-a*y) - sqrt(abs(x)) + pi*E + atan2(y, x) + 1e-3", SYMS)
    x, y, a = SYMS["x"], SYMS["y"], SYMS["a"]
    assert sp.simplify(e - (sp.sin(x) ** 2 + sp.exp(-a * y) - sp.sqrt(sp.Abs(x)) + sp.pi * sp.E
                            + sp.atan2(y, x) + sp.Float(1e-3))) == 0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("__import__('os').system('x')", r"attribute access \"__import__\('os'\)\.system\""),
        ("__import__('os')", r"unknown function '__import__'"),
        ("os.system", r"attribute access 'os.system' not allowed"),
        ("(lambda q: q)(x)", r"lambda 'lambda q: q' not allowed"),
        ("eval('x')", r"unknown function 'eval'"),
        ("open('f')", r"unknown function 'open'"),
        ("x[0]", r"subscript 'x\[0\]' not allowed"),
        ("'abc'", r"unsupported constant"),
        ("x^2", r"use \*\* for powers"),
        ("[q for q in y]", r"comprehension"),
        ("sin(x=1)", r"keyword arguments"),
        ("x if y else a", r"conditional"),
        ("x < y", r"comparison"),
        ("z + x", r"unknown symbol 'z'.*known: a, x, y"),
        ("sin", r"function 'sin' used without a call"),
        ("x +* y", r"syntax error"),
        ("x @ y", r"operator MatMult not allowed"),
    ],
)
def test_rejections_name_the_offending_token(text, message):
    with pytest.raises(ModelFileError, match=message):
        parse_expression(text, SYMS, "equation for 'x'")


def _data(**over):
    base = {"name": "m", "states": ["x", "y"], "parameters": {"a": 1.0},
            "equations": {"x": "a*y", "y": "-x"}}
    base.update(over)
    return base


def test_wrong_number_of_equations_list():
    with pytest.raises(ModelFileError, match=r"1 equations for 2 states \(x, y\)"):
        model_from_dict(_data(equations=["a*y"]))


def test_wrong_equations_table():
    with pytest.raises(ModelFileError, match=r"missing equations for \['y'\].*non-states \['z'\]"):
        model_from_dict(_data(equations={"x": "a*y", "z": "1"}))


def test_unknown_symbol_reported_with_equation():
    with pytest.raises(ModelFileError, match=r"unknown symbol 'b' in equation for 'y'"):
        model_from_dict(_data(equations={"x": "a*y", "y": "b*x"}))


@pytest.mark.parametrize(
    ("over", "message"),
    [
        ({"extra": 1}, r"unknown key\(s\) \['extra'\]"),
        ({"kind": "pde"}, "kind must be 'ode' or 'map'"),
        ({"states": "x"}, "'states' must be a list"),
        ({"parameters": {"a": "ten"}}, "not a number"),
        ({"parameters": {"a": {"latex": "a"}}}, "needs a default"),
        ({"parameters": {"a": {"default": 1, "colour": 2}}}, r"unknown field\(s\) \['colour'\]"),
        ({"parameters": {"sin": 1.0}}, "'sin' cannot be used as a symbol name"),
        ({"states": ["x", "x"]}, "duplicate state names"),
    ],
)
def test_malformed_files_rejected(over, message):
    with pytest.raises(ModelFileError, match=message):
        model_from_dict(_data(**over))


def test_missing_required_key():
    d = _data()
    del d["equations"]
    with pytest.raises(ModelFileError, match="missing required key 'equations'"):
        model_from_dict(d)


def test_invalid_toml_and_unknown_suffix(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = ")
    with pytest.raises(ModelFileError, match="invalid TOML"):
        load_model(bad)
    other = tmp_path / "m.json"
    other.write_text("{}")
    with pytest.raises(ModelFileError, match="unknown model file type"):
        load_model(other)
    with pytest.raises(ModelFileError, match="cannot read"):
        load_model(tmp_path / "missing.toml")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("sin()", r"sin\(\) takes 1 argument\(s\), got 0"),
        ("sin(x, y)", r"sin\(\) takes 1 argument\(s\), got 2"),
        ("atan2(x)", r"atan2\(\) takes 2 argument\(s\), got 1"),
        ("atan2(x, y, a)", r"atan2\(\) takes 2 argument\(s\), got 3"),
        ("log(x, 2, 3)", r"log\(\) takes 1 to 2 argument\(s\), got 3"),
        ("max(x)", r"max\(\) takes 2 to 8 argument\(s\), got 1"),
        ("sqrt()", r"sqrt\(\) takes 1 argument\(s\), got 0"),
        ("abs(*y)", r"starred argument"),
        ("max(x, 0/0)", r"invalid expression .*not comparable"),
    ],
)
def test_function_arities_checked(text, message):
    with pytest.raises(ModelFileError, match=message):
        parse_expression(text, SYMS, "equation for 'x'")


def test_chains_and_numbers_convert_as_sympy_operators_do():
    x, y, a = SYMS["x"], SYMS["y"], SYMS["a"]
    assert parse_expression("x - y + a/x*y - 2/a/x + 1/3 - 0.5*x", SYMS) == (
        x - y + a / x * y - 2 / a / x + sp.Rational(1, 3) - sp.Float(0.5) * x)
    assert parse_expression("-(x - y)**2**-1 * 2**-2", SYMS) == -((x - y) ** sp.Rational(1, 2)) / 4
    assert parse_expression(7, SYMS) == 7 and parse_expression(0.25, SYMS) == sp.Float(0.25)
    assert parse_expression("log(x, 2) + max(x, y, a)", SYMS) == sp.log(x, 2) + sp.Max(x, y, a)


@pytest.mark.parametrize("value", [True, None, [1], 1j, float("nan")])
def test_non_expression_values_rejected(value):
    with pytest.raises(ModelFileError):
        parse_expression(value, SYMS)


def test_every_file_function_builds_an_allowed_expression():
    from dynsys.core.model import ALLOWED_FUNCTIONS
    from dynsys.core.modelfile import _ARITY, FUNCTIONS

    x = SYMS["x"]
    for name, func in FUNCTIONS.items():
        expr = func(*[x + k for k in range(_ARITY.get(name, (1, 1))[0])])
        assert all(f.func in ALLOWED_FUNCTIONS for f in expr.atoms(sp.Function, sp.Min, sp.Max))


@pytest.mark.parametrize(
    ("over", "message"),
    [
        ({"name": 5}, "'name' must be a string, got 5"),
        ({"name": "n" * 65}, "MAX_NAME_LENGTH"),
        ({"description": ["a"]}, "'description' must be a string"),
        ({"citation": 1.0}, "'citation' must be a string"),
        ({"time": 3}, "'time' must be a string"),
        ({"time": "x y"}, "time name 'x y' is not a valid identifier"),
        ({"reference": 5}, "'reference' must be a table"),
        ({"states": []}, "at least one state"),
        ({"states": [1, 2]}, "state names must be strings, got 1"),
        ({"states": {"x": 1, "y": {}}}, "state 'x' must be a table of description, latex, period"),
        ({"states": {"x": {"period": "2pi"}, "y": {}}}, "period of state 'x' must be a finite"),
        ({"states": {"x": {"period": -1}, "y": {}}}, "period of state 'x' must be > 0"),
        ({"states": {"x": {"default": 1}, "y": {}}}, r"'x': unknown field\(s\) \['default'\]"),
        ({"parameters": {1: 2.0}}, "parameter names must be strings, got 1"),
        ({"parameters": {"a": float("nan")}}, "parameter 'a' must be finite, got nan"),
        ({"parameters": {"a": {"default": float("inf")}}}, "must be finite, got inf"),
        ({"parameters": {"a": True}}, "default of parameter 'a' is not a number"),
        ({"parameters": {"a": 10**400}}, "default of parameter 'a' is not a number"),
        ({"parameters": {"a": {"default": 1, "bounds": ["lo", 2]}}}, "finite number, got 'lo'"),
        ({"parameters": {"a": {"default": 1, "bounds": [float("nan")] * 2}}}, "got nan"),
        ({"parameters": {"a": {"default": 1, "bounds": [2, 0]}}}, "low <= high"),
        ({"parameters": {"a": {"default": 1, "bounds": 3}}}, r"must be \(low, high\)"),
        ({"parameters": {"a": {"default": 1, "period": 3}}}, r"unknown field\(s\) \['period'\]"),
        ({"parameters": [1]}, "'parameters' must be a table"),
        ({"observables": {"o o": "x"}}, "observable name 'o o' is not a valid identifier"),
        ({"equations": "x"}, "'equations' must be a list or a table"),
        ({"equations": {"x": "a*y", "y": "-x", 3: "1"}}, r"non-states \[3\]"),
        ({"equations": ["x", {"a": 1}]}, "expected an expression string"),
        ({"kind": ["ode"]}, "kind must be 'ode' or 'map'"),
        ({"equations": {"x": "sqrt(-1)", "y": "-x"}}, "equation for 'x' is not finite and real"),
    ],
)
def test_malformed_contents_are_one_model_file_error(over, message):
    with pytest.raises((ModelFileError, LimitError), match=message) as info:
        model_from_dict(_data(**over), source="m.toml")
    assert str(info.value).startswith("m.toml: ")


def test_yaml_aliases_merge_keys_and_duplicate_keys_refused(tmp_path):
    pytest.importorskip("yaml")
    body = "states: [x]\nequations: [x]\n"
    for text, message in [
        ("n: &n m\nname: *n\n" + body, r"aliases \(\*name\) are not allowed"),
        ("name: m\nname: m\n" + body, "duplicate key 'name'"),
        ("name: m\nreference: {a: 1, a: 2}\n" + body, "duplicate key 'a'"),
        ("name: m\nreference: {<<: {a: 1}}\n" + body, r"merge keys \(<<\)"),
        ("name: !!python/name:os.system\n" + body, "could not determine a constructor"),
        ("name: m\nstates: [x]\nequations: [" + "9" * 5000 + "]\n", "invalid YAML"),
        ("- 1\n", "top level must be a table"),
    ]:
        path = tmp_path / "m.yaml"
        path.write_text(text)
        with pytest.raises(ModelFileError, match=message):
            load_model(path)
    path.write_text("name: m\nn: &n x\nstates: [x]\nequations: [x]\n")
    with pytest.raises(ModelFileError, match=r"unknown key\(s\) \['n'\]"):
        load_model(path)  # an anchor without an alias is harmless


def test_model_files_must_be_utf8(tmp_path):
    for data, message in [
        ('name = "Hénon"\n'.encode("latin-1"), r"byte 0xe9 at offset 9"),
        ('name = "m"\n'.encode("utf-16"), r"byte 0xff at offset 0"),
        (b'name = "\xc3"\n', r"byte 0xc3 at offset 8"),
    ]:
        path = tmp_path / "m.toml"
        path.write_bytes(data)
        with pytest.raises(ModelFileError, match=rf"not valid UTF-8 \({message}\)"):
            load_model(path)
