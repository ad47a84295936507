"""Untrusted model files and expressions: no code runs, no unbounded work, one clear error.

Each test would fail if the corresponding fix were reverted: the payloads create a
file (``pwned``) in the working directory when they run, and every hostile input must
end quickly in :class:`ModelFileError` or :class:`LimitError` naming the problem.
"""

from __future__ import annotations

import os
import re
import sys
import time
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynsys
from dynsys import ODE, ModelError
from dynsys.core import codegen, compile, limits
from dynsys.core.limits import LimitError
from dynsys.core.modelfile import (
    ModelFileError,
    load_model,
    model_from_dict,
    parse_expression,
)

HOSTILE = Path(__file__).parent / "data" / "hostile"
#: Seconds within which a refusal must come. A refusal takes milliseconds; the work it
#: prevents took 24 s to over 300 s (symbolic blow-ups, parser recursion), so the bound tells
#: them apart with room for a loaded 2-core machine, where 1 s was exceeded under load.
QUICK = 5.0
DOCS = Path(__file__).parent.parent / "docs" / "security.md"
SYMS = {n: sp.Symbol(n, real=True) for n in ("x", "y", "a")}
x, y = SYMS["x"], SYMS["y"]
PAYLOAD = "__import__('os').system('touch pwned')"
REFUSED = (ModelFileError, LimitError)


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """Run in an empty directory with a private kernel cache; return that directory."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("DYNSYS_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path


def _pwned(root: Path) -> list[Path]:
    return list(root.rglob("pwned*"))


def _kernel_sources() -> dict[str, str]:
    return {p.name: p.read_text() for p in compile.cache_dir().glob("*.py")}


# ------------------------------------------------------------- no user text in generated code
def test_hostile_names_and_texts_never_reach_generated_code(sandbox):
    m = load_model(HOSTILE / "name_injection.toml")
    assert m.name.startswith('"""; __import__')  # the payload is kept, as data
    m.compiled.eval_rhs(0.0, [1.0, 2.0], m.param_vector())
    sources = _kernel_sources()
    assert len(sources) == 1
    (source,) = sources.values()
    for text in (m.name, m.description, m.citation, m.parameters[0].latex, *m.state_names,
                 *m.param_names, *m.observable_names, "pwned", "system", "__import__"):
        assert text not in source
    assert _pwned(sandbox) == []


def test_a_module_declaring_another_dimension_is_refused(sandbox):
    """``_DIM`` passes the whitelist as any integer literal in range, but the compiled loops
    size their work by it: a module whose ``_DIM`` differs from its model's dimension is
    refused when loaded (and the loops themselves also return False on mismatched arrays)."""
    m = ODE("victim", [x, y], [y, -x + 0.7713])
    key = compile._model_key(m)
    source = compile._model_source(m, key).replace("_DIM = 2\n", "_DIM = 3\n", 1)
    compile.verify_kernel_source(source)  # the layout alone is fine
    (compile.cache_dir() / f"dynsys_kernels_{key}.py").write_text(source)
    with pytest.raises(compile.UnsafeKernelError, match="declares dimension 3, not the "
                                                        "model's 2"):
        _ = m.compiled


def test_hostile_description_citation_and_names_through_the_api(sandbox):
    inject = '"""\nimport os; os.system("touch pwned")\n"""'
    u, os_state = sp.symbols("u os_system_state", real=True)
    m = ODE(inject[:60], [u, os_state], [os_state - 0.7306, -u],
            observables={"exec_observable": u * os_state}, citation=inject, description=inject)
    m.compiled.eval_obs(0.0, [1.0, 2.0], m.param_vector())
    sources = "\n".join(_kernel_sources().values())
    for text in (inject, inject[:60], "import os", "os_system_state", "exec_observable"):
        assert text not in sources
    assert _pwned(sandbox) == []


