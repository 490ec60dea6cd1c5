//! Generates the protocol constants from `firmware/protocol/protocol.yaml` and the build-time
//! robot defaults from `arborist/data/rbe3001.yaml`, so that no number is copied by hand.
//!
//! Output (in OUT_DIR): `protocol.rs` (IDs, reason codes, flag bits, slot indices, field limits)
//! and `robot_defaults.rs` (a `RobotParams` constant). A malformed spec stops the build with a
//! message naming the file and the field.

use arborist_description::{Description, JOINTS};
use serde_yaml::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const SPEC: &str = "../protocol/protocol.yaml";
const ROBOT: &str = "../../arborist/data/rbe3001.yaml";

fn main() {
    let dir = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    let spec_path = dir.join(SPEC);
    let robot_path = dir.join(ROBOT);
    println!("cargo:rerun-if-changed={}", spec_path.display());
    println!("cargo:rerun-if-changed={}", robot_path.display());
    println!("cargo:rerun-if-changed=build.rs");

    let protocol = generate_protocol(&spec_path).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(out.join("protocol.rs"), protocol).expect("write protocol.rs");
    let robot = Description::from_path(&robot_path).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(out.join("robot_defaults.rs"), generate_robot(&robot))
        .expect("write robot_defaults.rs");
}

struct Spec<'a> {
    file: &'a str,
}

impl Spec<'_> {
    fn err(&self, field: &str, message: &str) -> String {
        format!("{}: {field}: {message}", self.file)
    }

    fn get<'v>(&self, map: &'v Value, field: &str, key: &str) -> Result<&'v Value, String> {
        map.get(key)
            .ok_or_else(|| self.err(field, &format!("missing '{key}'")))
    }

    fn uint(&self, map: &Value, field: &str, key: &str) -> Result<u64, String> {
        self.get(map, field, key)?
            .as_u64()
            .ok_or_else(|| self.err(&format!("{field}.{key}"), "expected a whole number >= 0"))
    }

    fn float(&self, map: &Value, field: &str, key: &str) -> Result<Option<f64>, String> {
        match map.get(key) {
            None => Ok(None),
            Some(v) => v
                .as_f64()
                .filter(|x| x.is_finite())
                .map(Some)
                .ok_or_else(|| self.err(&format!("{field}.{key}"), "expected a finite number")),
        }
    }
}

fn ident(name: &str) -> String {
    name.trim_end_matches("[j]").to_ascii_uppercase()
}

/// `name[k]` as (`name`, Some(k)) (None for a non-number k); other names give None.
fn joint_name(name: &str) -> Option<(&str, Option<usize>)> {
    let (stem, rest) = name.split_once('[')?;
    let index = rest.strip_suffix(']')?;
    Some((stem, index.parse().ok()))
}

fn f32_literal(x: f64) -> String {
    let x = x as f32;
    if x == f32::INFINITY {
        "f32::INFINITY".into()
    } else if x == f32::NEG_INFINITY {
        "f32::NEG_INFINITY".into()
    } else {
        format!("{x:?}_f32")
    }
}

/// One direction (request or reply) of one server.
fn generate_fields(
    spec: &Spec,
    fields: &Value,
    field: &str,
    slots: usize,
) -> Result<String, String> {
    let mut code = String::new();
    let mut table = String::new();
    let mut used = vec![false; slots];
    let list = match fields {
        Value::Null => return Ok("pub const FIELDS: &[FieldSpec] = &[];\n".into()),
        Value::Sequence(list) => list,
        _ => return Err(spec.err(field, "expected a list of fields")),
    };
    for (k, f) in list.iter().enumerate() {
        let at = format!("{field}[{k}]");
        let name = spec
            .get(f, &at, "name")?
            .as_str()
            .ok_or_else(|| spec.err(&at, "name must be text"))?;
        let id = ident(name);
        let indices: Vec<u64> = if name.ends_with("[j]") {
            let base = spec.uint(f, &at, "base")?;
            let stride = spec.uint(f, &at, "stride")?;
            (0..JOINTS as u64).map(|j| base + stride * j).collect()
        } else {
            vec![spec.uint(f, &at, "slot")?]
        };
        for &i in &indices {
            let i = i as usize;
            if i >= slots {
                return Err(spec.err(&at, &format!("slot {i} is outside 0..{slots}")));
            }
            if used[i] {
                return Err(spec.err(&at, &format!("slot {i} is used twice")));
            }
            used[i] = true;
        }
        let list_text = indices
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        if name.ends_with("[j]") {
            writeln!(code, "pub const {id}: [usize; {JOINTS}] = [{list_text}];").unwrap();
        } else {
            writeln!(code, "pub const {id}: usize = {list_text};").unwrap();
        }
        let min = spec.float(f, &at, "min")?.unwrap_or(f64::NEG_INFINITY);
        let max = spec.float(f, &at, "max")?.unwrap_or(f64::INFINITY);
        if min > max {
            return Err(spec.err(&at, "min is above max"));
        }
        let integer = match f.get("integer") {
            None => false,
            Some(v) => v
                .as_bool()
                .ok_or_else(|| spec.err(&at, "integer must be true or false"))?,
        };
        let mut values = Vec::new();
        if let Some(map) = f.get("values") {
            let map = map
                .as_mapping()
                .ok_or_else(|| spec.err(&at, "values must be a mapping"))?;
            for (key, value) in map {
                let key = key
                    .as_str()
                    .ok_or_else(|| spec.err(&at, "value names must be text"))?;
                let value = value
                    .as_f64()
                    .ok_or_else(|| spec.err(&format!("{at}.values.{key}"), "expected a number"))?;
                writeln!(
                    code,
                    "pub const {id}_{}: f32 = {};",
                    key.to_ascii_uppercase(),
                    f32_literal(value)
                )
                .unwrap();
                values.push(f32_literal(value));
            }
        }
        if min.is_finite() {
            writeln!(code, "pub const {id}_MIN: f32 = {};", f32_literal(min)).unwrap();
        }
        if max.is_finite() {
            writeln!(code, "pub const {id}_MAX: f32 = {};", f32_literal(max)).unwrap();
        }
        writeln!(
            table,
            "    FieldSpec {{ name: {name:?}, slots: &[{list_text}], min: {}, max: {}, \
             integer: {integer}, values: &[{}] }},",
            f32_literal(min),
            f32_literal(max),
            values.join(", ")
        )
        .unwrap();
    }
    writeln!(code, "pub const FIELDS: &[FieldSpec] = &[\n{table}];").unwrap();
    Ok(code)
}

