//! The firmware: the servers that answer the host's reports and the 1 kHz control tick.
//!
//! Call [`Firmware::tick`] once per millisecond (the board's timer interrupt, the simulator's
//! step) and [`Firmware::handle`] with every report from the host; the latter returns the reply.
//! A rejected report gets an error reply (ID 99) and changes nothing, not even the watchdog.

use crate::filters::{wrap_ticks, LoadCellAverager, VelocityFilter};
use crate::gravity::holding_torques;
use crate::hal::Hardware;
use crate::params::{Gains, RobotParams, JOINTS};
use crate::pid::{Pid, PidInput};
use crate::report::{Reject, Report};
use crate::spec::{self, REPORT_BYTES};

/// Settings the host changes through the pid_config server.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    pub gains: [Gains; JOINTS],
    pub gravity_compensation: bool,
    /// Load-cell samples averaged per status reply, 1..=64.
    pub load_cell_samples: u32,
    /// Host silence after which the arm is held, ms.
    pub watchdog_ms: u32,
}

impl Config {
    /// The defaults the robot description gives.
    pub fn from_params(params: &RobotParams) -> Self {
        Config {
            gains: [
                params.joints[0].gains,
                params.joints[1].gains,
                params.joints[2].gains,
            ],
            gravity_compensation: params.gravity_compensation,
            load_cell_samples: params.load_cell_samples,
            watchdog_ms: params.watchdog_ms,
        }
    }
}

/// Everything the firmware remembers. Compared before and after a rejected report in tests.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub config: Config,
    /// Raw encoder ticks at which each joint reads zero.
    pub home_offset_ticks: [f32; JOINTS],
    /// PID targets, rad from home, and their velocity feed-forward, rad/s.
    pub setpoint_rad: [f32; JOINTS],
    pub setpoint_velocity_rad_s: [f32; JOINTS],
    /// Last raw encoder reading, ticks.
    pub raw_ticks: [f32; JOINTS],
    /// Measured joint angles, ticks from home, and speeds, ticks/s.
    pub position_ticks: [f32; JOINTS],
    pub velocity: [VelocityFilter; JOINTS],
    pub pid: [Pid; JOINTS],
    pub load_cells: LoadCellAverager,
    /// Last motor torques commanded, N·m.
    pub torque_nm: [f32; JOINTS],
    pub torque_saturated: bool,
    /// Time of the last accepted report, ms.
    pub last_host_ms: u64,
    pub watchdog_hold: bool,
    /// The gripper's last command: open (true) or closed.
    pub gripper_open: bool,
}

/// The firmware core driving hardware `H`.
#[derive(Debug, Clone, PartialEq)]
pub struct Firmware<H> {
    params: RobotParams,
    state: State,
    hw: H,
}

impl<H: Hardware> Firmware<H> {
    /// Power up: read the sensors once and hold the pose the arm is in.
    pub fn new(params: RobotParams, mut hw: H) -> Self {
        let raw = hw.read_raw_ticks().map(|t| t as f32);
        let now = hw.now_ms();
        let mut load_cells = LoadCellAverager::new();
        load_cells.push(hw.read_counts());
        let ticks = params.ticks_per_rev as f32;
        let position_ticks = raw.map(|r| wrap_ticks(r, ticks));
        let rad_per_tick = params.rad_per_tick();
        let state = State {
            config: Config::from_params(&params),
            home_offset_ticks: [0.0; JOINTS],
            setpoint_rad: position_ticks.map(|p| p * rad_per_tick),
            setpoint_velocity_rad_s: [0.0; JOINTS],
            raw_ticks: raw,
            position_ticks,
            velocity: raw.map(VelocityFilter::new),
            pid: [Pid::default(); JOINTS],
            load_cells,
            torque_nm: [0.0; JOINTS],
            torque_saturated: false,
            last_host_ms: now,
            watchdog_hold: false,
            gripper_open: hw.opening() >= 0.5,
        };
        Firmware { params, state, hw }
    }

    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn hardware(&self) -> &H {
        &self.hw
    }

    /// The hardware, for the simulator's plant step and the board's peripheral interrupts.
    pub fn hardware_mut(&mut self) -> &mut H {
        &mut self.hw
    }

    /// Control period, s.
    pub const DT_S: f32 = 0.001;