@pytest.mark.parametrize("name", ["ａ", "ﬁ", "ℌ", "µ", "K"])
def test_names_not_in_nfkc_form_are_refused_for_every_kind(name):
    # fullwidth a, the fi ligature, black-letter H, the micro sign, the Kelvin sign
    """Python reads identifiers in NFKC form, so ``ａ`` (fullwidth) in an expression is ``a``:
    a name not already in that form could silently alias another. Every kind of name is
    checked by the same rule: states, parameters, observables, and symbols given to the API."""
    sym = sp.Symbol(name, real=True)
    a = sp.Symbol("a", real=True)
    with pytest.raises(ModelError, match="state name .* not in Unicode NFKC form"):
        ODE("m", [sym], [-sym])
    with pytest.raises(ModelError, match="parameter name .* not in Unicode NFKC form"):
        ODE("m", [x], [-sym * x], {name: 1.0})
    with pytest.raises(ModelError, match="observable name .* not in Unicode NFKC form"):
        ODE("m", [x], [-a * x], {"a": 1.0}, observables={name: x})
    with pytest.raises(ModelError, match="not in Unicode NFKC form"):
        model_from_dict({"name": "m", "states": ["x"], "parameters": {name: 1.0},
                         "equations": {"x": "-x"}})
    # the NFKC form of the same name is an ordinary name
    import unicodedata
    normal = unicodedata.normalize("NFKC", name)
    m = ODE("m", [x], [-sp.Symbol(normal, real=True) * x], {normal: 2.0})
    assert m.param_vector().tolist() == [2.0]


def test_look_alike_parameter_cannot_rewire_an_expression():
    """``x' = -ａ x`` with ``a = 1`` was run as ``-a x`` (λ = -1 instead of the intended
    parameter's +1): the expression itself is refused, naming the character."""
    with pytest.raises(ModelFileError, match=r"'ａ' \(U\+FF41\), which Python reads as 'a'"):
        model_from_dict({"name": "m", "states": ["x"], "parameters": {"a": 1.0},
                         "equations": {"x": "-ａ*x"}})


def test_printer_refuses_other_symbols_and_unsupported_constructs():
    printer = codegen._KernelPrinter({"strict": True})
    with pytest.raises(ModelError, match="cannot compile the symbol 'os'"):
        printer.doprint(sp.Symbol("os"))
    # The Jacobian of sign(x) contains DiracDelta, which has no kernel: a clear error
    # instead of a commented-out line (or a SymPy exception).
    m = ODE("signed", [x], [sp.sign(x) - 0.4187])
    with pytest.raises(ModelError, match=r"cannot compile DiracDelta"):
        _ = m.compiled


@pytest.mark.parametrize(
    "expr",
    [sp.Function("os.system")(x), sp.Function("f")(x), sp.Integral(x, x), sp.Derivative(x**3, x),
     sp.Sum(x * y, (y, 0, 3)), sp.Piecewise((x, x > 0), (0, True)),
     sp.floor(x), sp.gamma(x)],
    ids=["os.system", "undefined", "integral", "derivative", "sum", "piecewise", "floor",
         "gamma"],
)
def test_only_known_functions_in_model_equations(expr):
    with pytest.raises(ModelError, match=r"equation for 'x' contains"):
        ODE("m", [x], [expr])


@pytest.mark.parametrize(
    "expr", [sp.I * x, sp.nan, sp.zoo * x, sp.oo, -sp.oo + x, sp.acos(2) * x,
             sp.Integer(-8) ** sp.Rational(1, 3), "sqrt(-1)", "log(-1)", "1/0", "x**(0/0)"],
)
def test_constant_nan_or_complex_refused_when_built(expr):
    with pytest.raises(ModelError, match="not finite and real"):
        ODE("m", [x], [expr])


# ---------------------------------------------------------------------- verified kernel cache
def _poisons(source: str) -> dict[str, str]:
    return {
        "replaced": "import os\nos.system('touch pwned')\n",
        "appended statement": source + "\nimport os\nos.system('touch pwned')\n",
        "module-level call": source.replace("import math\n", "import math\n__import__('os')."
                                            "system('touch pwned')\n"),
        "shadowed math": source.replace("import math", "import os as math"),
        "call in an expression": source.replace(
            "out[0] = ", "out[0] = __import__('os').system('touch pwned') + ", 1),
        "math attribute": source.replace("math.sin(", "math.__loader__.load_module(", 1),
        "decorator": source.replace("@cfunc(RHS_SIG", "@__import__('os').system('touch pwned')"
                                    "\n@cfunc(RHS_SIG", 1),
        "string constant": source.replace("out[0] = ", "out[0] = 'touch pwned' + ", 1),
        "default argument": source.replace("def obs(t, y, p, out)",
                                           "def obs(t, y, p, out=print('pwned'))"),
        "call in the RK4 step": source.replace(
            "_h6 = h / 6.0", "_h6 = h / 6.0 + __import__('os').system('touch pwned')", 1),
        "decorated RK4 step": source.replace("def rk4_step(", "@__import__('os').system\n"
                                             "def rk4_step(", 1),
        "RK4 step writes its input": source.replace("    _h6 = h / 6.0\n",
                                                    "    _h6 = h / 6.0\n    y[0] = 1.0\n", 1),
        "RK4 step with another local": source.replace("    _h6 = h / 6.0\n",
                                                      "    _h6 = h / 6.0\n    _q1 = h\n", 1),
        "RK4 step missing": re.sub(r"def rk4_step\(.*?(?=\n_DIM)", "", source, flags=re.S),
    }


