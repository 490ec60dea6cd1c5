"""The case list of a campaign: seeds x worlds x parameter settings, each with its drawn faults.

A `Case` is what is shipped to a worker: the mission path, the world path, the seed, the drawn
faults and the parameter settings (a few hundred bytes), never a loaded mission. Its `key` is a
hash of the mission's content (every file it includes), the world file's content, the device,
the seed, the faults and the parameters: the same case in a resumed or repeated campaign has
the same key, and a changed mission file makes every case new.
"""

from __future__ import annotations

import glob
import hashlib
import itertools
import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from arborist.campaign.errors import CampaignError
from arborist.campaign.faultmix import FaultMix, load_fault_mix

__all__ = ["CampaignSpec", "Case", "expand_worlds", "parse_seeds"]


@dataclass
class Case:
    """One run of a campaign. world: a world file ('' for a mission without one); faults: the
    drawn faults (arborist.campaign.faultmix); params: {'node.param': value}."""

    index: int
    key: str
    mission: str
    world: str
    seed: int
    device: str
    mission_digest: str
    faults: list[dict[str, Any]] = field(default_factory=list)
    params: dict[str, Any] = field(default_factory=dict)
    faults_file: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def command(self) -> str:
        """The `arborist run` command that runs this case alone (faults and settings included)."""
        import shlex

        parts = ["arborist", "run", self.mission, "--device", self.device, "--seed", str(self.seed)]
        if self.world:
            parts += ["--world", self.world]
        if self.faults_file and self.faults:
            parts += ["--faults", self.faults_file]
        for name, value in sorted(self.params.items()):
            parts += ["--set", f"{name}={json.dumps(value)}"]
        return " ".join(shlex.quote(p) for p in parts)


MAX_CASES = 1_000_000
"""The most cases one campaign runs (seeds x worlds x settings): its case list, ~1 KB a case, is
held by the client; more is refused before anything is built."""
MAX_SAMPLED_GRID = 2**62
"""The largest grid of settings `--sample` draws from (numpy's generator draws int64 indices)."""


def parse_seeds(text: str) -> list[int]:
    """'0:1000' (start:stop, stop excluded), '7' or '1,5,9' -> the seeds; CampaignError if bad."""
    option = f"--seeds {text}"
    try:
        if ":" in text:
            start, _, stop = text.partition(":")
            seeds: range | list[int] = range(int(start), int(stop))
        else:
            seeds = [int(part) for part in text.split(",")]
    except ValueError:
        message = f"{option}: expected START:STOP, N or N,M,... (whole numbers)"
        raise CampaignError(message) from None
    if len(seeds) > MAX_CASES:
        raise CampaignError(
            f"{option}: {len(seeds)} seeds; a campaign runs at most {MAX_CASES} cases"
        )
    seeds = list(seeds)
    if not seeds:
        raise CampaignError(f"{option}: the range holds no seed (STOP is excluded)")
    if min(seeds) < 0:
        raise CampaignError(f"{option}: seeds must be >= 0")
    if len(set(seeds)) != len(seeds):
        raise CampaignError(f"{option}: a seed is given twice")
    return seeds


def grid_row(columns: list[list[Any]], index: int) -> list[Any]:
    """Row `index` of itertools.product(*columns), computed (the last column varies fastest)."""
    row = []
    for values in reversed(columns):
        index, digit = divmod(index, len(values))
        row.append(values[digit])
    return row[::-1]


def expand_worlds(pattern: str) -> list[str]:
    """The world files a glob names, sorted; CampaignError when it names none."""
    found = sorted(p for p in glob.glob(pattern, recursive=True) if Path(p).is_file())
    if not found:
        raise CampaignError(f"--worlds {pattern}: no world file matches")
    return found


def _digest(*chunks: bytes) -> str:
    h = hashlib.sha256()
    for chunk in chunks:
        h.update(len(chunk).to_bytes(8, "little"))
        h.update(chunk)
    return h.hexdigest()


def mission_digest(mission: Any) -> str:
    """A hash of the mission file and every file it includes."""
    return _digest(*(Path(s.path).read_bytes() for s in mission.files))


def case_key(
    mission_digest: str, world_digest: str, device: str, seed: int, faults: list[dict], params: dict
) -> str:
    """The case's identity: 20 hex digits of a hash of everything that decides its outcome."""
    text = json.dumps([device, seed, faults, params], sort_keys=True, default=list)
    return _digest(mission_digest.encode(), world_digest.encode(), text.encode())[:20]


def _shown(path: str | Path) -> str:
    """A path as a command line shows it: relative to the working folder when inside it."""
    relative = os.path.relpath(path)
    return relative if not relative.startswith("..") else str(path)


