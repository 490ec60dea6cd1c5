"""A fault mix: scripted faults with probabilities, drawn for each case from its seed.

    # missions/campaigns/slips.yaml
    faults:
      - {kind: slip, probability: 0.05}                          # each object, independently
      - {kind: nudge, probability: 0.02, offset_m: [0.03, 0.0]}  # the grasp misses
      - {kind: lose_device, probability: 0.01, at_s: [2, 25]}    # per case, at a drawn time

World faults (slip, nudge, remove, push: arborist.world.cell, through the testing kit's
WorldScript) are drawn per object, optionally only for the `objects:` listed; device faults
(lose_device, device_timeout on sim and mock; stuck_joint on the mock only: the testing kit's
DeviceFaults) are drawn once per case. A time written as [lo, hi] is drawn uniformly in that
range (s of robot time since the run started). The draw depends only on the seed, the world's
object names and the mix, so `arborist run --seed N --faults MIX` draws the same faults as the
campaign's case, and cases that differ only in a swept parameter meet the same faults (a paired
comparison). A drawn fault is a plain dict, e.g. {"kind": "slip", "object": "blue-light"}.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arborist.campaign.errors import CampaignError
from arborist.yamlsource import (
    FINITE_NUMBER_MESSAGES,
    FieldReader,
    Locations,
    YamlSyntaxError,
    load_yaml,
)

__all__ = [
    "DEVICE_KINDS",
    "WORLD_KINDS",
    "FaultMix",
    "FaultRule",
    "apply_faults",
    "load_fault_mix",
    "mix_text",
]

# kind: (required fields, optional fields with defaults)
WORLD_KINDS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "slip": ((), {"height_m": 0.02}),
    "nudge": (("offset_m",), {"within_m": 0.05}),
    "remove": ((), {"within_m": 0.05}),
    "push": (("to_m",), {"at_s": 0.0}),
}
DEVICE_KINDS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "lose_device": ((), {"at_s": 0.0}),
    "device_timeout": ((), {"at_s": 0.0, "duration_s": 0.0}),
    "stuck_joint": (("joint",), {"at_s": 0.0, "duration_s": 0.0}),
}
DEVICES_OF = {
    "lose_device": ("sim", "mock"),
    "device_timeout": ("sim", "mock"),
    "stuck_joint": ("mock",),
}
_COMMON = {"kind", "probability", "objects"}
_TIME_FIELDS = ("at_s",)
_STREAM = 0xFA017  # keeps the fault draw apart from the simulator's own use of the seed


@dataclass(frozen=True)
class FaultRule:
    """One line of a mix: `kind` with `probability` (per object or per case), its fields, and
    where it was written (for errors found when the mix meets a world)."""

    kind: str
    probability: float
    fields: dict[str, Any]
    objects: tuple[str, ...] | None
    where: str

    @property
    def per_object(self) -> bool:
        """World faults are drawn per object, device faults once per case."""
        return self.kind in WORLD_KINDS


@dataclass(frozen=True)
class FaultMix:
    """A validated fault mix: its rules, the file it came from and a hash of its content."""

    rules: tuple[FaultRule, ...]
    source: str = "<memory>"
    digest: str = field(default="")

    def check_device(self, device: str) -> None:
        """CampaignError if a rule's fault does not exist on `device` (most need sim or mock)."""
        for rule in self.rules:
            allowed = DEVICES_OF.get(rule.kind, ("sim", "mock"))
            if device not in allowed:
                raise CampaignError(
                    f"{rule.where}: fault '{rule.kind}' needs the {' or '.join(allowed)} device; "
                    f"this campaign runs on '{device}'"
                )

    def check_world(self, object_names: list[str], world: str) -> None:
        """CampaignError if a rule names an object the world does not have."""
        for rule in self.rules:
            for name in rule.objects or ():
                if name not in object_names:
                    raise CampaignError(
                        f"{rule.where}: objects: world {world} has no object '{name}'; "
                        f"objects: {', '.join(object_names) or 'none'}"
                    )

    def draw(self, seed: int, object_names: list[str]) -> list[dict[str, Any]]:
        """The faults of the case with this seed in a world with these objects (in order)."""
        import numpy as np

        rng = np.random.default_rng([_STREAM, int(seed)])
        drawn: list[dict[str, Any]] = []
        for rule in self.rules:
            targets = [n for n in object_names if rule.objects is None or n in rule.objects]
            for name in targets if rule.per_object else [None]:
                hit = rng.random() < rule.probability
                values = {k: _draw_value(rng, v) for k, v in rule.fields.items()}
                if not hit:
                    continue
                fault = {"kind": rule.kind}
                if name is not None:
                    fault["object"] = name
                fault.update(values)
                drawn.append(fault)
        return drawn


def _draw_value(rng: Any, value: Any) -> Any:
    """A time range (lo, hi) drawn uniformly to the ms; other values as they are."""
    if isinstance(value, tuple) and len(value) == 3 and value[0] == "range":
        return round(float(rng.uniform(value[1], value[2])), 3)
    return value


class _Fields(FieldReader[CampaignError]):
    def __init__(self, locations: Locations) -> None:
        super().__init__(locations, CampaignError, messages=FINITE_NUMBER_MESSAGES)