@pytest.mark.parametrize("kind", list(_poisons("")))
def test_tampered_cache_file_is_refused_not_executed(sandbox, kind):
    m = ODE("victim", [x], [sp.sin(x) * 0.2841 + len(kind)])
    key = compile._model_key(m)
    source = compile._model_source(m, key)
    compile.verify_kernel_source(source)
    poisoned = _poisons(source)[kind]
    assert poisoned != source
    path = compile.cache_dir() / f"dynsys_kernels_{key}.py"
    path.write_text(poisoned)
    with pytest.raises(compile.UnsafeKernelError, match=r"refusing to load the cached kernel "
                                                        r"module .*dynsys_kernels_"):
        _ = m.compiled
    assert _pwned(sandbox) == []
    assert f"dynsys_kernels_{key}" not in sys.modules


def test_generated_sources_pass_the_whitelist_and_old_cache_entries_are_not_reused():
    t = dynsys.TIME
    models = [dynsys.models.CATALOGUE[k]() for k in sorted(dynsys.models.CATALOGUE)]
    models.append(ODE("functions", [x, y], [sp.Max(x, y) + sp.Min(x, 2) - sp.Abs(y) * sp.pi,
                                            sp.atan2(y, x) + sp.exp(-t) * sp.E ** x / x**3]))
    for m in models:
        compile.verify_kernel_source(compile._model_source(m, compile._model_key(m)))
    assert compile.CODEGEN_VERSION != "1"  # version 1 wrote the model name into the module


def _template_poisons(source: str) -> dict[str, str]:
    """Edits of the fixed part of a generated module after the four kernels: the dimension
    line ``_DIM = n`` and the template."""
    head, sep, template = source.partition("# ---- the fixed template")
    assert sep and template
    template = sep + template
    return {
        "template missing (a codegen v3 module)": head,
        "call in the template": head + template.replace(
            "acc += Y[_DIM - 1]", "acc += Y[_DIM - 1] + __import__('os').system('touch "
            "pwned')", 1),
        "import in the template": head + template.replace(
            "from numba import njit", "from numba import njit\nimport os", 1),
        "other function inlined": head + template.replace("_nrt=False)(rk4_step)",
                                                          "_nrt=False)(obs.__wrapped__)", 1),
        "statement added to the loop": head + template.replace(
            "        j += 1\n", "        j += 1\n        total[0] = 0.0\n", 1),
        "option changed": head + template.replace("_nrt=False)\ndef lyapunov_rk4",
                                                  "_nrt=True)\ndef lyapunov_rk4", 1),
        "template twice": head + template + "\n" + template,
        "dimension a call": re.sub(r"_DIM = \d+", "_DIM = __import__('os').system('touch pwned')",
                                   head) + template,
        "dimension a float": re.sub(r"_DIM = \d+", "_DIM = 1.0", head) + template,
        "dimension zero": re.sub(r"_DIM = \d+", "_DIM = 0", head) + template,
        "dimension beyond the limit": re.sub(r"_DIM = \d+", f"_DIM = {10**12}", head) + template,
        "dimension missing": re.sub(r"_DIM = \d+", "", head) + template,
        "dimension twice": re.sub(r"(_DIM = \d+)", r"\1\n\1", head) + template,
    }


@pytest.mark.parametrize("kind", list(_template_poisons(compile._model_source(
    ODE("t", [x], [-x]), "0" * 24))))
def test_tampered_template_is_refused_not_executed(sandbox, kind):
    """The template part of a module must equal ``compile._TEMPLATE`` statement for statement
    (AST dumps: only comments and layout may differ); any other change is refused before
    anything runs, like a poisoned kernel."""
    m = ODE("victim", [x], [sp.cos(x) * 0.6173 + len(kind)])
    key = compile._model_key(m)
    source = compile._model_source(m, key)
    poisoned = _template_poisons(source)[kind]
    assert poisoned != source
    with pytest.raises(compile.UnsafeKernelError, match="not a dynsys kernel module"):
        compile.verify_kernel_source(poisoned)
    path = compile.cache_dir() / f"dynsys_kernels_{key}.py"
    path.write_text(poisoned)
    with pytest.raises(compile.UnsafeKernelError, match=r"refusing to load the cached kernel "):
        _ = m.compiled
    assert _pwned(sandbox) == []
    assert f"dynsys_kernels_{key}" not in sys.modules


