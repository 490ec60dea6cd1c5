//! What the firmware knows about the arm: geometry, masses, limits and default settings, in SI
//! units (f32). The built-in defaults are generated from `arborist/data/rbe3001.yaml`.

/// Number of joints.
pub const JOINTS: usize = 3;

/// One standard DH row: T = Rz(theta + theta_offset) Tz(d) Tx(a) Rx(alpha). rad and m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dh {
    pub theta_offset_rad: f32,
    pub d_m: f32,
    pub a_m: f32,
    pub alpha_rad: f32,
}

/// PID gains on joint angle: kp N·m/rad, ki N·m/(rad·s), kd N·m·s/rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    pub kp: f32,
    pub ki: f32,
    pub kd: f32,
}

/// One joint and the link it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointParams {
    pub dh: Dh,
    /// Joint limits, rad from home (zero reading).
    pub lower_rad: f32,
    pub upper_rad: f32,
    /// The PID output saturates here, N·m.
    pub max_torque_nm: f32,
    pub link_mass_kg: f32,
    /// Link centre of mass in the joint's own DH frame (frame i), m.
    pub link_com_m: [f32; 3],
    /// Default gains.
    pub gains: Gains,
}

/// The arm and the firmware's default settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotParams {
    pub joints: [JointParams; JOINTS],
    /// Encoder resolution, ticks per revolution.
    pub ticks_per_rev: u32,
    pub gravity_m_s2: f32,
    /// Default host silence after which the arm is held, ms.
    pub watchdog_ms: u32,
    /// Default number of load-cell samples averaged per status reply.
    pub load_cell_samples: u32,
    /// Default state of the gravity feed-forward.
    pub gravity_compensation: bool,
    /// Gripper full open-to-close travel time, s.
    pub gripper_travel_s: f32,
}

include!(concat!(env!("OUT_DIR"), "/robot_defaults.rs"));

impl RobotParams {
    /// Encoder resolution, rad per tick.
    pub fn rad_per_tick(&self) -> f32 {
        core::f32::consts::TAU / self.ticks_per_rev as f32
    }
}

impl Default for RobotParams {
    fn default() -> Self {
        Self::BUILT_IN
    }
}
