r"""Models from small text files (TOML, or YAML with PyYAML), read by a restricted parser.

A model file names the states, the parameters with their defaults, and one
equation per state as a string::

    name = "Lorenz"
    kind = "ode"                      # or "map"
    citation = "E. N. Lorenz, J. Atmos. Sci. 20, 130 (1963)"
    states = ["x", "y", "z"]

    [parameters]
    sigma = 10.0
    rho = 28.0
    beta = { default = 2.6666666666666665, latex = "\\beta" }

    [equations]
    x = "sigma*(y - x)"
    y = "x*(rho - z) - y"
    z = "x*y - beta*z"

A model file is data.  Equations are parsed with :mod:`ast` and converted to SymPy
node by node — nothing is ever passed to ``eval``.  Only numbers, the declared
symbols, the constants ``pi`` and ``E``, the arithmetic operators ``+ - * / **`` and
calls of the functions in :data:`FUNCTIONS` (with their numbers of arguments) are
accepted; anything else (attribute access, subscripts, lambdas, comprehensions,
keyword arguments, strings, unknown names or functions) is rejected with a
:class:`ModelFileError` naming the offending token.

Sizes are bounded before any work is done (:mod:`dynsys.core.limits`): the file's bytes,
the length, node count and nesting depth of an expression, the digits of integers,
numeric exponents, the numbers of states, parameters and observables, and the
lengths of names and texts; exceeding one is a :class:`~dynsys.core.limits.LimitError`
naming the limit.  Files must be regular files of UTF-8 text; YAML aliases and
duplicate keys are refused (TOML refuses duplicate keys itself).  See
``docs/security.md``.
"""

from __future__ import annotations

import ast
import math
import re
import tomllib
import unicodedata
from collections.abc import Hashable, Mapping
from functools import cache
from pathlib import Path
from typing import Any

import sympy as sp

from dynsys.core import limits
from dynsys.core.limits import LimitError, check_limit
from dynsys.core.model import ODE, TIME, Map, Model, Parameter, State
from dynsys.core.safe_read import read_regular_file
from dynsys.core.validate import ModelError, check_box

__all__ = [
    "FUNCTIONS", "ModelFileError", "load_model",
    "model_from_dict", "parse_expression",
]

#: Functions allowed in equations, by name.
FUNCTIONS: dict[str, Any] = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan,
    "asin": sp.asin, "acos": sp.acos, "atan": sp.atan, "atan2": sp.atan2,
    "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh,
    "exp": sp.exp, "log": sp.log, "sqrt": sp.sqrt, "abs": sp.Abs, "Abs": sp.Abs,
    "sign": sp.sign, "min": sp.Min, "max": sp.Max,
}
#: Numbers of arguments, ``(least, most)``, of the functions that do not take exactly one.
_ARITY: dict[str, tuple[int, int]] = {
    "atan2": (2, 2), "log": (1, 2),
    "min": (2, limits.MAX_MINMAX_ARGUMENTS), "max": (2, limits.MAX_MINMAX_ARGUMENTS),
}
CONSTANTS: dict[str, sp.Expr] = {"pi": sp.pi, "E": sp.E}

#: Chains of these operators (``a + b - c``, ``a * b / c``) are converted as one n-ary
#: sum or product, not as nested binary operations.
_CHAINS = {ast.Add: sp.Add, ast.Sub: sp.Add, ast.Mult: sp.Mul, ast.Div: sp.Mul}
_TOP_KEYS = {
    "name", "kind", "states", "parameters", "equations", "observables", "citation",
    "description", "time", "reference",
}
_STATE_FIELDS = {"latex", "units", "description", "period"}
_PARAMETER_FIELDS = {"default", "latex", "units", "description", "bounds"}


class ModelFileError(ModelError):
    """A malformed model file or a rejected expression."""


def _describe(node: ast.AST) -> str:
    names = {
        ast.Attribute: "attribute access", ast.Subscript: "subscript", ast.Lambda: "lambda",
        ast.Compare: "comparison", ast.BoolOp: "boolean operator", ast.IfExp: "conditional",
        ast.ListComp: "comprehension", ast.GeneratorExp: "comprehension",
        ast.SetComp: "comprehension", ast.DictComp: "comprehension", ast.List: "list",
        ast.Tuple: "tuple", ast.Dict: "dict", ast.Set: "set", ast.Starred: "starred argument",
        ast.NamedExpr: "assignment", ast.JoinedStr: "f-string", ast.Await: "await",
    }
    return names.get(type(node), type(node).__name__)