def test_template_comments_and_layout_may_differ_but_not_its_code():
    """The check compares ASTs: a reformatted template passes, so the comparison is of the
    code and not only a byte-for-byte match of the text (which would pass trivially)."""
    source = compile._model_source(ODE("t", [x], [-x]), "0" * 24)
    compile.verify_kernel_source(source.replace("# ---- the fixed template", "# reformatted")
                                 .replace("    h = dt\n", "    h = (dt)  # same code\n"))
    assert "template" in compile.verify_kernel_source.__doc__


@pytest.mark.parametrize("key", ["../../etc/passwd", "abc", "0123456789abcdef/x"])
def test_kernel_keys_are_hashes(key):
    with pytest.raises(ValueError, match="hexadecimal hash"):
        compile.load_generated_module(key, lambda: "")


# ------------------------------------------------------------------ no eval of string equations
def test_string_equations_are_parsed_not_evaluated(sandbox):
    with pytest.raises(ModelError, match="attribute access"):
        ODE("m", ["x"], [PAYLOAD])
    with pytest.raises(ModelError, match="attribute access"):
        ODE("m", ["x"], ["-x"], observables={"o": PAYLOAD})
    with pytest.raises(ModelError, match="unknown function 'eval'"):
        dynsys.Map("m", ["x"], {"x": "eval('1')"})
    assert _pwned(sandbox) == []
    m = ODE("m", ["x"], ["-a*x + sin(t)"], {"a": 2.0})
    assert m.equations[0] == -m.param_symbols[0] * m.state_symbols[0] + sp.sin(dynsys.TIME)


class _Sneaky:
    """sympify would fall back to parsing ``str(obj)`` (with eval) for unknown objects."""

    def __str__(self) -> str:
        return PAYLOAD


@pytest.mark.parametrize("value", [_Sneaky(), [x], True, None, b"x"])
def test_other_equation_types_are_a_type_error(sandbox, value):
    with pytest.raises(TypeError, match="expected a SymPy expression, a number or a string"):
        ODE("m", [x], [value])
    assert _pwned(sandbox) == []


# ----------------------------------------------------------------------- denial of service
def _quick(call, expected, match):
    start = time.perf_counter()
    with pytest.raises(expected, match=match):
        call()
    assert time.perf_counter() - start < QUICK


@pytest.mark.parametrize(
    ("text", "expected", "match"),
    [
        ("9**9**9", LimitError, "MAX_EXPONENT"),
        ("2**2**2**2**2**2", LimitError, "MAX_EXPONENT"),
        ("x**(10**10**10)", LimitError, "MAX_EXPONENT"),
        ("E**(10**10)", LimitError, "MAX_EXPONENT"),
        ("(((10**29)**64)**64)**64", LimitError, "MAX_INTEGER_DIGITS"),
        ("*".join(["10**29"] * 300), LimitError, "MAX_INTEGER_DIGITS"),
        ("x*1" + "0" * 40, LimitError, "MAX_INTEGER_DIGITS"),
        ("9" * 5000, LimitError, "MAX_INTEGER_DIGITS"),
        ("0x" + "f" * 5000, LimitError, "MAX_INTEGER_DIGITS"),
        ("sin(" * 190 + "x" + ")" * 190, LimitError, "MAX_EXPRESSION_DEPTH"),
        ("-" * 100 + "x", LimitError, "MAX_EXPRESSION_DEPTH"),
        ("2**" * 100 + "x", LimitError, "MAX_EXPRESSION_DEPTH"),
        ("+".join(["x"] * 1500), LimitError, "MAX_EXPRESSION_NODES"),
        ("+".join(["x"] * 4900), LimitError, r"at least its operators\) \(4899\) exceeds"),
        ("-" * 9000 + "x", LimitError, r"at least its operators\) \(9000\) exceeds"),
        ("x" * (limits.MAX_EXPRESSION_LENGTH + 1), LimitError, "MAX_EXPRESSION_LENGTH"),
        ("max(" * 40 + "x" + "".join(f", sin({k}*x))" for k in range(40)), LimitError,
         "MAX_MINMAX_ARGUMENTS"),
        ("--" + "exp(-" * 20 + "pi" + ")" * 20, LimitError, "MAX_CONSTANT_DEPTH"),
        ("--" + "pi**-" * 24 + "pi", LimitError, "MAX_CONSTANT_DEPTH"),
        ("--" + "atan2(1, -" * 17 + "pi" + ")" * 17, LimitError, "MAX_CONSTANT_DEPTH"),
        ("1e999", ModelFileError, "not finite"),
        ("1e308*1e308", ModelFileError, "overflows a double"),
    ],
    ids=lambda v: v[:24] if isinstance(v, str) else None,
)
def test_small_inputs_cannot_cause_unbounded_work(text, expected, match):
    _quick(lambda: parse_expression(text, SYMS, "equation for 'x'"), expected, match)


