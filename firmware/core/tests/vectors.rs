//! The shared test vectors, `firmware/protocol/vectors.json`: request bytes and the reply a
//! fresh firmware (built-in arm at power-up, seed 0, no steps) must give. The host's codec and
//! the simulator extension are tested against the same file.
//!
//! This test regenerates the vectors from the core and fails if the file differs (stale or
//! edited by hand). Regenerate with:
//!     ARBORIST_UPDATE_VECTORS=1 cargo test -p arborist-firmware-core --test vectors
//!
//! Each vector also states what it is for (`expect`), checked here, so the file is not merely
//! "whatever the code does". Non-finite field values are written as the strings "nan", "inf"
//! and "-inf" (JSON has no literal for them; Python's float() reads them).
//!
//! `faults` lists encoder faults to inject right after power-up, before the setup reports:
//! `[joint, kind, readings]` with kind one of "parity", "alarm_high", "alarm_low",
//! "error_flag", "bus" (the simulator's `Firmware.inject_encoder_fault(joint, kind, readings)`).

#![allow(clippy::needless_range_loop)]

mod common;

use arborist_core::drivers::encoder::EncoderFault;
use arborist_core::spec::{
    self, calibration, error, gripper, pid_config, reasons, setpoint, status, FieldSpec,
};
use arborist_core::{Report, RobotParams};
use serde_json::{json, Map, Value};

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../protocol/vectors.json");

/// What a vector demonstrates: checked against the reply the core gives.
enum Expect {
    /// A reply with the request's ID.
    Ok,
    /// The reply repeats the request's slots exactly.
    Echo,
    /// An error reply with this reason and field slot (-1 for none).
    Error(u8, i32),
    /// A reply whose slot holds this value.
    Slot(usize, f32),
}

