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

/// The point masses (kg), their positions and their linear-velocity Jacobians (columns: joints).
pub fn masses(d: &Description, q: &V3, payload_kg: f64) -> [(f64, M3); 4] {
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

/// Mass matrix (kg·m², rotor inertia included), velocity bias and gravity holding torques
/// (N·m) at `q`, `qd`, with `payload_kg` at the tool.
pub fn dynamics(d: &Description, q: &V3, qd: &V3, payload_kg: f64) -> (M3, V3, V3) {
    let now = masses(d, q, payload_kg);
    let h = 1e-6;
    let ahead_q = [0, 1, 2].map(|k| q[k] + h * qd[k]);
    let ahead = masses(d, &ahead_q, payload_kg);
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
        let g = transpose_vec(jac, &[0.0, 0.0, d.gravity_m_s2]);
        for k in 0..3 {
            bias[k] += mass * b[k];
            gravity[k] += mass * g[k];
        }
    }
    for (k, row) in m.iter_mut().enumerate() {
        row[k] += d.joints[k].rotor_inertia_kg_m2;
    }
    (m, bias, gravity)
}
