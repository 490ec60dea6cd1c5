# A small sorting cell for campaign tests: two objects (placed by the seed) and the six bins the
# sort mission's rules name, so a case is short but runs every skill.
name: campaign-small
workspace: {x_m: [0.12, 0.26], y_m: [-0.12, 0.12]}
placement: {seed: 0, min_spacing_m: 0.05}
objects:
  - {name: yellow-light, colour: yellow, mass_g: 40, shape: cube, size_m: 0.03, height_m: 0.03}
  - {name: blue-heavy, colour: blue, mass_g: 165, shape: cylinder, size_m: 0.026, height_m: 0.032}
bins:
  - {name: bin-yellow-light, position_m: [0.07, 0.19], size_m: [0.06, 0.06], colour: yellow, weight: light}
  - {name: bin-yellow-heavy, position_m: [0.07, -0.19], size_m: [0.06, 0.06], colour: yellow, weight: heavy}
  - {name: bin-green-light, position_m: [0.14, 0.19], size_m: [0.06, 0.06], colour: green, weight: light}
  - {name: bin-green-heavy, position_m: [0.14, -0.19], size_m: [0.06, 0.06], colour: green, weight: heavy}
  - {name: bin-blue-light, position_m: [0.21, 0.19], size_m: [0.06, 0.06], colour: blue, weight: light}
  - {name: bin-blue-heavy, position_m: [0.21, -0.19], size_m: [0.06, 0.06], colour: blue, weight: heavy}
