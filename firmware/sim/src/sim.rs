//! The simulator: the firmware core driving the emulated board and arm, in simulated time.

use crate::board::{ArmBuild, SimBoard};
use crate::encoder_chip::ChipFault;
use crate::plant::MAX_PAYLOAD_KG;
use arborist_core::hal::STORAGE_BYTES;
use arborist_core::{Firmware, RobotParams};
use arborist_description::{Description, DescriptionError};

/// The robot description shipped with arborist, the default plant and firmware build.
pub const BUILT_IN_YAML: &str = include_str!("../../../arborist/data/rbe3001.yaml");

/// One line ending in .yaml/.yml with no mapping in it: a file name, not a description.
fn looks_like_a_path(text: &str) -> bool {
    let t = text.trim();
    !t.contains('\n') && !t.contains(": ") && (t.ends_with(".yaml") || t.ends_with(".yml"))
}

/// The description from its text or a path to it (`None`: the built-in arm).
pub fn description(robot_yaml: Option<&str>) -> Result<Description, DescriptionError> {
    match robot_yaml {
        // A one-line file name is never a description's text: read the file it names.
        Some(text) if looks_like_a_path(text) => {
            let path = std::path::Path::new(text.trim());
            let body = std::fs::read_to_string(path).map_err(|e| {
                DescriptionError(format!(
                    "robot_yaml: expected the text of a robot description file or a path \
                     to one; cannot read {}: {e}",
                    path.display()
                ))
            })?;
            Description::from_yaml_str(&body, &format!("robot_yaml ({})", path.display()))
        }
        Some(text) => Description::from_yaml_str(text, "robot_yaml"),
        None => Description::from_yaml_str(BUILT_IN_YAML, "rbe3001.yaml"),
    }
}

/// The true (unmeasured) state of the simulated arm: for the simulated world, never for the
/// host's decisions (the board cannot sense the jaw's opening).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueState {
    pub q_rad: [f64; 3],
    pub qd_rad_s: [f64; 3],
    pub time_s: f64,
    pub gripper_opening: f64,
}

/// Firmware plus board plus arm; deterministic for a seed and an arm build.
#[derive(Debug, Clone)]
pub struct Simulator {
    fw: Firmware<SimBoard>,
    serial: String,
    /// The board stops answering reports (it keeps running; its watchdog sees silence).
    silent: bool,
}

impl Simulator {
    /// The built-in or given arm, as one physical arm `build`, noise from `seed`.
    pub fn new(
        seed: u64,
        robot_yaml: Option<&str>,
        build: &ArmBuild,
    ) -> Result<Self, DescriptionError> {
        let d = description(robot_yaml)?;
        let params = RobotParams::from_description(&d);
        Ok(Simulator {
            fw: Firmware::new(params, SimBoard::new(d, build, seed)),
            serial: build.serial(),
            silent: false,
        })
    }

    /// One report in, the firmware's reply out (any length in; 64 bytes out), or `None` while
    /// the board is silent (the report is lost, as on a hung USB link).
    pub fn exchange(&mut self, report: &[u8]) -> Option<[u8; 64]> {
        (!self.silent).then(|| self.fw.handle(report))
    }

    /// Advance firmware and board by `ms` 1 ms ticks.
    pub fn step(&mut self, ms: u64) {
        for _ in 0..ms {
            self.fw.tick();
            self.fw.hardware_mut().step_1ms();
        }
    }

    /// Stop (or resume) answering reports.
    pub fn set_silent(&mut self, silent: bool) {
        self.silent = silent;
    }

    pub fn silent(&self) -> bool {
        self.silent
    }

    /// The board's USB serial number.
    pub fn serial(&self) -> &str {
        &self.serial
    }

    /// The flash page as it is now (to keep across simulated resets).
    pub fn flash(&self) -> [u8; STORAGE_BYTES] {
        self.fw.hardware().flash().bytes()
    }

    /// Joint `joint`'s encoder produces fault `kind` (see `ChipFault::NAMES`) on its next
    /// `readings` angle readings.
    pub fn inject_encoder_fault(
        &mut self,
        joint: usize,
        kind: &str,
        readings: u32,
    ) -> Result<(), String> {
        let fault = ChipFault::from_name(kind).ok_or_else(|| {
            format!(
                "encoder fault kind must be one of {}, got {kind:?}",
                ChipFault::NAMES
            )
        })?;
        check_joint(joint)?;
        self.fw
            .hardware_mut()
            .inject_encoder_fault(joint, fault, readings);
        Ok(())
    }

    /// Freeze (or release) joint `joint`'s encoder at its present reading.
    pub fn set_stuck_encoder(&mut self, joint: usize, stuck: bool) -> Result<(), String> {
        check_joint(joint)?;
        self.fw.hardware_mut().set_stuck_encoder(joint, stuck);
        Ok(())
    }

    /// Load-cell noise per joint, counts (standard deviation, >= 0).
    pub fn set_load_cell_noise_counts(&mut self, noise: [f64; 3]) -> Result<(), String> {
        check_noise(&noise)?;
        self.fw.hardware_mut().set_load_cell_noise_counts(noise);
        Ok(())
    }

    /// Hang a payload on the tool, kg in 0..=MAX_PAYLOAD_KG.
    pub fn set_payload(&mut self, mass_kg: f64) -> Result<(), String> {
        if !mass_kg.is_finite() || !(0.0..=MAX_PAYLOAD_KG).contains(&mass_kg) {
            return Err(format!(
                "payload mass_kg must be within 0..={MAX_PAYLOAD_KG} kg, got {mass_kg}"
            ));
        }
        self.fw.hardware_mut().plant_mut().set_payload(mass_kg);
        Ok(())
    }

    pub fn payload_kg(&self) -> f64 {
        self.fw.hardware().plant().payload_kg()
    }

    /// Block the gripper's jaws at `opening` (0..=1, an object's width over the full opening);
    /// 0 when nothing is between them.
    pub fn set_gripper_obstruction(&mut self, opening: f64) -> Result<(), String> {
        if !opening.is_finite() || !(0.0..=1.0).contains(&opening) {
            return Err(format!(
                "gripper obstruction must be an opening within 0..=1, got {opening}"
            ));
        }
        self.fw
            .hardware_mut()
            .plant_mut()
            .set_gripper_obstruction(opening);
        Ok(())
    }

    /// The opening at which the jaws are blocked (0: nothing between them).
    pub fn gripper_obstruction(&self) -> f64 {
        self.fw.hardware().plant().gripper_obstruction()
    }

    pub fn time_ms(&self) -> u64 {
        self.fw.hardware().plant().time_ms()
    }

    pub fn true_state(&self) -> TrueState {
        let plant = self.fw.hardware().plant();
        TrueState {
            q_rad: plant.q_rad(),
            qd_rad_s: plant.qd_rad_s(),
            time_s: plant.time_ms() as f64 * 1e-3,
            gripper_opening: plant.gripper_opening(),
        }
    }

    pub fn firmware(&self) -> &Firmware<SimBoard> {
        &self.fw
    }
}

fn check_joint(joint: usize) -> Result<(), String> {
    if joint < 3 {
        Ok(())
    } else {
        Err(format!("joint must be 0, 1 or 2, got {joint}"))
    }
}

/// Load-cell noise values must be finite and >= 0 counts.
pub fn check_noise(noise: &[f64; 3]) -> Result<(), String> {
    match noise.iter().find(|n| !n.is_finite() || **n < 0.0) {
        Some(bad) => Err(format!(
            "load_cell_noise_counts must be finite and >= 0, got {bad}"
        )),
        None => Ok(()),
    }
}
