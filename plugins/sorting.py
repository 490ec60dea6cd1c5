"""The `sorting:` mission section (seed 2.2.9, figure 11): colour x weight class -> bin.

    sorting:
      weight_classes_g: {light: [0, 100], heavy: [100, 1000]}   # [low, high) grams
      rules:
        - {colour: yellow, weight: light, bin: bin-yellow-light}
        - {colour: blue, bin: bin-blue}                          # any weight class

Validation reports, at the value's file:line:col, overlapping or malformed classes
(arborist.weighing.check_classes), colours vision does not know, weight classes not declared,
duplicate rules, and bins the mission's world does not have. The built resource is a
`SortingRules` (`context.resource("sorting")`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import msgspec

from arborist.mission import Scope, Section, suggest
from arborist.vision import BUILTIN_COLOURS
from arborist.weighing import WeighingError, check_classes, classify
from arborist.yamlsource import load_yaml

__all__ = ["SORTING", "Rule", "SortingError", "SortingRules"]

_TOP = ("weight_classes_g", "rules")
_RULE = ("colour", "weight", "bin")


class SortingError(ValueError):
    """No rule sorts an object, or the rules name bins the world does not have."""


class Rule(msgspec.Struct, frozen=True):
    """One row of the sorting table: colour and (optional) weight class -> bin."""

    colour: str
    weight: str | None
    bin: str


class SortingRules(msgspec.Struct, frozen=True):
    """The validated sorting table. `classes` maps a weight class to [low_g, high_g)."""

    classes: dict[str, tuple[float, float]]
    rules: tuple[Rule, ...]

    @classmethod
    def from_dict(cls, value: dict[str, Any]) -> SortingRules:
        """Build from a validated `sorting:` mapping."""
        classes = {k: (float(v[0]), float(v[1])) for k, v in value["weight_classes_g"].items()}
        rules = tuple(Rule(r["colour"], r.get("weight"), r["bin"]) for r in value.get("rules", []))
        return cls(classes, rules)

    @property
    def colours(self) -> list[str]:
        """Colours some rule sorts, in rule order."""
        return list(dict.fromkeys(r.colour for r in self.rules))

    def weight_class(self, mass_g: float) -> str | None:
        """The class whose [low, high) holds the mass, or None."""
        return classify(mass_g, self.classes)

    def knows(self, colour: str) -> bool:
        """Whether any rule sorts this colour."""
        return any(r.colour == colour for r in self.rules)

    def bin_for(self, colour: str, weight_class: str | None) -> str:
        """The bin for a colour and weight class; SortingError says why there is none."""
        if not self.knows(colour):
            raise SortingError(
                f"unknown colour '{colour}': the sorting rules sort {', '.join(self.colours)}"
            )
        for rule in self.rules:
            if rule.colour == colour and rule.weight in (None, weight_class):
                return rule.bin
        raise SortingError(
            f"no sorting rule for a {weight_class or 'unclassified'} {colour} object"
        )

    def check_bins(self, bin_names: list[str], where: str) -> None:
        """SortingError unless every rule's bin is one of `bin_names` (the world's bins)."""
        for i, rule in enumerate(self.rules):
            if rule.bin not in bin_names:
                raise SortingError(
                    f"sorting: rules[{i}]: bin '{rule.bin}' is not in {where}"
                    f"{suggest(rule.bin, bin_names)}; bins: {', '.join(bin_names)}"
                )


def _world_bins(scope: Scope) -> tuple[list[str], str] | None:
    """The bin names of the world the mission file names, or None if it cannot be read."""
    from arborist.world.cell import load_cell_world
    from arborist.world.model import WorldError

    try:
        data, _ = load_yaml(scope.locations.file)
    except Exception:  # the loader reports the mission file's own problems
        return None
    world = data.get("world") if isinstance(data, dict) else None
    if not isinstance(world, str):
        return None
    path = Path(world).expanduser()
    path = path if path.is_absolute() else scope.base_dir / path
    try:
        loaded, _ = load_cell_world(path, reachable=_anywhere)  # the bins; the world check IKs
    except (WorldError, OSError):
        return None  # the world section reports it
    return [b.name for b in loaded.bins], f"world '{loaded.name}' ({path.name})"


def _anywhere(point_m: Any) -> bool:
    """Every grasp point counts as reachable: the world section checks them with the arm."""
    return True


def _finite(value: int | float) -> bool:
    """A number a float holds, finite (an integer too large for a float is not)."""
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _check_classes(value: Any, scope: Scope) -> dict[str, Any]:
    classes = value.get("weight_classes_g")
    if classes is None:
        scope.error("sorting: missing 'weight_classes_g' (class name -> [low_g, high_g])")
        return {}
    if not isinstance(classes, dict) or not classes:
        scope.error("sorting: weight_classes_g: expected a mapping of class -> [low_g, high_g]",
                    "weight_classes_g")  # fmt: skip
        return {}
    good = {}
    for name, span in classes.items():
        if (
            not isinstance(span, list)
            or len(span) != 2
            or any(isinstance(v, bool) or not isinstance(v, int | float) for v in span)
            or not all(_finite(v) for v in span)
        ):
            scope.error(f"sorting: weight class '{name}': expected [low_g, high_g], got {span!r}",
                        "weight_classes_g", name)  # fmt: skip
            continue
        good[name] = span
    try:
        check_classes(good)
    except WeighingError as error:
        scope.error(f"sorting: {error}", "weight_classes_g")
    return good


def check_sorting(value: Any, scope: Scope) -> None:
    """Report every problem of a `sorting:` section at its file:line:col."""
    if not isinstance(value, dict):
        scope.error("sorting: expected a mapping with weight_classes_g and rules")
        return
    for key in value:
        if key not in _TOP:
            scope.error(f"sorting: unknown field '{key}'{suggest(str(key), _TOP)}", key)
    classes = _check_classes(value, scope)
    rules = value.get("rules")
    if not isinstance(rules, list) or not rules:
        scope.error("sorting: 'rules' must be a non-empty list of {colour, weight, bin}", "rules")
        return
    bins = _world_bins(scope)
    seen: dict[tuple[Any, Any], int] = {}
    for i, rule in enumerate(rules):
        if not isinstance(rule, dict):
            scope.error("sorting: a rule is a mapping {colour, weight, bin}", "rules", i)
            continue
        for key in rule:
            if key not in _RULE:
                scope.error(f"sorting: unknown rule field '{key}'{suggest(str(key), _RULE)}",
                            "rules", i, key)  # fmt: skip
        colour, weight = rule.get("colour"), rule.get("weight")
        if not isinstance(colour, str) or not (weight is None or isinstance(weight, str)):
            field = "weight" if isinstance(colour, str) else "colour"
            scope.error(f"sorting: a rule's {field} is a name, got {rule.get(field)!r}",
                        "rules", i, field)  # fmt: skip
            continue
        if colour not in BUILTIN_COLOURS:
            hint = suggest(str(colour), BUILTIN_COLOURS)
            scope.error(f"sorting: unknown colour {colour!r}{hint}; vision knows "
                        f"{', '.join(BUILTIN_COLOURS)}", "rules", i, "colour")  # fmt: skip
        if weight is not None and weight not in classes:
            scope.error(f"sorting: unknown weight class {weight!r}{suggest(str(weight), classes)}"
                        f"; classes: {', '.join(classes)}", "rules", i, "weight")  # fmt: skip
        bin_name = rule.get("bin")
        if not isinstance(bin_name, str) or not bin_name:
            scope.error("sorting: a rule needs a 'bin' (a bin name of the world)", "rules", i)
        elif bins is not None and bin_name not in bins[0]:
            scope.error(f"sorting: unknown bin '{bin_name}'{suggest(bin_name, bins[0])}; "
                        f"{bins[1]} has {', '.join(bins[0])}", "rules", i, "bin")  # fmt: skip
        key = (colour, weight)
        if key in seen:
            scope.error(f"sorting: this rule repeats rules[{seen[key]}] ({colour}, {weight})",
                        "rules", i)  # fmt: skip
        else:
            seen[key] = i


SORTING = Section(
    "sorting",
    "how objects are sorted: weight classes (g) and colour x class -> bin rules",
    validate=check_sorting,
    build=lambda value, context: SortingRules.from_dict(value),
    schema={
        "type": "object",
        "properties": {
            "weight_classes_g": {
                "type": "object",
                "additionalProperties": {"type": "array", "items": {"type": "number"}},
            },
            "rules": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {k: {"type": "string"} for k in _RULE},
                    "required": ["colour", "bin"],
                },
            },
        },
        "required": ["weight_classes_g", "rules"],
    },
)
