//! The arborist robot description (`arborist/data/rbe3001.yaml` and users' copies), parsed and
//! validated in SI units.
//!
//! The file format is defined by `arborist/robot.py`; this crate reads the same format for the
//! firmware: `arborist-firmware-core`'s build script takes its build-time defaults from it, and the
//! simulator builds its plant from a user's description at run time. Errors name the field.

use serde::Deserialize;
use std::fmt;

/// Number of joints arborist drives.
pub const JOINTS: usize = 3;

/// A description file that does not parse or fails validation; the message names the field.
#[derive(Debug, Clone, PartialEq)]
pub struct DescriptionError(pub String);

impl fmt::Display for DescriptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DescriptionError {}

/// One standard DH row, as written in the file (degrees and metres).
#[derive(Debug, Clone, Deserialize)]
pub struct DhRow {
    pub theta_offset_deg: f64,
    pub d_m: f64,
    pub a_m: f64,
    pub alpha_deg: f64,
}

/// Joint torque sensor: torque_nm = (raw_counts - offset_counts) * scale_nm_per_count.
#[derive(Debug, Clone, Deserialize)]
pub struct LoadCell {
    pub offset_counts: f64,
    pub scale_nm_per_count: f64,
    pub noise_counts: f64,
}

/// PID gains on joint angle giving the servo command u in [-1, 1]: kp 1/rad, ki 1/(rad·s),
/// kd s/rad.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct Gains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

/// A continuous-rotation hobby servo as a voltage-driven geared DC motor, at its horn:
/// stall torque (N·m) and no-load speed (rad/s) at `rated_v`, both scaling with the supply;
/// no drive within `deadband_us` of stop, the whole supply from `full_drive_us` off stop.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Servo {
    pub rated_v: f64,
    pub stall_torque_nm: f64,
    pub no_load_speed_rad_s: f64,
    pub deadband_us: f64,
    pub full_drive_us: f64,
}

/// The gear pair from servo horn to joint (teeth counts).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gear {
    pub servo_teeth: u32,
    pub joint_teeth: u32,
}

/// The joint servos' pulse contract and supply: servo command u in [-1, 1] maps to
/// `stop_pulse_us` (0) and the ends of `pulse_clamp_us` (-1, +1), repeated every period.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    pub supply_v: f64,
    pub pwm_period_ms: f64,
    pub stop_pulse_us: f64,
    pub pulse_clamp_us: [f64; 2],
    /// Outputs closer than this to stop (but not at it) are pushed out to it, µs.
    pub min_pulse_offset_us: f64,
}

/// What the board can sense of the gripper's jaw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripperFeedback {
    /// The real arm: the reported opening is only the last command.
    #[default]
    None,
    /// A sensor a team added that measures the opening.
    OpeningSensor,
}

/// One joint as written in the file.
#[derive(Debug, Clone, Deserialize)]
pub struct JointFile {
    pub name: String,
    pub dh: DhRow,
    pub limits_deg: [f64; 2],
    pub max_velocity_rad_s: f64,
    pub max_accel_rad_s2: f64,
    pub link_mass_kg: f64,
    pub link_com_m: [f64; 3],
    pub rotor_inertia_kg_m2: f64,
    pub viscous_friction_nm_s_rad: f64,
    pub coulomb_friction_nm: f64,
    pub load_cell: LoadCell,
    pub gains: Gains,
    pub end_stops_deg: [f64; 2],
    pub motor_polarity: i32,
    pub encoder_polarity: i32,
    pub servo: Servo,
    pub gear: Gear,
}

/// Gripper jaw range (m), full travel time (s), its servo's pulses and what the board senses.
#[derive(Debug, Clone, Deserialize)]
pub struct Gripper {
    pub max_opening_m: f64,
    pub travel_time_s: f64,
    pub open_pulse_us: f64,
    pub closed_pulse_us: f64,
    pub pwm_period_ms: f64,
    #[serde(default)]
    pub feedback: GripperFeedback,
}

/// Firmware defaults (the host may change them at run time through the pid_config server).
#[derive(Debug, Clone, Deserialize)]
pub struct FirmwareSettings {
    pub control_rate_hz: u32,
    pub watchdog_ms: u32,
    pub load_cell_samples: u32,
    pub gravity_compensation: bool,
}

/// The file's top level, as written. Fields the firmware does not use (e.g. the host's
/// `gain_schedule`) are ignored: `arborist/robot.py` validates the whole format.
#[derive(Debug, Clone, Deserialize)]
struct DescriptionFile {
    name: String,
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
    encoder_ticks_per_rev: u32,
    gravity_m_s2: f64,
    joints: Vec<JointFile>,
    home_deg: Vec<f64>,
    gripper: Gripper,
    firmware: FirmwareSettings,
    drive: Drive,
}

