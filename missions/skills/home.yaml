# One skill: home. Move to a given pose by the fastest move the joint limits allow, then to the
# robot description's home pose.
name: skill-home
description: Move to a pose and back home.
device: sim
rate_hz: 100
timeout_s: 10
tree:
  sequence:
    - home: {name: Reach out, pose_deg: [30.0, 20.0, 40.0]}
    - home
