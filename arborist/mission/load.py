"""Loading a mission file: YAML with positions, includes, plugin folders, core fields, sections.

`load_mission` never raises on a bad file: every problem goes to the ErrorCollector with its
file:line:col, and the returned Mission holds whatever could be read.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import msgspec

from arborist.behaviours.params import KEY_PATTERN
from arborist.mission.errors import ErrorCollector, suggest
from arborist.mission.parse import parse_node
from arborist.mission.registry import CLAIMABLE_KEYS, CORE_KEYS, Registry, default_registry
from arborist.mission.types import NodeSpec
from arborist.robot import RobotDescription, RobotDescriptionError, load_robot, resolve_robot_path
from arborist.yamlsource import Locations, Mark, YamlSyntaxError, load_yaml, number_text_hint

DEVICES = ("sim", "mock", "hid")
DEFAULT_RATE_HZ = 50.0
#: rate_hz bounds (Hz): at least a tick a second, so the timeout is checked at least that often
MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 1000.0
DEFAULT_TIMEOUT_S = 300.0
#: timeout_s bound (s of robot time): one day
MAX_TIMEOUT_S = 86_400.0
#: The longest path a mission may name, and the longest part of one (characters).
MAX_PATH_CHARS = 4096
MAX_NAME_CHARS = 255
TRUST_ENV = "ARBORIST_TRUST"
"""Folders (os.pathsep-separated) whose plugin folders and includes any mission may use."""


def path_problem(text: str) -> str | None:
    """What makes `text` unusable as a path (a NUL byte, too long), or None."""
    if "\x00" in text:
        return "the path holds a NUL byte"
    if len(text) > MAX_PATH_CHARS:
        return f"the path is longer than {MAX_PATH_CHARS} characters"
    if any(len(part) > MAX_NAME_CHARS for part in text.split("/")):
        return f"a part of the path is longer than {MAX_NAME_CHARS} characters"
    return None


def user_path(text: str, base_dir: Path) -> Path | str:
    """The absolute path a mission means by `text` (~ expanded, relative to base_dir), or the
    reason it is not a usable path (as text)."""
    problem = path_problem(text)
    if problem:
        return problem
    try:
        path = Path(text).expanduser()
        return (base_dir / path).resolve() if not path.is_absolute() else path.resolve()
    except RuntimeError as error:  # ~nosuchuser, or a symlink loop
        return f"cannot resolve the path: {error}"
    except (OSError, ValueError) as error:
        return f"cannot resolve the path: {error}"


class Trust(msgspec.Struct, frozen=True):
    """Where a mission's code may come from: plugin folders (if allowed at all) and includes
    must sit inside the mission's own folder or one of `folders` (`--trust`, ARBORIST_TRUST)."""

    plugin_folders: bool = True
    folders: tuple[Path, ...] = ()

    @classmethod
    def from_settings(
        cls, plugin_folders: bool = True, folders: Sequence[str | Path] = ()
    ) -> Trust:
        """Trust from the command line plus the ARBORIST_TRUST setting."""
        named = [*folders, *filter(None, os.environ.get(TRUST_ENV, "").split(os.pathsep))]
        resolved = [user_path(str(f), Path.cwd()) for f in named]
        return cls(plugin_folders, tuple(p for p in resolved if isinstance(p, Path)))

    def allows(self, path: Path, mission_dir: Path) -> bool:
        """Whether code at `path` (resolved) may be used by a mission in `mission_dir`."""
        return any(path.is_relative_to(folder) for folder in (mission_dir, *self.folders))


class SourceFile(msgspec.Struct):
    """One loaded YAML file of a mission (the mission itself or an include)."""

    path: Path
    data: dict[str, Any]
    locations: Locations

    @property
    def base_dir(self) -> Path:
        return self.path.parent

    def mark(self, *path: str | int) -> Mark:
        return self.locations.of(path)


class Mission(msgspec.Struct):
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
    blackboard: dict[str, Any] = msgspec.field(default_factory=dict)
    sections: dict[str, Any] = msgspec.field(default_factory=dict)
    tree: NodeSpec | None = None
    subtrees: dict[str, NodeSpec] = msgspec.field(default_factory=dict)
    subtree_marks: dict[str, Mark] = msgspec.field(default_factory=dict)
    files: list[SourceFile] = msgspec.field(default_factory=list)
    registry: Registry = msgspec.field(default_factory=Registry)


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
        path = user_path(item, source.base_dir)
        if isinstance(path, str):
            errors.add(mark, f"{key}: {item[:80]!r}: {path}")
            continue
        found.append((path, mark))
    return found


def _untrusted(key: str, path: Path, mission_dir: Path, trust: Trust) -> str | None:
    """The error for code (a plugin folder, an include) from outside the trusted folders."""
    if trust.allows(path, mission_dir):
        return None
    return (
        f"{key}: {path} is outside the mission's folder {mission_dir}; its code runs when the "
        f"mission is validated, so trust it explicitly (--trust FOLDER or {TRUST_ENV})"
    )


