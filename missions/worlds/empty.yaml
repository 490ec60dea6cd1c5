# An empty cell: the table and the bins, no objects (for false-positive checks and calibration).
name: empty
workspace: {x_m: [0.12, 0.26], y_m: [-0.12, 0.12]}
objects: []
bins:
  - {name: bin-left, position_m: [0.14, 0.19], size_m: [0.06, 0.06]}
  - {name: bin-right, position_m: [0.14, -0.19], size_m: [0.06, 0.06]}