/// One joint in SI units (rad, m, kg, N·m).
#[derive(Debug, Clone)]
pub struct Joint {
    pub name: String,
    pub theta_offset_rad: f64,
    pub d_m: f64,
    pub a_m: f64,
    pub alpha_rad: f64,
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub max_velocity_rad_s: f64,
    pub link_mass_kg: f64,
    /// Link centre of mass in the joint's own DH frame (frame i, at the link's far end), m.
    pub link_com_m: [f64; 3],
    pub rotor_inertia_kg_m2: f64,
    pub viscous_friction_nm_s_rad: f64,
    pub coulomb_friction_nm: f64,
    pub load_cell: LoadCell,
    pub gains: Gains,
    /// Hard mechanical stops, rad, at or beyond the limits.
    pub end_stops_rad: [f64; 2],
    /// +1 when a pulse above stop turns the joint toward +q, else -1.
    pub motor_polarity: i32,
    /// +1 when the raw encoder ticks grow toward +q, else -1.
    pub encoder_polarity: i32,
    pub servo: Servo,
    pub gear: Gear,
    /// Reduction from servo horn to joint (joint teeth / servo teeth).
    pub gear_ratio: f64,
    /// Joint torque at full command against a stalled joint, at the supply voltage, N·m.
    pub stall_torque_nm: f64,
    /// Joint speed at full command with no load, at the supply voltage, rad/s.
    pub no_load_speed_rad_s: f64,
}

impl Joint {
    /// The motor's back-EMF damping seen at the joint (stall torque / no-load speed), N·m·s/rad.
    pub fn back_emf_damping_nm_s_rad(&self) -> f64 {
        self.stall_torque_nm / self.no_load_speed_rad_s
    }
}

/// A validated robot description in SI units.
#[derive(Debug, Clone)]
pub struct Description {
    pub name: String,
    pub encoder_ticks_per_rev: u32,
    pub gravity_m_s2: f64,
    pub joints: [Joint; JOINTS],
    pub home_rad: [f64; JOINTS],
    pub gripper: Gripper,
    pub firmware: FirmwareSettings,
    pub drive: Drive,
}

fn fail(field: &str, message: String) -> DescriptionError {
    DescriptionError(format!("{field}: {message}"))
}

fn finite(field: &str, value: f64) -> Result<f64, DescriptionError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(fail(field, format!("must be finite, got {value}")))
    }
}

fn positive(field: &str, value: f64) -> Result<f64, DescriptionError> {
    if finite(field, value)? > 0.0 {
        Ok(value)
    } else {
        Err(fail(field, format!("must be > 0, got {value}")))
    }
}

fn non_negative(field: &str, value: f64) -> Result<f64, DescriptionError> {
    if finite(field, value)? >= 0.0 {
        Ok(value)
    } else {
        Err(fail(field, format!("must be >= 0, got {value}")))
    }
}

fn polarity(field: &str, value: i32) -> Result<i32, DescriptionError> {
    if value == 1 || value == -1 {
        Ok(value)
    } else {
        Err(fail(field, format!("expected 1 or -1, got {value}")))
    }
}

fn servo(at: &dyn Fn(&str) -> String, s: &Servo) -> Result<Servo, DescriptionError> {
    positive(&at("servo.rated_v"), s.rated_v)?;
    positive(&at("servo.stall_torque_nm"), s.stall_torque_nm)?;
    positive(&at("servo.no_load_speed_rad_s"), s.no_load_speed_rad_s)?;
    non_negative(&at("servo.deadband_us"), s.deadband_us)?;
    positive(&at("servo.full_drive_us"), s.full_drive_us)?;
    if s.deadband_us >= s.full_drive_us {
        return Err(fail(
            &at("servo.deadband_us"),
            format!(
                "must be below full_drive_us ({}), got {}",
                s.full_drive_us, s.deadband_us
            ),
        ));
    }
    Ok(*s)
}

