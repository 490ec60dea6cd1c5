"""The C-parser loader and the pure-Python one give the same values, marks and errors."""

from __future__ import annotations

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from arborist import yamlsource
from arborist.mission import default_registry, validate_mission
from arborist.yamlsource import YamlSyntaxError, fast_loader_class, parse_yaml

HAS_LIBYAML = fast_loader_class() is not None
LOADERS = [
    pytest.param("c", marks=pytest.mark.skipif(not HAS_LIBYAML, reason="PyYAML without libyaml")),
    "python",
]


@pytest.fixture(params=LOADERS)
def loader(request, monkeypatch) -> str:
    """Run the test once on libyaml's parser and once on PyYAML's pure-Python one."""
    monkeypatch.setattr(
        yamlsource, "FAST_LOADER", fast_loader_class() if request.param == "c" else None
    )
    return request.param


def outcome(text: str, loader_class: type | None) -> tuple:
    """What parse_yaml makes of text with that FAST_LOADER: data and marks, or the error."""
    saved = yamlsource.FAST_LOADER
    yamlsource.FAST_LOADER = loader_class
    try:
        data, locations = parse_yaml(text, "doc.yaml")
    except YamlSyntaxError as error:
        return ("error", str(error))
    except Exception as error:  # PyYAML's own bugs (e.g. chr() of a bad escape) must match too
        return ("raised", type(error).__name__, str(error))
    finally:
        yamlsource.FAST_LOADER = saved
    return ("ok", repr(data), {path: str(mark) for path, mark in locations.marks.items()})


BAD_MISSIONS = {
    "field errors": (
        "name: bad\nrate_hz: fast\ntree:\n  sequence:\n"
        "    - home: {name: Reach out, pose_deg: [30.0, twenty, 40.0]}\n"
        "    - hoem\n"
        "    - wait: {duration_s: -1}\n",
        [
            "2:10: rate_hz: expected a finite number, got 'fast'",
            "5:41: home: parameter 'pose_deg': item [1]: expected a number, got str 'twenty'",
            "6:7: unknown node type 'hoem' (did you mean 'home'?)",
            "7:7: wait: missing parameter 'seconds'",
            "7:26: wait: unknown parameter 'duration_s'",
        ],
    ),
    "non-ASCII text before the error": (
        'name: "Grüße — ünïcode"\ntree:\n  sequence:\n'
        '    - wait: {name: "Straße ✓", seconds: zwölf}\n',
        ["4:41: wait: parameter 'seconds': expected a number, got str 'zwölf'"],
    ),
    "unclosed flow mapping": (
        "name: bad\ntree:\n  sequence:\n    - home: {name: x, pose_deg: [1, 2, 3]\n    - home\n",
        ["5:5: YAML syntax: expected ',' or '}', but got '-'"],
    ),
    "mapping value in a plain scalar": (
        "name: bad\ntree:\n  sequence:\n    - wait: seconds: 2\n",
        ["4:20: YAML syntax: mapping values are not allowed here"],
    ),
    "tab indentation": (
        "name: bad\ntree:\n\t- wait\n",
        ["3:1: YAML syntax: found character '\\t' that cannot start any token"],
    ),
    "undefined alias": (
        "name: bad\ntree:\n  sequence:\n    - wait: {seconds: *later}\n",
        ["4:23: YAML syntax: found undefined alias 'later'"],
    ),
    "duplicate key": (
        "name: bad\nname: again\ntree: {wait: {seconds: 1}}\n",
        ["2:1: YAML syntax: duplicate key 'name' in (top level)"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_MISSIONS))
def test_both_loaders_point_at_the_same_place_in_bad_missions(tmp_path, loader, case):
    text, expected = BAD_MISSIONS[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    _, issues = validate_mission(path, default_registry())
    got = [str(issue) for issue in issues]
    assert len(got) == len(expected), got
    for line, want in zip(got, expected, strict=True):
        assert line.startswith(f"{path}:{want}"), (line, want)


def test_the_c_parser_is_used_where_pyyaml_has_libyaml():
    if not yaml.__with_libyaml__:
        pytest.skip("PyYAML without libyaml")
    loader_class = fast_loader_class()
    assert loader_class is not None
    assert any(base.__module__ == "yaml._yaml" for base in loader_class.__mro__)
    assert yamlsource.FAST_LOADER is not None


def test_without_libyaml_the_pure_python_loader_does_everything(monkeypatch):
    monkeypatch.setattr(yaml, "__with_libyaml__", False)
    assert fast_loader_class() is None
    monkeypatch.setattr(yamlsource, "FAST_LOADER", fast_loader_class())
    data, where = parse_yaml("a:\n  - 1\n  - {b: x}\n", "p.yaml")
    assert data == {"a": [1, {"b": "x"}]}
    assert str(where.of(("a", 1, "b"))) == "p.yaml:3:9"
    with pytest.raises(YamlSyntaxError, match=r"^p\.yaml:2:5: mapping values are not allowed"):
        parse_yaml("a:\nb: c: d\n", "p.yaml")


def test_deep_nesting_is_an_error_not_a_crash(loader):
    # yaml.CSafeLoader's C composer overflows the C stack at this depth and kills the process
    with pytest.raises(YamlSyntaxError, match="nests more than 64 levels deep"):
        parse_yaml("[" * 200_000 + "]" * 200_000, "deep.yaml")


def test_text_the_c_parser_cannot_encode_is_an_error_at_the_character(loader):
    with pytest.raises(YamlSyntaxError, match=r"^s\.yaml:1:4: character #xd800 is not allowed"):
        parse_yaml("a: \ud800\n", "s.yaml")


scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=False),
    st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12),
)
keys = st.text(
    st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), min_size=1, max_size=8
)
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=4)),
    max_leaves=20,
)


