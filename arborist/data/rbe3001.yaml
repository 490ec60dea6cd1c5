# Robot description: the RBE 3001 3-DoF elbow arm on a NUCLEO-F746ZG (WPI RBE 3001, 2018).
#
# Every part of arborist reads this one file: kinematics, motion limits, the drivers' unit
# conversions, the firmware's build-time defaults and the simulator's plant model.
# Units are in the key names: _m metres, _deg degrees, _rad_s rad/s, _kg kilograms, _nm N·m,
# _us microseconds, _v volts. A user's own arm is described by a copy of this file
# (`robot: path/to/arm.yaml` in a mission): change the values marked "assumed" or "datasheet
# class" to what you measured on your arm.
#
# Where each physical value comes from (see ../shared/RBE3001-HARDWARE.md in the project notes):
#   course firmware  - WPI's RBE3001_nucleo_firmware (2018-2020);
#   CAD/BOM          - the arm's CAD and bill of materials (SeriesElasticActuator);
#   team             - measured by a student team on their arm (yours will differ);
#   datasheet class  - the JX PDI-HV5932MG "30 kg" servo class, not measured on the arm;
#   assumed          - a plausible value nobody measured: measure it on your arm.
name: rbe3001
description: RBE 3001 three-joint elbow manipulator (base yaw, shoulder and elbow pitch)
# AS5055A-class magnetic encoder, 12 bits (course firmware's AS5050 driver decodes 12 bits).
# Each sits on its joint's shaft, 1:1 with the joint (inferred from the CAD).
encoder_ticks_per_rev: 4096
gravity_m_s2: 9.81                  # standard gravity (use your lab's if you weigh precisely)

# The joint servos' drive (shared by the three joints): continuous-rotation hobby servos whose
# pulse width is a speed/effort command. The firmware's servo command u in [-1, 1] maps to
# stop_pulse_us + u * (clamp end - stop): -1 = 1.3 ms, 0 = stop, +1 = 1.7 ms.
drive:
  supply_v: 8.4                     # course set-up: the servos run from 8.4 V
  pwm_period_ms: 5.0                # course firmware: TIM1 at 200 Hz, one period for all three
  stop_pulse_us: 1500.0             # course firmware: 1.5 ms = stop
  pulse_clamp_us: [1300.0, 1700.0]  # course firmware: u clamped to 0.3..0.7 (1.3-1.7 ms)
  min_pulse_offset_us: 10.0         # course firmware: outputs within 10 us of stop pushed out

