"""Seeded random placement of objects in the camera workspace: minimum spacing, all reachable."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from arborist.world.model import Region, WorldError, WorldObject

Reachable = Callable[[np.ndarray], bool]


def arm_reachable() -> Reachable:
    """A predicate: can the default arm reach this grasp point (x, y, z) m? (kinematics IK)."""
    from arborist.kinematics import Arm, UnreachableError

    arm = Arm.default()

    def reachable(point_m: np.ndarray) -> bool:
        try:
            arm.ik(np.asarray(point_m, float))
        except UnreachableError:
            return False
        return True

    return reachable


def place_objects(
    objects: Sequence[WorldObject],
    region: Region,
    *,
    seed: int,
    min_spacing_m: float = 0.05,
    reachable: Reachable | None = None,
    fixed: Sequence[WorldObject] = (),
    attempts: int = 50,
) -> None:
    """Give each object a random position (and yaw) in `region`, in place.

    Centres are at least `min_spacing_m` apart (and footprints 1 cm apart), also from `fixed`
    objects; every grasp point passes `reachable` (default: the arm's IK). Same seed, same layout.
    Raises WorldError (changing nothing) when no layout is found after `attempts` restarts.
    """
    check = reachable if reachable is not None else arm_reachable()
    rng = np.random.default_rng(seed)
    for _ in range(attempts):
        layout = _try_layout(objects, region, rng, min_spacing_m, check, fixed)
        if layout is not None:
            for obj, (xy, yaw) in zip(objects, layout, strict=True):
                obj.position_m = xy
                obj.yaw_rad = yaw
            return
    raise WorldError(
        f"cannot place {len(objects)} objects {min_spacing_m} m apart, all reachable, in the "
        f"workspace x {region.x_m} m, y {region.y_m} m; enlarge it or reduce min_spacing_m"
    )


def _try_layout(objects, region, rng, spacing, reachable, fixed):
    placed: list[tuple[np.ndarray, float]] = [(o.position_m, o.radius_m) for o in fixed]
    layout = []
    for obj in objects:
        inner = region.shrunk(obj.radius_m)
        if inner.x_m[0] >= inner.x_m[1] or inner.y_m[0] >= inner.y_m[1]:
            raise WorldError(f"object '{obj.name}' ({obj.size_m} m) does not fit in the workspace")
        for _ in range(200):
            xy = np.array([rng.uniform(*inner.x_m), rng.uniform(*inner.y_m)])
            if any(
                np.linalg.norm(xy - p) < max(spacing, r + obj.radius_m + 0.01) for p, r in placed
            ):
                continue
            if not reachable(np.array([xy[0], xy[1], obj.height_m / 2])):
                continue
            yaw = float(rng.uniform(0, np.pi / 2)) if obj.shape == "cube" else 0.0
            placed.append((xy, obj.radius_m))
            layout.append((xy, yaw))
            break
        else:
            return None
    return layout
