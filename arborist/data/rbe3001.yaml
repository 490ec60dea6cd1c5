# Robot description: the RBE 3001 3-DoF elbow arm on a NUCLEO-F746ZG (WPI RBE 3001, 2018).
#
# Every part of arborist reads this one file: kinematics, motion limits, the drivers' unit
# conversions, the firmware's build-time defaults and the simulator's plant model.
# Units are in the key names: _m metres, _deg degrees, _rad_s rad/s, _kg kilograms, _nm N·m.
# A user's own arm is described by a copy of this file (`robot: path/to/arm.yaml` in a mission).
name: rbe3001
description: RBE 3001 three-joint elbow manipulator (base yaw, shoulder and elbow pitch)
encoder_ticks_per_rev: 4096
gravity_m_s2: 9.81

# Standard Denavit-Hartenberg rows, one per joint: T_i = Rz(theta_i + theta_offset) Tz(d) Tx(a) Rx(alpha).
# q = 0 puts link 2 horizontal and link 3 pointing straight down: the tool at (L2, 0, L1 - L3).
#
# Joint limits, checked against this convention (the course gave theta1 +-90, theta2 -15..135,
# theta3 +-130 in degrees). Link 3's angle to link 2 is phi = theta3 - 90 deg, so theta3 = -90 deg
# folds link 3 back onto link 2; the course's -130 deg would pass through it. The lower elbow limit
# is therefore -75 deg (15 deg clear of folded). The upper +130 deg (phi = +40 deg) is kept.
joints:
  - name: base
    dh: {theta_offset_deg: 0.0, d_m: 0.135, a_m: 0.0, alpha_deg: 90.0}
    limits_deg: [-90.0, 90.0]
    max_velocity_rad_s: 2.0
    max_accel_rad_s2: 8.0
    max_torque_nm: 3.0
    # Link mass and its centre of mass in the link's own DH frame (frame i, at the link's far end).
    link_mass_kg: 0.40
    link_com_m: [0.0, -0.0675, 0.0]
    # Motor rotor inertia reflected through the gearbox, about the joint axis.
    rotor_inertia_kg_m2: 0.010
    viscous_friction_nm_s_rad: 0.05
    coulomb_friction_nm: 0.02
    # Strain-gauge load cell on the joint: torque_nm = (raw - offset) * scale_nm_per_count.
    load_cell: {offset_counts: 2048.0, scale_nm_per_count: 0.0015, noise_counts: 3.0}
    # Tuned on the simulator (firmware/sim/tests/step_response.rs): a 0.5 rad step settles within
    # 0.01 rad in about 0.25 s, overshoot under 0.01 rad, with or without a 0.2 kg payload.
    gains: {kp: 60.0, ki: 100.0, kd: 3.0}
  - name: shoulder
    dh: {theta_offset_deg: 0.0, d_m: 0.0, a_m: 0.175, alpha_deg: 0.0}
    limits_deg: [-15.0, 135.0]
    max_velocity_rad_s: 2.0
    max_accel_rad_s2: 8.0
    max_torque_nm: 3.0
    link_mass_kg: 0.25
    link_com_m: [-0.0875, 0.0, 0.0]
    rotor_inertia_kg_m2: 0.010
    viscous_friction_nm_s_rad: 0.05
    coulomb_friction_nm: 0.02
    load_cell: {offset_counts: 2048.0, scale_nm_per_count: 0.0015, noise_counts: 3.0}
    gains: {kp: 60.0, ki: 100.0, kd: 3.0}
  - name: elbow
    dh: {theta_offset_deg: -90.0, d_m: 0.0, a_m: 0.16928, alpha_deg: 0.0}
    limits_deg: [-75.0, 130.0]
    max_velocity_rad_s: 2.0
    max_accel_rad_s2: 8.0
    max_torque_nm: 2.0
    link_mass_kg: 0.20
    link_com_m: [-0.085, 0.0, 0.0]
    rotor_inertia_kg_m2: 0.008
    viscous_friction_nm_s_rad: 0.04
    coulomb_friction_nm: 0.015
    load_cell: {offset_counts: 2048.0, scale_nm_per_count: 0.0015, noise_counts: 3.0}
    gains: {kp: 40.0, ki: 60.0, kd: 2.0}

# A safe pose above the table, where missions start and end.
home_deg: [0.0, 45.0, 0.0]

gripper:
  max_opening_m: 0.05
  travel_time_s: 0.30

firmware:
  control_rate_hz: 1000
  watchdog_ms: 200
  load_cell_samples: 16
  gravity_compensation: true
