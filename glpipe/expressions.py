"""A small, safe expression language for curves in scene files, translated to numpy and to GLSL.

    numbers, the variables x, y, t, the constants pi and e, + - * / ^ (power), parentheses,
    and the functions sin cos tan sqrt abs exp log min max

Expressions are parsed with Python's ``ast`` and every node is checked against that whitelist;
nothing is ever ``eval``'d. ``^`` is the power operator (as in the seed's notes: y = x^2).
"""
from __future__ import annotations

import ast
import math
from dataclasses import dataclass

import numpy as np

from .errors import GlpipeError
from .keys import MAX_EXPRESSION_DEPTH, MAX_EXPRESSION_LENGTH, MAX_NUMBER_LENGTH

FUNCTIONS = {"sin": 1, "cos": 1, "tan": 1, "sqrt": 1, "abs": 1, "exp": 1, "log": 1, "min": 2, "max": 2}
CONSTANTS = {"pi": math.pi, "e": math.e}
VARIABLES = ("x", "y", "t")
_NUMPY = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "sqrt": np.sqrt, "abs": np.abs, "exp": np.exp, "log": np.log,
          "min": np.minimum, "max": np.maximum}
_OPERATORS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "^"}


class ExpressionError(GlpipeError):
    """An expression that does not parse or uses something outside the whitelist."""


@dataclass(frozen=True)
class Expression:
    """A checked expression: ``evaluate(**arrays)`` in numpy (float64), ``glsl`` as a GLSL float expression."""

    text: str
    tree: ast.Expression
    variables: tuple[str, ...]

    def evaluate(self, **values) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.asarray(_evaluate(self.tree.body, values), dtype=np.float64)

    @property
    def glsl(self) -> str:
        return _glsl(self.tree.body)


def _quote(text: str) -> str:
    """``text`` for an error message: quoted, and cut short so the message stays one readable line."""
    return repr(text) if len(text) <= 60 else repr(text[:50]) + f"... ({len(text)} characters)"


def parse(text: str, allowed=VARIABLES) -> Expression:
    """Check and parse ``text``; raises ExpressionError naming what is wrong.

    Limits (glpipe/keys.py): MAX_EXPRESSION_LENGTH characters, MAX_EXPRESSION_DEPTH nested
    operations and calls (the evaluators recurse once per level), number literals of at most
    MAX_NUMBER_LENGTH characters whose value is a finite float.
    """
    if not isinstance(text, str) or not text.strip():
        raise ExpressionError("expected an expression such as x^2 - y, got nothing")
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise ExpressionError(f"expected an expression of at most {MAX_EXPRESSION_LENGTH} characters, "
                              f"got {len(text)} characters")
    try:
        tree = ast.parse(text.replace("^", "**"), mode="eval")
    except SyntaxError as exc:
        column = f" at column {exc.offset}" if exc.offset else ""
        raise ExpressionError(f"expression {_quote(text)} does not parse{column}") from None
    except (RecursionError, MemoryError):
        raise ExpressionError(f"expression {_quote(text)}: nested more than {MAX_EXPRESSION_DEPTH} levels deep") from None
    text_for_errors = _quote(text)
    _check_depth(tree.body, text_for_errors)
    used: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Expression, ast.Load)) or type(node) in _OPERATORS or isinstance(node, (ast.USub, ast.UAdd)):
            continue
        if isinstance(node, ast.BinOp):
            if type(node.op) not in _OPERATORS:
                raise ExpressionError(f"expression {text_for_errors}: operator not allowed (allowed: + - * / ^)")
        elif isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, (ast.USub, ast.UAdd)):
                raise ExpressionError(f"expression {text_for_errors}: operator not allowed (allowed: + - * / ^)")
        elif isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise ExpressionError(f"expression {text_for_errors}: only numbers are allowed as constants, "
                                      f"got {_quote(repr(node.value))}")
            length = node.end_col_offset - node.col_offset if node.end_col_offset is not None else 0
            if length > MAX_NUMBER_LENGTH:
                raise ExpressionError(f"expression {text_for_errors}: expected numbers of at most {MAX_NUMBER_LENGTH} "
                                      f"characters, got a number of {length}")
            if not math.isfinite(float(node.value)):
                raise ExpressionError(f"expression {text_for_errors}: expected finite numbers, got {node.value!r}")
        elif isinstance(node, ast.Name):
            if node.id in FUNCTIONS:
                continue  # checked as a call
            if node.id not in CONSTANTS and node.id not in allowed:
                names = ", ".join([*allowed, *CONSTANTS])
                raise ExpressionError(f"expression {text_for_errors}: unknown name {node.id!r} (allowed: {names})")
            if node.id in allowed and node.id not in used:
                used.append(node.id)
        elif isinstance(node, ast.Call):
            name = node.func.id if isinstance(node.func, ast.Name) else None
            if name not in FUNCTIONS or node.keywords:
                raise ExpressionError(f"expression {text_for_errors}: unknown function (allowed: {' '.join(FUNCTIONS)})")
            if len(node.args) != FUNCTIONS[name]:
                raise ExpressionError(f"expression {text_for_errors}: {name}() takes {FUNCTIONS[name]} argument(s), "
                                      f"got {len(node.args)}")
        else:
            raise ExpressionError(f"expression {text_for_errors}: {type(node).__name__.lower()} is not allowed "
                                  "(numbers, x y t, + - * / ^ and the listed functions only)")
    return Expression(text, tree, tuple(used))


