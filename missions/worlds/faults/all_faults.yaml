# Every failure path of the sorting mission in one cell (load with arborist.world.cell, which
# reads the `faults:` list; plain world loaders do not). Positions are fixed so the faults are
# deterministic. The workspace reaches further than the arm so the pushed object is still seen.
name: all-faults
workspace: {x_m: [0.12, 0.40], y_m: [-0.12, 0.12]}
objects:
  - {name: yellow-light, colour: yellow, mass_g: 40, shape: cube, size_m: 0.03, height_m: 0.03,
     position_m: [0.15, 0.08]}
  - {name: green-heavy, colour: green, mass_g: 200, shape: cube, size_m: 0.028, height_m: 0.028,
     position_m: [0.16, -0.06]}
  - {name: blue-light, colour: blue, mass_g: 35, shape: cube, size_m: 0.03, height_m: 0.03,
     position_m: [0.20, 0.06]}
  - {name: blue-heavy, colour: blue, mass_g: 165, shape: cylinder, size_m: 0.026, height_m: 0.032,
     position_m: [0.22, -0.04]}
  - {name: red-light, colour: red, mass_g: 50, shape: cube, size_m: 0.03, height_m: 0.03,
     position_m: [0.25, 0.03]}
  - {name: green-light, colour: green, mass_g: 45, shape: cylinder, size_m: 0.028, height_m: 0.032,
     position_m: [0.25, -0.09]}
bins:
  - {name: bin-yellow-light, position_m: [0.07, 0.19], size_m: [0.06, 0.06], colour: yellow, weight: light}
  - {name: bin-yellow-heavy, position_m: [0.07, -0.19], size_m: [0.06, 0.06], colour: yellow, weight: heavy}
  - {name: bin-green-light, position_m: [0.14, 0.19], size_m: [0.06, 0.06], colour: green, weight: light}
  - {name: bin-green-heavy, position_m: [0.14, -0.19], size_m: [0.06, 0.06], colour: green, weight: heavy}
  - {name: bin-blue-light, position_m: [0.21, 0.19], size_m: [0.06, 0.06], colour: blue, weight: light}
  - {name: bin-blue-heavy, position_m: [0.21, -0.19], size_m: [0.06, 0.06], colour: blue, weight: heavy}
faults:
  # slips out of the gripper once, 2 cm above where it was grasped: dropped, then picked again
  - {object: yellow-light, kind: slip}
  # nudged 3 cm as the arm comes down on it: the grasp misses, a fresh look finds it
  - {object: green-heavy, kind: nudge, offset_m: [0.03, 0.0]}
  # taken away as the arm comes near: the grasp misses, then it is not found again
  - {object: blue-light, kind: remove}
  # pushed out of the arm's reach before the run starts: approach fails, unreachable
  - {object: blue-heavy, kind: push, to_m: [0.37, 0.0]}
# red-light: a colour the sorting rules do not know. green-light: no fault, sorted as usual.
