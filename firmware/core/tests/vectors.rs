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

#![allow(clippy::needless_range_loop)]

mod common;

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
            (r::KP[j], 50.0 + 5.0 * j as f32),
            (r::KI[j], 80.0),
            (r::KD[j], 2.5),
        ]);
    }
    slots.extend([
        (r::GRAVITY_COMPENSATION, 1.0),
        (r::LOAD_CELL_SAMPLES, 8.0),
        (r::WATCHDOG_MS, 250.0),
    ]);
    slots.extend_from_slice(with);
    report(pid_config::ID, &slots)
}

fn vectors() -> Vec<Vector> {
    let params = RobotParams::BUILT_IN;
    let tick = params.rad_per_tick();
    let upper2 = (params.joints[2].upper_rad / tick).ceil() + 100.0;
    let lower0 = (params.joints[0].lower_rad / tick).floor() - 1.0;
    let sp = setpoint::request::POSITION;
    let cal = calibration::request::POSITION;
    let mut long = report(status::ID, &[]);
    long.push(0);
    vec![
        Vector {
            name: "status_power_up",
            doc: "Status at power-up: home pose (0, 45, 0 deg) in ticks, unloaded load cells, gravity compensation on, gripper open, uptime 0",
            setup: vec![],
            request: report(status::ID, &[]),
            expect: vec![Expect::Ok, Expect::Slot(status::reply::POSITION[1], 512.0)],
        },
        Vector {
            name: "setpoint_in_limits",
            doc: "A setpoint inside the limits is taken; the reply is the joint state (the arm has not moved yet)",
            setup: vec![],
            request: setpoint_ticks([100.0, 600.0, -200.0], [10.0, 0.0, -5.0]),
            expect: vec![Expect::Ok, Expect::Slot(setpoint::reply::POSITION[1], 512.0)],
        },
        Vector {
            name: "pid_config_round_trip",
            doc: "The pid_config reply is the configuration now in force: here exactly the request",
            setup: vec![],
            request: config(&[]),
            expect: vec![Expect::Echo],
        },
        Vector {
            name: "pid_config_gravity_off_then_status",
            doc: "After gravity compensation is switched off, the status flags no longer carry its bit",
            setup: vec![config(&[(pid_config::request::GRAVITY_COMPENSATION, 0.0)])],
            request: report(status::ID, &[]),
            expect: vec![Expect::Slot(status::reply::FLAGS, 0.0)],
        },
        Vector {
            name: "rejected_config_changes_nothing",
            doc: "A pid_config rejected for one bad slot (kd[1] above max) changed nothing: gravity compensation is still on",
            setup: vec![config(&[
                (pid_config::request::GRAVITY_COMPENSATION, 0.0),
                (pid_config::request::KD[1], 150.0),
            ])],
            request: report(status::ID, &[]),
            expect: vec![Expect::Slot(status::reply::FLAGS, spec::flags::GRAVITY_COMPENSATION as f32)],
        },
        Vector {
            name: "calibration_moves_home",
            doc: "Calibration adds the positions to the home offsets (raw ticks, wrapped into 0..4096)",
            setup: vec![],
            request: report(calibration::ID, &[(cal[0], 10.0), (cal[1], -20.0), (cal[2], 30.0)]),
            expect: vec![Expect::Slot(calibration::reply::HOME_OFFSET[1], 4076.0)],
        },
        Vector {
            name: "status_after_calibration",
            doc: "Sending the current positions to calibration makes the current pose read zero",
            setup: vec![report(calibration::ID, &[(cal[0], 10.0), (cal[1], 512.0)])],
            request: report(status::ID, &[]),
            expect: vec![Expect::Slot(status::reply::POSITION[0], -10.0), Expect::Slot(status::reply::POSITION[1], 0.0)],
        },
        Vector {
            name: "gripper_close",
            doc: "Close the gripper: the reply repeats the command and the jaw's present opening (still open)",
            setup: vec![],
            request: report(gripper::ID, &[(gripper::request::COMMAND, gripper::request::COMMAND_CLOSE)]),
            expect: vec![Expect::Slot(gripper::reply::COMMAND, 1.0), Expect::Slot(gripper::reply::GRIPPER_OPENING, 1.0)],
        },
        Vector {
            name: "gripper_open",
            doc: "Open the gripper",
            setup: vec![],
            request: report(gripper::ID, &[(gripper::request::COMMAND, gripper::request::COMMAND_OPEN)]),
            expect: vec![Expect::Slot(gripper::reply::COMMAND, 0.0)],
        },
        Vector {
            name: "error_unknown_server",
            doc: "ID 7 names no server",
            setup: vec![],
            request: report(7, &[]),
            expect: vec![Expect::Error(reasons::UNKNOWN_SERVER, -1)],
        },
        Vector {
            name: "error_not_finite_nan_setpoint",
            doc: "NaN in position[1] of a setpoint",
            setup: vec![],
            request: setpoint_ticks([0.0, f32::NAN, 0.0], [0.0; 3]),
            expect: vec![Expect::Error(reasons::NOT_FINITE, sp[1] as i32)],
        },
        Vector {
            name: "error_not_finite_inf_pid_config",
            doc: "Infinity in kp[2] of a pid_config",
            setup: vec![],
            request: config(&[(pid_config::request::KP[2], f32::INFINITY)]),
            expect: vec![Expect::Error(reasons::NOT_FINITE, pid_config::request::KP[2] as i32)],
        },
        Vector {
            name: "error_out_of_limits_above",
            doc: "position[2] of a setpoint 100 ticks above the elbow's upper limit",
            setup: vec![],
            request: setpoint_ticks([0.0, 512.0, upper2], [0.0; 3]),
            expect: vec![Expect::Error(reasons::OUT_OF_LIMITS, sp[2] as i32)],
        },
        Vector {
            name: "error_out_of_limits_below",
            doc: "position[0] of a setpoint one tick below the base's lower limit",
            setup: vec![],
            request: setpoint_ticks([lower0, 512.0, 0.0], [0.0; 3]),
            expect: vec![Expect::Error(reasons::OUT_OF_LIMITS, sp[0] as i32)],
        },
        Vector {
            name: "error_out_of_range_gain",
            doc: "kd[1] = 150 is above its max of 100",
            setup: vec![],
            request: config(&[(pid_config::request::KD[1], 150.0)]),
            expect: vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::KD[1] as i32)],
        },
        Vector {
            name: "error_out_of_range_not_whole",
            doc: "load_cell_samples = 2.5 is not a whole number",
            setup: vec![],
            request: config(&[(pid_config::request::LOAD_CELL_SAMPLES, 2.5)]),
            expect: vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::LOAD_CELL_SAMPLES as i32)],
        },
        Vector {
            name: "error_out_of_range_watchdog",
            doc: "watchdog_ms = 5 is below its min of 10",
            setup: vec![],
            request: config(&[(pid_config::request::WATCHDOG_MS, 5.0)]),
            expect: vec![Expect::Error(reasons::OUT_OF_RANGE, pid_config::request::WATCHDOG_MS as i32)],
        },
        Vector {
            name: "error_out_of_range_calibration",
            doc: "A calibration shift of 5000 ticks is more than a revolution",
            setup: vec![],
            request: report(calibration::ID, &[(cal[0], 5000.0)]),
            expect: vec![Expect::Error(reasons::OUT_OF_RANGE, cal[0] as i32)],
        },
        Vector {
            name: "error_bad_command_gripper",
            doc: "Gripper command 2 names nothing",
            setup: vec![],
            request: report(gripper::ID, &[(gripper::request::COMMAND, 2.0)]),
            expect: vec![Expect::Error(reasons::BAD_COMMAND, gripper::request::COMMAND as i32)],
        },
        Vector {
            name: "error_bad_length_short",
            doc: "A 10-byte report: the ID is still named",
            setup: vec![],
            request: report(status::ID, &[])[..10].to_vec(),
            expect: vec![Expect::Error(reasons::BAD_LENGTH, -1), Expect::Slot(error::reply::OFFENDING_ID, 36.0)],
        },
        Vector {
            name: "error_bad_length_long",
            doc: "A 65-byte report",
            setup: vec![],
            request: long,
            expect: vec![Expect::Error(reasons::BAD_LENGTH, -1)],
        },
        Vector {
            name: "error_bad_length_empty",
            doc: "An empty report: no ID to name, so offending_id is 0",
            setup: vec![],
            request: vec![],
            expect: vec![Expect::Error(reasons::BAD_LENGTH, -1), Expect::Slot(error::reply::OFFENDING_ID, 0.0)],
        },
    ]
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
        let mut fw = common::firmware();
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
        let mut fw = common::firmware();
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
    ] {
        assert!(
            names
                .iter()
                .any(|n| n.starts_with(&format!("error_{reason}"))),
            "{reason}"
        );
    }
}
