# One skill: approach. Go down onto each yellow object in turn (above it, then to its grasp
# point) and back home. An object out of reach would fail with the kinematics' reason.
name: skill-approach
description: Move the gripper onto each yellow object.
device: sim
world: ../worlds/default.yaml
camera: ../cameras/sim_calibration.yaml
rate_hz: 100
timeout_s: 30
tree:
  sequence:
    - detect: {colours: [yellow], min_objects: 1}
    - for_each:
        items: objects
        as: target
        child: {sequence: [approach: {hover_m: 0.06}, home]}
