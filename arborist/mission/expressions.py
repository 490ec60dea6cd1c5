"""A small, safe expression language over the blackboard, for node conditions and post-actions.

    skip_if: "target.colour == 'red' and attempts >= 3"
    on_success: {placed: "placed + 1"}

Grammar (a subset of Python's expression syntax, parsed by `ast` and rebuilt from whitelisted
node types only; nothing is ever passed to eval): numbers, 'text', true/false/null (also
True/False/None), blackboard keys, field access `target.colour` and `target['colour']`, list
items `objects[0]`, list literals `['red', 'blue']`, arithmetic `+ - * / // %` and unary minus,
comparisons `== != < <= > >= in, not in` (chained), `and`, `or`, `not`, and `a if c else b`.
No calls, no attribute access on Python objects (fields are dict entries), no `**`, no names
starting with `_`, at most MAX_LENGTH characters and MAX_DEPTH levels.

`parse()` gives an `Expression`; `infer()` checks it against the types of the blackboard keys
(from the declared ports) before anything runs; `Expression.evaluate(lookup)` computes it.
Why not a library: asteval runs statements and calls (too much to take away safely) and neither
it nor simpleeval type-checks; lark would need the grammar written anyway. `ast` gives the
grammar, positions and a closed set of node types to accept.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from arborist.mission.errors import EvaluationError, ExpressionError
from arborist.mission.flowtypes import (
    ANY,
    BOOL,
    DICT,
    FLOAT,
    INT,
    LIST,
    NUMBERS,
    STR,
    type_of_value,
)

MAX_LENGTH = 500
MAX_DEPTH = 32
MAX_TEXT = 10_000
"""Longest text an expression may build (by +), characters."""

_CONSTANT_NAMES = {"true": True, "false": False, "null": None, "True": True, "False": False,
                   "None": None}  # fmt: skip


# ----------------------------------------------------------------------------- the tree
@dataclass(frozen=True)
class Node:
    offset: int


@dataclass(frozen=True)
class Const(Node):
    value: Any


@dataclass(frozen=True)
class Key(Node):
    name: str


@dataclass(frozen=True)
class Field(Node):
    target: Node
    field: str | int


@dataclass(frozen=True)
class ListOf(Node):
    items: tuple[Node, ...]


@dataclass(frozen=True)
class Unary(Node):
    op: str
    operand: Node


@dataclass(frozen=True)
class Binary(Node):
    op: str
    left: Node
    right: Node


@dataclass(frozen=True)
class Compare(Node):
    first: Node
    ops: tuple[str, ...]
    rest: tuple[Node, ...]


@dataclass(frozen=True)
class Logic(Node):
    op: str  # "and" | "or"
    values: tuple[Node, ...]


@dataclass(frozen=True)
class Choice(Node):
    test: Node
    then: Node
    otherwise: Node


_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.FloorDiv: "//",
           ast.Mod: "%"}  # fmt: skip
_COMPARE = {ast.Eq: "==", ast.NotEq: "!=", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">",
            ast.GtE: ">=", ast.In: "in", ast.NotIn: "not in"}  # fmt: skip
_UNARY = {ast.Not: "not", ast.USub: "-", ast.UAdd: "+"}
_FORBIDDEN = {
    ast.Call: "calls are not allowed",
    ast.Pow: "'**' is not allowed",
    ast.Lambda: "lambdas are not allowed",
    ast.NamedExpr: "':=' is not allowed",
    ast.Dict: "mapping literals are not allowed",
    ast.Set: "set literals are not allowed",
    ast.Tuple: "tuples are not allowed (use [a, b])",
    ast.ListComp: "comprehensions are not allowed",
    ast.GeneratorExp: "comprehensions are not allowed",
    ast.Starred: "'*' unpacking is not allowed",
    ast.JoinedStr: "f-strings are not allowed",
    ast.Slice: "slices are not allowed",
    ast.Await: "await is not allowed",
    ast.BitAnd: "'&' is not allowed (use and)",
    ast.BitOr: "'|' is not allowed (use or)",
    ast.BitXor: "'^' is not allowed",
    ast.Invert: "'~' is not allowed (use not)",
    ast.LShift: "'<<' is not allowed",
    ast.RShift: "'>>' is not allowed",
    ast.MatMult: "'@' is not allowed",
    ast.Is: "'is' is not allowed (use ==)",
    ast.IsNot: "'is not' is not allowed (use !=)",
}


@dataclass(frozen=True)
class Expression:
    """A parsed expression: its text, its tree and the blackboard keys it reads."""

    text: str
    tree: Node
    keys: frozenset[str]

    def evaluate(self, lookup: Callable[[str], Any]) -> Any:
        """The value, reading blackboard keys through `lookup(key)` (KeyError if unset)."""
        return _evaluate(self.tree, lookup)

    def __str__(self) -> str:
        return self.text

    def renamed(self, rename: Callable[[str], str]) -> Expression:
        """The same expression reading every blackboard key under `rename(key)` (a scope)."""
        return _Renamed(self, rename)


class _Renamed(Expression):
    """An expression whose blackboard keys live under other names (a subtree's scope)."""

    def __init__(self, inner: Expression, rename: Callable[[str], str]):
        object.__setattr__(self, "text", inner.text)
        object.__setattr__(self, "tree", inner.tree)
        object.__setattr__(self, "keys", frozenset(rename(k) for k in inner.keys))
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_map", rename)

    def evaluate(self, lookup: Callable[[str], Any]) -> Any:
        return self._inner.evaluate(lambda key: lookup(self._map(key)))


def parse(text: Any) -> Expression:
    """Parse an expression; ExpressionError (with the character offset) says what is wrong."""
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise ExpressionError(f"expected an expression as text, got {type(text).__name__}")
    text = str(text) if not isinstance(text, str) else text
    if not text.strip():
        raise ExpressionError("the expression is empty")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"longer than {MAX_LENGTH} characters", MAX_LENGTH)
    try:
        module = ast.parse(text.strip(), mode="eval")
    except SyntaxError as error:
        offset = max(0, (error.offset or 1) - 1) + (len(text) - len(text.lstrip()))
        raise ExpressionError(f"syntax: {error.msg}", offset) from None
    lead = len(text) - len(text.lstrip())
    keys: set[str] = set()
    tree = _build(module.body, lead, keys, 0)
    return Expression(text, tree, frozenset(keys))


