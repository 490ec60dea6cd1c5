# The simulated camera: a 640x480 webcam above the table, in front of the arm, looking back at the
# camera workspace. World frame = robot base frame (m), z up, table top at z = 0.
name: sim-overhead
image_size_px: [640, 480]
intrinsics: {fx_px: 700.0, fy_px: 700.0, cx_px: 320.0, cy_px: 240.0, distortion: [0, 0, 0, 0, 0]}
pose:
  position_m: [0.42, 0.0, 0.50]
  look_at_m: [0.19, 0.0, 0.0]
# Rendering only: sensor noise (grey levels, 1 sigma), ambient light fraction, lamp position (m).
sim:
  noise_sigma: 3.0
  ambient: 0.5
  light_position_m: [0.10, -0.15, 0.60]
