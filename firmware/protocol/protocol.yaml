# The arborist wire protocol: the single source of truth for IDs, layouts, units and reason codes.
#
# Compatible with the RBE 3001 course firmware (2018): one 64-byte HID report each way.
# Bytes 0..3 hold the server ID (uint32, little-endian); bytes 4..63 hold fifteen float32 values
# (little-endian), called slots 0..14 below. The device answers every report with exactly one
# report carrying the same ID, or an error report (ID 99) that changes nothing.
#
# Version 2 drives the arm's real actuators: continuous-rotation hobby servos whose pulse width
# is a speed/effort command (1.5 ms = stop). Safety rules every server follows:
# - From power-up every servo output is at stop (1.5 ms) until the arm is calibrated (home offsets
#   set by the calibration server, or loaded from flash with a good checksum and version) and a
#   setpoint with enable = 1 has been accepted. enable = 0 puts every output back at stop.
# - A joint whose encoder reports a fault (parity, alarm, error flag) is at stop until a good
#   reading and then a new setpoint; a joint measured beyond a limit gets no drive toward it.
# - The velocity feed-forward of a setpoint is bounded and stops adding feedforward_ttl_ms after
#   its setpoint arrived.
#
# Read by: firmware/core/build.rs (generates Rust constants and slot indices) and
# arborist/drivers/codec.py (builds the host codec). Never copy these numbers by hand.
version: 2
report_bytes: 64
id_bytes: 4
slots: 15
byte_order: little
usb: {vid: 0x3742, pid: 0x0007, interval_ms: 1}

# Joint-indexed fields are written `name[j]`; j runs over the three joints, slot = base + stride*j.
servers:
  status:
    id: 36
    doc: Read the joint state. The request's slots are ignored (the course host sends zeros).
    request: []
    reply: &state_reply
      - {name: "position[j]", base: 0, stride: 3, unit: tick, doc: "joint angle, encoder ticks from home, after the encoder polarity (last good reading while the encoder faults)"}
      - {name: "velocity[j]", base: 1, stride: 3, unit: tick/s, doc: "joint speed, encoder ticks per second (tick-interval estimate)"}
      - {name: "torque[j]", base: 2, stride: 3, unit: count, doc: "load-cell reading averaged over load_cell_samples samples, raw 12-bit ADC counts"}
      - {name: flags, slot: 9, unit: bitfield, doc: "status flags, see flags below"}
      - {name: gripper_command, slot: 10, unit: fraction, doc: "the gripper's last command, 1 open .. 0 closed; a command, not a measurement (the board has no jaw sensor)"}
      - {name: uptime, slot: 11, unit: s, doc: "firmware time since reset"}
      - {name: "drive[j]", base: 12, stride: 1, unit: command, doc: "the servo command sent this tick, -1 full reverse (1.3 ms) .. 0 stop (1.5 ms) .. +1 full forward (1.7 ms), after the motor polarity is undone (positive drives the joint's angle up)"}
  setpoint:
    id: 37
    doc: >
      Set the PID position setpoints of all three joints and enable or disable the drives. Each
      position must lie inside the joint limits the firmware was configured with; each velocity
      feed-forward inside its min..max and the joint's max_velocity_rad_s (else out_of_range).
      enable = 1 is rejected with not_calibrated until the arm is calibrated. A setpoint clears a
      watchdog hold and an encoder fault latch (of an encoder whose reading is good again).
      Replies with the joint state.
    request:
      - {name: "position[j]", base: 0, stride: 3, unit: tick, doc: "target joint angle, ticks from home"}
      - {name: "velocity[j]", base: 1, stride: 3, unit: tick/s, min: -1303.8, max: 1303.8, doc: "velocity feed-forward, ticks per second; bounded by max_velocity_rad_s of the description (2 rad/s = 1303.8 ticks/s); adds for feedforward_ttl_ms after this setpoint, then stops (flag feedforward_expired)"}
      - {name: enable, slot: 9, unit: bool, min: 0.0, max: 1.0, integer: true, doc: "1 the drives follow the controller; 0 every servo output at stop (1.5 ms)"}
    reply: *state_reply
  pid_config:
    id: 65
    doc: >
      Set the PID gains of every joint and the controller options. Gains act on the joint angle in
      rad and produce a servo command u in [-1, 1] (-1 full reverse = 1.3 ms, 0 stop = 1.5 ms,
      +1 full forward = 1.7 ms). The gravity feed-forward is in the same command units: the
      holding torque of the links (and payload_kg at the tool) over the joint's stall torque.
      A change of polarity_mask disables the drives (outputs at stop until an enabled setpoint);
      a change of an encoder's polarity also clears the calibration (its home offsets were taken
      counting the other way).
      Replies with the configuration now in force.
    request: &pid_config_fields
      - {name: "kp[j]", base: 0, stride: 3, unit: 1/rad, min: 0.0, max: 1000.0, doc: "servo command per rad of angle error"}
      - {name: "ki[j]", base: 1, stride: 3, unit: 1/(rad·s), min: 0.0, max: 1000.0, doc: "servo command per rad·s of integrated error"}
      - {name: "kd[j]", base: 2, stride: 3, unit: s/rad, min: 0.0, max: 100.0, doc: "servo command per rad/s of speed error (feed-forward minus measured)"}
      - {name: gravity_compensation, slot: 9, unit: bool, min: 0.0, max: 1.0, integer: true, doc: "1 adds the gravity feed-forward"}
      - {name: load_cell_samples, slot: 10, unit: count, min: 1.0, max: 64.0, integer: true, doc: "load-cell samples averaged per status reply"}
      - {name: watchdog_ms, slot: 11, unit: ms, min: 10.0, max: 10000.0, integer: true, doc: "host silence after which the arm is held"}
      - {name: feedforward_ttl_ms, slot: 12, unit: ms, min: 10.0, max: 1000.0, integer: true, doc: "the velocity feed-forward stops adding this long after its setpoint (default 100)"}
      - {name: payload_kg, slot: 13, unit: kg, min: 0.0, max: 1.5, doc: "mass held at the tool, added to the gravity feed-forward"}
      - {name: polarity_mask, slot: 14, unit: bitfield, min: 0.0, max: 63.0, integer: true, doc: "bit j (0..2): joint j's motor is reversed (motor_polarity -1); bit 3+j: joint j's encoder is reversed (encoder_polarity -1)"}
    reply: *pid_config_fields
  calibration:
    id: 35
    doc: >
      Set the home offsets (raw encoder ticks, after the encoder polarity, at which each joint
      reads zero). mode relative: each joint's home becomes its old home plus the given position,
      so the arm's current pose reads as zero when the host sends the current positions (rejected
      with encoder_fault when a fresh reading of an encoder faults). mode absolute: the home offsets become slots
      0..2 (0..4096; to restore a stored calibration). mode clear: forget the calibration. Relative
      and absolute set calibrated; every mode disables the drives (outputs at stop). store = 1
      also writes the result to flash (magic, version, CRC), which the board loads at power-up;
      the write stalls the board for up to 0.5 s. Replies with the home offsets now in force.
    request:
      - {name: "position[j]", base: 0, stride: 1, unit: tick, min: -4096.0, max: 4096.0, doc: "relative: ticks to add to the home offset; absolute: the home offset, 0..4096"}
      - {name: mode, slot: 3, unit: enum, values: {relative: 0, absolute: 1, clear: 2}}
      - {name: store, slot: 4, unit: bool, min: 0.0, max: 1.0, integer: true, doc: "1 also writes the calibration to flash"}
    reply:
      - {name: "home_offset[j]", base: 0, stride: 1, unit: tick, doc: "raw encoder ticks at which each joint reads zero"}
      - {name: calibrated, slot: 3, unit: bool, doc: "1 when the home offsets are valid"}
      - {name: stored, slot: 4, unit: bool, doc: "1 when flash holds the calibration now in force (written now, or loaded at power-up and unchanged)"}
  gripper:
    id: 34
    doc: >
      Open or close the gripper servo (pulse widths from the robot description). Replies with the
      command only: the board has no jaw sensor.
    request:
      - {name: command, slot: 0, unit: enum, values: {open: 0, close: 1}}
    reply:
      - {name: command, slot: 0, unit: enum}
  error:
    id: 99
    doc: Sent by the device only, in answer to a report it rejected. Nothing was changed.
    reply:
      - {name: offending_id, slot: 0, unit: id, doc: "the ID of the rejected report (0 when shorter than 4 bytes)"}
      - {name: reason, slot: 1, unit: enum, doc: "a reason code below"}
      - {name: field_slot, slot: 2, unit: index, doc: "the offending payload slot, or -1"}