struct Vector {
    name: &'static str,
    doc: &'static str,
    faults: Vec<(usize, &'static str, u32)>,
    setup: Vec<Vec<u8>>,
    request: Vec<u8>,
    expect: Vec<Expect>,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn number(x: f32) -> Value {
    if x.is_nan() {
        json!("nan")
    } else if x.is_infinite() {
        json!(if x > 0.0 { "inf" } else { "-inf" })
    } else {
        json!(f64::from(x))
    }
}

/// Named fields of a report, joint fields expanded as `name[0]`.
fn fields(bytes: &[u8], table: &[FieldSpec]) -> Value {
    let mut out = Map::new();
    if let Ok(report) = Report::decode(bytes) {
        for field in table {
            for (j, &slot) in field.slots.iter().enumerate() {
                let name = match field.name.strip_suffix("[j]") {
                    Some(base) => format!("{base}[{j}]"),
                    None => field.name.to_string(),
                };
                out.insert(name, number(report.slots[slot]));
            }
        }
    }
    Value::Object(out)
}

fn tables(id: u32) -> (&'static [FieldSpec], &'static [FieldSpec]) {
    match id {
        status::ID => (status::request::FIELDS, status::reply::FIELDS),
        setpoint::ID => (setpoint::request::FIELDS, setpoint::reply::FIELDS),
        pid_config::ID => (pid_config::request::FIELDS, pid_config::reply::FIELDS),
        calibration::ID => (calibration::request::FIELDS, calibration::reply::FIELDS),
        gripper::ID => (gripper::request::FIELDS, gripper::reply::FIELDS),
        _ => (&[], &[]),
    }
}

fn report(id: u32, slots: &[(usize, f32)]) -> Vec<u8> {
    common::report(id, slots)
}

fn setpoint_ticks(p: [f32; 3], v: [f32; 3]) -> Vec<u8> {
    let r = setpoint::request::POSITION;
    let s = setpoint::request::VELOCITY;
    report(
        setpoint::ID,
        &[
            (r[0], p[0]),
            (r[1], p[1]),
            (r[2], p[2]),
            (s[0], v[0]),
            (s[1], v[1]),
            (s[2], v[2]),
        ],
    )
}

/// A complete, valid pid_config report; `with` overrides slots.
fn config(with: &[(usize, f32)]) -> Vec<u8> {
    use pid_config::request as r;
    let mut slots = Vec::new();
    for j in 0..3 {
        slots.extend([
            (r::KP[j], 5.0 + j as f32),
            (r::KI[j], 2.0),
            (r::KD[j], 0.25),
        ]);
    }
    slots.extend([
        (r::GRAVITY_COMPENSATION, 1.0),
        (r::LOAD_CELL_SAMPLES, 8.0),
        (r::WATCHDOG_MS, 250.0),
        (r::FEEDFORWARD_TTL_MS, 150.0),
        (r::PAYLOAD_KG, 0.25),
        (r::POLARITY_MASK, 0.0),
    ]);
    slots.extend_from_slice(with);
    report(pid_config::ID, &slots)
}

fn calibrate(mode: f32, store: f32, positions: [f32; 3]) -> Vec<u8> {
    use calibration::request as r;
    report(
        calibration::ID,
        &[
            (r::MODE, mode),
            (r::STORE, store),
            (r::POSITION[0], positions[0]),
            (r::POSITION[1], positions[1]),
            (r::POSITION[2], positions[2]),
        ],
    )
}

fn enabled(p: [f32; 3], v: [f32; 3]) -> Vec<u8> {
    let mut bytes = setpoint_ticks(p, v);
    let mut r = Report::decode(&bytes).unwrap();
    r.slots[setpoint::request::ENABLE] = 1.0;
    bytes.copy_from_slice(&r.encode());
    bytes
}

fn vectors() -> Vec<Vector> {
    use calibration::request::{
        MODE_ABSOLUTE as ABSOLUTE, MODE_CLEAR as CLEAR, MODE_RELATIVE as RELATIVE,
    };
    use spec::flags;
    let params = RobotParams::BUILT_IN;
    let tick = params.rad_per_tick();
    let upper2 = (params.joints[2].upper_rad / tick).ceil() + 100.0;
    let lower0 = (params.joints[0].lower_rad / tick).floor() - 1.0;
    let max_speed1 = (params.joints[1].max_velocity_rad_s / tick).ceil() + 1.0;
    let sp = setpoint::request::POSITION;
    let sv = setpoint::request::VELOCITY;
    let cal = calibration::request::POSITION;
    let cr = calibration::reply::HOME_OFFSET;
    // The power-up pose read as positions: sending them makes it read zero.
    let here = common::POWER_UP_RAW.map(|t| {
        let t = f32::from(t);
        if t >= 2048.0 {
            t - 4096.0
        } else {
            t
        }
    });
    let grav = flags::GRAVITY_COMPENSATION as f32;
    let calibrated = (flags::GRAVITY_COMPENSATION | flags::CALIBRATED) as f32;
    let running = (flags::GRAVITY_COMPENSATION | flags::CALIBRATED | flags::ENABLED) as f32;
    let mut long = report(status::ID, &[]);
    long.push(0);
    let v = |name, doc, setup, request, expect| Vector {
        name,
        doc,
        faults: vec![],
        setup,
        request,
        expect,
    };
    vec![
        v("status_power_up",
          "Status at power-up: the simulated arm at its calibration pose reads its magnets' raw angles (uncalibrated), load cells at rest, gravity compensation on, not calibrated, not enabled, gripper command open, uptime 0, drives 0",
          vec![], report(status::ID, &[]),
          vec![Expect::Ok, Expect::Slot(status::reply::POSITION[1], here[1]), Expect::Slot(status::reply::FLAGS, grav),
               Expect::Slot(status::reply::GRIPPER_COMMAND, 1.0), Expect::Slot(status::reply::DRIVE[1], 0.0)]),
        v("setpoint_disabled_in_limits",
          "A setpoint inside the limits with enable = 0 is taken while uncalibrated; the reply is the joint state, the drives stay disabled",
          vec![], setpoint_ticks([100.0, 600.0, -200.0], [10.0, 0.0, -5.0]),
          vec![Expect::Ok, Expect::Slot(setpoint::reply::FLAGS, grav)]),
        v("error_not_calibrated_enable",
          "enable = 1 before any calibration is refused: the outputs stay at stop",
          vec![], enabled([0.0; 3], [0.0; 3]),
          vec![Expect::Error(reasons::NOT_CALIBRATED, setpoint::request::ENABLE as i32)]),
        v("setpoint_enabled_after_calibration",
          "After a relative calibration at the power-up pose, an enabled setpoint is taken: flags calibrated and enabled, the pose reads zero",
          vec![calibrate(RELATIVE, 0.0, here)], enabled([0.0, 100.0, 0.0], [0.0, 50.0, 0.0]),
          vec![Expect::Ok, Expect::Slot(setpoint::reply::FLAGS, running), Expect::Slot(setpoint::reply::POSITION[2], 0.0)]),
        v("setpoint_disable_after_enable",
          "enable = 0 after an enabled setpoint: calibrated, no longer enabled",
          vec![calibrate(RELATIVE, 0.0, here), enabled([0.0; 3], [0.0; 3])], setpoint_ticks([0.0; 3], [0.0; 3]),
          vec![Expect::Slot(setpoint::reply::FLAGS, calibrated)]),
        v("pid_config_round_trip",
          "The pid_config reply is the configuration now in force: here exactly the request (servo-command gains, feed-forward TTL 150 ms, payload 0.25 kg)",
          vec![], config(&[]),
          vec![Expect::Echo]),
        v("pid_config_polarity_mask",
          "polarity_mask 9: motor 0 and encoder 0 reversed; echoed",
          vec![], config(&[(pid_config::request::POLARITY_MASK, 9.0)]),
          vec![Expect::Echo]),
        v("pid_config_gravity_off_then_status",
          "After gravity compensation is switched off, the status flags no longer carry its bit",
          vec![config(&[(pid_config::request::GRAVITY_COMPENSATION, 0.0)])], report(status::ID, &[]),
          vec![Expect::Slot(status::reply::FLAGS, 0.0)]),
        v("rejected_config_changes_nothing",
          "A pid_config rejected for one bad slot (kd[1] above max) changed nothing: gravity compensation is still on",
          vec![config(&[(pid_config::request::GRAVITY_COMPENSATION, 0.0), (pid_config::request::KD[1], 150.0)])],
          report(status::ID, &[]),
          vec![Expect::Slot(status::reply::FLAGS, grav)]),
        v("calibration_relative_moves_home",
          "Relative calibration adds the positions to the home offsets (raw ticks, wrapped into 0..4096) and sets calibrated; not stored",
          vec![], calibrate(RELATIVE, 0.0, [10.0, -20.0, 30.0]),
          vec![Expect::Slot(cr[1], 4076.0), Expect::Slot(calibration::reply::CALIBRATED, 1.0), Expect::Slot(calibration::reply::STORED, 0.0)]),
        v("status_after_calibration",
          "Sending the current positions to calibration makes the current pose read zero",
          vec![calibrate(RELATIVE, 0.0, here)], report(status::ID, &[]),
          vec![Expect::Slot(status::reply::POSITION[0], 0.0), Expect::Slot(status::reply::POSITION[2], 0.0), Expect::Slot(status::reply::FLAGS, calibrated)]),
        v("calibration_absolute_store",
          "Absolute calibration sets the raw home offsets directly and, with store = 1, writes them to flash",
          vec![], calibrate(ABSOLUTE, 1.0, [100.0, 2000.0, 4095.0]),
          vec![Expect::Slot(cr[2], 4095.0), Expect::Slot(calibration::reply::CALIBRATED, 1.0), Expect::Slot(calibration::reply::STORED, 1.0)]),
        v("calibration_clear",
          "mode clear forgets the calibration: offsets 0, not calibrated",
          vec![calibrate(ABSOLUTE, 0.0, [100.0, 2000.0, 4095.0])], calibrate(CLEAR, 0.0, [0.0; 3]),
          vec![Expect::Slot(cr[0], 0.0), Expect::Slot(calibration::reply::CALIBRATED, 0.0)]),
        v("gripper_close",
          "Close the gripper: the reply is the command only (the board has no jaw sensor)",
          vec![], report(gripper::ID, &[(gripper::request::COMMAND, gripper::request::COMMAND_CLOSE)]),
          vec![Expect::Slot(gripper::reply::COMMAND, 1.0), Expect::Slot(1, 0.0)]),
        v("gripper_open",
          "Open the gripper",
          vec![], report(gripper::ID, &[(gripper::request::COMMAND, gripper::request::COMMAND_OPEN)]),
          vec![Expect::Slot(gripper::reply::COMMAND, 0.0)]),
        v("status_after_gripper_close",
          "The status reports the gripper's last command (0 closed), not a measured opening",
          vec![report(gripper::ID, &[(gripper::request::COMMAND, gripper::request::COMMAND_CLOSE)])], report(status::ID, &[]),
          vec![Expect::Slot(status::reply::GRIPPER_COMMAND, 0.0)]),
        v("error_unknown_server", "ID 7 names no server", vec![], report(7, &[]),
          vec![Expect::Error(reasons::UNKNOWN_SERVER, -1)]),
        v("error_not_finite_nan_setpoint", "NaN in position[1] of a setpoint", vec![],
          setpoint_ticks([0.0, f32::NAN, 0.0], [0.0; 3]),
          vec![Expect::Error(reasons::NOT_FINITE, sp[1] as i32)]),
        v("error_not_finite_inf_pid_config", "Infinity in kp[2] of a pid_config", vec![],
          config(&[(pid_config::request::KP[2], f32::INFINITY)]),
          vec![Expect::Error(reasons::NOT_FINITE, pid_config::request::KP[2] as i32)]),
        v("error_out_of_limits_above", "position[2] of a setpoint 100 ticks above the elbow's upper limit", vec![],
          setpoint_ticks([0.0, 512.0, upper2], [0.0; 3]),
          vec![Expect::Error(reasons::OUT_OF_LIMITS, sp[2] as i32)]),
        v("error_out_of_limits_below", "position[0] of a setpoint one tick below the base's lower limit", vec![],
          setpoint_ticks([lower0, 512.0, 0.0], [0.0; 3]),
          vec![Expect::Error(reasons::OUT_OF_LIMITS, sp[0] as i32)]),
        v("error_out_of_range_feedforward_spec", "velocity[0] feed-forward of 5000 ticks/s is outside the spec's min..max", vec![],
          setpoint_ticks([0.0; 3], [5000.0, 0.0, 0.0]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, sv[0] as i32)]),
        v("error_out_of_range_feedforward_joint", "velocity[1] feed-forward one tick/s above the shoulder's max_velocity_rad_s", vec![],
          setpoint_ticks([0.0; 3], [0.0, -max_speed1, 0.0]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, sv[1] as i32)]),
        v("error_out_of_range_enable", "enable = 2 is not a bool", vec![],
          report(setpoint::ID, &[(setpoint::request::ENABLE, 2.0)]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, setpoint::request::ENABLE as i32)]),
        v("error_out_of_range_gain", "kd[1] = 150 is above its max of 100", vec![],
          config(&[(pid_config::request::KD[1], 150.0)]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::KD[1] as i32)]),
        v("error_out_of_range_not_whole", "load_cell_samples = 2.5 is not a whole number", vec![],
          config(&[(pid_config::request::LOAD_CELL_SAMPLES, 2.5)]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::LOAD_CELL_SAMPLES as i32)]),
        v("error_out_of_range_watchdog", "watchdog_ms = 5 is below its min of 10", vec![],
          config(&[(pid_config::request::WATCHDOG_MS, 5.0)]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::WATCHDOG_MS as i32)]),
        v("error_out_of_range_feedforward_ttl", "feedforward_ttl_ms = 5 is below its min of 10", vec![],
          config(&[(pid_config::request::FEEDFORWARD_TTL_MS, 5.0)]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::FEEDFORWARD_TTL_MS as i32)]),
        v("error_out_of_range_payload", "payload_kg = 2 is above its max of 1.5", vec![],
          config(&[(pid_config::request::PAYLOAD_KG, 2.0)]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::PAYLOAD_KG as i32)]),
        v("error_out_of_range_polarity_mask", "polarity_mask = 64 sets a bit no joint has", vec![],
          config(&[(pid_config::request::POLARITY_MASK, 64.0)]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::POLARITY_MASK as i32)]),
        v("error_out_of_range_calibration", "A relative calibration shift of 5000 ticks is more than a revolution", vec![],
          report(calibration::ID, &[(cal[0], 5000.0)]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, cal[0] as i32)]),
        v("error_out_of_range_calibration_absolute", "An absolute home offset of 4096 ticks is not inside a revolution (0..4096)", vec![],
          calibrate(ABSOLUTE, 0.0, [0.0, 4096.0, 0.0]),
          vec![Expect::Error(reasons::OUT_OF_RANGE, cal[1] as i32)]),
        v("error_bad_command_gripper", "Gripper command 2 names nothing", vec![],
          report(gripper::ID, &[(gripper::request::COMMAND, 2.0)]),
          vec![Expect::Error(reasons::BAD_COMMAND, gripper::request::COMMAND as i32)]),
        v("error_bad_command_calibration_mode", "Calibration mode 3 names nothing", vec![],
          calibrate(3.0, 0.0, [0.0; 3]),
          vec![Expect::Error(reasons::BAD_COMMAND, calibration::request::MODE as i32)]),
        v("error_bad_length_short", "A 10-byte report: the ID is still named", vec![],
          report(status::ID, &[])[..10].to_vec(),
          vec![Expect::Error(reasons::BAD_LENGTH, -1), Expect::Slot(error::reply::OFFENDING_ID, 36.0)]),
        v("error_bad_length_long", "A 65-byte report", vec![], long,
          vec![Expect::Error(reasons::BAD_LENGTH, -1)]),
        v("error_bad_length_empty", "An empty report: no ID to name, so offending_id is 0", vec![], vec![],
          vec![Expect::Error(reasons::BAD_LENGTH, -1), Expect::Slot(error::reply::OFFENDING_ID, 0.0)]),
        Vector {
            name: "error_encoder_fault_calibration",
            doc: "A relative calibration while joint 1's encoder sends a parity error (injected for one reading) is refused: it reads the encoders afresh and never homes on a bad reading",
            faults: vec![(1, "parity", 1)],
            setup: vec![],
            request: calibrate(RELATIVE, 0.0, here),
            expect: vec![Expect::Error(reasons::ENCODER_FAULT, cal[1] as i32)],
        },
    ]
}

