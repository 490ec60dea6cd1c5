"""The named surface colours of world objects, shared by the sim camera and the live view.

A module of its own (outside arborist.world, which loads OpenCV) so that the view's feeder
process imports it cheaply.
"""

PALETTE_RGB: dict[str, tuple[int, int, int]] = {
    "yellow": (235, 205, 40),
    "green": (50, 165, 70),
    "blue": (30, 90, 205),
    "red": (205, 40, 40),
    "orange": (240, 130, 30),
    "purple": (130, 60, 170),
}
"""Surface colours (RGB) of the named object colours; an object's own `rgb` overrides these."""