def test_long_sums_within_the_limits_parse_without_recursion():
    """999 terms are 1997 nodes but one level of nesting: no RecursionError."""
    assert parse_expression("+".join(["x"] * 999), SYMS) == 999 * x
    assert parse_expression("x" + "-y/2" * 400, SYMS) == x - 200 * y
    assert parse_expression("x" + "*y/2" * 40, SYMS) == x * y**40 / 2**40


def test_limits_are_read_when_checked(monkeypatch):
    monkeypatch.setattr(limits, "MAX_EXPONENT", 1000)
    assert parse_expression("x**100", SYMS) == x**100
    monkeypatch.setattr(limits, "MAX_STATES", 1)
    with pytest.raises(LimitError, match=r"number of states \(2\) exceeds the limit of 1"):
        ODE("m", [x, y], [y, x])


def _file(tmp_path: Path, text: str, name: str = "big.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


_BASE = 'name = "m"\nstates = ["x"]\nequations = ["x"]\n'


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (_BASE + "[parameters]\n" + "".join(f"p{i}=1\n" for i in range(100_000)),
         r"number of parameters \(100000\) exceeds .*MAX_PARAMETERS"),
        (_BASE + "[observables]\n" + "".join(f'o{i}="x"\n' for i in range(20_000)),
         r"number of observables \(20000\) exceeds .*MAX_OBSERVABLES"),
        ('name = "m"\nequations = []\nstates = [' + ", ".join(f'"s{i}"' for i in range(201)) + "]",
         r"number of states \(201\) exceeds .*MAX_STATES"),
        (_BASE + "# padding\n" * (limits.MAX_MODEL_FILE_BYTES // 10 + 1),
         r"size in bytes .*MAX_MODEL_FILE_BYTES"),
    ],
    ids=["100000 parameters", "20000 observables", "201 states", "file over 1 MiB"],
)
def test_big_files_refused_quickly(tmp_path, monkeypatch, text, match):
    monkeypatch.setattr(limits, "MAX_STATES", 200)  # the state cap, set low to test it
    path = _file(tmp_path, text)
    _quick(lambda: load_model(path), LimitError, match)


def test_api_counts_are_limited_and_duplicates_found_in_linear_time(monkeypatch):
    _quick(lambda: ODE("m", [x], [x], {f"p{i}": 1.0 for i in range(100_000)}), LimitError,
           "MAX_PARAMETERS")
    _quick(lambda: ODE("m", [x], [x], observables={f"o{i}": x for i in range(20_000)}),
           LimitError, "MAX_OBSERVABLES")
    # names.count() per name took ~3 s for 20 000 names; a Counter takes milliseconds.
    monkeypatch.setattr(limits, "MAX_PARAMETERS", 20_000)
    params = {f"p{i}": 1.0 for i in range(20_000)}
    start = time.perf_counter()
    assert len(ODE("m", [x], [x], params).parameters) == 20_000
    assert time.perf_counter() - start < 2.0
    with pytest.raises(ModelError, match=r"duplicate symbol names \['p7', 'x'\]"):
        ODE("m", [x, sp.Symbol("p7", real=True)], [x, x], {"p7": 1.0, "x": 1.0})


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX FIFOs")
def test_fifo_and_devices_named_toml_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    _quick(lambda: load_model(fifo), ModelFileError, "not a regular file")
    if os.path.exists("/dev/zero"):
        zero = tmp_path / "zero.toml"
        zero.symlink_to("/dev/zero")
        _quick(lambda: load_model(zero), ModelFileError, "not a regular file")
    _quick(lambda: load_model(tmp_path), ModelFileError, "unknown model file type")
    (tmp_path / "dir.toml").mkdir()
    _quick(lambda: load_model(tmp_path / "dir.toml"), ModelFileError, "not a regular file")


