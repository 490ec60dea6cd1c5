//! What the firmware knows about the arm: geometry, masses, limits, the servo drive and default
//! settings, in SI units (f32). The built-in defaults are generated from
//! `arborist/data/rbe3001.yaml`; with the `description` feature a host program (the simulator)
//! builds the same from any description file with [`RobotParams::from_description`].

use crate::drivers::servo::ServoMap;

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

/// PID gains on joint angle producing a servo command u (-1..1): kp 1/rad, ki 1/(rad·s),
/// kd s/rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    pub kp: f32,
    pub ki: f32,
    pub kd: f32,
}

/// One joint, the servo that drives it and the link it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointParams {
    pub dh: Dh,
    /// Joint limits, rad from home (zero reading).
    pub lower_rad: f32,
    pub upper_rad: f32,
    /// Largest speed a setpoint's feed-forward may ask for, rad/s.
    pub max_velocity_rad_s: f32,
    /// Torque the servo holds at the joint with full command (u = 1) at zero speed, N·m: its
    /// stall torque at the supply voltage times the gear reduction.
    pub stall_torque_nm: f32,
    /// Joint speed at full command with no load, rad/s: the servo's no-load speed at the supply
    /// voltage over the gear reduction.
    pub no_load_speed_rad_s: f32,
    /// A pulse above stop turns this joint toward -q (the description's motor_polarity -1).
    pub motor_reversed: bool,
    /// The encoder's raw ticks grow toward -q (the description's encoder_polarity -1).
    pub encoder_reversed: bool,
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
    /// The joint servos' pulse mapping (shared by the three joints).
    pub servo: ServoMap,
    /// The joint servos' PWM period, ms (TIM1, one period for all three).
    pub servo_period_ms: f32,
    /// The gripper servo's pulse when open and when closed, µs, and its PWM period, ms.
    pub gripper_open_us: f32,
    pub gripper_closed_us: f32,
    pub gripper_period_ms: f32,
    /// Gripper full open-to-close travel time, s (for the simulator's jaw; the board has no
    /// sensor).
    pub gripper_travel_s: f32,
    /// Default host silence after which the arm is held, ms.
    pub watchdog_ms: u32,
    /// Default number of load-cell samples averaged per status reply.
    pub load_cell_samples: u32,
    /// Default state of the gravity feed-forward.
    pub gravity_compensation: bool,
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

#[cfg(feature = "description")]
impl RobotParams {
    /// The firmware's view of a robot description (what `build.rs` bakes in as
    /// [`RobotParams::BUILT_IN`] for the shipped one).
    pub fn from_description(d: &arborist_description::Description) -> Self {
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
                max_velocity_rad_s: j.max_velocity_rad_s as f32,
                stall_torque_nm: j.stall_torque_nm as f32,
                no_load_speed_rad_s: j.no_load_speed_rad_s as f32,
                motor_reversed: j.motor_polarity < 0,
                encoder_reversed: j.encoder_polarity < 0,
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
            servo: ServoMap {
                reverse_us: d.drive.pulse_clamp_us[0] as f32,
                stop_us: d.drive.stop_pulse_us as f32,
                forward_us: d.drive.pulse_clamp_us[1] as f32,
                min_offset_us: d.drive.min_pulse_offset_us as f32,
            },
            servo_period_ms: d.drive.pwm_period_ms as f32,
            gripper_open_us: d.gripper.open_pulse_us as f32,
            gripper_closed_us: d.gripper.closed_pulse_us as f32,
            gripper_period_ms: d.gripper.pwm_period_ms as f32,
            gripper_travel_s: d.gripper.travel_time_s as f32,
            watchdog_ms: d.firmware.watchdog_ms,
            load_cell_samples: d.firmware.load_cell_samples,
            gravity_compensation: d.firmware.gravity_compensation,
        }
    }
}
