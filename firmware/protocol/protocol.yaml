# The arborist wire protocol: the single source of truth for IDs, layouts, units and reason codes.
#
# Compatible with the RBE 3001 course firmware (2018): one 64-byte HID report each way.
# Bytes 0..3 hold the server ID (uint32, little-endian); bytes 4..63 hold fifteen float32 values
# (little-endian), called slots 0..14 below. The device answers every report with exactly one
# report carrying the same ID, or an error report (ID 99) that changes nothing.
#
# Read by: firmware/core/build.rs (generates Rust constants and slot indices) and
# arborist/drivers/codec.py (builds the host codec). Never copy these numbers by hand.
version: 1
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
      - {name: "position[j]", base: 0, stride: 3, unit: tick, doc: "joint angle, encoder ticks from home"}
      - {name: "velocity[j]", base: 1, stride: 3, unit: tick/s, doc: "joint speed, encoder ticks per second"}
      - {name: "torque[j]", base: 2, stride: 3, unit: count, doc: "load-cell reading averaged over load_cell_samples samples, raw ADC counts"}
      - {name: flags, slot: 9, unit: bitfield, doc: "status flags, see flags below"}
      - {name: gripper_opening, slot: 10, unit: fraction, doc: "gripper opening, 0 closed .. 1 open"}
      - {name: uptime, slot: 11, unit: s, doc: "firmware time since reset"}
  setpoint:
    id: 37
    doc: >
      Set the PID position setpoints of all three joints. Each must lie inside the joint limits the
      firmware was configured with. A setpoint clears a watchdog hold. Replies with the joint state.
    request:
      - {name: "position[j]", base: 0, stride: 3, unit: tick, doc: "target joint angle, ticks from home"}
      - {name: "velocity[j]", base: 1, stride: 3, unit: tick/s, doc: "velocity feed-forward, ticks per second"}
    reply: *state_reply
  pid_config:
    id: 65
    doc: >
      Set the PID gains of every joint and the controller options. Gains act on the joint angle in
      rad and produce a motor torque in N·m. Replies with the configuration now in force.
    request: &pid_config_fields
      - {name: "kp[j]", base: 0, stride: 3, unit: N·m/rad, min: 0.0, max: 1000.0}
      - {name: "ki[j]", base: 1, stride: 3, unit: N·m/(rad·s), min: 0.0, max: 1000.0}
      - {name: "kd[j]", base: 2, stride: 3, unit: N·m·s/rad, min: 0.0, max: 100.0}
      - {name: gravity_compensation, slot: 9, unit: bool, min: 0.0, max: 1.0, integer: true, doc: "1 adds the gravity feed-forward"}
      - {name: load_cell_samples, slot: 10, unit: count, min: 1.0, max: 64.0, integer: true, doc: "load-cell samples averaged per status reply"}
      - {name: watchdog_ms, slot: 11, unit: ms, min: 10.0, max: 10000.0, integer: true, doc: "host silence after which the arm is held"}
    reply: *pid_config_fields
  calibration:
    id: 35
    doc: >
      Move the home offsets: each joint's home becomes its old home plus the given position, so the
      arm's current pose reads as zero when the host sends the current positions. Replies with the
      new home offsets (raw encoder ticks at which each joint reads zero).
    request:
      - {name: "position[j]", base: 0, stride: 1, unit: tick, min: -4096.0, max: 4096.0}
    reply:
      - {name: "home_offset[j]", base: 0, stride: 1, unit: tick}
  gripper:
    id: 34
    doc: Open or close the gripper servo. Replies with the command and the jaw's present opening.
    request:
      - {name: command, slot: 0, unit: enum, values: {open: 0, close: 1}}
    reply:
      - {name: command, slot: 0, unit: enum}
      - {name: gripper_opening, slot: 1, unit: fraction}
  error:
    id: 99
    doc: Sent by the device only, in answer to a report it rejected. Nothing was changed.
    reply:
      - {name: offending_id, slot: 0, unit: id, doc: "the ID of the rejected report (0 when shorter than 4 bytes)"}
      - {name: reason, slot: 1, unit: enum, doc: "a reason code below"}
      - {name: field_slot, slot: 2, unit: index, doc: "the offending payload slot, or -1"}

flags:
  watchdog_hold: {bit: 0, doc: "the host was silent longer than watchdog_ms; joints hold their pose until a new setpoint"}
  gravity_compensation: {bit: 1, doc: "the gravity feed-forward is on"}
  torque_saturated: {bit: 2, doc: "a joint's PID output hit its torque limit this tick"}
  gripper_moving: {bit: 3, doc: "the gripper servo is still travelling"}

reasons:
  unknown_server: {code: 1, doc: "no server has this ID"}
  not_finite: {code: 2, doc: "a slot holds NaN or infinity"}
  out_of_limits: {code: 3, doc: "a setpoint lies outside the joint limits"}
  bad_length: {code: 4, doc: "the report is not exactly 64 bytes"}
  out_of_range: {code: 5, doc: "a configuration value lies outside its min..max or is not a whole number"}
  bad_command: {code: 6, doc: "an enum slot holds a value that names nothing"}