/// A fresh firmware with the vector's encoder faults injected.
fn fresh(v_faults: &[(usize, &str, u32)]) -> common::Fw {
    let mut fw = common::firmware();
    for &(joint, kind, readings) in v_faults {
        let kind = match kind {
            "parity" => EncoderFault::Parity,
            "alarm_high" => EncoderFault::AlarmHigh,
            "alarm_low" => EncoderFault::AlarmLow,
            "error_flag" => EncoderFault::ErrorFlag,
            "bus" => EncoderFault::Bus,
            other => panic!("unknown fault kind {other}"),
        };
        fw.hardware_mut().chips[joint].fault = Some((kind, readings));
    }
    fw
}

fn check(v: &Vector, reply: &[u8]) {
    let r = Report::decode(reply).unwrap();
    let sent = Report::decode(&v.request).ok();
    for e in &v.expect {
        match *e {
            Expect::Ok => assert_eq!(Some(r.id), sent.map(|s| s.id), "{}: reply ID", v.name),
            Expect::Echo => assert_eq!(reply, v.request.as_slice(), "{}: echo", v.name),
            Expect::Error(reason, slot) => {
                assert_eq!(r.id, error::ID, "{}: error reply", v.name);
                assert_eq!(
                    r.slots[error::reply::REASON],
                    f32::from(reason),
                    "{}: reason",
                    v.name
                );
                assert_eq!(
                    r.slots[error::reply::FIELD_SLOT],
                    slot as f32,
                    "{}: slot",
                    v.name
                );
            }
            Expect::Slot(slot, value) => {
                assert_eq!(r.slots[slot], value, "{}: slot {slot}", v.name)
            }
        }
    }
}

