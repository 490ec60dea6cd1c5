"""The condition expression language: the same value as a reference on random expressions, no
way out of the blackboard (no calls, no attributes of Python objects), types checked before."""

from __future__ import annotations

import math
import operator
import re

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from arborist.mission.expressions import (
    BOOL,
    FLOAT,
    INT,
    STR,
    EvaluationError,
    ExpressionError,
    infer,
    parse,
)

BLACKBOARD = {
    "n": 3,
    "x": 2.5,
    "flag": True,
    "name": "red",
    "items": [1, 2, 3],
    "target": {"colour": "red", "mass_g": 42.0, "tags": ["a"]},
}
TYPES = {"n": INT, "x": FLOAT, "flag": BOOL, "name": STR, "items": "list", "target": "dict"}


def lookup(key):
    return BLACKBOARD[key]


# ---------------------------------------------------------------- a reference on random trees
# Each generated expression is (text, value): the text in the language, the value computed here
# with Python's operators on the parts (never by evaluating the text).
def _paren(text: str) -> str:
    return f"({text})"


numbers = st.one_of(
    st.integers(-1000, 1000).map(lambda v: (str(v) if v >= 0 else f"({v})", v)),
    st.sampled_from([("n", 3), ("x", 2.5), ("target.mass_g", 42.0), ("items[1]", 2)]),
)


def _arith(children):
    ops = {"+": operator.add, "-": operator.sub, "*": operator.mul, "//": None, "%": None}

    def build(parts):
        (lt, lv), op, (rt, rv) = parts
        if op in ("//", "%"):
            assume(rv != 0)
            value = lv // rv if op == "//" else lv % rv
        else:
            value = ops[op](lv, rv)
        assume(abs(value) < 1e12)
        return (_paren(f"{lt} {op} {rt}"), value)

    return st.tuples(children, st.sampled_from(sorted(ops)), children).map(build)


arith = st.recursive(numbers, _arith, max_leaves=8)
COMPARE = {"==": operator.eq, "!=": operator.ne, "<": operator.lt, "<=": operator.le,
           ">": operator.gt, ">=": operator.ge}  # fmt: skip


def _comparison(parts):
    (lt, lv), op, (rt, rv) = parts
    return (_paren(f"{lt} {op} {rt}"), COMPARE[op](lv, rv))


comparisons = st.one_of(
    st.tuples(arith, st.sampled_from(sorted(COMPARE)), arith).map(_comparison),
    st.sampled_from(
        [
            ("flag", True),
            ("name == 'red'", True),
            ("'b' in items", False),
            ("2 in items", True),
            ("target.colour != name", False),
            ("'a' in target.tags", True),
            ("true", True),
            ("false", False),
        ]
    ),
)


def _logic(children):
    def build(parts):
        kind, (lt, lv), (rt, rv) = parts
        if kind == "and":
            return (_paren(f"{lt} and {rt}"), lv and rv)
        if kind == "or":
            return (_paren(f"{lt} or {rt}"), lv or rv)
        return (_paren(f"not {lt}"), not lv)

    return st.tuples(st.sampled_from(["and", "or", "not"]), children, children).map(build)


logic = st.recursive(comparisons, _logic, max_leaves=8)


@given(arith)
def test_arithmetic_matches_the_reference(case):
    text, value = case
    result = parse(text).evaluate(lookup)
    assert math.isclose(result, value, rel_tol=1e-9, abs_tol=1e-9), text
    assert infer(parse(text), TYPES) in (INT, FLOAT, "any")  # a field is any


@given(logic)
def test_logic_and_comparisons_match_the_reference(case):
    text, value = case
    expression = parse(text)
    assert expression.evaluate(lookup) is value, text
    assert infer(expression, TYPES) == BOOL


# ---------------------------------------------------------------- no way out
ESCAPES = [
    "__import__('os')",
    "open('/etc/passwd')",
    "target.keys()",
    "().__class__",
    "target.__class__",
    "name.__class__.__mro__",
    "target['__class__']",
    "_private",
    "(lambda: 1)",
    "[x for x in items]",
    "{'a': 1}",
    "n ** 99999999",
    "f'{n}'",
    "items[0:2]",
    "n if flag",
    "x := 1",
    "n is 3",
    "~n",
    "b'bytes'",
    "1j",
]


@pytest.mark.parametrize("text", ESCAPES)
def test_escapes_are_refused_at_parse_time(text):
    with pytest.raises(ExpressionError):
        parse(text)


class Recorder:
    """A Python object on the blackboard: the language must not touch its attributes."""

    def __init__(self):
        self.touched: list[str] = []

    def __getattr__(self, name):
        self.touched.append(name)
        return lambda *a: "escaped"


@given(st.text(max_size=60))
def test_any_text_parses_or_is_refused_cleanly_and_never_reaches_python_objects(text):
    try:
        expression = parse(text)
    except ExpressionError:
        return
    spy = Recorder()
    try:
        expression.evaluate(lambda key: spy)
    except EvaluationError:
        pass
    assert spy.touched == []


@given(st.sampled_from(["spy.secret", "spy.name == 1", "spy['x']", "spy + 1", "spy[0]"]))
def test_fields_of_python_objects_are_errors_not_lookups(text):
    spy = Recorder()
    with pytest.raises(EvaluationError):
        parse(text).evaluate(lambda key: spy)
    assert spy.touched == []


def test_resource_limits():
    with pytest.raises(ExpressionError, match="longer than"):
        parse("1 + " * 200 + "1")
    with pytest.raises(ExpressionError, match="nested deeper"):
        parse("not " * 40 + "true")
    with pytest.raises(EvaluationError, match="cannot compute"):
        parse("name * 100000").evaluate(lookup)
    with pytest.raises(EvaluationError, match="division by zero"):
        parse("n / 0").evaluate(lookup)


# ---------------------------------------------------------------- types, before anything runs
@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("name > 3", "cannot compare str > int"),
        ("n + name", "cannot compute int + str"),
        ("n.colour", "an int has no field 'colour'"),
        ("flag and n", "'and' needs true or false, got an int"),
        ("not name", "'not' needs true or false, got a str"),
        ("3 in n", "cannot test int in int"),
        ("items.colour", "a list has no field 'colour'"),
    ],
)
def test_type_errors_are_found_before_running(text, problem):
    with pytest.raises(ExpressionError, match=re.escape(problem)):
        infer(parse(text), TYPES)


def test_positions_point_at_the_problem():
    with pytest.raises(ExpressionError) as info:
        parse("n == 1 and target.go()")
    assert info.value.offset == 11
    with pytest.raises(ExpressionError) as info:
        infer(parse("n == 1 and name < 2"), TYPES)
    assert info.value.offset == 18


def test_values_follow_the_documented_rules():
    assert parse("target.colour == 'red' and target['mass_g'] > 40").evaluate(lookup) is True
    assert parse("items[-1] + n").evaluate(lookup) == 6
    assert parse("'big' if target.mass_g > 100 else 'small'").evaluate(lookup) == "small"
    assert parse("1 < n < 5").evaluate(lookup) is True
    assert parse("true == 1").evaluate(lookup) is False  # a boolean equals only a boolean
    with pytest.raises(EvaluationError, match="has no field 'upper'"):
        parse("name.upper").evaluate(lookup)  # text is not an object with methods
    with pytest.raises(EvaluationError, match="no field 'weight'"):
        parse("target.weight").evaluate(lookup)
    with pytest.raises(EvaluationError, match="expected true or false"):
        parse("n and flag").evaluate(lookup)
