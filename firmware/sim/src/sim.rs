//! The simulator: the firmware core driving the plant, in simulated time.

use crate::plant::{Plant, MAX_PAYLOAD_KG};
use arborist_core::{Dh, Firmware, Gains, JointParams, RobotParams};
use arborist_description::{Description, DescriptionError};

/// The robot description shipped with arborist, the default plant and firmware build.
pub const BUILT_IN_YAML: &str = include_str!("../../../arborist/data/rbe3001.yaml");

/// One line ending in .yaml/.yml with no mapping in it: a file name, not a description.
fn looks_like_a_path(text: &str) -> bool {
    let t = text.trim();
    !t.contains('\n') && !t.contains(": ") && (t.ends_with(".yaml") || t.ends_with(".yml"))
}

/// The firmware's view of a description (f32, SI).
pub fn firmware_params(d: &Description) -> RobotParams {
    let joint = |k: usize| {
        let j = &d.joints[k];
        JointParams {
            dh: Dh {
                theta_offset_rad: j.theta_offset_rad as f32,
                d_m: j.d_m as f32,
                a_m: j.a_m as f32,
                alpha_rad: j.alpha_rad as f32,
            },
            lower_rad: j.lower_rad as f32,
            upper_rad: j.upper_rad as f32,
            max_torque_nm: j.max_torque_nm as f32,
            link_mass_kg: j.link_mass_kg as f32,
            link_com_m: j.link_com_m.map(|x| x as f32),
            gains: Gains {
                kp: j.gains.kp as f32,
                ki: j.gains.ki as f32,
                kd: j.gains.kd as f32,
            },
        }
    };
    RobotParams {
        joints: [joint(0), joint(1), joint(2)],
        ticks_per_rev: d.encoder_ticks_per_rev,
        gravity_m_s2: d.gravity_m_s2 as f32,
        watchdog_ms: d.firmware.watchdog_ms,
        load_cell_samples: d.firmware.load_cell_samples,
        gravity_compensation: d.firmware.gravity_compensation,
        gripper_travel_s: d.gripper.travel_time_s as f32,
    }
}

/// The true (unmeasured) state of the simulated arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueState {
    pub q_rad: [f64; 3],
    pub qd_rad_s: [f64; 3],
    pub time_s: f64,
    pub gripper_opening: f64,
}

/// Firmware plus plant; deterministic for a seed.
#[derive(Debug, Clone)]
pub struct Simulator {
    fw: Firmware<Plant>,
}

impl Simulator {
    /// Build from the text of a description file, or a path to one (`None`: the built-in arm).
    pub fn new(seed: u64, robot_yaml: Option<&str>) -> Result<Self, DescriptionError> {
        let d = match robot_yaml {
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
                Description::from_yaml_str(&body, &format!("robot_yaml ({})", path.display()))?
            }
            Some(text) => Description::from_yaml_str(text, "robot_yaml")?,
            None => Description::from_yaml_str(BUILT_IN_YAML, "rbe3001.yaml")?,
        };
        let params = firmware_params(&d);
        Ok(Simulator {
            fw: Firmware::new(params, Plant::new(d, seed)),
        })
    }

    /// One report in, the firmware's reply out (any length in; always 64 bytes out).
    pub fn exchange(&mut self, report: &[u8]) -> [u8; 64] {
        self.fw.handle(report)
    }

    /// Advance firmware and plant by `ms` 1 ms ticks.
    pub fn step(&mut self, ms: u64) {
        for _ in 0..ms {
            self.fw.tick();
            self.fw.hardware_mut().step_1ms();
        }
    }

    /// Hang a payload on the tool, kg in 0..=MAX_PAYLOAD_KG.
    pub fn set_payload(&mut self, mass_kg: f64) -> Result<(), String> {
        if !mass_kg.is_finite() || !(0.0..=MAX_PAYLOAD_KG).contains(&mass_kg) {
            return Err(format!(
                "payload mass_kg must be within 0..={MAX_PAYLOAD_KG} kg, got {mass_kg}"
            ));
        }
        self.fw.hardware_mut().set_payload(mass_kg);
        Ok(())
    }

    pub fn payload_kg(&self) -> f64 {
        self.fw.hardware().payload_kg()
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
            .set_gripper_obstruction(opening as f32);
        Ok(())
    }

    /// The opening at which the jaws are blocked (0: nothing between them).
    pub fn gripper_obstruction(&self) -> f64 {
        f64::from(self.fw.hardware().gripper_obstruction())
    }

    pub fn time_ms(&self) -> u64 {
        self.fw.hardware().time_ms()
    }

    pub fn true_state(&self) -> TrueState {
        let plant = self.fw.hardware();
        TrueState {
            q_rad: plant.q_rad(),
            qd_rad_s: plant.qd_rad_s(),
            time_s: plant.time_ms() as f64 * 1e-3,
            gripper_opening: f64::from(plant.gripper_opening()),
        }
    }

    pub fn firmware(&self) -> &Firmware<Plant> {
        &self.fw
    }
}
