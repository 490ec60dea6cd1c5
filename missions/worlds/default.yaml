# The default sorting world (seed 2.2.9): three colours x two weights, six bins beside the
# camera workspace. Light objects are plastic (30-60 g), heavy ones copper (150-250 g); shapes are
# mixed so only weighing tells them apart. Objects without position_m are placed at random
# (placement.seed, overridden by `arborist run --seed N`), spaced and all within the arm's reach.
name: default
table: {centre_m: [0.15, 0.0], size_m: [0.60, 0.80], rgb: [205, 200, 190]}
# The camera workspace: where objects lie and the camera looks (m, robot frame).
workspace: {x_m: [0.12, 0.26], y_m: [-0.12, 0.12]}
placement: {seed: 0, min_spacing_m: 0.05}
objects:
  - {name: yellow-light, colour: yellow, mass_g: 40, shape: cube, size_m: 0.03, height_m: 0.03}
  - {name: yellow-heavy, colour: yellow, mass_g: 180, shape: cylinder, size_m: 0.028, height_m: 0.032}
  - {name: green-light, colour: green, mass_g: 45, shape: cylinder, size_m: 0.028, height_m: 0.032}
  - {name: green-heavy, colour: green, mass_g: 200, shape: cube, size_m: 0.028, height_m: 0.028}
  - {name: blue-light, colour: blue, mass_g: 35, shape: cube, size_m: 0.03, height_m: 0.03}
  - {name: blue-heavy, colour: blue, mass_g: 165, shape: cylinder, size_m: 0.026, height_m: 0.032}
# Light objects go to the bins on the left (y > 0), heavy ones to the right (y < 0).
bins:
  - {name: bin-yellow-light, position_m: [0.07, 0.19], size_m: [0.06, 0.06], colour: yellow, weight: light}
  - {name: bin-yellow-heavy, position_m: [0.07, -0.19], size_m: [0.06, 0.06], colour: yellow, weight: heavy}
  - {name: bin-green-light, position_m: [0.14, 0.19], size_m: [0.06, 0.06], colour: green, weight: light}
  - {name: bin-green-heavy, position_m: [0.14, -0.19], size_m: [0.06, 0.06], colour: green, weight: heavy}
  - {name: bin-blue-light, position_m: [0.21, 0.19], size_m: [0.06, 0.06], colour: blue, weight: light}
  - {name: bin-blue-heavy, position_m: [0.21, -0.19], size_m: [0.06, 0.06], colour: blue, weight: heavy}