@st.composite
def yaml_texts(draw) -> str:
    """A dumped document in a drawn style, sometimes damaged by an edit at a drawn place."""
    text = yaml.safe_dump(
        draw(documents),
        default_flow_style=draw(st.sampled_from([False, True, None])),
        allow_unicode=draw(st.booleans()),
        indent=draw(st.integers(2, 6)),
        width=draw(st.sampled_from([20, 80, 10**6])),
    )
    if draw(st.booleans()):
        at = draw(st.integers(0, len(text)))
        cut = draw(st.integers(0, 3))
        insert = draw(st.sampled_from(["", ":", "- ", "[", "}", "\n", "\t", " ", "&a ", "*a", "#"]))
        text = text[:at] + insert + text[at + cut :]
    return text


@settings(max_examples=300, deadline=None)
@given(yaml_texts())
def test_both_loaders_agree_on_generated_documents(text):
    if not HAS_LIBYAML:
        pytest.skip("PyYAML without libyaml")
    assert outcome(text, fast_loader_class()) == outcome(text, None)


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(st.text(max_size=120), st.text(alphabet="ab:-[]{},?!&*#\n \"'|>%@`.é", max_size=40))
)
def test_both_loaders_agree_on_any_text_the_pure_python_loader_accepts(text):
    # libyaml accepts a few oddities PyYAML refuses ('{a?b}', '>#'): only those may differ
    if not HAS_LIBYAML:
        pytest.skip("PyYAML without libyaml")
    pure = outcome(text, None)
    fast = outcome(text, fast_loader_class())
    if pure[0] == "ok" or fast[0] != "ok":
        assert fast == pure


@pytest.mark.parametrize(
    ("text", "where", "says"),
    [
        ('name: "\\U00110000"\n', "doc.yaml:1:", "chr()"),  # an escape past the last code point
        ("name: x\nwhen: 2001-13-45\n", "doc.yaml:2:7", "2001-13-45"),  # a date YAML cannot build
        ("x:\n  - {2001-02-30: 1}\n", "doc.yaml:2:6", "2001-02-30"),  # ... as a mapping key
    ],
)
def test_values_yaml_cannot_build_are_errors_at_their_place(loader, text, where, says):
    with pytest.raises(YamlSyntaxError) as raised:
        parse_yaml(text, "doc.yaml")
    assert str(raised.value).startswith(where) and says in str(raised.value)


def test_a_file_read_again_is_a_fresh_copy_and_a_changed_file_is_read_anew(tmp_path):
    from arborist.yamlsource import load_yaml

    path = tmp_path / "cell.yaml"
    path.write_text("bins:\n  - {name: red, x_m: 0.1}\n")
    first, where = load_yaml(path)
    first["bins"][0]["name"] = "changed by the caller"
    where.marks.clear()
    again, where_again = load_yaml(path)
    assert again == {"bins": [{"name": "red", "x_m": 0.1}]}
    assert str(where_again.of(("bins", 0, "x_m"))) == f"{path}:2:22"
    path.write_text("bins:\n  - {name: blue, x_m: 0.25}\n")
    assert load_yaml(path)[0] == {"bins": [{"name": "blue", "x_m": 0.25}]}
    path.write_text("bins: [\n")
    with pytest.raises(YamlSyntaxError, match=r"cell\.yaml:2:1"):
        load_yaml(path)