def test_symbolic_work_has_a_time_budget(monkeypatch):
    m = ODE("m", [x, y], [x * y, sp.sin(x)])
    monkeypatch.setattr(limits, "SYMBOLIC_SECONDS", 0.0)
    with pytest.raises(LimitError, match=r"the Jacobian took more than 0 s \(1 of 2 rows; "
                                         r"dynsys.core.limits.SYMBOLIC_SECONDS\)"):
        _ = m.jacobian
    monkeypatch.setattr(limits, "SYMBOLIC_SECONDS", 20.0)
    assert m.jacobian == sp.Matrix([[y, x], [sp.cos(x), 0]])


# ------------------------------------------------------------------------- hostile data files
HOSTILE_FILES = {
    "acos_two.toml": (ModelFileError, "not finite and real: x\\*acos\\(2\\)"),
    "alias_bomb.yaml": (ModelFileError, r"aliases \(\*name\) are not allowed"),
    "atan2_one_arg.toml": (ModelFileError, r"atan2\(\) takes 2 argument\(s\), got 1"),
    "big_integer.toml": (LimitError, "MAX_INTEGER_DIGITS"),
    "bounds_nan.toml": (ModelFileError, "bound of parameter 'a' must be a finite number, got nan"),
    "bounds_reversed.toml": (ModelFileError, "bounds of parameter 'a' must have low <= high"),
    "bounds_strings.toml": (ModelFileError, "must be a finite number, got 'lo'"),
    "deep_array.toml": (LimitError, "nesting of brackets .*MAX_FILE_NESTING"),
    "dotted_key_deep.toml": (LimitError, "nesting of brackets or dotted keys .*MAX_FILE_NESTING"),
    "flow_nesting.yaml": (LimitError, "nesting of brackets or dotted keys .*MAX_FILE_NESTING"),
    "default_inf.toml": (ModelFileError, "parameter 'a' must be finite, got inf"),
    "default_nan.toml": (ModelFileError, "parameter 'a' must be finite, got nan"),
    "div_zero.toml": (ModelFileError, "not finite and real: zoo"),
    "dup_keys.toml": (ModelFileError, "invalid TOML: Cannot overwrite a value"),
    "dup_keys.yaml": (ModelFileError, "duplicate key 'name'"),
    "huge_exponent.toml": (LimitError, "numeric exponent 10000000000 .*MAX_EXPONENT"),
    "huge_literal.toml": (LimitError, "MAX_INTEGER_DIGITS"),
    "ic_box_infinite_width.toml": (ModelFileError, "reference ic_box .*finite width"),
    "ic_box_nan.toml": (ModelFileError, r"reference ic_box must be finite .*\[\[nan, 1.0\]\]"),
    "import_payload.toml": (ModelFileError, "attribute access"),
    "initial_state_wrong.toml": (ModelFileError, "state of .* must have 1 components"),
    "keyword_state.toml": (ModelFileError, "state name 'lambda' is not a valid identifier"),
    "latin1.toml": (ModelFileError, r"not valid UTF-8 \(byte 0xe9 at offset 9\)"),
    "log_minus_one.toml": (ModelFileError, r"not finite and real: x \+ I\*pi"),
    "long_description.toml": (LimitError, "description .*MAX_TEXT_LENGTH"),
    "long_expression.toml": (LimitError, "MAX_EXPRESSION_LENGTH"),
    "long_state_name.toml": (LimitError, "state name .*MAX_NAME_LENGTH"),
    "max_nan.toml": (ModelFileError, "invalid expression .*not comparable"),
    "merge_key.yaml": (ModelFileError, r"merge keys \(<<\) are not allowed"),
    "nfkc_expression.toml": (ModelFileError, r"'ａ' \(U\+FF41\), which Python reads as 'a'"),
    "nfkc_ligature.yaml": (ModelFileError, "state name 'ﬁ' is not in Unicode NFKC form.*'fi'"),
    "nfkc_observable.toml": (ModelFileError, "observable name 'ℌ' is not in Unicode NFKC form"),
    "nfkc_parameter.toml": (ModelFileError, "parameter name 'ａ' is not in Unicode NFKC form"),
    "nfkc_states.toml": (ModelFileError, "state name 'ｘ' is not in Unicode NFKC form"),
    "name_int.toml": (ModelFileError, "'name' must be a string, got 5"),
    "nan_equation.toml": (ModelFileError, "number nan is not finite"),
    "nested_190.toml": (LimitError, "MAX_EXPRESSION_DEPTH"),
    "nested_max.toml": (LimitError, "MAX_MINMAX_ARGUMENTS"),
    "nine_nine_nine.toml": (LimitError, "numeric exponent 387420489 .*MAX_EXPONENT"),
    "param_name_int.yaml": (ModelFileError, "parameter names must be strings, got 1"),
    "period_negative.toml": (ModelFileError, "period of state 'x' must be > 0"),
    "period_string.toml": (ModelFileError, "period of state 'x' must be a finite number"),
    "power_tower.toml": (LimitError, "numeric exponent 65536 .*MAX_EXPONENT"),
    "python_tag.yaml": (ModelFileError, "could not determine a constructor"),
    "reference_int.toml": (ModelFileError, "'reference' must be a table"),
    "sin_no_args.toml": (ModelFileError, r"sin\(\) takes 1 argument\(s\), got 0"),
    "sqrt_minus_one.toml": (ModelFileError, "not finite and real: I$"),
    "state_name_int.toml": (ModelFileError, "state names must be strings, got 1"),
    "states_empty.toml": (ModelFileError, "'states' must name at least one state"),
    "sum_1500.toml": (LimitError, r"nodes .*\(2999\) exceeds .*MAX_EXPRESSION_NODES"),
    "sum_4900.toml": (LimitError, r"at least its operators\) \(4899\) exceeds"),
    "undefined_function.toml": (ModelFileError, "unknown function 'f'"),
    "unary_100.toml": (LimitError, "MAX_EXPRESSION_DEPTH"),
    "utf16.toml": (ModelFileError, r"not valid UTF-8 \(byte 0xff at offset 0\)"),
}