def _build(node: ast.AST, lead: int, keys: set[str], depth: int) -> Node:
    offset = lead + getattr(node, "col_offset", 0)
    if depth > MAX_DEPTH:
        raise ExpressionError(f"nested deeper than {MAX_DEPTH} levels", offset)
    for kind, message in _FORBIDDEN.items():
        if isinstance(node, kind) or isinstance(getattr(node, "op", None), kind):
            raise ExpressionError(message, offset)
    nxt = depth + 1
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool | int | float | str) or node.value is None:
            if isinstance(node.value, str) and len(node.value) > MAX_TEXT:
                raise ExpressionError(f"text longer than {MAX_TEXT} characters", offset)
            return Const(offset, node.value)
        raise ExpressionError(f"{type(node.value).__name__} values are not allowed", offset)
    if isinstance(node, ast.Name):
        if node.id in _CONSTANT_NAMES:
            return Const(offset, _CONSTANT_NAMES[node.id])
        if node.id.startswith("_"):
            raise ExpressionError(f"names starting with '_' are not allowed: {node.id}", offset)
        keys.add(node.id)
        return Key(offset, node.id)
    if isinstance(node, ast.Attribute):
        if node.attr.startswith("_"):
            raise ExpressionError(f"fields starting with '_' are not allowed: {node.attr}", offset)
        return Field(offset, _build(node.value, lead, keys, nxt), node.attr)
    if isinstance(node, ast.Subscript):
        index = node.slice
        if not (
            isinstance(index, ast.Constant)
            and isinstance(index.value, int | str)
            and not isinstance(index.value, bool)
        ) and not (
            isinstance(index, ast.UnaryOp)
            and isinstance(index.op, ast.USub)
            and isinstance(index.operand, ast.Constant)
            and type(index.operand.value) is int
        ):
            raise ExpressionError("an index must be a whole number or 'text'", offset)
        value = index.value if isinstance(index, ast.Constant) else -index.operand.value
        if isinstance(value, str) and value.startswith("_"):
            raise ExpressionError(f"fields starting with '_' are not allowed: {value}", offset)
        return Field(offset, _build(node.value, lead, keys, nxt), value)
    if isinstance(node, ast.List):
        return ListOf(offset, tuple(_build(item, lead, keys, nxt) for item in node.elts))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return Unary(offset, _UNARY[type(node.op)], _build(node.operand, lead, keys, nxt))
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        return Binary(
            offset,
            _BINARY[type(node.op)],
            _build(node.left, lead, keys, nxt),
            _build(node.right, lead, keys, nxt),
        )
    if isinstance(node, ast.Compare):
        for op in node.ops:
            if type(op) not in _COMPARE:
                raise ExpressionError(_FORBIDDEN.get(type(op), "comparison not allowed"), offset)
        return Compare(
            offset,
            _build(node.left, lead, keys, nxt),
            tuple(_COMPARE[type(op)] for op in node.ops),
            tuple(_build(item, lead, keys, nxt) for item in node.comparators),
        )
    if isinstance(node, ast.BoolOp):
        op = "and" if isinstance(node.op, ast.And) else "or"
        return Logic(offset, op, tuple(_build(v, lead, keys, nxt) for v in node.values))
    if isinstance(node, ast.IfExp):
        return Choice(
            offset,
            _build(node.test, lead, keys, nxt),
            _build(node.body, lead, keys, nxt),
            _build(node.orelse, lead, keys, nxt),
        )
    raise ExpressionError(f"'{type(node).__name__}' is not part of the expression language", offset)