fn generate_protocol(path: &Path) -> Result<String, String> {
    let file = path.display().to_string();
    let spec = Spec { file: &file };
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: {e}"))?;
    let root: Value = serde_yaml::from_str(&text).map_err(|e| format!("{file}: {e}"))?;
    let mut code = String::from("// Generated by core/build.rs from protocol.yaml. Do not edit.\n");
    let report_bytes = spec.uint(&root, "", "report_bytes")?;
    let id_bytes = spec.uint(&root, "", "id_bytes")?;
    let slots = spec.uint(&root, "", "slots")?;
    if id_bytes != 4 || report_bytes != id_bytes + 4 * slots {
        return Err(spec.err(
            "report_bytes",
            "expected a 4-byte ID and 4-byte float slots",
        ));
    }
    if root.get("byte_order").and_then(Value::as_str) != Some("little") {
        return Err(spec.err("byte_order", "only 'little' is supported"));
    }
    let usb = spec.get(&root, "", "usb")?;
    writeln!(
        code,
        "pub const VERSION: u32 = {};",
        spec.uint(&root, "", "version")?
    )
    .unwrap();
    writeln!(code, "pub const REPORT_BYTES: usize = {report_bytes};").unwrap();
    writeln!(code, "pub const ID_BYTES: usize = {id_bytes};").unwrap();
    writeln!(code, "pub const SLOTS: usize = {slots};").unwrap();
    writeln!(
        code,
        "pub const USB_VID: u16 = {:#06x};",
        spec.uint(usb, "usb", "vid")?
    )
    .unwrap();
    writeln!(
        code,
        "pub const USB_PID: u16 = {:#06x};",
        spec.uint(usb, "usb", "pid")?
    )
    .unwrap();
    let interval = spec.uint(usb, "usb", "interval_ms")?;
    writeln!(code, "pub const USB_INTERVAL_MS: u8 = {interval};").unwrap();

    let servers = spec
        .get(&root, "", "servers")?
        .as_mapping()
        .ok_or_else(|| spec.err("servers", "expected a mapping"))?;
    let mut ids = Vec::new();
    for (name, server) in servers {
        let name = name
            .as_str()
            .ok_or_else(|| spec.err("servers", "names must be text"))?;
        let at = format!("servers.{name}");
        let id = spec.uint(server, &at, "id")?;
        if ids.contains(&id) {
            return Err(spec.err(&at, &format!("id {id} is used twice")));
        }
        ids.push(id);
        writeln!(
            code,
            "pub mod {name} {{\n#[allow(unused_imports)]\nuse crate::spec::FieldSpec;"
        )
        .unwrap();
        writeln!(code, "pub const ID: u32 = {id};").unwrap();
        for direction in ["request", "reply"] {
            let fields = server.get(direction).unwrap_or(&Value::Null);
            let body =
                generate_fields(&spec, fields, &format!("{at}.{direction}"), slots as usize)?;
            writeln!(
                code,
                "pub mod {direction} {{\nuse crate::spec::FieldSpec;\n{body}}}"
            )
            .unwrap();
        }
        writeln!(code, "}}").unwrap();
    }

    for (section, ty, key) in [("flags", "u32", "bit"), ("reasons", "u8", "code")] {
        let map = spec
            .get(&root, "", section)?
            .as_mapping()
            .ok_or_else(|| spec.err(section, "expected a mapping"))?;
        writeln!(code, "pub mod {section} {{").unwrap();
        // Joint-indexed entries `name[k]`, gathered into one `[ty; JOINTS]` array per name.
        let mut joint_entries: Vec<(String, Vec<Option<String>>)> = Vec::new();
        for (name, entry) in map {
            let name = name
                .as_str()
                .ok_or_else(|| spec.err(section, "names must be text"))?;
            let value = spec.uint(entry, &format!("{section}.{name}"), key)?;
            let value = if section == "flags" {
                if value >= 24 {
                    return Err(spec.err(
                        &format!("{section}.{name}"),
                        "bits above 23 do not survive a float32 slot",
                    ));
                }
                format!("1 << {value}")
            } else {
                value.to_string()
            };
            if let Some((stem, index)) = joint_name(name) {
                let at = format!("{section}.{name}");
                let index = index
                    .filter(|&k| k < JOINTS)
                    .ok_or_else(|| spec.err(&at, &format!("joint index must be 0..{JOINTS}")))?;
                let slot = match joint_entries.iter_mut().find(|(s, _)| *s == stem) {
                    Some((_, values)) => values,
                    None => {
                        joint_entries.push((stem.to_string(), vec![None; JOINTS]));
                        &mut joint_entries.last_mut().expect("just pushed").1
                    }
                };
                slot[index] = Some(value);
                continue;
            }
            writeln!(
                code,
                "pub const {}: {ty} = {value};",
                name.to_ascii_uppercase()
            )
            .unwrap();
        }
        for (stem, values) in joint_entries {
            let values: Option<Vec<String>> = values.into_iter().collect();
            let values = values.ok_or_else(|| {
                spec.err(&format!("{section}.{stem}"), "needs one entry per joint")
            })?;
            writeln!(
                code,
                "pub const {}: [{ty}; {JOINTS}] = [{}];",
                stem.to_ascii_uppercase(),
                values.join(", ")
            )
            .unwrap();
        }
        writeln!(code, "}}").unwrap();
    }
    Ok(code)
}

