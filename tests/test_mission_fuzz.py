"""Fuzzing the loader: random or truncated YAML yields validation errors, never a traceback."""

from __future__ import annotations

import math

from arborist.behaviours.params import Param
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_mission_support import ROOT, generic_registry

from arborist.mission import Issue, validate_mission

REGISTRY = generic_registry()
EXAMPLE = (ROOT / "missions/examples/sort_shaped.yaml").read_text(encoding="utf-8")
FALLBACK = (ROOT / "missions/examples/fallback.yaml").read_text(encoding="utf-8")
FUZZ = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def check(tmp_path, text: str) -> list[Issue]:
    path = tmp_path / "fuzz.yaml"
    path.write_text(text, encoding="utf-8")
    _, issues = validate_mission(path, REGISTRY)
    for issue in issues:
        assert issue.file and issue.line >= 1 and issue.column >= 1 and issue.message
    return issues


@FUZZ
@given(cut=st.integers(min_value=0, max_value=len(EXAMPLE)))
def test_truncated_missions_give_errors_only(tmp_path, cut):
    check(tmp_path, EXAMPLE[:cut])


@FUZZ
@given(text=st.text(alphabet=st.sampled_from(list("{}[]:,-#&*!|>'\"%@` \n\tab01.")), max_size=120))
def test_random_yaml_like_text_gives_errors_only(tmp_path, text):
    check(tmp_path, text)


@FUZZ
@given(data=st.data())
def test_mutated_missions_give_errors_only(tmp_path, data):
    lines = FALLBACK.splitlines()
    index = data.draw(st.integers(0, len(lines) - 1))
    replacement = data.draw(st.sampled_from(["", "  - wait", "tree: 3", "  x: [", "    - {}"]))
    lines[index] = replacement
    check(tmp_path, "\n".join(lines))


yaml_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-5, 5)
    | st.floats(allow_nan=True)
    | st.text(max_size=8)
    | st.sampled_from(["sequence", "wait", "for_each", "subtree", "children", "child", "seconds"]),
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(
                [
                    "sequence",
                    "selector",
                    "wait",
                    "seconds",
                    "children",
                    "child",
                    "name",
                    "key",
                    "retry",
                    "attempts",
                    "for_each",
                    "items",
                    "as",
                    "subtree",
                    "x",
                ]
            ),
            inner,
            max_size=3,
        )
    ),
    max_leaves=12,
)


@FUZZ
@given(tree=yaml_values, blackboard=st.dictionaries(st.text(max_size=4), yaml_values, max_size=2))
def test_random_trees_give_errors_only(tmp_path, tree, blackboard):
    import yaml

    text = yaml.safe_dump({"tree": tree, "blackboard": blackboard, "device": "mock"})
    check(tmp_path, text)


@given(
    value=st.floats(allow_nan=True, allow_infinity=True) | st.integers() | st.text(max_size=3),
    low=st.floats(-10, 0),
    high=st.floats(0, 10),
)
def test_param_check_accepts_exactly_finite_numbers_in_range(value, low, high):
    param = Param(float, minimum=low, maximum=high, name="p")
    coerced, problem = param.check(value)
    ok = (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and low <= value <= high
    )
    assert (problem is None) == ok
    if ok:
        assert isinstance(coerced, float) and coerced == value


@FUZZ
@given(blob=st.binary(max_size=200))
def test_random_bytes_give_errors_only(tmp_path, blob):
    path = tmp_path / "fuzz.yaml"
    path.write_bytes(blob)
    _, issues = validate_mission(path, REGISTRY)
    assert issues, "random bytes are never a valid mission"
