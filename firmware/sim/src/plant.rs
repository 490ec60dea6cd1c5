//! A physical model of the 3-DoF arm, as the firmware's hardware: rigid-body dynamics of point
//! masses on the DH chain, gearbox friction, torque-limited motors, quantised absolute encoders,
//! noisy load cells and a gripper servo. Deterministic for a seed; time advances in 1 ms steps.

use arborist_core::filters::ServoRamp;
use arborist_core::hal::{Clock, Encoders, GripperServo, LoadCells, Motors};
use arborist_description::Description;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

/// The plant integrates with this many sub-steps per 1 ms firmware tick.
const SUBSTEPS: usize = 2;
/// The STM32F7 ADC is 12-bit: load-cell readings saturate at 0 and this.
pub const ADC_MAX_COUNTS: f64 = 4095.0;
/// Mechanical end stops sit this far outside the joint limits, rad (5 deg).
const END_STOP_MARGIN_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// Heaviest payload the world may hang on the tool, kg.
pub const MAX_PAYLOAD_KG: f64 = 5.0;

/// The arm, its sensors and actuators.
#[derive(Debug, Clone)]
pub struct Plant {
    d: Description,
    q_rad: V3,
    qd_rad_s: V3,
    command_nm: V3,
    cell_counts: [f32; 3],
    payload_kg: f64,
    time_ms: u64,
    gripper: ServoRamp,
    /// Opening (0..1) at which an object between the jaws stops them; 0 when nothing is there.
    jaw_stop: f32,
    rng: Pcg64Mcg,
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Frames 0..=3 of the DH chain: rotation (rows) and origin, m.
fn frames(d: &Description, q: &V3) -> [(M3, V3); 4] {
    let mut out = [(
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        [0.0; 3],
    ); 4];
    for i in 0..3 {
        let j = &d.joints[i];
        let (st, ct) = (q[i] + j.theta_offset_rad).sin_cos();
        let (sa, ca) = j.alpha_rad.sin_cos();
        let a = [
            [ct, -st * ca, st * sa],
            [st, ct * ca, -ct * sa],
            [0.0, sa, ca],
        ];
        let (r, p) = out[i];
        let mut rn = [[0.0; 3]; 3];
        for (row, rrow) in rn.iter_mut().zip(r.iter()) {
            for (c, cell) in row.iter_mut().enumerate() {
                *cell = (0..3).map(|k| rrow[k] * a[k][c]).sum();
            }
        }
        let local = [j.a_m * ct, j.a_m * st, j.d_m];
        let mut pn = p;
        for (o, rrow) in pn.iter_mut().zip(r.iter()) {
            *o += rrow[0] * local[0] + rrow[1] * local[1] + rrow[2] * local[2];
        }
        out[i + 1] = (rn, pn);
    }
    out
}

fn apply((r, p): &(M3, V3), v: V3) -> V3 {
    let mut out = *p;
    for (o, row) in out.iter_mut().zip(r.iter()) {
        *o += row[0] * v[0] + row[1] * v[1] + row[2] * v[2];
    }
    out
}

/// The point masses (kg), their positions and their linear-velocity Jacobians (columns: joints).
fn masses(d: &Description, q: &V3, payload_kg: f64) -> [(f64, M3); 4] {
    let f = frames(d, q);
    let jacobian = |point: V3, last: usize| {
        let mut jac = [[0.0; 3]; 3];
        for k in 0..=last {
            let z = [f[k].0[0][2], f[k].0[1][2], f[k].0[2][2]];
            let col = cross(z, sub(point, f[k].1));
            for row in 0..3 {
                jac[row][k] = col[row];
            }
        }
        jac
    };
    let mut out = [(0.0, [[0.0; 3]; 3]); 4];
    for i in 0..3 {
        let point = apply(&f[i + 1], d.joints[i].link_com_m);
        out[i] = (d.joints[i].link_mass_kg, jacobian(point, i));
    }
    out[3] = (payload_kg, jacobian(f[3].1, 2));
    out
}

fn mat_vec(m: &M3, v: &V3) -> V3 {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

fn transpose_vec(m: &M3, v: &V3) -> V3 {
    [0, 1, 2].map(|c| m[0][c] * v[0] + m[1][c] * v[1] + m[2][c] * v[2])
}

/// Solve the symmetric positive-definite system `m x = b` (Cholesky).
fn solve_spd(m: &M3, b: &V3) -> V3 {
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            l[i][j] = if i == j {
                (m[i][i] - s).max(1e-12).sqrt()
            } else {
                (m[i][j] - s) / l[j][j]
            };
        }
    }
    let mut y = [0.0; 3];
    for i in 0..3 {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        x[i] = (y[i] - (i + 1..3).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    x
}

impl Plant {
    /// The arm at rest at its home pose, gripper open, load cells unloaded, time 0.
    pub fn new(d: Description, seed: u64) -> Self {
        let cell_counts = [0, 1, 2].map(|j| d.joints[j].load_cell.offset_counts.round() as f32);
        let gripper = ServoRamp::new(1.0, d.gripper.travel_time_s as f32);
        Plant {
            q_rad: d.home_rad,
            qd_rad_s: [0.0; 3],
            command_nm: [0.0; 3],
            cell_counts,
            payload_kg: 0.0,
            time_ms: 0,
            gripper,
            jaw_stop: 0.0,
            rng: Pcg64Mcg::seed_from_u64(seed),
            d,
        }
    }

    pub fn description(&self) -> &Description {
        &self.d
    }

    pub fn q_rad(&self) -> V3 {
        self.q_rad
    }

    pub fn qd_rad_s(&self) -> V3 {
        self.qd_rad_s
    }

    pub fn time_ms(&self) -> u64 {
        self.time_ms
    }

    pub fn payload_kg(&self) -> f64 {
        self.payload_kg
    }

    /// Hang `mass_kg` on the tool (0 to drop it). The caller validates the range.
    pub fn set_payload(&mut self, mass_kg: f64) {
        self.payload_kg = mass_kg;
    }

    /// Put an object between the jaws that stops them at `opening` (0..1; 0 removes it).
    /// The caller validates the range.
    pub fn set_gripper_obstruction(&mut self, opening: f32) {
        self.jaw_stop = opening;
        self.hold_jaw_at_stop();
    }

    /// The opening at which the jaws are blocked, 0 when nothing is between them.
    pub fn gripper_obstruction(&self) -> f32 {
        self.jaw_stop
    }

    /// A closing jaw stops at the object; opening again starts from there.
    fn hold_jaw_at_stop(&mut self) {
        if self.jaw_stop > 0.0 && self.gripper.opening() < self.jaw_stop {
            let open = self.gripper.target() > self.jaw_stop;
            self.gripper = ServoRamp::new(self.jaw_stop, self.d.gripper.travel_time_s as f32);
            self.gripper.command(open);
        }
    }

    /// Mass matrix (kg·m², rotor inertia included), velocity bias (Coriolis and centrifugal)
    /// and gravity holding torques, N·m, at the present state.
    fn dynamics(&self, q: &V3, qd: &V3) -> (M3, V3, V3) {
        let now = masses(&self.d, q, self.payload_kg);
        let h = 1e-6;
        let ahead_q = [0, 1, 2].map(|k| q[k] + h * qd[k]);
        let ahead = masses(&self.d, &ahead_q, self.payload_kg);
        let mut m = [[0.0; 3]; 3];
        let mut bias = [0.0; 3];
        let mut gravity = [0.0; 3];
        for ((mass, jac), (_, jac_ahead)) in now.iter().zip(ahead.iter()) {
            if *mass == 0.0 {
                continue;
            }
            for r in 0..3 {
                for c in 0..3 {
                    m[r][c] += mass * (0..3).map(|k| jac[k][r] * jac[k][c]).sum::<f64>();
                }
            }
            let v_now = mat_vec(jac, qd);
            let v_ahead = mat_vec(jac_ahead, qd);
            let jdot_qd = [0, 1, 2].map(|k| (v_ahead[k] - v_now[k]) / h);
            let b = transpose_vec(jac, &jdot_qd);
            let g = transpose_vec(jac, &[0.0, 0.0, self.d.gravity_m_s2]);
            for k in 0..3 {
                bias[k] += mass * b[k];
                gravity[k] += mass * g[k];
            }
        }
        for (k, row) in m.iter_mut().enumerate() {
            row[k] += self.d.joints[k].rotor_inertia_kg_m2;
        }
        (m, bias, gravity)
    }

    /// Advance the arm, the load cells and the gripper by 1 ms.
    pub fn step_1ms(&mut self) {
        let dt = 1e-3 / SUBSTEPS as f64;
        let torque: V3 = [0, 1, 2].map(|k| {
            self.command_nm[k].clamp(
                -self.d.joints[k].max_torque_nm,
                self.d.joints[k].max_torque_nm,
            )
        });
        let mut link_torque = [0.0; 3];
        for _ in 0..SUBSTEPS {
            let (q, qd) = (self.q_rad, self.qd_rad_s);
            let (m, bias, gravity) = self.dynamics(&q, &qd);
            let free: V3 = [0, 1, 2].map(|k| {
                torque[k]
                    - bias[k]
                    - gravity[k]
                    - self.d.joints[k].viscous_friction_nm_s_rad * qd[k]
            });
            let accel = solve_spd(&m, &free);
            let mut qd_new = [0.0; 3];
            for k in 0..3 {
                let joint = &self.d.joints[k];
                let free_v = qd[k] + dt * accel[k];
                // Coulomb friction as an impulse that can stop the joint but never reverse it.
                let dv = dt * joint.coulomb_friction_nm / m[k][k];
                qd_new[k] = if free_v.abs() <= dv {
                    0.0
                } else {
                    free_v - dv.copysign(free_v)
                };
                let coulomb = (free_v - qd_new[k]) * m[k][k] / dt;
                let accel_k = (qd_new[k] - qd[k]) / dt;
                // Gearbox output torque, what the link-side load cell feels.
                link_torque[k] = torque[k]
                    - joint.rotor_inertia_kg_m2 * accel_k
                    - joint.viscous_friction_nm_s_rad * qd[k]
                    - coulomb;
            }
            for k in 0..3 {
                let joint = &self.d.joints[k];
                let mut q_new = q[k] + dt * qd_new[k];
                let (lo, hi) = (
                    joint.lower_rad - END_STOP_MARGIN_RAD,
                    joint.upper_rad + END_STOP_MARGIN_RAD,
                );
                if q_new < lo || q_new > hi {
                    q_new = q_new.clamp(lo, hi);
                    qd_new[k] = 0.0;
                }
                self.q_rad[k] = q_new;
            }
            self.qd_rad_s = qd_new;
        }
        for (k, counts) in self.cell_counts.iter_mut().enumerate() {
            let cell = &self.d.joints[k].load_cell;
            let noise: f64 = StandardNormal.sample(&mut self.rng);
            let raw = cell.offset_counts
                + link_torque[k] / cell.scale_nm_per_count
                + cell.noise_counts * noise;
            *counts = raw.round().clamp(0.0, ADC_MAX_COUNTS) as f32;
        }
        self.gripper.step(1e-3);
        self.hold_jaw_at_stop();
        self.time_ms += 1;
    }

    /// The gripper's present opening, 0 closed .. 1 open.
    pub fn gripper_opening(&self) -> f32 {
        self.gripper.opening()
    }

    /// Encoder reading of a joint angle: absolute, quantised, wrapped into 0..ticks_per_rev.
    pub fn encoder_ticks(&self, q_rad: f64) -> u32 {
        let ticks = f64::from(self.d.encoder_ticks_per_rev);
        ((q_rad / std::f64::consts::TAU * ticks)
            .round()
            .rem_euclid(ticks) as u32)
            % self.d.encoder_ticks_per_rev
    }
}

impl Encoders for Plant {
    fn read_raw_ticks(&mut self) -> [u32; 3] {
        self.q_rad.map(|q| self.encoder_ticks(q))
    }
}

impl Motors for Plant {
    fn set_torques(&mut self, torque_nm: [f32; 3]) {
        self.command_nm = torque_nm.map(f64::from);
    }
}

impl LoadCells for Plant {
    fn read_counts(&mut self) -> [f32; 3] {
        self.cell_counts
    }
}

impl GripperServo for Plant {
    fn command(&mut self, open: bool) {
        self.gripper.command(open);
    }
    fn opening(&self) -> f32 {
        self.gripper.opening()
    }
}

impl Clock for Plant {
    fn now_ms(&self) -> u64 {
        self.time_ms
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> Plant {
        let text = include_str!("../../../arborist/data/rbe3001.yaml");
        Plant::new(Description::from_yaml_str(text, "rbe3001.yaml").unwrap(), 0)
    }

    #[test]
    fn an_unpowered_arm_falls_and_a_held_one_does_not() {
        let mut p = plant();
        let start = p.q_rad();
        for _ in 0..200 {
            p.step_1ms();
        }
        assert!(
            p.q_rad()[1] < start[1] - 0.05,
            "the shoulder falls under gravity"
        );
        let mut held = plant();
        let (_, _, g) = held.dynamics(&held.q_rad(), &[0.0; 3]);
        held.set_torques(g.map(|x| x as f32));
        for _ in 0..200 {
            held.step_1ms();
        }
        for k in 0..3 {
            assert!((held.q_rad()[k] - start[k]).abs() < 1e-3, "joint {k} held");
        }
    }

    #[test]
    fn an_object_between_the_jaws_stops_them_until_they_open() {
        let mut p = plant();
        p.set_gripper_obstruction(0.6);
        p.command(false);
        for _ in 0..400 {
            p.step_1ms();
        }
        assert!(
            (p.opening() - 0.6).abs() < 0.01,
            "blocked at {}",
            p.opening()
        );
        p.command(true);
        for _ in 0..30 {
            p.step_1ms();
        }
        assert!(p.opening() > 0.65, "opens from the stop: {}", p.opening());
        p.set_gripper_obstruction(0.0);
        p.command(false);
        for _ in 0..400 {
            p.step_1ms();
        }
        assert!(
            p.opening() < 1e-6,
            "closes fully when empty: {}",
            p.opening()
        );
    }

    #[test]
    fn the_load_cell_feels_the_payload() {
        let mut p = plant();
        p.set_payload(0.2);
        let (_, _, g) = p.dynamics(&p.q_rad(), &[0.0; 3]);
        p.set_torques(g.map(|x| x as f32));
        let mut sum = 0.0;
        for _ in 0..400 {
            p.step_1ms();
            sum += p.read_counts()[1] as f64;
        }
        let cell = &p.description().joints[1].load_cell;
        let measured_nm = (sum / 400.0 - cell.offset_counts) * cell.scale_nm_per_count;
        assert!(
            (measured_nm - g[1]).abs() < 0.01,
            "{measured_nm} vs {}",
            g[1]
        );
    }

    #[test]
    fn energy_is_conserved_without_friction_or_torque() {
        let text = include_str!("../../../arborist/data/rbe3001.yaml");
        let mut d = Description::from_yaml_str(text, "rbe3001.yaml").unwrap();
        for j in d.joints.iter_mut() {
            j.viscous_friction_nm_s_rad = 0.0;
            j.coulomb_friction_nm = 0.0;
        }
        d.home_rad = [0.2, 1.2, 0.5];
        let mut p = Plant::new(d, 0);
        p.qd_rad_s = [1.5, 0.0, 0.0];
        let energy = |p: &Plant| {
            let (m, _, _) = p.dynamics(&p.q_rad, &p.qd_rad_s);
            let kinetic = 0.5
                * (0..3)
                    .map(|r| p.qd_rad_s[r] * mat_vec(&m, &p.qd_rad_s)[r])
                    .sum::<f64>();
            let f = frames(&p.d, &p.q_rad);
            let potential: f64 = (0..3)
                .map(|i| {
                    p.d.joints[i].link_mass_kg
                        * p.d.gravity_m_s2
                        * apply(&f[i + 1], p.d.joints[i].link_com_m)[2]
                })
                .sum();
            kinetic + potential
        };
        let e0 = energy(&p);
        for _ in 0..100 {
            p.step_1ms();
        }
        let e1 = energy(&p);
        assert!((e1 - e0).abs() < 0.01 * e0.abs().max(0.1), "{e0} -> {e1}");
    }
}
