"""YAML loading that remembers where every value came from.

Robot descriptions, worlds and missions are written by hand, so their errors must point at a line
and column. `load_yaml` returns plain Python data together with a `Locations` map from each value's
path (a tuple of keys and list indices) to its position in the file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

Path_ = tuple[str | int, ...]


@dataclass(frozen=True)
class Mark:
    """A position in a source file; line and column are 1-based, as editors show them."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


@dataclass
class Locations:
    """Where each value of a loaded document stands in its file."""

    file: str
    marks: dict[Path_, Mark] = field(default_factory=dict)

    def of(self, path: Path_) -> Mark:
        """The mark of `path`, or of its nearest ancestor that has one."""
        path = tuple(path)
        while path:
            if path in self.marks:
                return self.marks[path]
            path = path[:-1]
        return self.marks.get((), Mark(self.file, 1, 1))


class YamlSyntaxError(ValueError):
    """The file is not valid YAML; the message carries file:line:col."""

    def __init__(self, mark: Mark, problem: str):
        super().__init__(f"{mark}: {problem}")
        self.mark = mark
        self.problem = problem


def format_path(path: Path_) -> str:
    """Render a value path as users write it: joints[1].limits_deg."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text or "(top level)"


def _mark(file: str, node: yaml.Node) -> Mark:
    return Mark(file, node.start_mark.line + 1, node.start_mark.column + 1)


_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"


def _build(
    node: yaml.Node,
    path: Path_,
    locations: Locations,
    loader: yaml.SafeLoader,
    open_nodes: frozenset[int] = frozenset(),
) -> Any:
    locations.marks[path] = _mark(locations.file, node)
    if isinstance(node, yaml.MappingNode | yaml.SequenceNode):
        if id(node) in open_nodes:
            raise YamlSyntaxError(
                _mark(locations.file, node), f"{format_path(path)}: an alias refers to itself"
            )
        open_nodes = open_nodes | {id(node)}
        expected = _MAP_TAG if isinstance(node, yaml.MappingNode) else _SEQ_TAG
        if node.tag != expected:
            raise YamlSyntaxError(_mark(locations.file, node), f"unsupported tag '{node.tag}'")
    if isinstance(node, yaml.MappingNode):
        result: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=True)
            if not isinstance(key, str | int | float | bool) or key is None:
                raise YamlSyntaxError(_mark(locations.file, key_node), "mapping keys must be text")
            key = str(key)
            if key in result:
                raise YamlSyntaxError(
                    _mark(locations.file, key_node),
                    f"duplicate key '{key}' in {format_path(path)}",
                )
            result[key] = _build(value_node, (*path, key), locations, loader, open_nodes)
        return result
    if isinstance(node, yaml.SequenceNode):
        return [
            _build(item, (*path, index), locations, loader, open_nodes)
            for index, item in enumerate(node.value)
        ]
    return loader.construct_object(node, deep=True)


def parse_yaml(text: str, file: str = "<string>") -> tuple[Any, Locations]:
    """Parse one YAML document from text; raise YamlSyntaxError with its position on bad syntax."""
    locations = Locations(file)
    loader = None
    try:
        loader = yaml.SafeLoader(text)
        node = loader.get_single_node()
        if node is None:
            return None, locations
        return _build(node, (), locations, loader), locations
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = Mark(file, mark.line + 1, mark.column + 1) if mark is not None else Mark(file, 1, 1)
        raise YamlSyntaxError(where, str(error.problem or error.context or error)) from None
    except yaml.YAMLError as error:
        raise YamlSyntaxError(Mark(file, 1, 1), str(error)) from None
    except RecursionError:
        raise YamlSyntaxError(Mark(file, 1, 1), "the document nests too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml(path: str | Path) -> tuple[Any, Locations]:
    """Read and parse a YAML file; errors name the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise FileNotFoundError(f"{path}: cannot read: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise YamlSyntaxError(Mark(str(path), 1, 1), f"not UTF-8 text ({error.reason})") from None
    return parse_yaml(text, str(path))