def _check_depth(root, text_for_errors: str) -> None:
    """Refuse trees nested past MAX_EXPRESSION_DEPTH operations and calls, walking without recursion."""
    stack = [(root, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, (ast.BinOp, ast.UnaryOp, ast.Call)):
            depth += 1
            if depth > MAX_EXPRESSION_DEPTH:
                raise ExpressionError(f"expression {text_for_errors}: nested more than {MAX_EXPRESSION_DEPTH} "
                                      "levels deep")
        stack.extend((child, depth) for child in ast.iter_child_nodes(node))


def _evaluate(node, values):
    if isinstance(node, ast.Constant):
        return float(node.value)
    if isinstance(node, ast.Name):
        return CONSTANTS[node.id] if node.id in CONSTANTS else values[node.id]
    if isinstance(node, ast.UnaryOp):
        inner = _evaluate(node.operand, values)
        return -inner if isinstance(node.op, ast.USub) else inner
    if isinstance(node, ast.BinOp):
        a, b = _evaluate(node.left, values), _evaluate(node.right, values)
        op = type(node.op)
        return a + b if op is ast.Add else a - b if op is ast.Sub else a * b if op is ast.Mult else a / b if op is ast.Div \
            else np.power(a, b)
    return _NUMPY[node.func.id](*(_evaluate(a, values) for a in node.args))


def _glsl(node) -> str:
    if isinstance(node, ast.Constant):
        return repr(float(node.value))
    if isinstance(node, ast.Name):
        return repr(CONSTANTS[node.id]) if node.id in CONSTANTS else node.id
    if isinstance(node, ast.UnaryOp):
        return f"(-{_glsl(node.operand)})" if isinstance(node.op, ast.USub) else _glsl(node.operand)
    if isinstance(node, ast.BinOp):
        a, b = _glsl(node.left), _glsl(node.right)
        if isinstance(node.op, ast.Pow):
            # GLSL's pow() is undefined for a negative base; an integer exponent multiplies out
            exponent = node.right.value if isinstance(node.right, ast.Constant) else None
            if isinstance(exponent, (int, float)) and float(exponent).is_integer() and 0 <= exponent <= 8:
                return "(" + " * ".join([a] * int(exponent)) + ")" if exponent else "1.0"
            return f"pow({a}, {b})"
        return f"({a} {_OPERATORS[type(node.op)]} {b})"
    return f"{node.func.id}({', '.join(_glsl(a) for a in node.args)})"
