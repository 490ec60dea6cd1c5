//! The joint servo as a voltage-driven geared DC motor, for the feed-forward: the servo command u
//! is the fraction of the supply voltage applied, so at joint speed ω the joint torque is
//! τ = τ_stall · (u − ω / ω_0) (τ_stall the stall torque at the joint, ω_0 the no-load speed at
//! the joint). Holding τ at rest needs u = τ / τ_stall; moving at ω unloaded needs u = ω / ω_0.

use crate::gravity::holding_torques;
use crate::params::{JointParams, RobotParams, JOINTS};

/// The command that makes joint `joint` give `torque_nm` at rest.
pub fn command_for_torque(joint: &JointParams, torque_nm: f32) -> f32 {
    torque_nm / joint.stall_torque_nm
}

/// The command that turns the unloaded joint at `speed_rad_s` (the back-EMF term).
pub fn command_for_speed(joint: &JointParams, speed_rad_s: f32) -> f32 {
    speed_rad_s / joint.no_load_speed_rad_s
}

/// The gravity feed-forward in servo command units: the commands that hold the links and
/// `payload_kg` at the tool still at `q_rad`.
pub fn gravity_commands(
    params: &RobotParams,
    q_rad: &[f32; JOINTS],
    payload_kg: f32,
) -> [f32; JOINTS] {
    let torques = holding_torques(params, q_rad, payload_kg);
    let mut out = [0.0; JOINTS];
    for j in 0..JOINTS {
        out[j] = command_for_torque(&params.joints[j], torques[j]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holding_the_shoulder_level_takes_a_fraction_of_the_stall_torque() {
        let p = RobotParams::BUILT_IN;
        let q = [0.0; JOINTS];
        let empty = gravity_commands(&p, &q, 0.0);
        let loaded = gravity_commands(&p, &q, 0.5);
        let torques = holding_torques(&p, &q, 0.5);
        assert!((loaded[1] * p.joints[1].stall_torque_nm - torques[1]).abs() < 1e-5);
        // 0.5 kg at the tool, 0.175 m out: 0.86 N·m more on the shoulder.
        let extra = (loaded[1] - empty[1]) * p.joints[1].stall_torque_nm;
        assert!((extra.abs() - 0.5 * 9.81 * 0.175).abs() < 0.01, "{extra}");
        assert!(loaded.iter().all(|u| u.abs() < 1.0));
    }

    #[test]
    fn full_command_is_the_no_load_speed() {
        let j = RobotParams::BUILT_IN.joints[0];
        assert!((command_for_speed(&j, j.no_load_speed_rad_s) - 1.0).abs() < 1e-6);
        assert!((command_for_torque(&j, -j.stall_torque_nm) + 1.0).abs() < 1e-6);
    }
}