    /// One 1 ms control step: sense, watchdog, PID (+ gravity feed-forward), actuate.
    pub fn tick(&mut self) {
        let ticks_per_rev = self.params.ticks_per_rev as f32;
        let rad_per_tick = self.params.rad_per_tick();
        let s = &mut self.state;
        let raw = self.hw.read_raw_ticks();
        for j in 0..JOINTS {
            let r = raw[j] as f32;
            s.raw_ticks[j] = r;
            s.velocity[j].update(r, ticks_per_rev, Self::DT_S);
            s.position_ticks[j] = wrap_ticks(r - s.home_offset_ticks[j], ticks_per_rev);
        }
        s.load_cells.push(self.hw.read_counts());

        let now = self.hw.now_ms();
        let silent_ms = now.saturating_sub(s.last_host_ms);
        if !s.watchdog_hold && silent_ms > u64::from(s.config.watchdog_ms) {
            s.watchdog_hold = true;
            s.setpoint_rad = s.position_ticks.map(|p| p * rad_per_tick);
            s.setpoint_velocity_rad_s = [0.0; JOINTS];
        }

        let q = s.position_ticks.map(|p| p * rad_per_tick);
        let feedforward = if s.config.gravity_compensation {
            holding_torques(&self.params, &q, 0.0)
        } else {
            [0.0; JOINTS]
        };
        let mut saturated = false;
        for j in 0..JOINTS {
            let input = PidInput {
                setpoint_rad: s.setpoint_rad[j],
                setpoint_velocity_rad_s: s.setpoint_velocity_rad_s[j],
                position_rad: q[j],
                velocity_rad_s: s.velocity[j].velocity_ticks_s() * rad_per_tick,
                feedforward_nm: feedforward[j],
                limit_nm: self.params.joints[j].max_torque_nm,
                dt_s: Self::DT_S,
            };
            let out = s.pid[j].update(&s.config.gains[j], &input);
            s.torque_nm[j] = out.torque_nm;
            saturated |= out.saturated;
        }
        s.torque_saturated = saturated;
        self.hw.set_torques(s.torque_nm);
    }

    /// Answer one report from the host (any length; exactly 64 bytes is valid).
    pub fn handle(&mut self, request: &[u8]) -> [u8; REPORT_BYTES] {
        let reply = match Report::decode(request).and_then(|r| self.serve(&r)) {
            Ok(reply) => reply,
            Err(reject) => reject.reply(),
        };
        reply.encode()
    }

    /// Dispatch a decoded report to its server. Validation happens before any change.
    pub fn serve(&mut self, request: &Report) -> Result<Report, Reject> {
        let reply = match request.id {
            spec::status::ID => self.state_reply(spec::status::ID),
            spec::setpoint::ID => self.setpoint(request)?,
            spec::pid_config::ID => self.pid_config(request)?,
            spec::calibration::ID => self.calibration(request)?,
            spec::gripper::ID => self.gripper(request)?,
            id => return Err(Reject::new(id, spec::reasons::UNKNOWN_SERVER, None)),
        };
        self.state.last_host_ms = self.hw.now_ms();
        Ok(reply)
    }

    /// Status flags, see `spec::flags`.
    pub fn flags(&self) -> u32 {
        let s = &self.state;
        let target = if s.gripper_open { 1.0 } else { 0.0 };
        let mut flags = 0;
        if s.watchdog_hold {
            flags |= spec::flags::WATCHDOG_HOLD;
        }
        if s.config.gravity_compensation {
            flags |= spec::flags::GRAVITY_COMPENSATION;
        }
        if s.torque_saturated {
            flags |= spec::flags::TORQUE_SATURATED;
        }
        if self.hw.opening() != target {
            flags |= spec::flags::GRIPPER_MOVING;
        }
        flags
    }

    fn state_reply(&self, id: u32) -> Report {
        use spec::status::reply as r;
        let s = &self.state;
        let mut out = Report::empty(id);
        let torque = s.load_cells.mean(s.config.load_cell_samples as usize);
        for j in 0..JOINTS {
            out.slots[r::POSITION[j]] = s.position_ticks[j];
            out.slots[r::VELOCITY[j]] = s.velocity[j].velocity_ticks_s();
            out.slots[r::TORQUE[j]] = torque[j];
        }
        out.slots[r::FLAGS] = self.flags() as f32;
        out.slots[r::GRIPPER_OPENING] = self.hw.opening();
        out.slots[r::UPTIME] = self.hw.now_ms() as f32 * 1e-3;
        out
    }