def _too_many_digits(ctx: str) -> LimitError:
    return LimitError(f"an integer{ctx} has more than {limits.MAX_INTEGER_DIGITS} digits "
                      "(dynsys.core.limits.MAX_INTEGER_DIGITS)")


def _check_integer(value: int, ctx: str) -> None:
    if abs(value) >= 10**limits.MAX_INTEGER_DIGITS:
        raise _too_many_digits(ctx)


def _number(value: int | float, ctx: str) -> sp.Expr:
    """A literal ``int`` or ``float`` as SymPy, after checking its size."""
    if isinstance(value, int):
        _check_integer(value, ctx)
        return sp.Integer(value)
    if not math.isfinite(value):
        raise ModelFileError(f"number {value} is not finite{ctx}")
    return sp.Float(value)


def _checked(expr: sp.Expr, ctx: str) -> sp.Expr:
    """``expr`` if it is not a number beyond the size of the literals a file may contain."""
    if expr.is_Rational:
        _check_integer(int(expr.p), ctx)
        _check_integer(int(expr.q), ctx)
    elif expr.is_Float and not math.isfinite(float(expr)):
        raise ModelFileError(f"number {sp.sstr(expr)[:40]} overflows a double{ctx}")
    return expr


def _chain_kind(node: ast.AST) -> Any:
    return _CHAINS.get(type(node.op)) if isinstance(node, ast.BinOp) else None


def _operands(node: ast.expr) -> list[tuple[ast.expr, int]]:
    """The operands of ``node`` with the nesting they add: 0 for the left operand of a
    chain ``a + b - c`` or ``a * b / c`` (which reads, and is converted, as one level)."""
    kind = _chain_kind(node)
    func = node.func if isinstance(node, ast.Call) else None
    return [(c, 0 if kind is not None and c is node.left and _chain_kind(c) is kind else 1)
            for c in ast.iter_child_nodes(node) if isinstance(c, ast.expr) and c is not func]


def _check_size(root: ast.expr, ctx: str) -> None:
    """Bound the nodes, the nesting depth and the depth of constants of a parsed expression.

    Runs before any SymPy object is built, without recursion (so no input can exhaust
    the Python stack).
    """
    nodes = [n for n in ast.walk(root) if isinstance(n, ast.expr)]  # parents before children
    check_limit(f"number of nodes of the expression{ctx}", len(nodes), "MAX_EXPRESSION_NODES")
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        check_limit(f"nesting depth of the expression{ctx}", depth, "MAX_EXPRESSION_DEPTH")
        stack += [(child, depth + step) for child, step in _operands(node)]
    height: dict[int, int] = {}  # of the constant subexpression at a node; 0: not constant
    for node in reversed(nodes):
        operands = _operands(node)
        if isinstance(node, ast.Name):
            height[id(node)] = int(node.id in CONSTANTS)
        elif not operands:
            height[id(node)] = int(isinstance(node, ast.Constant))
        elif all(height[id(c)] for c, _ in operands):
            height[id(node)] = max(height[id(c)] + step for c, step in operands)
        else:
            height[id(node)] = 0
        if height[id(node)] > limits.MAX_CONSTANT_DEPTH:
            raise LimitError(
                f"a constant subexpression{ctx} is nested more than {limits.MAX_CONSTANT_DEPTH} "
                f"levels deep: {ast.unparse(node)[:80]!r} (dynsys.core.limits."
                "MAX_CONSTANT_DEPTH)"
            )


