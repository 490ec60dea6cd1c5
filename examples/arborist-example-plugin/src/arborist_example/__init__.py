"""An example arborist plugin package: the `wave` node (see arborist_example.wave)."""

from arborist_example.wave import Wave

__all__ = ["Wave"]
