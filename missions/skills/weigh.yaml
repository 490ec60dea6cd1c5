# One skill: weigh (seed 2.2.8). Tare at the weighing pose empty, then pick each blue object,
# weigh it by the load-cell torques and put it in the bin of its weight class.
name: skill-weigh
description: Weigh the blue objects and sort them by weight.
device: sim
world: ../worlds/default.yaml
camera: ../cameras/sim_calibration.yaml
rate_hz: 100
timeout_s: 60
sorting:
  weight_classes_g: {light: [0, 100], heavy: [100, 1000]}
  rules:
    - {colour: blue, weight: light, bin: bin-blue-light}
    - {colour: blue, weight: heavy, bin: bin-blue-heavy}
tree:
  sequence:
    - tare
    - detect: {colours: [blue], min_objects: 2}
    - for_each:
        items: objects
        as: target
        on_failure: skip
        child: {sequence: [approach, grasp, weigh, place]}
    - home