@dataclass
class CampaignSpec:
    """What a campaign runs; `build` validates everything on the client, before any run."""

    mission: str
    device: str
    seeds: list[int]
    worlds: list[str]
    sweeps: dict[str, list[Any]]
    sample: int | None = None
    sample_seed: int = 0
    fault_mix: FaultMix | None = None
    faults_file: str | None = None
    mission_digest: str = ""
    world_objects: dict[str, list[str]] = field(default_factory=dict)
    world_digests: dict[str, str] = field(default_factory=dict)

    @classmethod
    def build(
        cls,
        mission: str | Path,
        *,
        seeds: Any = (0,),
        worlds: list[str | Path] | None = None,
        faults: str | Path | FaultMix | None = None,
        sweeps: dict[str, list[Any]] | None = None,
        sample: int | None = None,
        sample_seed: int = 0,
        device: str | None = None,
    ) -> CampaignSpec:
        """Validate the mission (and each world with it), the fault mix and every swept value.

        seeds: an iterable of ints or a '0:100' text. worlds: world files (default: the
        mission's own). faults: a fault mix file (or a FaultMix). sweeps: {'node.param':
        [values]}, crossed into a grid; sample: that many settings of the grid, drawn with
        sample_seed. device: overrides the mission's (sim or mock). CampaignError if anything
        is wrong, naming the file:line:col or the option.
        """
        from arborist.campaign.execute import load_mission_for
        from arborist.campaign.overrides import apply_overrides

        seed_list = parse_seeds(seeds) if isinstance(seeds, str) else [int(s) for s in seeds]
        if not seed_list:
            raise CampaignError("a campaign needs at least one seed")
        sweeps = {k: list(v) for k, v in (sweeps or {}).items()}
        for name, values in sweeps.items():
            if not values:
                raise CampaignError(f"--set {name}: no values")
        base = load_mission_for(str(mission), "", {})
        device = device or base.device
        if device not in ("sim", "mock"):
            raise CampaignError(f"a campaign runs on the sim or mock device, not '{device}'")
        world_list = [str(w) for w in worlds] if worlds else []
        if not world_list:
            own = base.sections.get("world")
            world_list = [_shown(own)] if isinstance(own, str) else [""]
        mix = faults if isinstance(faults, FaultMix) or faults is None else load_fault_mix(faults)
        if mix is not None:
            mix.check_device(device)
        spec = cls(
            mission=str(mission),
            device=device,
            seeds=seed_list,
            worlds=world_list,
            sweeps=sweeps,
            sample=sample,
            sample_seed=sample_seed,
            fault_mix=mix,
            faults_file=None if faults is None or isinstance(faults, FaultMix) else str(faults),
            mission_digest=mission_digest(base),
        )
        spec._check_size()
        spec._check_worlds()
        for world in spec.worlds:
            loaded = load_mission_for(spec.mission, world, {})  # the mission with this world
            for name, values in sweeps.items():
                for value in values:  # every swept value fits its parameter
                    apply_overrides(loaded, {name: value}, check_only=True)
        spec.settings()  # a bad --sample fails here, before any run
        return spec

    def _grid_size(self) -> int:
        return math.prod(len(values) for values in self.sweeps.values())

    def _check_size(self) -> None:
        """CampaignError if the campaign holds more than MAX_CASES cases."""
        settings = self._grid_size() if self.sample is None else self.sample
        total = len(self.seeds) * len(self.worlds) * settings
        if total > MAX_CASES:
            raise CampaignError(
                f"{len(self.seeds)} seeds x {len(self.worlds)} worlds x {settings} settings = "
                f"{total} cases; a campaign runs at most {MAX_CASES} (fewer seeds, values or a "
                "--sample)"
            )

    def _check_worlds(self) -> None:
        from arborist.world.cell import load_cell_world
        from arborist.world.model import WorldError

        for world in self.worlds:
            if not world:
                self.world_objects[world], self.world_digests[world] = [], ""
                continue
            try:
                loaded, _ = load_cell_world(world)
            except WorldError as error:
                raise CampaignError(f"world: {error}") from None
            self.world_objects[world] = loaded.names()
            self.world_digests[world] = _digest(Path(world).read_bytes())
            if self.fault_mix is not None:
                self.fault_mix.check_world(loaded.names(), world)

    def settings(self) -> list[dict[str, Any]]:
        """The parameter settings: the grid of the sweeps (in itertools.product order, by
        parameter name), or `sample` of them (seeded). A sample is drawn by index, so a large
        grid is never built whole."""
        names = sorted(self.sweeps)
        columns = [self.sweeps[n] for n in names]
        size = self._grid_size()
        if self.sample is None:
            return [dict(zip(names, values, strict=True)) for values in itertools.product(*columns)]
        if size > MAX_SAMPLED_GRID:
            raise CampaignError(
                f"--sample {self.sample}: the grid has {size} settings, more than a sample is "
                f"drawn from (at most {MAX_SAMPLED_GRID}); sweep fewer values"
            )
        if not 1 <= self.sample <= size:
            raise CampaignError(
                f"--sample {self.sample}: expected 1..{size} (the grid has {size} settings)"
            )
        import numpy as np

        rng = np.random.default_rng(self.sample_seed)
        picked = sorted(rng.choice(size, size=self.sample, replace=False).tolist())
        return [dict(zip(names, grid_row(columns, i), strict=True)) for i in picked]

    def cases(self) -> list[Case]:
        """Every case, seed by seed (so a part-finished campaign covers worlds and settings)."""
        cases = []
        settings = self.settings()
        for seed in self.seeds:
            for world in self.worlds:
                names = self.world_objects.get(world, [])
                faults = self.fault_mix.draw(seed, names) if self.fault_mix else []
                for params in settings:
                    key = case_key(
                        self.mission_digest,
                        self.world_digests.get(world, ""),
                        self.device,
                        seed,
                        faults,
                        params,
                    )
                    cases.append(
                        Case(
                            len(cases),
                            key,
                            self.mission,
                            world,
                            seed,
                            self.device,
                            self.mission_digest,
                            faults,
                            dict(params),
                            self.faults_file,
                        )
                    )
        return cases

    def describe(self) -> dict[str, Any]:
        """The campaign as JSON-ready data (the store's manifest)."""
        return {
            "mission": self.mission,
            "mission_digest": self.mission_digest,
            "device": self.device,
            "seeds": [min(self.seeds), max(self.seeds), len(self.seeds)],
            "worlds": self.worlds,
            "faults_file": self.faults_file,
            "faults_digest": self.fault_mix.digest if self.fault_mix else None,
            "sweeps": self.sweeps,
            "sample": self.sample,
        }
