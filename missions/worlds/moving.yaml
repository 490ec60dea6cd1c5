# Objects on moving trays: each slides at 2-3 cm/s and bounces off the workspace edges, so the
# camera must track them (seed 2.2.7.1). Velocities in m/s; the paths keep the objects apart.
name: moving
workspace: {x_m: [0.12, 0.26], y_m: [-0.12, 0.12]}
objects:
  - {name: yellow-light, colour: yellow, mass_g: 40, shape: cube, size_m: 0.030, height_m: 0.030,
     position_m: [0.145, -0.08], velocity_m_s: [0.0, 0.03]}
  - {name: green-heavy, colour: green, mass_g: 200, shape: cylinder, size_m: 0.028, height_m: 0.032,
     position_m: [0.24, 0.08], velocity_m_s: [0.0, -0.03]}
  - {name: blue-light, colour: blue, mass_g: 35, shape: cube, size_m: 0.030, height_m: 0.030,
     position_m: [0.19, -0.095], velocity_m_s: [0.02, 0.0]}
bins:
  - {name: bin-light, position_m: [0.14, 0.19], size_m: [0.06, 0.06], weight: light}
  - {name: bin-heavy, position_m: [0.14, -0.19], size_m: [0.06, 0.06], weight: heavy}