def parse_expression(text: str, symbols: Mapping[str, sp.Symbol], where: str = "") -> sp.Expr:
    """Parse an arithmetic expression string into SymPy without ``eval``.

    Parameters
    ----------
    text
        The expression, e.g. ``"sigma*(y - x)"`` (an ``int`` or ``float`` is taken as a
        number).
    symbols
        The names that may appear, mapped to their SymPy symbols.
    where
        Context for error messages (e.g. ``"equation for 'x'"``).

    Raises
    ------
    ModelFileError
        Naming the offending token for anything outside the whitelist, or for a
        function called with the wrong number of arguments.
    LimitError
        If the text, its node count or nesting depth, an integer or a numeric exponent
        exceeds its limit in :mod:`dynsys.core.limits` (checked before the expression is
        built, so ``9**9**9`` fails at once).
    """
    ctx = f" in {where}" if where else ""
    if not isinstance(text, str):
        if isinstance(text, bool) or not isinstance(text, int | float):
            raise ModelFileError(f"expected an expression string{ctx}, got {text!r:.80}")
        return _number(text, ctx)
    check_limit(f"length of the expression{ctx}", len(text), "MAX_EXPRESSION_LENGTH")
    # every + - * / % is an operator node (or the exponent sign of a literal, itself a node),
    # so their count bounds the node count from below: a chain too long for the limit is
    # refused before Python's parser, whose own depth limit depends on the caller's stack
    check_limit(f"number of nodes of the expression{ctx} (at least its operators)",
                sum(map(text.count, "+-*/%")), "MAX_EXPRESSION_NODES")
    source = text.strip()
    normal = unicodedata.normalize("NFKC", source)
    if normal != source:
        # Python's parser folds identifiers to NFKC ("ａ" is read as "a"): refuse rather
        # than let a look-alike name silently mean another symbol
        odd = next((c for c in source if unicodedata.normalize("NFKC", c) != c), source)
        raise ModelFileError(
            f"expression{ctx} contains {odd!r} (U+{ord(odd):04X}), which Python reads as "
            f"{unicodedata.normalize('NFKC', odd)!r}: write names in Unicode NFKC form")
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        if "integer string conversion" in str(exc.msg):  # a literal of > 4300 digits
            raise _too_many_digits(ctx) from None
        raise ModelFileError(f"syntax error{ctx}: {source[:200]!r} ({exc.msg})") from None
    except (RecursionError, MemoryError):
        raise ModelFileError(f"expression{ctx} is too large or nested too deeply for Python's "
                             "parser") from None
    _check_size(tree.body, ctx)

    def seg(node: ast.AST) -> str:
        return (ast.get_source_segment(source, node) or type(node).__name__)[:200]

    def conv(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise ModelFileError(f"unsupported constant {seg(node)!r}{ctx}")
            return _number(node.value, ctx)
        if isinstance(node, ast.Name):
            if node.id in symbols:
                return symbols[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            if node.id in FUNCTIONS:
                raise ModelFileError(f"function {node.id!r} used without a call{ctx}")
            raise ModelFileError(
                f"unknown symbol {node.id!r}{ctx}; known: {', '.join(sorted(symbols)) or '(none)'}"
            )
        if isinstance(node, ast.BinOp):
            kind = _chain_kind(node)
            if kind is not None:
                links = []
                while _chain_kind(node) is kind:
                    links.append(node)
                    node = node.left
                terms = [conv(node)]
                for link in reversed(links):
                    term = conv(link.right)
                    if isinstance(link.op, ast.Sub):
                        term = -term
                    elif isinstance(link.op, ast.Div):
                        term = sp.Pow(term, -1)
                    terms.append(term)
                return _checked(kind(*terms), ctx)
            if isinstance(node.op, ast.Pow):
                base, exponent = conv(node.left), conv(node.right)
                if exponent.is_Number and exponent.is_finite and (
                        abs(exponent) > limits.MAX_EXPONENT):
                    raise LimitError(
                        f"numeric exponent {sp.sstr(exponent)[:40]}{ctx} exceeds "
                        f"{limits.MAX_EXPONENT} in magnitude (dynsys.core.limits.MAX_EXPONENT)"
                    )
                return _checked(base**exponent, ctx)
            hint = " (use ** for powers)" if isinstance(node.op, ast.BitXor) else ""
            raise ModelFileError(
                f"operator {type(node.op).__name__} not allowed{ctx}: {seg(node)!r}{hint}"
            )
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return _checked(-conv(node.operand), ctx)
            if isinstance(node.op, ast.UAdd):
                return conv(node.operand)
            raise ModelFileError(f"operator {type(node.op).__name__} not allowed{ctx}")
        if isinstance(node, ast.Call):
            return call(node)
        raise ModelFileError(f"{_describe(node)} {seg(node)!r} not allowed{ctx}")

    def call(node: ast.Call) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise ModelFileError(
                f"{_describe(node.func)} {seg(node.func)!r} not allowed{ctx}; only calls of "
                f"the functions {', '.join(sorted(FUNCTIONS))}"
            )
        name = node.func.id
        if name not in FUNCTIONS:
            raise ModelFileError(
                f"unknown function {name!r}{ctx}; allowed: {', '.join(sorted(FUNCTIONS))}"
            )
        if node.keywords:
            raise ModelFileError(f"keyword arguments not allowed{ctx}: {seg(node)!r}")
        least, most = _ARITY.get(name, (1, 1))
        if not least <= len(node.args) <= most:
            takes = f"{least}" if least == most else f"{least} to {most}"
            raise ModelFileError(
                f"{name}() takes {takes} argument(s), got {len(node.args)}{ctx}: {seg(node)!r}"
            )
        func = FUNCTIONS[name]
        args = [conv(a) for a in node.args]
        if func in (sp.Min, sp.Max):
            merged = sum(len(a.args) if a.func is func else 1 for a in args)
            if merged > limits.MAX_MINMAX_ARGUMENTS:
                raise LimitError(
                    f"{name}() with nested {name}() calls has {merged} arguments{ctx}, more "
                    f"than {limits.MAX_MINMAX_ARGUMENTS} "
                    "(dynsys.core.limits.MAX_MINMAX_ARGUMENTS)"
                )
        return _checked(func(*args), ctx)

    try:
        expr = conv(tree.body)
    except (ModelFileError, LimitError):
        raise
    except (TypeError, ValueError, ArithmeticError) as exc:  # e.g. max(x, 0/0)
        raise ModelFileError(f"invalid expression{ctx}: {source[:200]!r} ({exc})") from None
    for number in expr.atoms(sp.Rational):
        _checked(number, ctx)
    return expr


def _read_text(path: Path) -> str:
    """The UTF-8 text of a regular file of at most ``MAX_MODEL_FILE_BYTES`` bytes, read by
    :func:`~dynsys.core.safe_read.read_regular_file` (without blocking: a FIFO named
    ``m.toml`` cannot hang the reader)."""
    data = read_regular_file(path, "MAX_MODEL_FILE_BYTES", ModelFileError)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(
            f"{path}: not valid UTF-8 (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
            "model files must be UTF-8 text"
        ) from None


@cache
def _yaml_loader() -> type:
    """A PyYAML ``SafeLoader`` that refuses aliases (no "billion laughs") and duplicate keys."""
    import yaml

    class Loader(yaml.SafeLoader):
        def compose_node(self, parent: Any, index: Any) -> Any:
            if self.check_event(yaml.AliasEvent):
                raise yaml.composer.ComposerError(
                    None, None, "aliases (*name) are not allowed in model files",
                    self.peek_event().start_mark)
            return super().compose_node(parent, index)

        def construct_mapping(self, node: Any, deep: bool = False) -> Any:
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    raise yaml.constructor.ConstructorError(
                        None, None, "merge keys (<<) are not allowed in model files",
                        key_node.start_mark)
                key = self.construct_object(key_node, deep=True)
                if not isinstance(key, Hashable):
                    continue  # refused by SafeLoader itself
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r:.80}", key_node.start_mark)
                seen.add(key)
            return super().construct_mapping(node, deep=deep)

    return Loader


#: Tokens of a model file that matter for its nesting: strings and comments (matched whole, so
#: brackets and dots inside them do not count), brackets, ``=``, ``.`` and line ends.
_STRUCTURE = re.compile(
    r'"""(?:[^"\\]|\\.|"(?!""))*"""'  # TOML multi-line basic string
    r"|'''[\s\S]*?'''"  # multi-line literal string
    r'|"(?:[^"\\\n]|\\.)*"'  # basic string
    r"|'[^'\n]*'"  # literal string
    r"|#[^\n]*"  # comment
    r"|[\[\]{}=.\n]"
)


def _check_nesting(text: str, path: Path, toml: bool) -> None:
    """Refuse a file whose structure nests deeper than ``MAX_FILE_NESTING``.

    Counts the depth of brackets and braces and, in TOML, the parts of a dotted key (the
    dots before a line's ``=`` or in a ``[table]`` header), in one regular-expression pass
    over the text before any parser sees it: parsers are recursive, or quadratic in the
    depth of what they build (Python's TOML parser takes about a minute on a 100 kB key of
    50 000 parts).
    """
    depth = deepest = dots = 0
    in_key = True
    for token in _STRUCTURE.finditer(text):
        c = token.group()
        if c in ("[", "{"):
            depth += 1
        elif c in ("]", "}"):
            depth = max(depth - 1, 0)
        elif c == "=":
            in_key = False
        elif c == "\n":
            in_key, dots = depth == 0, 0
        elif c == "." and toml and in_key:
            dots += 1
        deepest = max(deepest, depth, dots + 1)
        if deepest > limits.MAX_FILE_NESTING:
            check_limit(f"{path}: nesting of brackets or dotted keys", deepest,
                        "MAX_FILE_NESTING")


def _load_data(path: Path) -> Any:
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".yaml", ".yml"):
        raise ModelFileError(f"{path}: unknown model file type {suffix!r} (use .toml or .yaml)")
    text = _read_text(path)
    _check_nesting(text, path, toml=suffix == ".toml")
    if suffix == ".toml":
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ModelFileError(f"{path}: invalid TOML: {exc}") from None
        except (ValueError, RecursionError, MemoryError) as exc:
            raise ModelFileError(f"{path}: invalid TOML: {type(exc).__name__}: {exc}") from None
    try:
        import yaml
    except ImportError:  # pragma: no cover - depends on the environment
        raise ModelFileError("YAML model files need PyYAML: pip install 'dynsys[yaml]'") from None
    try:
        return yaml.load(text, Loader=_yaml_loader())  # a SafeLoader subclass
    except (yaml.YAMLError, ValueError, RecursionError, MemoryError) as exc:
        raise ModelFileError(f"{path}: invalid YAML: {exc}") from None


