"""The mission engine: YAML missions become py_trees trees of plugin nodes.

    mission, issues = validate_mission("missions/examples/sort_shaped.yaml")
    result = run_mission("missions/examples/sort_shaped.yaml", device="mock", seed=1)

Modules: load (files, includes, core fields, sections), parse (node syntax), validate
(subtrees, data flow), registry (entry points, folders), builtins (py_trees composites and
decorators), build (py_trees behaviours), run (the tick loop), report (JSON run report),
context (what nodes reach), schema (JSON Schema), sections (plugin sections), terminal (the
terminal view).

Names are imported on first use (PEP 562 `__getattr__`): `arborist validate` needs the loader
and the registry, not the tick loop, the report writer or the recorder.
"""

from arborist.lazy import lazy_exports

_SOURCES = {
    "arborist.mission.build": ("build_node", "build_tree"),
    "arborist.mission.context": ("Context",),
    "arborist.mission.errors": (
        "ErrorCollector",
        "InvalidMissionError",
        "Issue",
        "Scope",
        "suggest",
    ),
    "arborist.mission.load": ("Mission", "load_mission"),
    "arborist.mission.registry": (
        "ENTRY_POINT_GROUP",
        "PluginError",
        "Registry",
        "builtin_registry",
        "default_registry",
    ),
    "arborist.mission.report": ("OUTCOMES", "RunReport"),
    "arborist.mission.run": (
        "EXIT_CODES",
        "Connector",
        "MissionRun",
        "RunResult",
        "TickObserver",
        "TickSnapshot",
        "default_report_path",
        "run_mission",
    ),
    "arborist.mission.schema": ("mission_schema",),
    "arborist.mission.sections": ("Section",),
    "arborist.mission.types": ("NodeSpec", "NodeType"),
    "arborist.mission.validate": ("check_mission", "validate_mission"),
}
_MODULE_OF = {name: module for module, names in _SOURCES.items() for name in names}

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

__getattr__, __dir__ = lazy_exports(__name__, _MODULE_OF, globals())
