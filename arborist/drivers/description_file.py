"""The user's copy of the robot description, edited in place by the bring-up commands.

`arborist calibrate arm` and `calibrate load-cells` write what they measured into the user's own
description file (never the packaged one). The file is hand-written and commented, so it is
edited as text: each value is replaced where it stands (the span of its YAML node), every other
line and comment is kept, and the result must still load as a robot description before it
replaces the file (atomically).
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from arborist.robot import (
    RobotDescription,
    RobotDescriptionError,
    builtin_robot_path,
    load_robot,
)

FieldPath = tuple[str | int, ...]


class DescriptionFileError(ValueError):
    """The user's description file cannot be used or written (the message says why)."""


def flow(value: Any) -> str:
    """A value as YAML flow text: numbers as written (no float noise), lists and mappings
    inline, text quoted."""
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(flow(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise DescriptionFileError(f"cannot write a non-finite number {value}")
        return repr(round(value, 10))
    return json.dumps(str(value))


def user_copy(path: str | Path, *, create: bool = True) -> Path:
    """The user's description file at `path`, created from the packaged description if missing
    (and `create`); DescriptionFileError for the packaged file itself, a missing folder, or (with
    create False) a missing file."""
    path = Path(path).expanduser()
    packaged = builtin_robot_path()
    if path.exists() and path.resolve() == packaged.resolve():
        raise DescriptionFileError(
            f"{path} is the packaged robot description; give --robot a copy of your own "
            "(e.g. --robot my-arm.yaml, created from the packaged one if missing)"
        )
    if path.is_dir():
        raise DescriptionFileError(f"{path} is a folder; --robot needs a description file")
    if not path.exists():
        if not create:
            raise DescriptionFileError(
                f"robot description {path} does not exist; run `arborist calibrate arm "
                f"--robot {path}` first (it creates it from the packaged one)"
            )
        if not path.parent.is_dir():
            raise DescriptionFileError(f"cannot create {path}: folder {path.parent} is missing")
        shutil.copyfile(packaged, path)
    return path


def load_user_copy(path: Path) -> RobotDescription:
    """Load the user's description; DescriptionFileError naming file:line:col if it is bad."""
    try:
        return load_robot(path)
    except RobotDescriptionError as error:
        raise DescriptionFileError(str(error)) from None


def _value_node(root: yaml.Node, path: FieldPath) -> tuple[yaml.Node | None, yaml.Node]:
    """The node at `path` (None if its last key is absent) and the mapping/sequence holding it."""
    node = root
    parent = root
    for key in path:
        parent = node
        if isinstance(node, yaml.MappingNode) and isinstance(key, str):
            found = [v for k, v in node.value if k.value == key]
            if not found:
                return None, parent
            node = found[0]
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
            node = node.value[key]
        else:
            raise DescriptionFileError(f"no field {path} in the description")
    return node, parent


def _edit(text: str, path: FieldPath, value: Any) -> str:
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    node, parent = _value_node(root, path)
    if node is not None:
        start, end = node.start_mark.index, node.end_mark.index
        return text[:start] + flow(value) + text[end:]
    if parent is not root or len(path) != 1:
        raise DescriptionFileError(f"the description has no {'.'.join(map(str, path[:-1]))}")
    return text.rstrip("\n") + f"\n\n{path[0]}: {flow(value)}\n"


def _comment_above(text: str, path: FieldPath, comment: str) -> str:
    """Put `# comment` on the line above the key of `path`, replacing an arborist note there."""
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    node, parent = _value_node(root, path)
    if node is None or not isinstance(parent, yaml.MappingNode):
        return text
    key = next(k for k, v in parent.value if v is node)
    lines = text.split("\n")
    row = key.start_mark.line
    indent = " " * key.start_mark.column
    note = f"{indent}# {comment}"
    if row > 0 and lines[row - 1].strip().startswith(f"# {comment.split(':')[0]}:"):
        lines[row - 1] = note
    else:
        lines.insert(row, note)
    return "\n".join(lines)


def write_fields(
    path: Path,
    values: Mapping[FieldPath, Any],
    comments: Mapping[FieldPath, str] | None = None,
) -> RobotDescription:
    """Set each field path (e.g. ("joints", 1, "load_cell")) to its value in the file at `path`,
    with optional comments above fields; the file is replaced only if the result loads.
    Returns the new description. Writing what is already there leaves the file unchanged."""
    text = path.read_text(encoding="utf-8")
    new = text
    try:
        for field, value in values.items():
            new = _edit(new, field, value)
        for field, comment in (comments or {}).items():
            new = _comment_above(new, field, comment)
    except yaml.YAMLError as error:
        raise DescriptionFileError(f"{path}: not valid YAML: {error}") from None
    if new == text:
        return load_user_copy(path)
    partial = path.absolute().with_name(f".{path.stem}.partial.yaml")
    partial.write_text(new, encoding="utf-8")
    try:
        load_user_copy(partial)
    except DescriptionFileError as error:
        partial.unlink()
        raise DescriptionFileError(
            f"{path}: the edited description would not load: {error}"
        ) from None
    partial.replace(path)
    return load_user_copy(path)
