//! Gravity feed-forward from the DH geometry: the joint torques (N·m) that hold the arm's links,
//! modelled as point masses at their centres of mass, still against gravity.

use crate::params::{Dh, RobotParams, JOINTS};

type Vec3 = [f32; 3];

/// A rigid transform: rotation (rows) and translation, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub r: [[f32; 3]; 3],
    pub p: Vec3,
}

impl Frame {
    pub const IDENTITY: Frame = Frame {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        p: [0.0; 3],
    };

    /// The joint axis (the frame's z) in base coordinates.
    pub fn z(&self) -> Vec3 {
        [self.r[0][2], self.r[1][2], self.r[2][2]]
    }

    /// A point given in this frame, in base coordinates.
    pub fn apply(&self, v: Vec3) -> Vec3 {
        let mut out = self.p;
        for (o, row) in out.iter_mut().zip(self.r.iter()) {
            *o += row[0] * v[0] + row[1] * v[1] + row[2] * v[2];
        }
        out
    }

    /// This frame followed by one DH row at joint angle `q_rad`.
    pub fn then_dh(&self, dh: &Dh, q_rad: f32) -> Frame {
        let (st, ct) = libm::sincosf(q_rad + dh.theta_offset_rad);
        let (sa, ca) = libm::sincosf(dh.alpha_rad);
        let a = [
            [ct, -st * ca, st * sa],
            [st, ct * ca, -ct * sa],
            [0.0, sa, ca],
        ];
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = (0..3).map(|k| self.r[i][k] * a[k][j]).sum();
            }
        }
        let p = self.apply([dh.a_m * ct, dh.a_m * st, dh.d_m]);
        Frame { r, p }
    }
}

/// The frames 0..=3 (base, after joint 1, 2, 3) at joint angles `q_rad`.
pub fn frames(params: &RobotParams, q_rad: &[f32; JOINTS]) -> [Frame; JOINTS + 1] {
    let mut out = [Frame::IDENTITY; JOINTS + 1];
    for i in 0..JOINTS {
        out[i + 1] = out[i].then_dh(&params.joints[i].dh, q_rad[i]);
    }
    out
}

/// Joint torques (N·m) that hold the links, plus `payload_kg` at the tool (frame 3's origin),
/// still at `q_rad`: the gradient of the potential energy.
pub fn holding_torques(
    params: &RobotParams,
    q_rad: &[f32; JOINTS],
    payload_kg: f32,
) -> [f32; JOINTS] {
    let frames = frames(params, q_rad);
    let g = params.gravity_m_s2;
    let mut torques = [0.0; JOINTS];
    let mut add = |mass: f32, point: Vec3, last_joint: usize| {
        for (k, tau) in torques.iter_mut().enumerate().take(last_joint + 1) {
            let z = frames[k].z();
            let r = [
                point[0] - frames[k].p[0],
                point[1] - frames[k].p[1],
                point[2] - frames[k].p[2],
            ];
            // z component of z x r: how fast the point rises as joint k turns.
            let rise = z[0] * r[1] - z[1] * r[0];
            *tau += mass * g * rise;
        }
    };
    for (i, joint) in params.joints.iter().enumerate() {
        add(joint.link_mass_kg, frames[i + 1].apply(joint.link_com_m), i);
    }
    if payload_kg != 0.0 {
        add(payload_kg, frames[JOINTS].p, JOINTS - 1);
    }
    torques
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn potential(params: &RobotParams, q: &[f32; 3]) -> f32 {
        let f = frames(params, q);
        params
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| j.link_mass_kg * params.gravity_m_s2 * f[i + 1].apply(j.link_com_m)[2])
            .sum()
    }

    #[test]
    fn tool_at_zero_pose_is_where_the_description_says() {
        // q = 0: link 2 horizontal, link 3 straight down: tool at (L2, 0, L1 - L3).
        let p = RobotParams::BUILT_IN;
        let f = frames(&p, &[0.0; 3]);
        let (l1, l2, l3) = (p.joints[0].dh.d_m, p.joints[1].dh.a_m, p.joints[2].dh.a_m);
        let tool = f[3].p;
        assert!((tool[0] - l2).abs() < 1e-5 && tool[1].abs() < 1e-5);
        assert!((tool[2] - (l1 - l3)).abs() < 1e-5);
    }

    proptest! {
        #[test]
        fn torques_are_the_gradient_of_potential_energy(
            q0 in -1.5f32..1.5, q1 in -0.2f32..2.3, q2 in -1.3f32..2.2) {
            let p = RobotParams::BUILT_IN;
            let q = [q0, q1, q2];
            let tau = holding_torques(&p, &q, 0.0);
            for k in 0..3 {
                let h = 1e-2;
                let mut up = q;
                let mut down = q;
                up[k] += h;
                down[k] -= h;
                let numeric = (potential(&p, &up) - potential(&p, &down)) / (2.0 * h);
                prop_assert!((tau[k] - numeric).abs() < 2e-3, "joint {} {} vs {}", k, tau[k], numeric);
            }
        }
    }

    #[test]
    fn base_yaw_never_fights_gravity_and_payload_loads_the_shoulder() {
        let p = RobotParams::BUILT_IN;
        let q = [0.3, 0.5, 0.2];
        let empty = holding_torques(&p, &q, 0.0);
        let loaded = holding_torques(&p, &q, 0.2);
        assert!(empty[0].abs() < 1e-6 && loaded[0].abs() < 1e-6);
        assert!((loaded[1] - empty[1]).abs() > 0.1);
    }
}