# Standard Denavit-Hartenberg rows, one per joint: T_i = Rz(theta_i + theta_offset) Tz(d) Tx(a) Rx(alpha).
# q = 0 puts link 2 horizontal and link 3 pointing straight down: the tool at (L2, 0, L1 - L3).
# That pose (DH zero) is the calibration pose; the simulated arm powers up in it.
# L1 = 135 mm, L2 = 175 mm, L3 = 169.28 mm: CAD/BOM and every 2018-2020 team.
#
# Joint limits, checked against this convention (the course gave theta1 +-90, theta2 -15..135,
# theta3 +-130 in degrees). Link 3's angle to link 2 is phi = theta3 - 90 deg, so theta3 = -90 deg
# folds link 3 back onto link 2; the course's -130 deg would pass through it. The lower elbow limit
# is therefore -75 deg (15 deg clear of folded). The upper +130 deg (phi = +40 deg) is kept.
#
# Per joint:
#   end_stops_deg  hard mechanical stops, a little beyond the limits (assumed: 5 deg).
#   motor_polarity +1 when a pulse above 1.5 ms turns the joint toward +q (DH sense), else -1.
#   encoder_polarity +1 when the encoder's raw ticks grow toward +q, else -1.
#     (The course firmware had no polarity: teams flipped signs in their kinematics.)
#   servo          the servo as a voltage-driven geared DC motor, at its horn, at rated_v:
#                  stall torque and no-load speed scale with supply_v / rated_v; the back-EMF
#                  damping is derived (stall torque / no-load speed); deadband_us is the
#                  half-width around stop in which the servo does not drive; full_drive_us the
#                  pulse offset from stop at which it applies the whole supply.
#   gear           teeth on the servo and on the joint (36:84, CAD/BOM; reduction inferred).
#   rotor_inertia_kg_m2  motor rotor through both gear stages, at the joint.
#   load_cell      strain-gauge torque sensor in the gear block, read by the 12-bit ADC:
#                  torque_nm = (raw - offset_counts) * scale_nm_per_count.
joints:
  - name: base
    dh: {theta_offset_deg: 0.0, d_m: 0.135, a_m: 0.0, alpha_deg: 90.0}
    limits_deg: [-90.0, 90.0]       # course / one team
    end_stops_deg: [-95.0, 95.0]    # assumed
    # Motion planning limits (the drive reaches ~3.9 rad/s with no load).
    max_velocity_rad_s: 2.0
    max_accel_rad_s2: 8.0
    motor_polarity: 1               # assumed (check with `arborist device check`)
    encoder_polarity: 1             # assumed (check with `arborist device check`)
    # datasheet class: 30 kg·cm = 2.94 N·m stall and 0.13 s/60° = 8.06 rad/s at 7.4 V;
    # deadband assumed (the course's 10 us minimum output suggests it is just below that);
    # full drive at the course clamp (200 us) assumed.
    servo: {rated_v: 7.4, stall_torque_nm: 2.94, no_load_speed_rad_s: 8.06, deadband_us: 8.0, full_drive_us: 200.0}
    gear: {servo_teeth: 36, joint_teeth: 84}
    # Link mass and its centre of mass in the link's own DH frame (frame i, at the link's far end):
    # assumed from the CAD's aluminium links (not weighed).
    link_mass_kg: 0.40
    link_com_m: [0.0, -0.0675, 0.0]
    rotor_inertia_kg_m2: 0.030      # assumed: a ~15 ms mechanical time constant with the back-EMF
    viscous_friction_nm_s_rad: 0.02 # assumed: bearings and gears (back-EMF damping is separate)
    coulomb_friction_nm: 0.6        # assumed: back-driving a metal-gear servo, ~2.6 kg·cm at its horn
    # offset: team; scale 1/178.5 N·m per count: the teams' (course) constant; noise: assumed
    # from team reports (heavy/light differences of a few counts).
    load_cell: {offset_counts: 2285.0, scale_nm_per_count: 0.0056022, noise_counts: 2.0}
    # PID gains on the joint angle giving the servo command u (-1..1): kp 1/rad, ki 1/(rad·s),
    # kd s/rad. Tuned on the simulator by the manual procedure (firmware/sim/tests/
    # step_response.rs): kp alone = 16 overshoots a 0.1 rad step by ~15 %; with ki 20, kd 0.2
    # a 0.5 rad step settles within 0.01 rad in 0.2-0.4 s, overshoot under 2 %, with or without
    # a 0.2 kg payload. Gains differ per arm (teams' course gains ~ kp 1.6-16 /rad): tune yours.
    gains: {kp: 16.0, ki: 20.0, kd: 0.2}
  - name: shoulder
    dh: {theta_offset_deg: 0.0, d_m: 0.0, a_m: 0.175, alpha_deg: 0.0}
    limits_deg: [-15.0, 135.0]      # course
    end_stops_deg: [-20.0, 140.0]   # assumed
    max_velocity_rad_s: 2.0
    max_accel_rad_s2: 8.0
    motor_polarity: 1               # assumed
    encoder_polarity: 1             # assumed
    # the same servo and gear as the base (datasheet class, CAD/BOM)
    servo: {rated_v: 7.4, stall_torque_nm: 2.94, no_load_speed_rad_s: 8.06, deadband_us: 8.0, full_drive_us: 200.0}
    gear: {servo_teeth: 36, joint_teeth: 84}
    link_mass_kg: 0.25              # assumed (CAD)
    link_com_m: [-0.0875, 0.0, 0.0] # assumed: mid-link
    rotor_inertia_kg_m2: 0.030      # assumed
    viscous_friction_nm_s_rad: 0.02 # assumed
    # assumed; above the 0.56 N·m of gravity at the calibration pose, so an arm whose drives
    # are at stop stays where it was put
    coulomb_friction_nm: 0.6
    # offset: team; scale: course constant; noise: assumed (the noisiest joint in team reports)
    load_cell: {offset_counts: 1640.0, scale_nm_per_count: 0.0056022, noise_counts: 3.0}
    gains: {kp: 16.0, ki: 20.0, kd: 0.2}   # tuned on the simulator, as the base
  - name: elbow
    dh: {theta_offset_deg: -90.0, d_m: 0.0, a_m: 0.16928, alpha_deg: 0.0}
    limits_deg: [-75.0, 130.0]      # course upper; lower 15 deg clear of folded (see above)
    end_stops_deg: [-80.0, 135.0]   # assumed
    max_velocity_rad_s: 2.0
    max_accel_rad_s2: 8.0
    motor_polarity: 1               # assumed
    encoder_polarity: 1             # assumed
    # the same servo and gear as the base (datasheet class, CAD/BOM)
    servo: {rated_v: 7.4, stall_torque_nm: 2.94, no_load_speed_rad_s: 8.06, deadband_us: 8.0, full_drive_us: 200.0}
    gear: {servo_teeth: 36, joint_teeth: 84}
    link_mass_kg: 0.20              # assumed (CAD), gripper included
    link_com_m: [-0.085, 0.0, 0.0]  # assumed: mid-link
    rotor_inertia_kg_m2: 0.030      # assumed
    viscous_friction_nm_s_rad: 0.02 # assumed
    coulomb_friction_nm: 0.6        # assumed
    # offset: team; scale: course constant; noise: assumed
    load_cell: {offset_counts: 2330.0, scale_nm_per_count: 0.0056022, noise_counts: 2.0}
    gains: {kp: 16.0, ki: 20.0, kd: 0.2}   # tuned on the simulator, as the base

# A safe pose above the table, where missions start and end (not the calibration pose).
home_deg: [0.0, 45.0, 0.0]

# The gripper: one hobby servo on PB10, commanded open or closed. The real board has no jaw
# sensor (feedback: none): the firmware reports the last command. A team that adds one declares
# `feedback: opening_sensor`.
gripper:
  max_opening_m: 0.05               # assumed (CAD jaw travel)
  travel_time_s: 0.30               # assumed: full open-to-close time
  open_pulse_us: 2000.0             # team: u = 1 in the course mapping (1.5 ms + 1 ms * (u - 0.5))
  closed_pulse_us: 1100.0           # team: u = 0.1
  pwm_period_ms: 5.0                # team: the course's 5 ms (one team used 20 ms)
  feedback: none

# The firmware's build-time defaults (arborist's choices, not the course firmware's 400 Hz loop);
# the host may change watchdog_ms, load_cell_samples and gravity_compensation at run time.
firmware:
  control_rate_hz: 1000
  watchdog_ms: 200
  load_cell_samples: 16               # teams: averaging matters for weighing (noise ~2-3 counts)
  gravity_compensation: true