    fn setpoint(&mut self, request: &Report) -> Result<Report, Reject> {
        use spec::setpoint::request as r;
        request.validate(r::FIELDS)?;
        let rad_per_tick = self.params.rad_per_tick();
        // Half a micro-tick of slack so a limit converted on the host still passes.
        let slack = 1e-3;
        for (j, joint) in self.params.joints.iter().enumerate() {
            let ticks = request.slots[r::POSITION[j]];
            let lower = joint.lower_rad / rad_per_tick - slack;
            let upper = joint.upper_rad / rad_per_tick + slack;
            if !(lower..=upper).contains(&ticks) {
                return Err(Reject::new(
                    request.id,
                    spec::reasons::OUT_OF_LIMITS,
                    Some(r::POSITION[j]),
                ));
            }
        }
        let s = &mut self.state;
        for j in 0..JOINTS {
            s.setpoint_rad[j] = request.slots[r::POSITION[j]] * rad_per_tick;
            s.setpoint_velocity_rad_s[j] = request.slots[r::VELOCITY[j]] * rad_per_tick;
        }
        s.watchdog_hold = false;
        Ok(self.state_reply(request.id))
    }

    fn pid_config(&mut self, request: &Report) -> Result<Report, Reject> {
        use spec::pid_config::request as r;
        request.validate(r::FIELDS)?;
        let slot = |i: usize| request.slots[i];
        let s = &mut self.state;
        for j in 0..JOINTS {
            let gains = Gains {
                kp: slot(r::KP[j]),
                ki: slot(r::KI[j]),
                kd: slot(r::KD[j]),
            };
            if gains.ki != s.config.gains[j].ki {
                s.pid[j].reset();
            }
            s.config.gains[j] = gains;
        }
        s.config.gravity_compensation = slot(r::GRAVITY_COMPENSATION) != 0.0;
        s.config.load_cell_samples = slot(r::LOAD_CELL_SAMPLES) as u32;
        s.config.watchdog_ms = slot(r::WATCHDOG_MS) as u32;
        Ok(self.config_reply(request.id))
    }

    fn config_reply(&self, id: u32) -> Report {
        use spec::pid_config::reply as r;
        let c = &self.state.config;
        let mut out = Report::empty(id);
        for j in 0..JOINTS {
            out.slots[r::KP[j]] = c.gains[j].kp;
            out.slots[r::KI[j]] = c.gains[j].ki;
            out.slots[r::KD[j]] = c.gains[j].kd;
        }
        out.slots[r::GRAVITY_COMPENSATION] = if c.gravity_compensation { 1.0 } else { 0.0 };
        out.slots[r::LOAD_CELL_SAMPLES] = c.load_cell_samples as f32;
        out.slots[r::WATCHDOG_MS] = c.watchdog_ms as f32;
        out
    }

    fn calibration(&mut self, request: &Report) -> Result<Report, Reject> {
        use spec::calibration::request as r;
        request.validate(r::FIELDS)?;
        let ticks_per_rev = self.params.ticks_per_rev as f32;
        let rad_per_tick = self.params.rad_per_tick();
        let s = &mut self.state;
        for j in 0..JOINTS {
            let shift = request.slots[r::POSITION[j]];
            let home = libm::fmodf(s.home_offset_ticks[j] + shift, ticks_per_rev);
            s.home_offset_ticks[j] = if home < 0.0 {
                home + ticks_per_rev
            } else {
                home
            };
            // The arm has not moved: its pose and target now read `shift` lower.
            s.position_ticks[j] =
                wrap_ticks(s.raw_ticks[j] - s.home_offset_ticks[j], ticks_per_rev);
            s.setpoint_rad[j] -= shift * rad_per_tick;
        }
        let mut out = Report::empty(request.id);
        for j in 0..JOINTS {
            out.slots[spec::calibration::reply::HOME_OFFSET[j]] = s.home_offset_ticks[j];
        }
        Ok(out)
    }

    fn gripper(&mut self, request: &Report) -> Result<Report, Reject> {
        use spec::gripper::request as r;
        request.validate(r::FIELDS)?;
        let command = request.slots[r::COMMAND];
        let open = command == r::COMMAND_OPEN;
        self.state.gripper_open = open;
        self.hw.command(open);
        let mut out = Report::empty(request.id);
        out.slots[spec::gripper::reply::COMMAND] = command;
        out.slots[spec::gripper::reply::GRIPPER_OPENING] = self.hw.opening();
        Ok(out)
    }
}
