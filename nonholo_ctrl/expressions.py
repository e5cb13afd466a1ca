"""The expression language: text from outside (a law's f, an expression block) turned into sympy, never run.

The text is parsed by Python's :mod:`ast` and the tree is built into a sympy expression node by node against a
whitelist: numbers, the declared variables, ``+ - * / **``, unary ``-``/``+``, parentheses, calls of
:data:`FUNCTIONS` and the constants of :data:`CONSTANTS`. Nothing else passes (attributes, subscripts, other names,
strings, lambdas, comprehensions, keyword arguments, comparisons, ...): :class:`ExpressionError` names the first
offending token and its column (1-based) in one line. Sizes are bounded before anything is built:
:data:`MAX_LENGTH` characters, :data:`MAX_DEPTH` levels of nesting, numeric exponents up to :data:`MAX_EXPONENT`
in size and every number, written or computed, within :data:`MAX_BITS` bits, so that ``9**9**9`` is refused at
once instead of being computed.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Iterable, Mapping

import sympy as sp

#: Functions an expression may call, with their number of arguments.
FUNCTIONS: Mapping[str, tuple[Callable, int]] = {
    "sin": (sp.sin, 1), "cos": (sp.cos, 1), "tan": (sp.tan, 1),
    "asin": (sp.asin, 1), "acos": (sp.acos, 1), "atan": (sp.atan, 1), "atan2": (sp.atan2, 2),
    "sinh": (sp.sinh, 1), "cosh": (sp.cosh, 1), "tanh": (sp.tanh, 1),
    "exp": (sp.exp, 1), "log": (sp.log, 1), "sqrt": (sp.sqrt, 1), "abs": (sp.Abs, 1),
}
#: Named constants.
CONSTANTS: Mapping[str, sp.Expr] = {"pi": sp.pi, "E": sp.E}
#: Longest text accepted, in characters.
MAX_LENGTH = 1000
#: Deepest nesting of operations and calls (parentheses alone do not count, nor does a chain such as a + b - c).
MAX_DEPTH = 32
#: Largest numeric exponent in size (``t**1000`` passes, ``t**1001`` and ``2**1e6`` do not).
MAX_EXPONENT = 1000
#: Largest integer numerator or denominator in bits, written or computed (2**1024 is beyond a double).
MAX_BITS = 1024

_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_GROUP = {ast.Add: 0, ast.Sub: 0, ast.Mult: 1, ast.Div: 1}  # operators of one precedence level
_HINTS = {ast.BitXor: "use ** for powers", ast.FloorDiv: "use /", ast.Mod: "no % operator",
          ast.MatMult: "use *"}
_NAMES = {  # what each refused node is called in the error line
    ast.Attribute: "attribute access", ast.Subscript: "subscript", ast.Lambda: "lambda", ast.IfExp: "if-else",
    ast.ListComp: "comprehension", ast.SetComp: "comprehension", ast.DictComp: "comprehension",
    ast.GeneratorExp: "comprehension", ast.JoinedStr: "f-string", ast.FormattedValue: "f-string",
    ast.Compare: "comparison", ast.BoolOp: "boolean operator", ast.NamedExpr: "assignment expression",
    ast.Starred: "starred argument", ast.List: "list", ast.Tuple: "tuple", ast.Set: "set", ast.Dict: "dict",
    ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield", ast.Slice: "slice",
}


class ExpressionError(ValueError):
    """Text that is not an expression of the language: one line naming the first offending token and column."""


def _variables(variables: Iterable[str] | Mapping[str, sp.Symbol]) -> dict[str, sp.Symbol]:
    table = dict(variables) if isinstance(variables, Mapping) else {v: sp.Symbol(v) for v in variables}
    for name, sym in table.items():
        if not (isinstance(name, str) and name.isidentifier() and name.isascii()) or name.startswith("_"):
            raise ValueError(f"variables must be ASCII identifiers not starting with '_', got {name!r}")
        if name in FUNCTIONS or name in CONSTANTS:
            raise ValueError(f"variables must not shadow a function or constant, got {name!r}")
        if not isinstance(sym, sp.Symbol):
            raise TypeError(f"variables must map names to sympy Symbols, got {name!r}: {sym!r}")
    return table


class _Builder:
    """Builds a sympy expression from a parsed tree, refusing everything outside the language."""

    def __init__(self, text: str, what: str, variables: dict[str, sp.Symbol], functions: Mapping, lead: int):
        self.text, self.what, self.variables, self.functions = text, what, variables, functions
        self.lead = lead  # columns of leading blanks stripped before parsing
        self.shown = repr(text if len(text) <= 80 else text[:77] + "...")

    def fail(self, node: ast.AST | None, message: str, column: int | None = None) -> ExpressionError:
        if column is None:
            column = getattr(node, "col_offset", 0)
        return ExpressionError(f"{self.what}: column {column + self.lead + 1}: {message} in {self.shown}")

    def token(self, node: ast.AST) -> str:
        segment = ast.get_source_segment(self.text, node) or type(node).__name__
        return repr(segment if len(segment) <= 40 else segment[:37] + "...")

    def allowed(self) -> str:
        names = ", ".join([*self.variables, *CONSTANTS]) or "none"
        return f"names: {names}; functions: {', '.join(self.functions)}"

    def number(self, node: ast.AST, value: sp.Expr) -> sp.Expr:
        """value, unless it is a number too large (MAX_BITS) or not a finite real."""
        if isinstance(value, sp.Rational) and max(abs(value.p), value.q).bit_length() > MAX_BITS:
            raise self.fail(node, f"{self.token(node)} gives a number beyond 2**{MAX_BITS}")
        if value.is_number and (value.has(sp.zoo, sp.oo, -sp.oo, sp.nan) or value.is_real is False):
            raise self.fail(node, f"{self.token(node)} is not a finite real number ({value})")
        return value

    def build(self, node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise self.fail(node, f"nesting deeper than {MAX_DEPTH} levels at {self.token(node)}")
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, ast.USub | ast.UAdd):
                symbol = "not" if isinstance(node.op, ast.Not) else "~"
                raise self.fail(node, f"operator {symbol!r} is not allowed (only unary - and +)")
            operand = self.build(node.operand, depth + 1)
            return self.number(node, -operand if isinstance(node.op, ast.USub) else operand)
        if isinstance(node, ast.BinOp):
            return self.binary(node, depth)
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        raise self.refuse(node, depth)

    def after(self, node: ast.expr) -> int:
        """The column of the first token after ``node`` (closing parentheses and blanks skipped)."""
        column = node.end_col_offset or 0
        while column < len(self.text) and self.text[column] in " )":
            column += 1
        return column

    def refuse(self, node: ast.AST, depth: int) -> ExpressionError:
        """The error for a construct outside the language, at its first token: a leading operand (the object of
        an attribute or subscript, the left side of a comparison or boolean operator) is checked first."""
        lead = {ast.Attribute: "value", ast.Subscript: "value", ast.Compare: "left", ast.IfExp: "body"}.get(type(node))
        first = getattr(node, lead) if lead else node.values[0] if isinstance(node, ast.BoolOp) else None
        kind = _NAMES.get(type(node), "construct")
        if first is None:
            return self.fail(node, f"{kind} {self.token(node)} is not allowed ({self.allowed()})")
        self.build(first, depth + 1)
        column = self.after(first)
        word = self.text[column:].split(None, 1)[0] if self.text[column:].strip() else ""
        operator = word[:len(word) - len(word.lstrip("<>=!["))]  # '<=', '[' or '' (a word: 'and', 'if', 'in')
        token = "." + node.attr if isinstance(node, ast.Attribute) else operator[:1] if word[:1] == "[" else \
            operator or word
        return self.fail(node, f"{kind} {token!r} is not allowed ({self.allowed()})", column)

    def constant(self, node: ast.Constant) -> sp.Expr:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(node, f"{self.token(node)} is not a number")
        if isinstance(value, float):
            if not math.isfinite(value):
                raise self.fail(node, f"{self.token(node)} is not a finite number")
            return sp.Float(value)
        if value.bit_length() > MAX_BITS:
            raise self.fail(node, f"the integer {self.token(node)} is beyond 2**{MAX_BITS}")
        return sp.Integer(value)

    def name(self, node: ast.Name) -> sp.Expr:
        if node.id in self.variables:
            return self.variables[node.id]
        if node.id in CONSTANTS:
            return CONSTANTS[node.id]
        if node.id in self.functions:
            raise self.fail(node, f"{node.id!r} is a function: call it, e.g. {node.id}(...)")
        raise self.fail(node, f"name {node.id!r} is not allowed ({self.allowed()})")

    def binary(self, node: ast.BinOp, depth: int) -> sp.Expr:
        chain = [node]  # a + b - c + ... (or a * b / c ...) is one level of nesting however long, built in a loop
        while (_GROUP.get(type(chain[-1].op)) is not None and isinstance(chain[-1].left, ast.BinOp)
               and _GROUP.get(type(chain[-1].left.op)) == _GROUP[type(chain[-1].op)]):
            chain.append(chain[-1].left)
        value = self.build(chain[-1].left, depth + 1)
        for link in reversed(chain):
            op = type(link.op)
            if op not in _BINARY:
                column = self.after(link.left)
                hint = _HINTS.get(op, "only + - * / **")
                raise self.fail(link, f"operator {self.text[column:column + 2].strip()!r} is not allowed ({hint})",
                                column)
            right = self.build(link.right, depth + 1)
            if op is ast.Pow:
                self.check_power(link, value, right)
                value = value**right
            elif op is ast.Add:
                value = value + right
            elif op is ast.Sub:
                value = value - right
            elif op is ast.Mult:
                value = value * right
            else:
                value = value / right
            value = self.number(link, value)
        return value

    def check_power(self, node: ast.BinOp, base: sp.Expr, exponent: sp.Expr) -> None:
        """Refuse a power before sympy evaluates it: a numeric exponent within MAX_EXPONENT, and a numeric base
        raised to it within MAX_BITS."""
        if not exponent.is_Number:
            return
        size = abs(float(exponent))
        if size > MAX_EXPONENT:
            raise self.fail(node.right, f"the exponent {self.token(node.right)} is larger than {MAX_EXPONENT}")
        if isinstance(base, sp.Rational) and base.p and size * math.log2(max(abs(base.p), base.q)) > MAX_BITS:
            raise self.fail(node, f"{self.token(node)} gives a number beyond 2**{MAX_BITS}")

    def call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            self.build(node.func, depth + 1)  # refuses the callee (an attribute, a lambda, ...)
            raise self.fail(node, f"only named functions can be called, got {self.token(node.func)}")
        name = node.func.id
        if name not in self.functions:
            what = "variable" if name in self.variables else "constant" if name in CONSTANTS else "function"
            raise self.fail(node.func, f"{what} {name!r} cannot be called ({self.allowed()})")
        if node.keywords:
            kw = node.keywords[0]
            raise self.fail(kw, f"keyword argument {self.token(kw)} is not allowed")
        func, arity = self.functions[name]
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise self.fail(arg, f"starred argument {self.token(arg)} is not allowed")
        if len(node.args) != arity:
            raise self.fail(node, f"{name} takes {arity} argument{'s' if arity > 1 else ''}, "
                                  f"got {len(node.args)}")
        return self.number(node, func(*(self.build(a, depth + 1) for a in node.args)))


def _check_characters(text: str, what: str) -> None:
    for i, ch in enumerate(text):
        if not (" " <= ch <= "~") or ch == "#":  # a comment would hide text from the error lines
            raise ExpressionError(f"{what}: column {i + 1}: character {ch!r} is not allowed (printable ASCII "
                                  f"without '#') in {text[:60]!r}")


def parse(text: str, variables: Iterable[str] | Mapping[str, sp.Symbol] = ("t",), what: str = "expression",
          functions: Iterable[str] | None = None) -> sp.Expr:
    """The sympy expression written as ``text``, built from its syntax tree.

    Parameters
    ----------
    text : str
        The expression (the language of :data:`FUNCTIONS`, numbers, the variables and ``+ - * / **``).
    variables : iterable of str or mapping of str to sympy.Symbol, default ("t",)
        The names it may use, or a name -> Symbol mapping.
    what : str, default "expression"
        What is parsed, the start of an error message (e.g. "--param f").
    functions : iterable of str, optional
        Restricts :data:`FUNCTIONS` to these; None (the default) for all.

    Returns
    -------
    sympy.Expr
        The expression.

    Raises
    ------
    ExpressionError
        (a ValueError) One line starting with ``what``, on the first token outside the language or a size beyond the
        limits.
    ValueError
        If ``functions`` names a function outside :data:`FUNCTIONS`.
    TypeError
        If ``text`` is not a string.
    """
    if not isinstance(text, str):
        raise TypeError(f"{what} must be a string, got {type(text).__name__} {text!r:.60}")
    table = _variables(variables)
    names = FUNCTIONS if functions is None else list(functions)
    unknown = [f for f in names if f not in FUNCTIONS]
    if unknown:
        raise ValueError(f"functions must be among {', '.join(FUNCTIONS)}, got {unknown}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"{what}: {len(text)} characters, more than the {MAX_LENGTH} allowed")
    _check_characters(text, what)
    if not text.strip():
        raise ExpressionError(f"{what}: empty expression")
    lead = len(text) - len(text.lstrip())
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        column = (exc.offset or 1) + lead
        near = text[column - 1: column + 9].split(" ", 1)[0]
        shown = repr(text if len(text) <= 80 else text[:77] + "...")
        raise ExpressionError(f"{what}: column {column}: {exc.msg}{f' at {near!r}' if near else ''} in {shown}") \
            from None
    except (ValueError, RecursionError, MemoryError) as exc:
        raise ExpressionError(f"{what}: cannot be parsed ({type(exc).__name__}) in {text[:60]!r}") from None
    builder = _Builder(text.strip(), what, table, {f: FUNCTIONS[f] for f in names}, lead)
    return builder.build(tree.body, 1)