# ----------------------------------------------------------------------------- evaluation
def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _arith(op: str, left: Any, right: Any) -> Any:
    if op == "+" and isinstance(left, str) and isinstance(right, str):
        if len(left) + len(right) > MAX_TEXT:
            raise EvaluationError(f"text longer than {MAX_TEXT} characters")
        return left + right
    if op == "+" and isinstance(left, list) and isinstance(right, list):
        return left + right
    if not (_number(left) and _number(right)):
        raise EvaluationError(f"cannot compute {_show(left)} {op} {_show(right)}")
    if op in ("/", "//", "%") and right == 0:
        raise EvaluationError(f"division by zero in {_show(left)} {op} {_show(right)}")
    result = {
        "+": operator.add,
        "-": operator.sub,
        "*": operator.mul,
        "/": operator.truediv,
        "//": operator.floordiv,
        "%": operator.mod,
    }[op](left, right)
    if isinstance(result, float) and not math.isfinite(result):
        raise EvaluationError(f"{_show(left)} {op} {_show(right)} is not finite")
    return result


_ORDER = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


def _compare(op: str, left: Any, right: Any) -> bool:
    if op == "==":
        return _equal(left, right)
    if op == "!=":
        return not _equal(left, right)
    if op in ("in", "not in"):
        if isinstance(right, str) and isinstance(left, str):
            found = left in right
        elif isinstance(right, list):
            found = any(_equal(left, item) for item in right)
        elif isinstance(right, dict):
            found = left in right
        else:
            raise EvaluationError(f"cannot test {_show(left)} {op} {_show(right)}")
        return found if op == "in" else not found
    if (_number(left) and _number(right)) or (isinstance(left, str) and isinstance(right, str)):
        return bool(_ORDER[op](left, right))
    raise EvaluationError(f"cannot compare {_show(left)} {op} {_show(right)}")


def _equal(left: Any, right: Any) -> bool:
    # true is not 1: a boolean equals only a boolean
    if isinstance(left, bool) != isinstance(right, bool):
        return False
    return bool(left == right)


def _truth(value: Any) -> bool:
    if isinstance(value, bool):
        return value
    raise EvaluationError(f"expected true or false, got {_show(value)}")


def _evaluate(node: Node, lookup: Callable[[str], Any]) -> Any:
    if isinstance(node, Const):
        return node.value
    if isinstance(node, Key):
        return lookup(node.name)
    if isinstance(node, Field):
        target = _evaluate(node.target, lookup)
        if isinstance(node.field, str):
            if not isinstance(target, Mapping):
                raise EvaluationError(f"{_show(target)} has no field '{node.field}'")
            if node.field not in target:
                have = ", ".join(sorted(map(str, target))) or "none"
                raise EvaluationError(f"no field '{node.field}' (it has: {have})")
            return target[node.field]
        if not isinstance(target, list):
            raise EvaluationError(f"{_show(target)} is not a list to index")
        if not -len(target) <= node.field < len(target):
            raise EvaluationError(f"index {node.field} is out of range (length {len(target)})")
        return target[node.field]
    if isinstance(node, ListOf):
        return [_evaluate(item, lookup) for item in node.items]
    if isinstance(node, Unary):
        value = _evaluate(node.operand, lookup)
        if node.op == "not":
            return not _truth(value)
        if not _number(value):
            raise EvaluationError(f"cannot compute {node.op}{_show(value)}")
        return -value if node.op == "-" else +value
    if isinstance(node, Binary):
        return _arith(node.op, _evaluate(node.left, lookup), _evaluate(node.right, lookup))
    if isinstance(node, Compare):
        left = _evaluate(node.first, lookup)
        for op, item in zip(node.ops, node.rest, strict=True):
            right = _evaluate(item, lookup)
            if not _compare(op, left, right):
                return False
            left = right
        return True
    if isinstance(node, Logic):
        for value in node.values[:-1]:
            truth = _truth(_evaluate(value, lookup))
            if truth is (node.op == "or"):
                return truth
        return _truth(_evaluate(node.values[-1], lookup))
    if isinstance(node, Choice):
        chosen = node.then if _truth(_evaluate(node.test, lookup)) else node.otherwise
        return _evaluate(chosen, lookup)
    raise EvaluationError(f"unknown expression node {type(node).__name__}")


