"""Pass criteria and other small expressions over one point's figures and axis values.

A campaign says ``pass = "stable == true and sensor1_peak_pu < 0.5"``. The expression is parsed
once with :mod:`ast` and only a small, safe subset is accepted: ``and``/``or``/``not``,
comparisons, ``+ - * /``, numbers, strings, ``true``/``false``/``null`` and the functions
``abs``, ``min``, ``max``. Names are figures (columns) or axes; an unknown name is refused when the
campaign is loaded, not when the first point finishes.

A figure that is ``null`` in the report (e.g. ``settling_time_s`` of a run that never settled)
makes every comparison with it false, except ``== null`` / ``!= null``; arithmetic with it gives
``null``. So ``settling_time_s < 0.1`` fails a run that did not settle.

>>> e = Expression("stable == true and sensor1_peak_pu < 0.5", "pass")
>>> sorted(e.names)
['sensor1_peak_pu', 'stable']
>>> e.evaluate({"stable": True, "sensor1_peak_pu": 0.31})
True
>>> e.evaluate({"stable": True, "sensor1_peak_pu": None})
False
>>> Expression("abs(speed) <= 3000 or not touchdown", "pass").evaluate({"speed": -6000, "touchdown": False})
True
"""
from __future__ import annotations

import ast
import operator
from typing import Any, Callable

_CONSTANTS = {"true": True, "false": False, "null": None}
_FUNCTIONS: dict[str, Callable[..., Any]] = {"abs": abs, "min": min, "max": max}
_COMPARE: dict[type, Callable[[Any, Any], bool]] = {
    ast.Eq: operator.eq, ast.NotEq: operator.ne, ast.Lt: operator.lt,
    ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge,
}
_ARITH: dict[type, Callable[[Any, Any], Any]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
}


class ExpressionError(ValueError):
    """An expression outside the accepted subset; ``str()`` is one line."""


class Expression:
    """A parsed, checked expression; ``names`` are the figures and axes it reads."""

    def __init__(self, source: str, what: str):
        self.source = source
        self.what = what
        try:
            tree = ast.parse(source.strip(), mode="eval")
        except SyntaxError as exc:
            raise ExpressionError(f"{what}: not a valid expression ({exc.msg} at column {exc.offset}): {source!r}") from None
        self.names: set[str] = set()
        self._check(tree.body)
        self._tree = tree.body

    def _check(self, node: ast.AST) -> None:
        if isinstance(node, ast.BoolOp):
            for v in node.values:
                self._check(v)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.Not, ast.USub, ast.UAdd)):
            self._check(node.operand)
        elif isinstance(node, ast.BinOp) and type(node.op) in _ARITH:
            self._check(node.left)
            self._check(node.right)
        elif isinstance(node, ast.Compare) and all(type(op) in _COMPARE for op in node.ops):
            self._check(node.left)
            for c in node.comparators:
                self._check(c)
        elif isinstance(node, ast.Constant) and isinstance(node.value, (bool, int, float, str)):
            pass
        elif isinstance(node, ast.Name):
            if node.id not in _CONSTANTS and node.id not in ("True", "False", "None"):
                self.names.add(node.id)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCTIONS
              and not node.keywords and node.args):
            for a in node.args:
                self._check(a)
        else:
            snippet = ast.unparse(node) if hasattr(ast, "unparse") else type(node).__name__
            raise ExpressionError(
                f"{self.what}: '{snippet}' is not allowed (use and/or/not, comparisons, + - * /, numbers, "
                f"strings, true/false/null, abs/min/max): {self.source!r}")

    def evaluate(self, env: dict[str, Any]) -> bool:
        """True or False for one point; a missing name counts as null."""
        return self._eval(self._tree, env) is True

    def _eval(self, node: ast.AST, env: dict[str, Any]) -> Any:
        if isinstance(node, ast.BoolOp):
            if isinstance(node.op, ast.And):
                return all(self._eval(v, env) is True for v in node.values)
            return any(self._eval(v, env) is True for v in node.values)
        if isinstance(node, ast.UnaryOp):
            v = self._eval(node.operand, env)
            if isinstance(node.op, ast.Not):
                return None if v is None else not v
            if v is None or isinstance(v, (bool, str)):
                return None
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp):
            a, b = self._eval(node.left, env), self._eval(node.right, env)
            if a is None or b is None or isinstance(a, (bool, str)) or isinstance(b, (bool, str)):
                return None
            if isinstance(node.op, ast.Div) and b == 0:
                return None
            return _ARITH[type(node.op)](a, b)
        if isinstance(node, ast.Compare):
            left = self._eval(node.left, env)
            for op, comp in zip(node.ops, node.comparators):
                right = self._eval(comp, env)
                if left is None or right is None:
                    if type(op) is ast.Eq:
                        ok = left is None and right is None
                    elif type(op) is ast.NotEq:
                        ok = (left is None) != (right is None)
                    else:
                        ok = False
                else:
                    try:
                        ok = bool(_COMPARE[type(op)](left, right))
                    except TypeError:  # e.g. a string against a number
                        ok = False
                if not ok:
                    return False
                left = right
            return True
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.Name):
            if node.id in _CONSTANTS:
                return _CONSTANTS[node.id]
            if node.id in ("True", "False", "None"):
                return {"True": True, "False": False, "None": None}[node.id]
            return env.get(node.id)
        if isinstance(node, ast.Call):
            args = [self._eval(a, env) for a in node.args]
            if any(a is None or isinstance(a, (bool, str)) for a in args):
                return None
            return _FUNCTIONS[node.func.id](*args)
        raise AssertionError("checked in _check")  # pragma: no cover
