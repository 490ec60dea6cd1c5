# A mission shaped like the sorting mission, built only from the generic nodes, so it runs on
# the mock device without the robot skills: for each object, a guarded pick-and-place subtree.
name: sort-shaped
description: Visit every object on the blackboard through a reusable pick-and-place subtree.
device: mock
rate_hz: 50
timeout_s: 60
include: lib/handling.yaml
blackboard:
  objects:
    - {id: obj-1, colour: yellow}
    - {id: obj-2, colour: green}
    - {id: obj-3, colour: blue}
  cell_clear: true
tree:
  sequence:
    name: Sort everything
    children:
      - log: {message: sorting started}
      - for_each: {items: objects, as: target, child: {subtree: pick_and_place}}
      - set: {key: finished, value: true}
      - check: {key: finished}