def _show(value: Any) -> str:
    text = repr(value)
    return f"{type(value).__name__} {text[:37] + '...' if len(text) > 40 else text}"


# ----------------------------------------------------------------------------- type checking


def _fits(actual: str, wanted: tuple[str, ...]) -> bool:
    return actual == ANY or actual in wanted


def infer(expression: Expression, types: Mapping[str, str]) -> str:
    """The type of the expression given each key's type; ExpressionError where it cannot work
    (e.g. 'cannot compare str < int'). Keys missing from `types` count as any."""
    return _infer(expression.tree, types)


def _infer(node: Node, types: Mapping[str, str]) -> str:
    if isinstance(node, Const):
        return type_of_value(node.value)
    if isinstance(node, Key):
        return types.get(node.name, ANY)
    if isinstance(node, Field):
        target = _infer(node.target, types)
        wanted = (DICT,) if isinstance(node.field, str) else (LIST,)
        if not _fits(target, wanted):
            what = f"field '{node.field}'" if isinstance(node.field, str) else "an index"
            raise ExpressionError(f"{_a(target)} has no {what}", node.offset)
        return ANY
    if isinstance(node, ListOf):
        for item in node.items:
            _infer(item, types)
        return LIST
    if isinstance(node, Unary):
        operand = _infer(node.operand, types)
        if node.op == "not":
            _want_bool(operand, node.operand, "not")
            return BOOL
        if not _fits(operand, NUMBERS):
            raise ExpressionError(f"cannot compute {node.op}{operand}", node.offset)
        return operand
    if isinstance(node, Binary):
        left, right = _infer(node.left, types), _infer(node.right, types)
        if ANY in (left, right):
            return ANY
        if node.op == "+" and left == right and left in (STR, LIST):
            return left
        if left in NUMBERS and right in NUMBERS:
            if node.op == "/" or FLOAT in (left, right):
                return FLOAT
            return INT
        raise ExpressionError(f"cannot compute {left} {node.op} {right}", node.offset)
    if isinstance(node, Compare):
        left = _infer(node.first, types)
        for op, item in zip(node.ops, node.rest, strict=True):
            right = _infer(item, types)
            _check_compare(op, left, right, item.offset)
            left = right
        return BOOL
    if isinstance(node, Logic):
        for value in node.values:
            _want_bool(_infer(value, types), value, node.op)
        return BOOL
    if isinstance(node, Choice):
        _want_bool(_infer(node.test, types), node.test, "if")
        then, otherwise = _infer(node.then, types), _infer(node.otherwise, types)
        return then if then == otherwise else ANY
    raise ExpressionError(f"unknown expression node {type(node).__name__}", node.offset)


def _a(kind: str) -> str:
    return f"an {kind}" if kind[0] in "aeiou" else f"a {kind}"


def _want_bool(actual: str, node: Node, where: str) -> None:
    if not _fits(actual, (BOOL,)):
        raise ExpressionError(f"'{where}' needs true or false, got {_a(actual)}", node.offset)


def _check_compare(op: str, left: str, right: str, offset: int) -> None:
    if ANY in (left, right) or op in ("==", "!="):
        return
    if op in ("in", "not in"):
        if right in (LIST, DICT) or (right == STR and left == STR):
            return
        raise ExpressionError(f"cannot test {left} {op} {right}", offset)
    if (left in NUMBERS and right in NUMBERS) or (left == right == STR):
        return
    raise ExpressionError(f"cannot compare {left} {op} {right}", offset)