def _string(data: Mapping[str, Any], key: str, default: str) -> str:
    value = data.get(key, default)
    if not isinstance(value, str):
        raise ModelFileError(f"{key!r} must be a string, got {value!r:.80}")
    return value


def _table(data: Mapping[str, Any], key: str, what: str) -> Mapping[Any, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise ModelFileError(f"{key!r} must be a table {what}")
    return value


def _names(names: Any, what: str) -> list[str]:
    out = list(names)
    for n in out:
        if not isinstance(n, str):
            raise ModelFileError(f"{what} names must be strings, got {n!r:.80}")
    return out


def _fields(spec: Any, what: str, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(spec, Mapping):
        raise ModelFileError(f"{what} must be a table of {', '.join(sorted(allowed))}")
    unknown = sorted(set(spec) - allowed, key=str)
    if unknown:
        raise ModelFileError(f"{what}: unknown field(s) {unknown}")
    return dict(spec)


def model_from_dict(data: Mapping[str, Any], source: str = "model") -> Model:
    """Build a :class:`~dynsys.core.model.Model` from the parsed contents of a model file.

    Unknown top-level keys are rejected; a ``reference`` table (published
    values, e.g. Lyapunov exponents) is kept in ``model.metadata["reference"]``.

    Raises
    ------
    ModelFileError
        For anything malformed, with ``source`` and the problem in the message.
    LimitError
        For a size beyond :mod:`dynsys.core.limits`.
    """
    try:
        return _model_from_dict(data, source)
    except LimitError as exc:
        raise LimitError(f"{source}: {exc}") from None
    except ModelError as exc:
        raise ModelFileError(f"{source}: {exc}") from None


def _model_from_dict(data: Mapping[str, Any], source: str) -> Model:
    if not isinstance(data, Mapping):
        raise ModelFileError("the top level must be a table")
    unknown = sorted(set(data) - _TOP_KEYS, key=str)
    if unknown:
        raise ModelFileError(f"unknown key(s) {unknown}; allowed: {sorted(_TOP_KEYS)}")
    for key in ("name", "states", "equations"):
        if key not in data:
            raise ModelFileError(f"missing required key {key!r}")
    name = _string(data, "name", "")
    kind = data.get("kind", "ode")
    if kind not in ("ode", "map"):
        raise ModelFileError(f"kind must be 'ode' or 'map', not {kind!r:.80}")
    time_name = _string(data, "time", "t")
    reference = _table(data, "reference", "of reference values")

    raw_states = data["states"]
    if not isinstance(raw_states, Mapping | list):
        raise ModelFileError("'states' must be a list of names or a table")
    check_limit("number of states", len(raw_states), "MAX_STATES")
    state_names = _names(raw_states, "state")
    if not state_names:
        raise ModelFileError("'states' must name at least one state")
    if len(set(state_names)) != len(state_names):
        raise ModelFileError(f"duplicate state names in {state_names}")
    raw_params = _table(data, "parameters", "name -> default")
    check_limit("number of parameters", len(raw_params), "MAX_PARAMETERS")
    raw_obs = _table(data, "observables", "name -> string")
    check_limit("number of observables", len(raw_obs), "MAX_OBSERVABLES")
    raw_eqs = data["equations"]
    if not isinstance(raw_eqs, Mapping | list):
        raise ModelFileError("'equations' must be a list or a table state -> string")
    check_limit("number of equations", len(raw_eqs), "MAX_STATES")

    param_names = _names(raw_params, "parameter")
    for n in [*state_names, *param_names, time_name]:
        if n in FUNCTIONS or n in CONSTANTS:
            raise ModelFileError(f"{n!r} cannot be used as a symbol name")
    symbols = {n: sp.Symbol(n, real=True) for n in state_names + param_names}
    time = TIME if time_name == "t" else sp.Symbol(time_name, real=True)
    symbols[time_name] = time

    specs = raw_states if isinstance(raw_states, Mapping) else dict.fromkeys(state_names, {})
    states = [State(symbols[n], **_fields(specs[n], f"state {n!r}", _STATE_FIELDS))
              for n in state_names]
    params = []
    for n in param_names:
        spec = raw_params[n]
        spec = _fields(spec if isinstance(spec, Mapping) else {"default": spec},
                       f"parameter {n!r}", _PARAMETER_FIELDS)
        if "default" not in spec:
            raise ModelFileError(f"parameter {n!r} needs a default value")
        raw = spec.pop("default")
        try:
            if isinstance(raw, bool):
                raise TypeError
            default = float(raw)
        except (TypeError, ValueError, OverflowError):
            raise ModelFileError(f"default of parameter {n!r} is not a number: {raw!r:.80}"
                                 ) from None
        params.append(Parameter(symbols[n], default, **spec))

    if isinstance(raw_eqs, list):
        if len(raw_eqs) != len(state_names):
            raise ModelFileError(
                f"{len(raw_eqs)} equations for {len(state_names)} states "
                f"({', '.join(state_names)})"
            )
        pairs = list(zip(state_names, raw_eqs))
    else:
        missing = [n for n in state_names if n not in raw_eqs]
        extra = sorted(set(raw_eqs) - set(state_names), key=str)
        if missing or extra:
            raise ModelFileError(
                f"{len(raw_eqs)} equations for {len(state_names)} states; "
                f"missing equations for {missing}, equations for non-states {extra}"
            )
        pairs = [(n, raw_eqs[n]) for n in state_names]
    eqs = [parse_expression(e, symbols, f"equation for {n!r}") for n, e in pairs]
    obs = {k: parse_expression(v, symbols, f"observable {k!r}") for k, v in raw_obs.items()}

    ctor = ODE if kind == "ode" else Map
    model = ctor(
        name, states, eqs, params, time=time, observables=obs,
        citation=_string(data, "citation", ""), description=_string(data, "description", ""),
        metadata={"source": source, "reference": dict(reference)},
    )
    # the reference values that analyses read are checked now, not when a command uses them
    if "initial_state" in reference:
        model.state_vector(reference["initial_state"])
    if "ic_box" in reference:
        check_box(reference["ic_box"], model.dim, "reference ic_box")
    return model


def load_model(path: str | Path) -> Model:
    """Load a model from a ``.toml`` or ``.yaml`` file (see the module docstring).

    Raises
    ------
    ModelFileError
        For a file that cannot be read, is not a regular file, is not UTF-8, or is
        malformed in any way (the message names the file and the problem).
    LimitError
        For a file or a part of it beyond :mod:`dynsys.core.limits`.
    """
    path = Path(path)
    return model_from_dict(_load_data(path), source=str(path))
