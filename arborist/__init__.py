"""arborist: a behaviour-tree task framework for a robot-arm work cell.

Missions written in YAML become py_trees behaviour trees of plugin nodes, which call the arm's
kinematics, vision and device drivers; the drivers speak 64-byte HID reports to the firmware.
"""

__version__ = "0.1.0"