fn generate_robot(d: &Description) -> String {
    let f = |x: f64| f32_literal(x);
    let mut joints = String::new();
    for j in &d.joints {
        writeln!(
            joints,
            "        JointParams {{ dh: Dh {{ theta_offset_rad: {}, d_m: {}, a_m: {}, alpha_rad: {} }}, \
             lower_rad: {}, upper_rad: {}, max_velocity_rad_s: {}, stall_torque_nm: {}, \
             no_load_speed_rad_s: {}, motor_reversed: {}, encoder_reversed: {}, link_mass_kg: {}, \
             link_com_m: [{}, {}, {}], gains: Gains {{ kp: {}, ki: {}, kd: {} }} }},",
            f(j.theta_offset_rad),
            f(j.d_m),
            f(j.a_m),
            f(j.alpha_rad),
            f(j.lower_rad),
            f(j.upper_rad),
            f(j.max_velocity_rad_s),
            f(j.stall_torque_nm),
            f(j.no_load_speed_rad_s),
            j.motor_polarity < 0,
            j.encoder_polarity < 0,
            f(j.link_mass_kg),
            f(j.link_com_m[0]),
            f(j.link_com_m[1]),
            f(j.link_com_m[2]),
            f(j.gains.kp),
            f(j.gains.ki),
            f(j.gains.kd),
        )
        .unwrap();
    }
    let drive = &d.drive;
    format!(
        "// Generated by core/build.rs from {name}'s robot description. Do not edit.\n\
         impl RobotParams {{\n\
         /// The robot the firmware is built for, from `arborist/data/rbe3001.yaml`.\n\
         pub const BUILT_IN: RobotParams = RobotParams {{\n    joints: [\n{joints}    ],\n    \
         ticks_per_rev: {ticks},\n    gravity_m_s2: {g},\n    \
         servo: ServoMap {{ reverse_us: {rev}, stop_us: {stop}, forward_us: {fwd}, min_offset_us: {min} }},\n    \
         servo_period_ms: {period},\n    gripper_open_us: {open},\n    gripper_closed_us: {closed},\n    \
         gripper_period_ms: {gperiod},\n    gripper_travel_s: {travel},\n    watchdog_ms: {wd},\n    \
         load_cell_samples: {n},\n    gravity_compensation: {gc},\n}};\n}}\n",
        name = d.name,
        ticks = d.encoder_ticks_per_rev,
        g = f(d.gravity_m_s2),
        rev = f(drive.pulse_clamp_us[0]),
        stop = f(drive.stop_pulse_us),
        fwd = f(drive.pulse_clamp_us[1]),
        min = f(drive.min_pulse_offset_us),
        period = f(drive.pwm_period_ms),
        open = f(d.gripper.open_pulse_us),
        closed = f(d.gripper.closed_pulse_us),
        gperiod = f(d.gripper.pwm_period_ms),
        travel = f(d.gripper.travel_time_s),
        wd = d.firmware.watchdog_ms,
        n = d.firmware.load_cell_samples,
        gc = d.firmware.gravity_compensation,
    )
}