def _rule(f: _Fields, item: Any, path: tuple) -> FaultRule:
    kinds = {**WORLD_KINDS, **DEVICE_KINDS}
    f.mapping(item, path)
    kind = f.text(item, path, "kind")
    if kind not in kinds:
        raise f.fail((*path, "kind"), f"expected one of {', '.join(kinds)}, got {kind!r}")
    required, optional = kinds[kind]
    f.mapping(item, path, _COMMON | set(required) | set(optional))
    probability = f.number(item, path, "probability")
    if not 0.0 <= probability <= 1.0:
        raise f.fail((*path, "probability"), f"must be within 0..1, got {probability}")
    objects = None
    if "objects" in item:
        if kind not in WORLD_KINDS:
            raise f.fail((*path, "objects"), f"a {kind} fault is drawn per case, not per object")
        names = item["objects"]
        if not isinstance(names, list) or not names:
            raise f.fail((*path, "objects"), f"expected a list of object names, got {names!r}")
        objects = tuple(
            f.text(dict(enumerate(names)), (*path, "objects"), i) for i in range(len(names))
        )
    fields: dict[str, Any] = {}
    for key in required:
        f.get(item, path, key)  # "missing field" at the fault's position
    for key in (*required, *optional):
        if key not in item:
            fields[key] = optional[key]
        elif key in ("offset_m", "to_m"):
            fields[key] = f.vector(item, path, key, 2)
        elif key == "joint":
            joint = f.integer(item, path, key, minimum=0)
            if joint > 2:
                raise f.fail((*path, key), f"expected a joint 0..2, got {joint}")
            fields[key] = joint
        elif key in _TIME_FIELDS and isinstance(item[key], list):
            lo, hi = f.vector(item, path, key, 2)
            if not 0 <= lo <= hi:
                message = f"expected [lo, hi] with 0 <= lo <= hi s, got {[lo, hi]}"
                raise f.fail((*path, key), message)
            fields[key] = ("range", lo, hi)
        elif key in ("height_m", "within_m"):
            fields[key] = f.number(item, path, key, positive=True)
        else:
            fields[key] = f.number(item, path, key, minimum=0.0)
    return FaultRule(kind, probability, fields, objects, str(f.locations.of(path)))


def parse_fault_mix(data: Any, locations: Locations, digest: str = "") -> FaultMix:
    """Validate parsed YAML as a fault mix; CampaignError names file:line:col and the field."""
    f = _Fields(locations)
    if data is None:
        raise CampaignError(f"{locations.of(())}: the fault mix is empty; expected faults: [...]")
    f.mapping(data, (), {"name", "description", "faults"})
    items = f.get(data, (), "faults")
    if not isinstance(items, list):
        raise f.fail(("faults",), f"expected a list of faults, got {type(items).__name__}")
    rules = tuple(_rule(f, item, ("faults", i)) for i, item in enumerate(items))
    return FaultMix(rules, str(locations.file), digest)


def mix_text(faults: dict[str, Any]) -> str:
    """A fault mix file's text from {kind: probability} or {kind: {probability: p, field: v}}
    (the testing kit's `campaign(faults={"slip": 0.05})`); load it to validate it."""
    import yaml

    items = []
    for kind, value in faults.items():
        fields = dict(value) if isinstance(value, dict) else {"probability": value}
        items.append({"kind": kind, **fields})
    return yaml.safe_dump({"faults": items}, sort_keys=False, default_flow_style=None)


def load_fault_mix(path: str | Path) -> FaultMix:
    """Read and validate a fault mix file; CampaignError naming file:line:col when it is bad."""
    import yaml

    try:
        raw = Path(path).read_bytes()
        data, locations = load_yaml(path)
    except YamlSyntaxError as error:
        raise CampaignError(str(error)) from None
    except yaml.YAMLError as error:  # e.g. a control character, refused before parsing
        raise CampaignError(f"{path}:1:1: not readable as YAML: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise CampaignError(f"{path}: cannot read the fault mix: {error}") from None
    return parse_fault_mix(data, locations, hashlib.sha256(raw).hexdigest())


def apply_faults(faults: list[dict[str, Any]], context: Any, robot: Any, start_s: float) -> None:
    """Script drawn faults into a started run: world faults on its cell, device faults on its
    robot (times in s since start_s), through the testing kit's WorldScript and DeviceFaults."""
    if not faults:
        return
    from arborist.testing.faults import DeviceFaults
    from arborist.testing.world_script import WorldScript

    world = WorldScript(context, start_s)
    device = None
    for fault in faults:
        kind, fields = fault["kind"], {k: v for k, v in fault.items() if k != "kind"}
        if kind in WORLD_KINDS:
            name = fields.pop("object")
            getattr(world, kind)(name, **fields)
            continue
        if device is None:
            device = DeviceFaults(robot, start_s)
        if kind == "lose_device":
            device.lose_device(at_s=fields["at_s"])
        elif kind == "device_timeout":
            device.device_timeout(at_s=fields["at_s"], duration_s=fields["duration_s"])
        else:
            device.stuck_joint(
                fields["joint"], at_s=fields["at_s"], duration_s=fields["duration_s"]
            )
