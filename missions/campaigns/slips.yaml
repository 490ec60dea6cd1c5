# A fault mix for `arborist campaign --faults` (docs/campaigns.md): the scripted faults of the
# simulated cell, each drawn per case from the case's seed. World faults (slip, nudge, remove,
# push) are drawn for every object independently; device faults once per case.
name: slips
faults:
  # 5 % of objects slip out of the gripper once, 2 cm above the grasp: picked again
  - {kind: slip, probability: 0.05}
  # 2 % are nudged 3 cm as the arm comes down: the grasp misses, a fresh look finds them
  - {kind: nudge, probability: 0.02, offset_m: [0.03, 0.0]}
  # 1 % of runs lose the device (USB unplugged) at a time drawn in 2..25 s
  - {kind: lose_device, probability: 0.01, at_s: [2, 25]}
