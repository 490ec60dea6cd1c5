# One skill: detect. The sim camera looks at the default world; every object found is written
# to the blackboard (`objects`) in robot coordinates and recorded in the run report.
name: skill-detect
description: Find the objects on the table.
device: sim
world: ../worlds/default.yaml
camera: ../cameras/sim_calibration.yaml
timeout_s: 5
tree:
  sequence:
    - detect: {min_objects: 6}
    - check: {key: objects, op: "!=", value: []}
    - log: {message: objects detected}