fn generate() -> String {
    let mut out = Vec::new();
    for v in vectors() {
        let mut fw = fresh(&v.faults);
        for s in &v.setup {
            fw.handle(s);
        }
        let reply = fw.handle(&v.request);
        check(&v, &reply);
        let id = Report::decode(&v.request).map(|r| r.id).unwrap_or(0);
        let (request_table, reply_table) = tables(id);
        let reply_table = if Report::decode(&reply).map(|r| r.id) == Ok(error::ID) {
            error::reply::FIELDS
        } else {
            reply_table
        };
        out.push(json!({
            "name": v.name,
            "doc": v.doc,
            "faults": v.faults.iter().map(|(j, k, n)| json!([j, k, n])).collect::<Vec<_>>(),
            "setup": v.setup.iter().map(|s| hex(s)).collect::<Vec<_>>(),
            "request": hex(&v.request),
            "reply": hex(&reply),
            "request_fields": fields(&v.request, request_table),
            "reply_fields": fields(&reply, reply_table),
        }));
    }
    serde_json::to_string_pretty(&Value::Array(out)).unwrap() + "\n"
}

#[test]
fn vectors_file_is_current() {
    let fresh = generate();
    if std::env::var_os("ARBORIST_UPDATE_VECTORS").is_some() {
        std::fs::write(PATH, &fresh).unwrap();
        return;
    }
    let on_disk = std::fs::read_to_string(PATH).unwrap_or_default();
    assert!(
        on_disk == fresh,
        "{PATH} is stale or was edited: regenerate it with \
         ARBORIST_UPDATE_VECTORS=1 cargo test -p arborist-firmware-core --test vectors"
    );
}

