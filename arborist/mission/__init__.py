"""The mission engine: YAML missions become py_trees trees of plugin nodes.

    mission, issues = validate_mission("missions/examples/sort_shaped.yaml")
    result = run_mission("missions/examples/sort_shaped.yaml", device="mock", seed=1)

Modules: load (files, includes, core fields, sections), parse (node syntax), validate
(subtrees, data flow), registry (entry points, folders), builtins (py_trees composites and
decorators), build (py_trees behaviours), run (the tick loop), report (JSON run report),
context (what nodes reach), schema (JSON Schema), sections (plugin sections), terminal (the
terminal view).
"""

from arborist.mission.build import build_node, build_tree
from arborist.mission.context import Context
from arborist.mission.errors import ErrorCollector, InvalidMissionError, Issue, Scope, suggest
from arborist.mission.load import Mission, load_mission
from arborist.mission.registry import (
    ENTRY_POINT_GROUP,
    PluginError,
    Registry,
    builtin_registry,
    default_registry,
)
from arborist.mission.report import OUTCOMES, RunReport
from arborist.mission.run import (
    EXIT_CODES,
    Connector,
    MissionRun,
    RunResult,
    TickObserver,
    TickSnapshot,
    default_report_path,
    run_mission,
)
from arborist.mission.schema import mission_schema
from arborist.mission.sections import Section
from arborist.mission.types import NodeSpec, NodeType
from arborist.mission.validate import check_mission, validate_mission

__all__ = [
    "ENTRY_POINT_GROUP",
    "EXIT_CODES",
    "OUTCOMES",
    "Connector",
    "Context",
    "ErrorCollector",
    "InvalidMissionError",
    "Issue",
    "Mission",
    "MissionRun",
    "NodeSpec",
    "NodeType",
    "PluginError",
    "Registry",
    "RunReport",
    "RunResult",
    "Scope",
    "Section",
    "TickObserver",
    "TickSnapshot",
    "build_node",
    "build_tree",
    "builtin_registry",
    "check_mission",
    "default_registry",
    "default_report_path",
    "load_mission",
    "mission_schema",
    "run_mission",
    "suggest",
    "validate_mission",
]