fn drive(d: &Drive) -> Result<Drive, DescriptionError> {
    positive("drive.supply_v", d.supply_v)?;
    let period = positive("drive.pwm_period_ms", d.pwm_period_ms)?;
    let stop = positive("drive.stop_pulse_us", d.stop_pulse_us)?;
    let [low, high] = d.pulse_clamp_us;
    finite("drive.pulse_clamp_us[0]", low)?;
    finite("drive.pulse_clamp_us[1]", high)?;
    if !(0.0 < low && low < stop && stop < high) {
        return Err(fail(
            "drive.pulse_clamp_us",
            format!("need 0 < low < stop_pulse_us ({stop}) < high, got [{low}, {high}]"),
        ));
    }
    if high >= period * 1000.0 {
        return Err(fail(
            "drive.pwm_period_ms",
            format!("must be longer than the widest pulse ({high} us)"),
        ));
    }
    let minimum = non_negative("drive.min_pulse_offset_us", d.min_pulse_offset_us)?;
    if minimum >= (stop - low).min(high - stop) {
        return Err(fail(
            "drive.min_pulse_offset_us",
            format!("must be inside the clamp, got {minimum}"),
        ));
    }
    Ok(*d)
}

fn joint(index: usize, file: &JointFile, supply_v: f64) -> Result<Joint, DescriptionError> {
    let at = |field: &str| format!("joints[{index}].{field}");
    let [lower_deg, upper_deg] = file.limits_deg;
    finite(&at("limits_deg[0]"), lower_deg)?;
    finite(&at("limits_deg[1]"), upper_deg)?;
    if lower_deg >= upper_deg || lower_deg < -180.0 || upper_deg > 180.0 {
        return Err(fail(
            &at("limits_deg"),
            format!("need -180 <= lower < upper <= 180, got [{lower_deg}, {upper_deg}]"),
        ));
    }
    for (k, value) in file.link_com_m.iter().enumerate() {
        finite(&at(&format!("link_com_m[{k}]")), *value)?;
    }
    let [low_stop, high_stop] = file.end_stops_deg;
    finite(&at("end_stops_deg[0]"), low_stop)?;
    finite(&at("end_stops_deg[1]"), high_stop)?;
    if low_stop > lower_deg || high_stop < upper_deg {
        return Err(fail(
            &at("end_stops_deg"),
            format!(
                "the end stops [{low_stop}, {high_stop}] must lie at or beyond the limits \
                 [{lower_deg}, {upper_deg}]"
            ),
        ));
    }
    let servo = servo(&at, &file.servo)?;
    for (name, teeth) in [
        ("gear.servo_teeth", file.gear.servo_teeth),
        ("gear.joint_teeth", file.gear.joint_teeth),
    ] {
        if teeth == 0 {
            return Err(fail(&at(name), "must be >= 1, got 0".into()));
        }
    }
    let gear_ratio = f64::from(file.gear.joint_teeth) / f64::from(file.gear.servo_teeth);
    let volts = supply_v / servo.rated_v;
    Ok(Joint {
        name: file.name.clone(),
        theta_offset_rad: finite(&at("dh.theta_offset_deg"), file.dh.theta_offset_deg)?
            .to_radians(),
        d_m: finite(&at("dh.d_m"), file.dh.d_m)?,
        a_m: finite(&at("dh.a_m"), file.dh.a_m)?,
        alpha_rad: finite(&at("dh.alpha_deg"), file.dh.alpha_deg)?.to_radians(),
        lower_rad: lower_deg.to_radians(),
        upper_rad: upper_deg.to_radians(),
        max_velocity_rad_s: positive(&at("max_velocity_rad_s"), file.max_velocity_rad_s)?,
        link_mass_kg: non_negative(&at("link_mass_kg"), file.link_mass_kg)?,
        link_com_m: file.link_com_m,
        rotor_inertia_kg_m2: positive(&at("rotor_inertia_kg_m2"), file.rotor_inertia_kg_m2)?,
        viscous_friction_nm_s_rad: non_negative(
            &at("viscous_friction_nm_s_rad"),
            file.viscous_friction_nm_s_rad,
        )?,
        coulomb_friction_nm: non_negative(&at("coulomb_friction_nm"), file.coulomb_friction_nm)?,
        load_cell: LoadCell {
            offset_counts: finite(&at("load_cell.offset_counts"), file.load_cell.offset_counts)?,
            scale_nm_per_count: positive(
                &at("load_cell.scale_nm_per_count"),
                file.load_cell.scale_nm_per_count,
            )?,
            noise_counts: non_negative(&at("load_cell.noise_counts"), file.load_cell.noise_counts)?,
        },
        gains: Gains {
            kp: non_negative(&at("gains.kp"), file.gains.kp)?,
            ki: non_negative(&at("gains.ki"), file.gains.ki)?,
            kd: non_negative(&at("gains.kd"), file.gains.kd)?,
        },
        end_stops_rad: [low_stop.to_radians(), high_stop.to_radians()],
        motor_polarity: polarity(&at("motor_polarity"), file.motor_polarity)?,
        encoder_polarity: polarity(&at("encoder_polarity"), file.encoder_polarity)?,
        servo,
        gear: file.gear,
        gear_ratio,
        stall_torque_nm: servo.stall_torque_nm * volts * gear_ratio,
        no_load_speed_rad_s: servo.no_load_speed_rad_s * volts / gear_ratio,
    })
}

