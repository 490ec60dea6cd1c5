# The sorting mission (seed 1, 2.2.9, figure 11): find the objects on the table, and for each
# one pick it up, weigh it, and put it in the bin its colour and weight class select.
# `arborist run missions/sort.yaml` runs it on the simulator; `--world`, `--seed` change the cell.
name: sort
description: Sort the objects on the table by colour and weight into their bins.
device: sim
world: worlds/default.yaml
camera: {source: sim, model: cameras/sim.yaml, calibration: cameras/sim_calibration.yaml}
rate_hz: 100
timeout_s: 240
sorting:
  weight_classes_g: {light: [0, 100], heavy: [100, 1000]}
  rules:
    - {colour: yellow, weight: light, bin: bin-yellow-light}
    - {colour: yellow, weight: heavy, bin: bin-yellow-heavy}
    - {colour: green, weight: light, bin: bin-green-light}
    - {colour: green, weight: heavy, bin: bin-green-heavy}
    - {colour: blue, weight: light, bin: bin-blue-light}
    - {colour: blue, weight: heavy, bin: bin-blue-heavy}
subtrees:
  # Find the object again (it may have moved), go down to it and close the gripper on it;
  # a missed grasp, an object dropped on the way up, one not found where it was or out of reach
  # is tried again from a fresh look, three tries in all; any other failure ends this object.
  pick:
    recover:
      attempts: 3
      on:
        grasp_missed: retry(2)
        dropped: retry(2)
        not_found: retry(2)
        unreachable: retry(2)
      child:
        sequence:
          name: Pick up
          children:
            - locate
            - approach
            - grasp
            - weigh
  sort_one:
    sequence:
      name: Sort one object
      children:
        - sortable
        - subtree: pick
        - place
tree:
  sequence:
    name: Sort the table
    children:
      - home
      - tare
      - detect: {objects: objects, min_objects: 1}
      # Each object is sorted in the subtree's own blackboard scope: it sees the object and the
      # tare through its ports, and what it writes for itself stays inside.
      - for_each:
          items: objects
          as: target
          on_failure: skip
          child: {subtree: {name: sort_one, ports: {target: target, tare: tare}}}
      - home