def test_every_hostile_file_is_tested():
    assert sorted(p.name for p in HOSTILE.iterdir()) == sorted(
        [*HOSTILE_FILES, "name_injection.toml"])


@pytest.mark.parametrize("name", sorted(HOSTILE_FILES))
def test_hostile_files_are_one_clear_error(sandbox, name):
    pytest.importorskip("yaml")
    expected, match = HOSTILE_FILES[name]
    path = HOSTILE / name
    start = time.perf_counter()
    with pytest.raises(expected, match=match) as info:
        load_model(path)
    assert time.perf_counter() - start < QUICK
    assert str(info.value).startswith(str(path))
    assert _pwned(sandbox) == []


# -------------------------------------------------------------------------------- fuzzing
_ATOMS = ["x", "y", "a", "t", "pi", "E", "0", "1", "2", "0.5", "1e-300", "1e308", "9" * 29,
          "10**29", "64"]
_FUNCS = ["sin", "atan2", "max", "min", "log", "sqrt", "abs", "sign", "exp", "acos", "tanh"]
_OPS = ["+", "-", "*", "/", "**"]
_BAD_ATOMS = ["z", "__import__", "os", "eval", "__class__", "__builtins__", "sin", "print",
              "1e999", "1j", "0x" + "f" * 40, "9" * 35, "nan", "inf", "True", "None", "...",
              "'abc'", f'"{PAYLOAD}"', "b'x'", "f'{x}'", "'touch pwned'"]
_BAD_FUNCS = ["__import__", "eval", "exec", "getattr", "open", "os.system", "x.__class__",
              "(lambda q: q)", "type", "f", "sin.__call__"]
_BAD_OPS = ["^", "@", "%", "//", "<", "==", " and ", " or ", "|", " if x else ", ", "]


