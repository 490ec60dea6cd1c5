//! Rigid-body dynamics of the arm: point masses (links and payload) on the DH chain. Gives the
//! mass matrix, the velocity bias (Coriolis and centrifugal) and the gravity holding torques.

use arborist_description::Description;

pub type V3 = [f64; 3];
pub type M3 = [[f64; 3]; 3];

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
pub fn frames(d: &Description, q: &V3) -> [(M3, V3); 4] {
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

pub fn apply((r, p): &(M3, V3), v: V3) -> V3 {
    let mut out = *p;
    for (o, row) in out.iter_mut().zip(r.iter()) {
        *o += row[0] * v[0] + row[1] * v[1] + row[2] * v[2];
    }
    out
}

/// The point masses (kg) and their linear-velocity Jacobians (columns: joints).
#[cfg(test)]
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

pub fn mat_vec(m: &M3, v: &V3) -> V3 {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

#[cfg(test)]
fn transpose_vec(m: &M3, v: &V3) -> V3 {
    [0, 1, 2].map(|c| m[0][c] * v[0] + m[1][c] * v[1] + m[2][c] * v[2])
}

/// Solve the symmetric positive-definite system `m x = b` (Cholesky).
pub fn solve_spd(m: &M3, b: &V3) -> V3 {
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

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: V3, k: f64) -> V3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// Mass matrix (kg·m², rotor inertia included), velocity bias (Coriolis and centrifugal,
/// J^T m dJ/dt qd) and gravity holding torques (N·m) at `q`, `qd`, with `payload_kg` at the tool.
/// dJ/dt qd is analytic: joint k's axis z_k turns with its frame's angular velocity w_k, so
/// d/dt [z_k x (p - o_k)] = (w_k x z_k) x (p - o_k) + z_k x (dp/dt - do_k/dt).
pub fn dynamics(d: &Description, q: &V3, qd: &V3, payload_kg: f64) -> (M3, V3, V3) {
    let f = frames(d, q);
    let z: [V3; 3] = [0, 1, 2].map(|k| [f[k].0[0][2], f[k].0[1][2], f[k].0[2][2]]);
    let o: [V3; 3] = [f[0].1, f[1].1, f[2].1];
    // Angular velocity of frame k and the velocity of its origin, from the joints before it.
    let mut w = [[0.0; 3]; 3];
    let mut o_dot = [[0.0; 3]; 3];
    for k in 1..3 {
        for i in 0..k {
            w[k] = add(w[k], scale(z[i], qd[i]));
            o_dot[k] = add(o_dot[k], scale(cross(z[i], sub(o[k], o[i])), qd[i]));
        }
    }
    let mut points = [(0.0, [0.0; 3], 0); 4];
    for i in 0..3 {
        points[i] = (
            d.joints[i].link_mass_kg,
            apply(&f[i + 1], d.joints[i].link_com_m),
            i,
        );
    }
    points[3] = (payload_kg, f[3].1, 2);
    let mut m = [[0.0; 3]; 3];
    let mut bias = [0.0; 3];
    let mut gravity = [0.0; 3];
    for (mass, p, last) in points {
        if mass == 0.0 {
            continue;
        }
        let mut columns = [[0.0; 3]; 3];
        let mut p_dot = [0.0; 3];
        for k in 0..=last {
            columns[k] = cross(z[k], sub(p, o[k]));
            p_dot = add(p_dot, scale(columns[k], qd[k]));
        }
        let mut jdot_qd = [0.0; 3];
        for k in 0..=last {
            let turning = cross(cross(w[k], z[k]), sub(p, o[k]));
            let sliding = cross(z[k], sub(p_dot, o_dot[k]));
            jdot_qd = add(jdot_qd, scale(add(turning, sliding), qd[k]));
        }
        let dot = |a: &V3, b: &V3| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        for r in 0..=last {
            for c in 0..=last {
                m[r][c] += mass * dot(&columns[r], &columns[c]);
            }
            bias[r] += mass * dot(&columns[r], &jdot_qd);
            gravity[r] += mass * columns[r][2] * d.gravity_m_s2;
        }
    }
    for (k, row) in m.iter_mut().enumerate() {
        row[k] += d.joints[k].rotor_inertia_kg_m2;
    }
    (m, bias, gravity)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The velocity bias by finite differences of the Jacobians: a reference for the analytic one.
    fn bias_by_differences(d: &Description, q: &V3, qd: &V3, payload_kg: f64) -> V3 {
        let h = 1e-7;
        let ahead = [0, 1, 2].map(|k| q[k] + h * qd[k]);
        let (now, next) = (masses(d, q, payload_kg), masses(d, &ahead, payload_kg));
        let mut bias = [0.0; 3];
        for ((mass, jac), (_, jac_next)) in now.iter().zip(next.iter()) {
            let (v, v_next) = (mat_vec(jac, qd), mat_vec(jac_next, qd));
            let jdot_qd = [0, 1, 2].map(|k| (v_next[k] - v[k]) / h);
            let b = transpose_vec(jac, &jdot_qd);
            for k in 0..3 {
                bias[k] += mass * b[k];
            }
        }
        bias
    }

    proptest::proptest! {
        #[test]
        fn the_analytic_velocity_bias_matches_finite_differences(
            q in proptest::array::uniform3(-2.0f64..2.0),
            qd in proptest::array::uniform3(-3.0f64..3.0),
            payload in 0.0f64..1.0,
        ) {
            let text = include_str!("../../../arborist/data/rbe3001.yaml");
            let d = Description::from_yaml_str(text, "rbe3001.yaml").unwrap();
            let (m, bias, gravity) = dynamics(&d, &q, &qd, payload);
            let reference = bias_by_differences(&d, &q, &qd, payload);
            for k in 0..3 {
                proptest::prop_assert!((bias[k] - reference[k]).abs() < 1e-4, "{bias:?} vs {reference:?}");
                proptest::prop_assert!(m[k][k] > 0.0 && gravity[k].is_finite());
            }
        }
    }
}