# Joint-indexed flags are written `name[j]` with one entry per joint.
flags:
  watchdog_hold: {bit: 0, doc: "the host was silent longer than watchdog_ms; joints hold their pose until a new setpoint"}
  gravity_compensation: {bit: 1, doc: "the gravity feed-forward is on"}
  drive_saturated: {bit: 2, doc: "a joint's servo command hit its clamp (|u| = 1) this tick"}
  calibrated: {bit: 3, doc: "the home offsets are valid (set by the calibration server, or loaded from flash with a good checksum and version)"}
  enabled: {bit: 4, doc: "the drives follow the controller; clear: every servo output at stop (1.5 ms)"}
  "encoder_fault[0]": {bit: 5, doc: "joint 0's encoder reported a parity error, an alarm or its error flag; its drive is at stop until a good reading and a new setpoint"}
  "encoder_fault[1]": {bit: 6, doc: "as encoder_fault[0], for joint 1"}
  "encoder_fault[2]": {bit: 7, doc: "as encoder_fault[0], for joint 2"}
  "limit_stop[0]": {bit: 8, doc: "joint 0 is measured beyond a joint limit: drive toward it is cut"}
  "limit_stop[1]": {bit: 9, doc: "as limit_stop[0], for joint 1"}
  "limit_stop[2]": {bit: 10, doc: "as limit_stop[0], for joint 2"}
  feedforward_expired: {bit: 11, doc: "the last setpoint's velocity feed-forward outlived feedforward_ttl_ms and no longer acts"}
  iwdg_reset: {bit: 12, doc: "the last reset was by the independent watchdog"}
  "runaway_stop[0]": {bit: 13, doc: "joint 0 moved away from its setpoint while its drive pushed that way for runaway_ms (a reversed motor or encoder?): its drive is at stop until a new setpoint"}
  "runaway_stop[1]": {bit: 14, doc: "as runaway_stop[0], for joint 1"}
  "runaway_stop[2]": {bit: 15, doc: "as runaway_stop[0], for joint 2"}

reasons:
  unknown_server: {code: 1, doc: "no server has this ID"}
  not_finite: {code: 2, doc: "a slot holds NaN or infinity"}
  out_of_limits: {code: 3, doc: "a setpoint lies outside the joint limits"}
  bad_length: {code: 4, doc: "the report is not exactly 64 bytes"}
  out_of_range: {code: 5, doc: "a configuration value lies outside its min..max or is not a whole number"}
  bad_command: {code: 6, doc: "an enum slot holds a value that names nothing"}
  not_calibrated: {code: 7, doc: "enable = 1 while the arm is not calibrated"}
  encoder_fault: {code: 8, doc: "a relative calibration while an encoder reports a fault"}