def _grammar(atoms: list[str], funcs: list[str], ops: list[str]) -> st.SearchStrategy[str]:
    """Expression strings from ``atoms``, calls of ``funcs`` with 0-3 arguments (so often
    the wrong number), binary ``ops``, and the shapes of the known attacks: deep nesting,
    long sums, power towers."""

    def grow(children: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
        return st.one_of(
            st.tuples(children, st.sampled_from(ops), children).map(
                lambda t: f"({t[0]}{t[1]}{t[2]})"),
            st.tuples(children, st.sampled_from(ops), children).map("".join),
            st.tuples(st.sampled_from(funcs), st.lists(children, max_size=3)).map(
                lambda t: f"{t[0]}({', '.join(t[1])})"),
            children.map(lambda c: f"-{c}"),
            st.tuples(children, st.integers(1, 250)).map(
                lambda t: "sin(" * t[1] + t[0] + ")" * t[1]),
            st.tuples(children, st.integers(1, 5000)).map(
                lambda t: "+".join([t[0]] * t[1])[:limits.MAX_EXPRESSION_LENGTH + 1]),
            st.tuples(children, st.integers(1, 80)).map(lambda t: "**".join([t[0]] * t[1])),
        )

    return st.recursive(st.sampled_from(atoms), grow, max_leaves=16)


ARITHMETIC = _grammar(_ATOMS, _FUNCS, _OPS)
HOSTILE_TEXT = _grammar(_ATOMS + _BAD_ATOMS, _FUNCS + _BAD_FUNCS, _OPS + _BAD_OPS)
EXPRESSIONS = st.one_of(
    ARITHMETIC, HOSTILE_TEXT,
    st.tuples(st.sampled_from(["{}.__class__", "{}[0]", "(lambda: {})()", "[{} for q in y]",
                               "{} + " + PAYLOAD]), ARITHMETIC).map(lambda t: t[0].format(t[1])),
)
FUZZ = settings(max_examples=300, deadline=1000, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    """An empty working directory for the fuzz tests (hypothesis reuses it per example)."""
    path = tmp_path_factory.mktemp("fuzz")
    cwd = os.getcwd()
    os.chdir(path)
    yield path
    os.chdir(cwd)


def _fuzz(call, root: Path) -> None:
    start = time.perf_counter()
    try:
        call()
    except REFUSED:
        pass
    assert time.perf_counter() - start < QUICK
    assert list(root.iterdir()) == []


@FUZZ
@given(text=EXPRESSIONS)
def test_fuzz_parse_expression(fuzz_dir, text):
    _fuzz(lambda: parse_expression(text, SYMS, "fuzz"), fuzz_dir)


@FUZZ
@given(text=EXPRESSIONS, name=st.one_of(st.text(max_size=80), st.integers(), st.none(),
                                        st.sampled_from([PAYLOAD, '"""' + PAYLOAD + '"""'])),
       state=st.sampled_from(["x", "lambda", "1x", "x y", "__import__", "x" * 70, "sin", "t"]))
def test_fuzz_model_from_dict(fuzz_dir, text, name, state):
    data = {"name": name, "states": [state, "y"], "parameters": {"a": 1.0},
            "equations": {state: text, "y": "-y"}, "observables": {"o": text}}
    _fuzz(lambda: model_from_dict(data), fuzz_dir)


# ---------------------------------------------------------------------------- documentation
def test_security_doc_lists_every_model_file_limit_with_its_value():
    """The limits that the model layer checks (named in its source) are in the doc's table."""
    dynsys_dir = Path(dynsys.__file__).parent
    source = "".join((dynsys_dir / "core" / f).read_text() for f in ("model.py", "modelfile.py"))
    names = [n for n in limits.__all__ if n.isupper() and re.search(rf"\b{n}\b", source)]
    assert len(names) >= 12
    table = {f"`{n}`": getattr(limits, n) for n in names}
    doc = DOCS.read_text()
    for name, value in table.items():
        assert re.search(rf"\| {re.escape(name)} \| {re.escape(str(value))} \|", doc), name


def test_show_of_a_small_file_with_high_powers_is_quick(tmp_path):
    """``(x+y+z+a)**60/(x+1)`` three times (a 155-byte file) ran past 300 s in ``simplify``
    in ``dynsys show``; no symbolic step of loading a model simplifies now, and each is
    bounded by SYMBOLIC_SECONDS. The divergence is checked term by term: d/dx of the first
    equation is 60 u**59/(x+1) - u**60/(x+1)**2 and the other two give 60 u**59/(x+1)."""
    from click.testing import CliRunner

    from dynsys.cli import main

    path = tmp_path / "powers.toml"
    eq = '"(x+y+z+a)**60/(x+1)"'
    path.write_text(f'name = "powers"\nstates = ["x", "y", "z"]\n[parameters]\na = 1.0\n'
                    f'[equations]\nx = {eq}\ny = {eq}\nz = {eq}\n')
    start = time.perf_counter()
    res = CliRunner().invoke(main, ["show", str(path)])
    assert time.perf_counter() - start < QUICK
    assert res.exit_code == 0, res.output
    div = res.output.split("divergence (tr J): ")[1].strip()
    a_, u = sp.Symbol("a", real=True), sp.Symbol("x", real=True)
    y_, z_ = sp.symbols("y z", real=True)
    s = u + y_ + z_ + a_
    expected = 180 * s**59 / (u + 1) - s**60 / (u + 1) ** 2
    got = parse_expression(div, {"x": u, "y": y_, "z": z_, "a": a_})
    assert sp.expand(got - expected) == 0