impl Description {
    /// Parse and validate the text of a description file. `source` names it in errors.
    pub fn from_yaml_str(text: &str, source: &str) -> Result<Self, DescriptionError> {
        let file: DescriptionFile =
            serde_yaml::from_str(text).map_err(|e| DescriptionError(format!("{source}: {e}")))?;
        Self::validate(file).map_err(|e| DescriptionError(format!("{source}: {}", e.0)))
    }

    /// Read, parse and validate a description file.
    pub fn from_path(path: &std::path::Path) -> Result<Self, DescriptionError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| DescriptionError(format!("{}: {e}", path.display())))?;
        Self::from_yaml_str(&text, &path.display().to_string())
    }

    fn validate(file: DescriptionFile) -> Result<Self, DescriptionError> {
        if file.joints.len() != JOINTS {
            return Err(fail(
                "joints",
                format!(
                    "expected a list of {JOINTS} joints, got {}",
                    file.joints.len()
                ),
            ));
        }
        if file.home_deg.len() != JOINTS {
            return Err(fail(
                "home_deg",
                format!("expected {JOINTS} numbers, got {}", file.home_deg.len()),
            ));
        }
        if file.encoder_ticks_per_rev < 16 {
            return Err(fail(
                "encoder_ticks_per_rev",
                format!("must be >= 16, got {}", file.encoder_ticks_per_rev),
            ));
        }
        non_negative("gravity_m_s2", file.gravity_m_s2)?;
        let drive = drive(&file.drive)?;
        let joints = [
            joint(0, &file.joints[0], drive.supply_v)?,
            joint(1, &file.joints[1], drive.supply_v)?,
            joint(2, &file.joints[2], drive.supply_v)?,
        ];
        let mut home_rad = [0.0; JOINTS];
        for (i, (home, j)) in home_rad.iter_mut().zip(&joints).enumerate() {
            let deg = finite(&format!("home_deg[{i}]"), file.home_deg[i])?;
            *home = deg.to_radians();
            if *home < j.lower_rad || *home > j.upper_rad {
                return Err(fail(
                    &format!("home_deg[{i}]"),
                    format!("home {deg} deg is outside joint '{}' limits", j.name),
                ));
            }
        }
        positive("gripper.max_opening_m", file.gripper.max_opening_m)?;
        positive("gripper.travel_time_s", file.gripper.travel_time_s)?;
        let period_us = positive("gripper.pwm_period_ms", file.gripper.pwm_period_ms)? * 1000.0;
        for (name, pulse) in [
            ("gripper.open_pulse_us", file.gripper.open_pulse_us),
            ("gripper.closed_pulse_us", file.gripper.closed_pulse_us),
        ] {
            if positive(name, pulse)? >= period_us {
                return Err(fail(
                    name,
                    format!("must be shorter than the gripper's pwm_period_ms, got {pulse}"),
                ));
            }
        }
        let fw = &file.firmware;
        if fw.control_rate_hz != 1000 {
            return Err(fail(
                "firmware.control_rate_hz",
                format!(
                    "the firmware runs its loop at 1000 Hz, got {}",
                    fw.control_rate_hz
                ),
            ));
        }
        if !(10..=10_000).contains(&fw.watchdog_ms) {
            return Err(fail(
                "firmware.watchdog_ms",
                format!("must be in 10..=10000, got {}", fw.watchdog_ms),
            ));
        }
        if !(1..=64).contains(&fw.load_cell_samples) {
            return Err(fail(
                "firmware.load_cell_samples",
                format!("must be in 1..=64, got {}", fw.load_cell_samples),
            ));
        }
        Ok(Description {
            name: file.name,
            encoder_ticks_per_rev: file.encoder_ticks_per_rev,
            gravity_m_s2: file.gravity_m_s2,
            joints,
            home_rad,
            gripper: file.gripper,
            firmware: file.firmware,
            drive,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Any text, and any one-byte corruption of the shipped file, parses or gives an error:
        /// never a panic.
        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
            let _ = Description::from_yaml_str(&text, "fuzz.yaml");
        }

        #[test]
        fn corrupted_descriptions_never_panic(at in 0usize..4000, byte in any::<u8>()) {
            let mut bytes = shipped().into_bytes();
            let at = at % bytes.len();
            bytes[at] = byte;
            let text = String::from_utf8_lossy(&bytes);
            if let Ok(d) = Description::from_yaml_str(&text, "fuzz.yaml") {
                for j in &d.joints {
                    prop_assert!(j.lower_rad < j.upper_rad && j.stall_torque_nm > 0.0);
                }
            }
        }
    }

    fn shipped() -> String {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../arborist/data/rbe3001.yaml"
        );
        std::fs::read_to_string(path).unwrap()
    }

    #[test]
    fn shipped_description_loads_in_si() {
        let d = Description::from_yaml_str(&shipped(), "rbe3001.yaml").unwrap();
        assert_eq!(d.encoder_ticks_per_rev, 4096);
        assert!((d.home_rad[1] - 45f64.to_radians()).abs() < 1e-12);
        assert!((d.joints[2].theta_offset_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn the_servo_model_is_derived_at_the_joint() {
        let d = Description::from_yaml_str(&shipped(), "rbe3001.yaml").unwrap();
        let j = &d.joints[1];
        assert!((j.gear_ratio - 84.0 / 36.0).abs() < 1e-12);
        // Torque and speed scale with 8.4 V / 7.4 V; the gear multiplies torque, divides speed.
        let volts = 8.4 / 7.4;
        assert!((j.stall_torque_nm - 2.94 * volts * 84.0 / 36.0).abs() < 1e-9);
        assert!((j.no_load_speed_rad_s - 8.06 * volts * 36.0 / 84.0).abs() < 1e-9);
        assert!(
            (j.back_emf_damping_nm_s_rad() - j.stall_torque_nm / j.no_load_speed_rad_s).abs()
                < 1e-12
        );
        assert_eq!(d.gripper.feedback, GripperFeedback::None);
        assert_eq!(d.drive.pulse_clamp_us, [1300.0, 1700.0]);
    }

    #[test]
    fn bad_drive_values_name_the_field() {
        for (old, new, field) in [
            (
                "motor_polarity: 1 ",
                "motor_polarity: 2 ",
                "joints[0].motor_polarity",
            ),
            (
                "end_stops_deg: [-20.0, 140.0]",
                "end_stops_deg: [-10.0, 140.0]",
                "joints[1].end_stops_deg",
            ),
            (
                "deadband_us: 8.0",
                "deadband_us: 300.0",
                "joints[0].servo.deadband_us",
            ),
            (
                "pulse_clamp_us: [1300.0, 1700.0]",
                "pulse_clamp_us: [1600.0, 1700.0]",
                "drive.pulse_clamp_us",
            ),
            (
                "open_pulse_us: 2000.0",
                "open_pulse_us: 9000.0",
                "gripper.open_pulse_us",
            ),
        ] {
            let text = shipped().replacen(old, new, 1);
            assert_ne!(text, shipped(), "{old}");
            let err = Description::from_yaml_str(&text, "arm.yaml").unwrap_err();
            assert!(err.0.contains(field), "{old}: {err}");
        }
        let text = shipped().replacen("  feedback: none\n", "  feedback: camera\n", 1);
        assert_ne!(text, shipped());
        assert!(Description::from_yaml_str(&text, "arm.yaml").is_err());
    }

    #[test]
    fn host_only_fields_are_ignored() {
        let text = shipped()
            + "\ngain_schedule:\n  - {payload_class: light, max_payload_g: 100, gains: []}\n";
        assert!(Description::from_yaml_str(&text, "arm.yaml").is_ok());
    }

    #[test]
    fn errors_name_the_field() {
        let text = shipped().replace("limits_deg: [-15.0, 135.0]", "limits_deg: [135.0, -15.0]");
        let err = Description::from_yaml_str(&text, "arm.yaml").unwrap_err();
        assert!(err.0.contains("arm.yaml: joints[1].limits_deg"), "{err}");
        let text = shipped().replace("home_deg: [0.0, 45.0, 0.0]", "home_deg: [0.0, 170.0, 0.0]");
        let err = Description::from_yaml_str(&text, "arm.yaml").unwrap_err();
        assert!(err.0.contains("home_deg[1]"), "{err}");
        let err = Description::from_yaml_str("name: [", "arm.yaml").unwrap_err();
        assert!(err.0.starts_with("arm.yaml: "), "{err}");
    }
}
