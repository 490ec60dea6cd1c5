# Camera calibration written by `arborist calibrate camera`.
# homography: pixel -> table (x, y) m at z = 0; intrinsics/extrinsics: the camera model
# (world = robot base frame) used to map points at other heights.
name: sim-overhead calibration (9x6 board, 20 mm, known intrinsics)
image_size_px: [640, 480]
homography:
- [-1.288318783e-07, 0.001163230369, -0.05493537092]
- [0.0009282941884, 1.591691737e-07, -0.2970895471]
- [-1.028871329e-06, 0.0007534524966, 1.0]
reprojection_error_mm: {rms: 0.0937, max: 0.1622}
intrinsics_given: true
intrinsics:
  fx_px: 700.0
  fy_px: 700.0
  cx_px: 320.0
  cy_px: 240.0
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
extrinsics:
  rotation:
  - [-9.396444242e-05, 0.9999999492, -0.0003045030907]
  - [0.9100571631, -4.069826961e-05, -0.4144827599]
  - [-0.4144827513, -0.0003160618603, -0.9100571131]
  translation_m: [1.07448532e-05, -0.1728522367, 0.6292138318]
board:
  columns: 9
  rows: 6
  square_m: 0.02
  origin_m: [0.24, -0.08]
  yaw_deg: 90.0
