# Follow a moving object (seed 2.2.7.1): the objects of the moving world slide on trays; the arm
# finds the yellow one and keeps its gripper 5 cm above it for ten seconds, aiming where the
# tracker predicts it will be. The run report's objects entry holds the tracking error.
name: track
description: Follow a moving object with the arm.
device: sim
world: worlds/moving.yaml
camera: {source: sim, calibration: cameras/sim_calibration.yaml}
rate_hz: 100
timeout_s: 60
tree:
  sequence:
    name: Follow the yellow object
    children:
      - home
      - detect: {colours: [yellow], min_objects: 1}
      - for_each:
          items: objects
          as: target
          child: {track: {duration_s: 10.0, hover_m: 0.05}}
      - home
