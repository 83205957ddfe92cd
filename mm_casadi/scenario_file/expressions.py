"""Safe arithmetic expressions (of ``t`` or of named symbols) parsed into CasADi SX, no ``eval``."""
from __future__ import annotations

import ast
import math
import operator

import casadi as ca

__all__ = ["parse_expression", "parse_number", "EXPRESSION_FUNCTIONS", "ExpressionSyntaxError"]

#: Functions a scenario expression may call, by name (one argument each but ``atan2``, ``fmin``, ``fmax``).
EXPRESSION_FUNCTIONS = {
    "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "asin": ca.asin, "acos": ca.acos,
    "atan": ca.atan, "atan2": ca.atan2, "sinh": ca.sinh, "cosh": ca.cosh, "tanh": ca.tanh,
    "exp": ca.exp, "log": ca.log, "sqrt": ca.sqrt, "abs": ca.fabs, "fmin": ca.fmin, "fmax": ca.fmax,
}
_ARITY = {"atan2": 2, "fmin": 2, "fmax": 2}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}


class ExpressionSyntaxError(ValueError):
    """An expression outside the allowed grammar; the message quotes the offending text."""


def parse_expression(text: str, symbols: dict | None = None) -> ca.SX:
    """Parse ``text`` into a scalar SX by walking Python's ``ast`` with an allow-list.

    Allowed: numbers, the constants ``pi`` and ``e``, the names in ``symbols`` (e.g.
    ``{"t": t}``), ``+ - * / **``, unary ``+``/``-``, parentheses, and calls of
    :data:`EXPRESSION_FUNCTIONS` by plain name. Anything else — other names, attributes, subscripts,
    keyword arguments, lambdas, comparisons, strings, ``__import__`` — is refused.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"-0.3*cos(2*t)"``.
    symbols : dict of str to casadi.SX, optional
        Names the expression may use (none by default: a constant expression).

    Raises
    ------
    ExpressionSyntaxError
        Bad syntax or a construct outside the allow-list, quoting it.
    """
    symbols = symbols or {}
    if not isinstance(text, str):
        raise ExpressionSyntaxError(f"an expression must be a string, got {text!r}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionSyntaxError(f"cannot parse {text!r}: {exc.msg}") from None

    def quote(node) -> str:
        return ast.get_source_segment(text.strip(), node) or ast.dump(node)

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return ca.SX(float(node.value))
        if isinstance(node, ast.Name):
            if node.id in symbols:
                return symbols[node.id]
            if node.id in _CONSTANTS:
                return ca.SX(_CONSTANTS[node.id])
            known = ", ".join(sorted({*symbols, *_CONSTANTS}))
            raise ExpressionSyntaxError(f"undefined name {node.id!r} in {text!r} (names: {known})")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](walk(node.left), walk(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return _UNARY[type(node.op)](walk(node.operand))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in EXPRESSION_FUNCTIONS \
                and not node.keywords:
            arity = _ARITY.get(node.func.id, 1)
            if len(node.args) != arity:
                raise ExpressionSyntaxError(f"{node.func.id} takes {arity} argument(s): {quote(node)!r} in {text!r}")
            return EXPRESSION_FUNCTIONS[node.func.id](*[walk(a) for a in node.args])
        if isinstance(node, ast.Call):
            raise ExpressionSyntaxError(f"call {quote(node)!r} in {text!r} is not allowed (functions: "
                                        f"{', '.join(EXPRESSION_FUNCTIONS)})")
        raise ExpressionSyntaxError(f"{quote(node)!r} in {text!r} is not allowed: only numbers, "
                                    f"{', '.join(sorted({*symbols, *_CONSTANTS}))}, + - * / ** and calls of "
                                    f"{', '.join(EXPRESSION_FUNCTIONS)}")

    return walk(tree)


def parse_number(value) -> float:
    """A number given as a number or as a constant expression (``"pi/2"``), as a float.

    Raises
    ------
    ExpressionSyntaxError
        Not a number, an unsafe or non-constant expression, or a non-finite value.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ExpressionSyntaxError(f"expected a number, got {value!r}")
    number = float(ca.evalf(parse_expression(value))) if isinstance(value, str) else float(value)
    if not math.isfinite(number):
        raise ExpressionSyntaxError(f"expected a finite number, got {value!r}")
    return number
