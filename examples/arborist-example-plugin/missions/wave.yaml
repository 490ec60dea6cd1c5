# Wave the base joint twice, pause, then wave the elbow once: the example plugin's mission.
name: wave
device: mock
rate_hz: 50
timeout_s: 30
tree:
  sequence:
    name: Greet
    children:
      - wave: {name: wave base, joint: 0, times: 2, amplitude_rad: 0.4}
      - wave: {name: wave elbow, joint: 2, times: 1, amplitude_rad: 0.3}
