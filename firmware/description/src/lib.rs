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

/// PID gains on joint angle: kp N·m/rad, ki N·m/(rad·s), kd N·m·s/rad.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct Gains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

/// One joint as written in the file.
#[derive(Debug, Clone, Deserialize)]
pub struct JointFile {
    pub name: String,
    pub dh: DhRow,
    pub limits_deg: [f64; 2],
    pub max_velocity_rad_s: f64,
    pub max_accel_rad_s2: f64,
    pub max_torque_nm: f64,
    pub link_mass_kg: f64,
    pub link_com_m: [f64; 3],
    pub rotor_inertia_kg_m2: f64,
    pub viscous_friction_nm_s_rad: f64,
    pub coulomb_friction_nm: f64,
    pub load_cell: LoadCell,
    pub gains: Gains,
}

/// Gripper jaw range (m) and full travel time (s).
#[derive(Debug, Clone, Deserialize)]
pub struct Gripper {
    pub max_opening_m: f64,
    pub travel_time_s: f64,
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
    pub max_torque_nm: f64,
    pub link_mass_kg: f64,
    /// Link centre of mass in the joint's own DH frame (frame i, at the link's far end), m.
    pub link_com_m: [f64; 3],
    pub rotor_inertia_kg_m2: f64,
    pub viscous_friction_nm_s_rad: f64,
    pub coulomb_friction_nm: f64,
    pub load_cell: LoadCell,
    pub gains: Gains,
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

fn joint(index: usize, file: &JointFile) -> Result<Joint, DescriptionError> {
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
        max_torque_nm: positive(&at("max_torque_nm"), file.max_torque_nm)?,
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
        let joints = [
            joint(0, &file.joints[0])?,
            joint(1, &file.joints[1])?,
            joint(2, &file.joints[2])?,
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
                    prop_assert!(j.lower_rad < j.upper_rad && j.max_torque_nm > 0.0);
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