def _collect_files(
    path: Path, errors: ErrorCollector, trust: Trust
) -> tuple[SourceFile | None, list[SourceFile]]:
    """The mission file and every file it includes (transitively); cycles are errors, and so
    are includes from outside the mission's folder that `trust` does not cover."""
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
            untrusted = _untrusted("include", resolved, path.resolve().parent, trust)
            if untrusted:
                errors.add(mark, untrusted)
                continue
            if not include.is_file():
                what = "not a regular file" if include.exists() else "no such file"
                errors.add(mark, f"include: {what} {include}")
                continue
            done.add(resolved)
            child = _read(include, errors, mark)
            if child is not None:
                ordered.append(child)
                visit(child, [*chain, resolved])

    visit(root, [path.resolve()])
    return root, ordered


def _number(source, key, default, errors, *, minimum: float, maximum: float, unit: str) -> float:
    """A number in [minimum, maximum] (minimum exclusive when it is 0)."""
    value = source.data.get(key, default)
    number = math.nan
    if not isinstance(value, bool) and isinstance(value, int | float):
        try:
            number = float(value)
        except OverflowError:  # an integer too large for a float
            number = math.inf
    if not math.isfinite(number):
        shown = repr(value) if not isinstance(value, int) else f"{str(value)[:20]}..."
        hint = number_text_hint(value)
        errors.add(source.mark(key), f"{key}: expected a finite number, got {shown}{hint}")
        return default
    low_ok = number > minimum if minimum == 0 else number >= minimum
    if not low_ok or number > maximum:
        low = f"> {minimum:g}" if minimum == 0 else f">= {minimum:g}"
        errors.add(source.mark(key), f"{key}: must be {low} and <= {maximum:g} {unit}, got {value}")
        return default
    return number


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
    elif path_problem(robot):
        errors.add(root.mark("robot"), f"robot: {robot[:80]!r}: {path_problem(robot)}")
    else:
        try:
            robot_path = resolve_robot_path(robot, relative_to=root.base_dir)
            mission.robot = load_robot(robot_path)
            mission.robot_path = robot_path
        except (RobotDescriptionError, OSError, YamlSyntaxError, ValueError) as error:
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
    mission.rate_hz = _number(
        root,
        "rate_hz",
        DEFAULT_RATE_HZ,
        errors,
        minimum=MIN_RATE_HZ,
        maximum=MAX_RATE_HZ,
        unit="Hz",
    )
    mission.timeout_s = _number(
        root, "timeout_s", DEFAULT_TIMEOUT_S, errors, minimum=0, maximum=MAX_TIMEOUT_S, unit="s"
    )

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
            resolved = user_path(value, root.base_dir)
            if isinstance(resolved, str):
                errors.add(root.mark(name), f"{name}: {value[:80]!r}: {resolved}")
                continue
            value = str(resolved)
        mission.sections[name] = value
        if section.validate is not None:
            section.validate(value, errors.scope(root.locations, (name,), root.base_dir))
    for name in CLAIMABLE_KEYS:
        if name not in root.data:
            continue
        value = root.data[name]
        if registry.section(name) is not None:
            setattr(mission, name, mission.sections.get(name))
        elif isinstance(value, str) and value.strip():
            path = user_path(value, root.base_dir)
            if isinstance(path, str):
                errors.add(root.mark(name), f"{name}: {value[:80]!r}: {path}")
                continue
            if not path.is_file():
                what = "not a regular file" if path.exists() else "no such file"
                errors.add(root.mark(name), f"{name}: {what}: {path}")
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
    trust: Trust | None = None,
) -> Mission:
    """Load a mission and everything it includes; problems go to `errors`, nothing raises.

    `world` overrides the mission's `world:` (a path, as from `arborist run --world`).
    `trust`: whether plugin folders load at all, and which folders besides the mission's own
    they and includes may come from (default: Trust.from_settings(), the ARBORIST_TRUST
    setting). Loading a plugin folder runs its code.
    """
    path = Path(path)
    trust = trust or Trust.from_settings()
    registry = (registry or default_registry()).copy()
    mission = Mission(path=path, name=path.stem, registry=registry)
    problem = path_problem(str(path))
    if problem:
        errors.add(Mark(str(path)[:80], 1, 1), f"cannot read the mission: {problem}")
        return mission
    root, included = _collect_files(path, errors, trust)
    if root is None:
        return mission
    if world is not None:
        root.data["world"] = str(Path(world).resolve())
    files = [root, *included]
    mission.files = files
    mission_dir = path.resolve().parent
    for source in files:
        for folder, mark in _path_list(source, "plugins", errors):
            if not trust.plugin_folders:
                errors.add(
                    mark,
                    f"plugins: {folder}: plugin folders are off (--no-plugin-folders); only "
                    "installed plugins (entry points) load",
                )
                continue
            untrusted = _untrusted("plugins", folder, mission_dir, trust)
            if untrusted:
                errors.add(mark, untrusted)
                continue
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
