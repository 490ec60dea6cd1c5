"""Loading a mission file: YAML with positions, includes, plugin folders, core fields, sections.

`load_mission` never raises on a bad file: every problem goes to the ErrorCollector with its
file:line:col, and the returned Mission holds whatever could be read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arborist.behaviours.params import KEY_PATTERN
from arborist.mission.errors import ErrorCollector, suggest
from arborist.mission.parse import parse_node
from arborist.mission.registry import CLAIMABLE_KEYS, CORE_KEYS, Registry, default_registry
from arborist.mission.types import NodeSpec
from arborist.robot import RobotDescription, RobotDescriptionError, load_robot, resolve_robot_path
from arborist.yamlsource import Locations, Mark, YamlSyntaxError, load_yaml

DEVICES = ("sim", "mock", "hid")
DEFAULT_RATE_HZ = 50.0
MAX_RATE_HZ = 1000.0
DEFAULT_TIMEOUT_S = 300.0


@dataclass
class SourceFile:
    """One loaded YAML file of a mission (the mission itself or an include)."""

    path: Path
    data: dict[str, Any]
    locations: Locations

    @property
    def base_dir(self) -> Path:
        return self.path.parent

    def mark(self, *path: str | int) -> Mark:
        return self.locations.of(path)


@dataclass
class Mission:
    """A loaded mission: core settings, plugin sections, subtrees and the tree, as NodeSpecs.

    `world` / `camera` are absolute path strings when written as paths, else the raw value a
    plugin section validated. `sections` holds every plugin section's value by name.
    """

    path: Path
    name: str
    description: str = ""
    robot_path: Path | None = None
    robot: RobotDescription | None = None
    device: str = "sim"
    rate_hz: float = DEFAULT_RATE_HZ
    timeout_s: float = DEFAULT_TIMEOUT_S
    world: Any = None
    camera: Any = None
    blackboard: dict[str, Any] = field(default_factory=dict)
    sections: dict[str, Any] = field(default_factory=dict)
    tree: NodeSpec | None = None
    subtrees: dict[str, NodeSpec] = field(default_factory=dict)
    subtree_marks: dict[str, Mark] = field(default_factory=dict)
    files: list[SourceFile] = field(default_factory=list)
    registry: Registry = field(default_factory=Registry)


def _read(path: Path, errors: ErrorCollector, where: Mark | None) -> SourceFile | None:
    try:
        data, locations = load_yaml(path)
    except YamlSyntaxError as error:
        errors.add(error.mark, f"YAML syntax: {error.problem}")
        return None
    except (FileNotFoundError, OSError) as error:
        errors.add(where or Mark(str(path), 1, 1), str(error))
        return None
    if not isinstance(data, dict):
        mark = locations.of(())
        got = "an empty file" if data is None else f"a {type(data).__name__}"
        errors.add(mark, f"a mission file is a mapping of sections (robot:, tree:, ...), got {got}")
        return None
    return SourceFile(path, data, locations)


def _path_list(source: SourceFile, key: str, errors: ErrorCollector) -> list[tuple[Path, Mark]]:
    value = source.data.get(key)
    if value is None:
        return []
    if isinstance(value, str):
        value = [value]
        marks = [source.mark(key)]
    elif isinstance(value, list):
        marks = [source.mark(key, i) for i in range(len(value))]
    else:
        errors.add(source.mark(key), f"{key}: expected a path or a list of paths")
        return []
    found = []
    for item, mark in zip(value, marks, strict=True):
        if not isinstance(item, str) or not item.strip():
            errors.add(mark, f"{key}: expected a path, got {item!r}")
            continue
        path = Path(item).expanduser()
        found.append(((source.base_dir / path) if not path.is_absolute() else path, mark))
    return found


def _collect_files(
    path: Path, errors: ErrorCollector
) -> tuple[SourceFile | None, list[SourceFile]]:
    """The mission file and every file it includes (transitively); cycles are errors."""
    root = _read(path, errors, None)
    if root is None:
        return None, []
    ordered: list[SourceFile] = []
    done: set[Path] = {path.resolve()}

    def visit(source: SourceFile, chain: list[Path]) -> None:
        for include, mark in _path_list(source, "include", errors):
            resolved = include.resolve()
            if resolved in chain:
                cycle = " -> ".join(p.name for p in [*chain, resolved])
                errors.add(mark, f"include cycle: {cycle}")
                continue
            if resolved in done:
                continue
            if not include.is_file():
                errors.add(mark, f"include: no such file {include}")
                continue
            done.add(resolved)
            child = _read(include, errors, mark)
            if child is not None:
                ordered.append(child)
                visit(child, [*chain, resolved])

    visit(root, [path.resolve()])
    return root, ordered


def _number(source, key, default, errors, *, minimum_exclusive=0.0, maximum=None) -> float:
    value = source.data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        errors.add(source.mark(key), f"{key}: expected a number, got {value!r}")
        return default
    if value <= minimum_exclusive or (maximum is not None and value > maximum):
        bound = f"> {minimum_exclusive:g}" + (f" and <= {maximum:g}" if maximum else "")
        errors.add(source.mark(key), f"{key}: must be {bound}, got {value}")
        return default
    return float(value)


def _core(mission: Mission, root: SourceFile, errors: ErrorCollector) -> None:
    data = root.data
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            errors.add(root.mark(key), f"{key}: expected text, got {data[key]!r}")
    if isinstance(data.get("name"), str) and data["name"].strip():
        mission.name = data["name"]
    if isinstance(data.get("description"), str):
        mission.description = data["description"]

    robot = data.get("robot", "rbe3001")
    if not isinstance(robot, str) or not robot.strip():
        errors.add(root.mark("robot"), f"robot: expected a built-in name or a path, got {robot!r}")
    else:
        try:
            robot_path = resolve_robot_path(robot, relative_to=root.base_dir)
            mission.robot = load_robot(robot_path)
            mission.robot_path = robot_path
        except (RobotDescriptionError, FileNotFoundError, OSError, YamlSyntaxError) as error:
            errors.add(root.mark("robot"), f"robot: {error}")

    device = data.get("device", "sim")
    if device not in DEVICES:
        errors.add(
            root.mark("device"),
            f"device: must be one of {', '.join(DEVICES)}, got {device!r}"
            f"{suggest(str(device), DEVICES)}",
        )
    else:
        mission.device = device
    mission.rate_hz = _number(root, "rate_hz", DEFAULT_RATE_HZ, errors, maximum=MAX_RATE_HZ)
    mission.timeout_s = _number(root, "timeout_s", DEFAULT_TIMEOUT_S, errors)

    blackboard = data.get("blackboard", {})
    if blackboard is None:
        blackboard = {}
    if not isinstance(blackboard, dict):
        errors.add(root.mark("blackboard"), "blackboard: expected a mapping of key: value")
    else:
        for key, value in blackboard.items():
            if not KEY_PATTERN.match(key):
                errors.add(
                    root.mark("blackboard", key),
                    f"blackboard: key '{key}' must be a name like 'objects' (letters, digits, _)",
                )
            else:
                mission.blackboard[key] = value


def _sections(mission: Mission, root: SourceFile, registry: Registry, errors: ErrorCollector):
    known = [*CORE_KEYS, *registry.sections()]
    for key in root.data:
        if key not in known:
            errors.add(root.mark(key), f"unknown section '{key}'{suggest(key, known)}")
    for name, section in registry.sections().items():
        if name not in root.data:
            if section.required:
                errors.add(root.mark(), f"missing section '{name}' ({section.doc})")
            continue
        value = root.data[name]
        if isinstance(value, str) and name in CLAIMABLE_KEYS:
            value = str((root.base_dir / Path(value).expanduser()).resolve())
        mission.sections[name] = value
        if section.validate is not None:
            section.validate(value, errors.scope(root.locations, (name,), root.base_dir))
    for name in CLAIMABLE_KEYS:
        if name not in root.data:
            continue
        value = root.data[name]
        if registry.section(name) is not None:
            setattr(mission, name, mission.sections[name])
        elif isinstance(value, str) and value.strip():
            path = (root.base_dir / Path(value).expanduser()).resolve()
            if not path.is_file():
                errors.add(root.mark(name), f"{name}: no such file {path}")
            setattr(mission, name, str(path))
        else:
            errors.add(root.mark(name), f"{name}: expected a path to a file, got {value!r}")


def _subtrees(
    mission: Mission, files: list[SourceFile], registry: Registry, errors: ErrorCollector
) -> None:
    declared: dict[str, Mark] = {}
    for source in files:
        value = source.data.get("subtrees")
        if value is None:
            continue
        if not isinstance(value, dict):
            errors.add(source.mark("subtrees"), "subtrees: expected a mapping of name: node")
            continue
        for name in value:
            if name in declared:
                errors.add(
                    source.mark("subtrees", name),
                    f"subtree '{name}' is already defined at {declared[name]}",
                )
            elif not KEY_PATTERN.match(name):
                errors.add(source.mark("subtrees", name), f"subtree name '{name}' is not a name")
            else:
                declared[name] = source.mark("subtrees", name)
    for source in files:
        value = source.data.get("subtrees")
        if not isinstance(value, dict):
            continue
        for name, body in value.items():
            if declared.get(name) != source.mark("subtrees", name):
                continue
            spec = parse_node(
                body, ("subtrees", name), source.locations, registry, errors, declared
            )
            if spec is not None:
                mission.subtrees[name] = spec
    mission.subtree_marks = declared


def load_mission(
    path: str | Path,
    errors: ErrorCollector,
    registry: Registry | None = None,
    *,
    world: str | Path | None = None,
) -> Mission:
    """Load a mission and everything it includes; problems go to `errors`, nothing raises.

    `world` overrides the mission's `world:` (a path, as from `arborist run --world`).
    """
    path = Path(path)
    registry = (registry or default_registry()).copy()
    mission = Mission(path=path, name=path.stem, registry=registry)
    root, included = _collect_files(path, errors)
    if root is None:
        return mission
    if world is not None:
        root.data["world"] = str(Path(world).resolve())
    files = [root, *included]
    mission.files = files
    for source in files:
        for folder, mark in _path_list(source, "plugins", errors):
            if not folder.is_dir():
                errors.add(mark, f"plugins: no such folder {folder}")
                continue
            for problem in registry.load_folder(folder):
                errors.add(mark, problem)
    _core(mission, root, errors)
    _sections(mission, root, registry, errors)
    _subtrees(mission, files, registry, errors)
    if "tree" not in root.data:
        errors.add(root.mark(), "missing section 'tree' (the mission's behaviour tree)")
    else:
        mission.tree = parse_node(
            root.data["tree"], ("tree",), root.locations, registry, errors, mission.subtree_marks
        )
    return mission
