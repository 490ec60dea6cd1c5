"""The simulated camera's file: a camera file (arborist.vision) plus a `sim:` render section."""

from __future__ import annotations

import math
from pathlib import Path

from arborist.vision.camera_file import parse_calibration
from arborist.vision.camera_model import PinholeCamera
from arborist.vision.errors import CalibrationError
from arborist.world.model import WorldError
from arborist.world.render import RenderSettings
from arborist.yamlsource import YamlSyntaxError, load_yaml

_MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def default_camera_path() -> Path:
    """missions/cameras/sim.yaml, the simulated camera shipped with arborist."""
    return _MISSIONS / "cameras" / "sim.yaml"


def load_sim_camera(path: str | Path, *, seed: int = 0) -> tuple[PinholeCamera, RenderSettings]:
    """The camera model and render settings of a sim camera file; errors name file:line:col."""
    try:
        data, locations = load_yaml(path)
        calibration = parse_calibration(data, locations)
    except (YamlSyntaxError, FileNotFoundError, CalibrationError) as error:
        raise WorldError(str(error)) from None
    if calibration.camera is None:
        raise WorldError(f"{path}: a sim camera needs intrinsics and a pose")
    sim = data.get("sim", {})
    mark = locations.of(("sim",))
    if not isinstance(sim, dict):
        raise WorldError(f"{mark}: sim: expected a mapping")
    unknown = set(sim) - {"noise_sigma", "ambient", "light_position_m"}
    if unknown:
        raise WorldError(f"{mark}: sim: unknown field(s) {sorted(unknown)}")
    values = {}
    for key in ("noise_sigma", "ambient"):
        if key in sim:
            value = sim[key]
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
            ):
                raise WorldError(f"{locations.of(('sim', key))}: sim.{key}: expected a number")
            values[key] = float(value)
    if "light_position_m" in sim:
        light = sim["light_position_m"]
        if not (
            isinstance(light, list)
            and len(light) == 3
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in light)
        ):
            raise WorldError(
                f"{locations.of(('sim', 'light_position_m'))}: sim.light_position_m: "
                "expected [x, y, z] in m"
            )
        values["light_position_m"] = tuple(float(v) for v in light)
    try:
        settings = RenderSettings(seed=seed, **values)
    except WorldError as error:
        raise WorldError(f"{mark}: {error}") from None
    return calibration.camera, settings