#[test]
fn every_vector_replays_on_a_fresh_core() {
    let text = std::fs::read_to_string(PATH).expect("vectors.json exists");
    let list: Vec<Value> = serde_json::from_str(&text).unwrap();
    assert!(list.len() >= 20);
    let unhex = |s: &str| hex::decode(s).unwrap();
    for v in list {
        let faults: Vec<(usize, String, u32)> = v["faults"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                (
                    f[0].as_u64().unwrap() as usize,
                    f[1].as_str().unwrap().to_string(),
                    f[2].as_u64().unwrap() as u32,
                )
            })
            .collect();
        let faults: Vec<(usize, &str, u32)> = faults
            .iter()
            .map(|(j, k, n)| (*j, k.as_str(), *n))
            .collect();
        let mut fw = fresh(&faults);
        for s in v["setup"].as_array().unwrap() {
            fw.handle(&unhex(s.as_str().unwrap()));
        }
        let reply = fw.handle(&unhex(v["request"].as_str().unwrap()));
        assert_eq!(
            hex(&reply),
            v["reply"].as_str().unwrap(),
            "vector {}",
            v["name"]
        );
    }
}

#[test]
fn every_reason_code_has_a_vector() {
    let names: Vec<&str> = vectors().iter().map(|v| v.name).collect();
    for reason in [
        "unknown_server",
        "not_finite",
        "out_of_limits",
        "bad_length",
        "out_of_range",
        "bad_command",
        "not_calibrated",
        "encoder_fault",
    ] {
        assert!(
            names
                .iter()
                .any(|n| n.starts_with(&format!("error_{reason}"))),
            "{reason}"
        );
    }
}
