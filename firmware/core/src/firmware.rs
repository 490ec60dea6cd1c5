//! The firmware: the servers that answer the host's reports and the 1 kHz control tick.
//!
//! Call [`Firmware::tick`] once per millisecond (the board's timer interrupt, the simulator's
//! step) and [`Firmware::handle`] with every report from the host; the latter returns the reply.
//! A rejected report gets an error reply (ID 99) and changes nothing, not even the watchdog.
//!
//! Safety, in the order the tick applies it: every servo output is at stop (1.5 ms) from
//! power-up until the arm is calibrated and a setpoint with enable = 1 arrives; a joint whose
//! encoder faults is at stop until a good reading and a new setpoint; the velocity feed-forward
//! stops adding `feedforward_ttl_ms` after its setpoint; drive toward a passed limit is cut; a
//! joint driven toward its setpoint that runs away from it is stopped; host silence holds the
//! pose.

use crate::drivers::adc;
use crate::drivers::encoder::{self, EncoderFault};
use crate::filters::{wrap_ticks, LoadCellAverager};
use crate::hal::Hardware;
use crate::model::{command_for_speed, gravity_commands};
use crate::params::{Gains, RobotParams, JOINTS};
use crate::pid::{Pid, PidInput};
use crate::report::{Reject, Report};
use crate::safety::{cut_toward_limit, stop_pulses_us, RunawayGuard};
use crate::spec::{self, REPORT_BYTES};
use crate::storage::{self, CalibrationRecord};
use crate::velocity::TickIntervalVelocity;

/// The velocity feed-forward's default time-to-live, ms.
pub const DEFAULT_FEEDFORWARD_TTL_MS: u32 = 100;

/// Settings the host changes through the pid_config server.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    pub gains: [Gains; JOINTS],
    pub gravity_compensation: bool,
    /// Load-cell samples averaged per status reply, 1..=64.
    pub load_cell_samples: u32,
    /// Host silence after which the arm is held, ms.
    pub watchdog_ms: u32,
    /// The velocity feed-forward stops adding this long after its setpoint, ms.
    pub feedforward_ttl_ms: u32,
    /// Mass held at the tool, kg, in the gravity feed-forward.
    pub payload_kg: f32,
    /// A pulse above stop turns joint j toward -q.
    pub motor_reversed: [bool; JOINTS],
    /// Joint j's encoder counts down as q grows.
    pub encoder_reversed: [bool; JOINTS],
}

impl Config {
    /// The defaults the robot description gives.
    pub fn from_params(params: &RobotParams) -> Self {
        Config {
            gains: params.joints.map(|j| j.gains),
            gravity_compensation: params.gravity_compensation,
            load_cell_samples: params.load_cell_samples,
            watchdog_ms: params.watchdog_ms,
            feedforward_ttl_ms: DEFAULT_FEEDFORWARD_TTL_MS,
            payload_kg: 0.0,
            motor_reversed: params.joints.map(|j| j.motor_reversed),
            encoder_reversed: params.joints.map(|j| j.encoder_reversed),
        }
    }

    /// The protocol's polarity_mask: bit j motor j reversed, bit 3 + j encoder j reversed.
    pub fn polarity_mask(&self) -> u32 {
        (0..JOINTS).fold(0, |mask, j| {
            mask | u32::from(self.motor_reversed[j]) << j
                | u32::from(self.encoder_reversed[j]) << (JOINTS + j)
        })
    }

    fn encoder_mask(&self) -> u8 {
        (self.polarity_mask() >> JOINTS) as u8
    }
}

/// Everything the firmware remembers. Compared before and after a rejected report in tests.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub config: Config,
    /// The home offsets are valid (set by the calibration server or loaded from flash).
    pub calibrated: bool,
    /// Flash holds the calibration in force.
    pub stored: bool,
    /// The drives follow the controller; false: every output at stop.
    pub enabled: bool,
    /// Raw encoder ticks (after polarity) at which each joint reads zero.
    pub home_offset_ticks: [f32; JOINTS],
    /// PID targets, rad from home, their velocity feed-forward, rad/s, and when they came, ms.
    pub setpoint_rad: [f32; JOINTS],
    pub feedforward_rad_s: [f32; JOINTS],
    pub setpoint_ms: u64,
    /// Last good reading of each encoder, description ticks before polarity.
    pub raw_ticks: [u32; JOINTS],
    /// Measured joint angles, ticks from home (last good reading).
    pub position_ticks: [f32; JOINTS],
    pub velocity: [TickIntervalVelocity; JOINTS],
    /// The last reading of each encoder, good or the fault it reported.
    pub last_reading: [Result<u16, EncoderFault>; JOINTS],
    /// Latched encoder fault: drive at stop until a good reading and a new setpoint.
    pub encoder_fault: [bool; JOINTS],
    /// Measured beyond a joint limit this tick.
    pub limit_stop: [bool; JOINTS],
    pub runaway: [RunawayGuard; JOINTS],
    /// Latched runaway: drive at stop until the drives are disabled and enabled again.
    pub runaway_stop: [bool; JOINTS],
    pub pid: [Pid; JOINTS],
    pub load_cells: LoadCellAverager,
    /// Last good load-cell conversion, counts (kept through a failed one).
    pub last_counts: [f32; JOINTS],
    /// Servo commands this tick (-1..1, positive toward +q) and the pulses sent, µs.
    pub command: [f32; JOINTS],
    pub pulse_us: [f32; JOINTS],
    pub drive_saturated: bool,
    pub feedforward_expired: bool,
    /// Time of the last accepted report, ms.
    pub last_host_ms: u64,
    pub watchdog_hold: bool,
    /// The gripper's last command: open (true) or closed.
    pub gripper_open: bool,
    /// The last reset was by the independent watchdog.
    pub iwdg_reset: bool,
}

/// The firmware core driving hardware `H`.
#[derive(Debug, Clone, PartialEq)]
pub struct Firmware<H> {
    params: RobotParams,
    state: State,
    hw: H,
}

impl<H: Hardware> Firmware<H> {
    /// Power up: outputs at stop, read the sensors once, load a stored calibration.
    pub fn new(params: RobotParams, mut hw: H) -> Self {
        let stop = stop_pulses_us(&params);
        hw.set_joint_pulses_us(stop);
        hw.set_gripper_pulse_us(params.gripper_open_us);
        let now = hw.now_ms();
        let config = Config::from_params(&params);
        let state = State {
            config,
            calibrated: false,
            stored: false,
            enabled: false,
            home_offset_ticks: [0.0; JOINTS],
            setpoint_rad: [0.0; JOINTS],
            feedforward_rad_s: [0.0; JOINTS],
            setpoint_ms: now,
            raw_ticks: [0; JOINTS],
            position_ticks: [0.0; JOINTS],
            velocity: [TickIntervalVelocity::new(0, now); JOINTS],
            last_reading: [Ok(0); JOINTS],
            encoder_fault: [false; JOINTS],
            limit_stop: [false; JOINTS],
            runaway: [RunawayGuard::default(); JOINTS],
            runaway_stop: [false; JOINTS],
            pid: [Pid::default(); JOINTS],
            load_cells: LoadCellAverager::new(),
            last_counts: [0.0; JOINTS],
            command: [0.0; JOINTS],
            pulse_us: stop,
            drive_saturated: false,
            feedforward_expired: false,
            last_host_ms: now,
            watchdog_hold: false,
            gripper_open: true,
            iwdg_reset: hw.reset_by_watchdog(),
        };
        let mut fw = Firmware { params, state, hw };
        fw.load_calibration();
        fw.sense();
        for j in 0..JOINTS {
            fw.state.velocity[j] = TickIntervalVelocity::new(fw.polarised_ticks(j), now);
        }
        fw.hold_present_pose();
        fw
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

    /// One 1 ms control step: sense, watchdog, control with the safety rules, actuate.
    pub fn tick(&mut self) {
        self.sense();
        let now = self.hw.now_ms();
        let s = &mut self.state;
        let silent_ms = now.saturating_sub(s.last_host_ms);
        if !s.watchdog_hold && silent_ms > u64::from(s.config.watchdog_ms) {
            s.watchdog_hold = true;
            self.hold_present_pose();
        }
        self.control(now);
    }

    /// Read the encoders (position and speed from good readings only) and the load cells.
    fn sense(&mut self) {
        let now = self.hw.now_ms();
        let ticks_per_rev = self.params.ticks_per_rev;
        for j in 0..JOINTS {
            let reading = encoder::read_angle(&mut self.hw, j);
            self.state.last_reading[j] = reading;
            match reading {
                Ok(counts) => {
                    self.state.raw_ticks[j] = encoder::counts_to_ticks(counts, ticks_per_rev);
                    let ticks = self.polarised_ticks(j);
                    self.state.velocity[j].update(ticks, ticks_per_rev, now);
                    self.state.position_ticks[j] = self.position_from_raw(j);
                }
                Err(_) => self.state.encoder_fault[j] = true,
            }
        }
        for j in 0..JOINTS {
            if let Some(counts) = self.hw.convert(j).and_then(adc::counts) {
                self.state.last_counts[j] = counts;
            }
        }
        self.state.load_cells.push(self.state.last_counts);
    }

    /// Joint j's last good reading after its encoder polarity, ticks 0..ticks_per_rev.
    fn polarised_ticks(&self, j: usize) -> u32 {
        let rev = self.params.ticks_per_rev;
        let raw = self.state.raw_ticks[j] % rev;
        if self.state.config.encoder_reversed[j] {
            (rev - raw) % rev
        } else {
            raw
        }
    }

    fn position_from_raw(&self, j: usize) -> f32 {
        let ticks = self.polarised_ticks(j) as f32;
        wrap_ticks(
            ticks - self.state.home_offset_ticks[j],
            self.params.ticks_per_rev as f32,
        )
    }

    /// Target the present pose with no feed-forward (power-up, watchdog hold, disable).
    fn hold_present_pose(&mut self) {
        let rad_per_tick = self.params.rad_per_tick();
        let s = &mut self.state;
        s.setpoint_rad = s.position_ticks.map(|p| p * rad_per_tick);
        s.feedforward_rad_s = [0.0; JOINTS];
    }

    /// Every output to stop and the controller forgotten, until an enabled setpoint.
    fn disable(&mut self) {
        self.state.enabled = false;
        for pid in self.state.pid.iter_mut() {
            pid.reset();
        }
        self.hold_present_pose();
        self.stop_outputs();
    }

    fn stop_outputs(&mut self) {
        let stop = stop_pulses_us(&self.params);
        self.state.command = [0.0; JOINTS];
        self.state.pulse_us = stop;
        self.hw.set_joint_pulses_us(stop);
    }

    fn control(&mut self, now: u64) {
        let rad_per_tick = self.params.rad_per_tick();
        let params = &self.params;
        let s = &mut self.state;
        let q = s.position_ticks.map(|p| p * rad_per_tick);
        let feedforward_live =
            now.saturating_sub(s.setpoint_ms) <= u64::from(s.config.feedforward_ttl_ms);
        s.feedforward_expired = !feedforward_live && s.feedforward_rad_s.iter().any(|v| *v != 0.0);
        let feedforward = if feedforward_live {
            s.feedforward_rad_s
        } else {
            [0.0; JOINTS]
        };
        let gravity = if s.config.gravity_compensation {
            gravity_commands(params, &q, s.config.payload_kg)
        } else {
            [0.0; JOINTS]
        };
        let mut saturated = false;
        for j in 0..JOINTS {
            let joint = &params.joints[j];
            let speed = s.velocity[j].velocity_ticks_s() * rad_per_tick;
            let drives = s.enabled && !s.encoder_fault[j] && !s.runaway_stop[j];
            let mut u = 0.0;
            if drives {
                let input = PidInput {
                    setpoint_rad: s.setpoint_rad[j],
                    setpoint_velocity_rad_s: feedforward[j],
                    position_rad: q[j],
                    velocity_rad_s: speed,
                    feedforward: gravity[j] + command_for_speed(joint, feedforward[j]),
                    limit: 1.0,
                    dt_s: Self::DT_S,
                };
                let out = s.pid[j].update(&s.config.gains[j], &input);
                saturated |= out.saturated;
                u = out.command;
            } else {
                s.pid[j].reset();
                s.runaway[j].reset();
            }
            let (cut, beyond) = cut_toward_limit(u, q[j], joint.lower_rad, joint.upper_rad);
            s.limit_stop[j] = beyond && s.calibrated;
            if s.calibrated {
                u = cut;
            }
            if drives && s.runaway[j].update(s.setpoint_rad[j] - q[j], speed, u) {
                s.runaway_stop[j] = true;
                s.pid[j].reset();
                u = 0.0;
            }
            s.command[j] = u;
            let signed = if s.config.motor_reversed[j] { -u } else { u };
            s.pulse_us[j] = params.servo.pulse(signed).us;
        }
        s.drive_saturated = saturated;
        self.hw.set_joint_pulses_us(self.state.pulse_us);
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
        use spec::flags as f;
        let s = &self.state;
        let mut flags = 0;
        for (set, bit) in [
            (s.watchdog_hold, f::WATCHDOG_HOLD),
            (s.config.gravity_compensation, f::GRAVITY_COMPENSATION),
            (s.drive_saturated, f::DRIVE_SATURATED),
            (s.calibrated, f::CALIBRATED),
            (s.enabled, f::ENABLED),
            (s.feedforward_expired, f::FEEDFORWARD_EXPIRED),
            (s.iwdg_reset, f::IWDG_RESET),
        ] {
            if set {
                flags |= bit;
            }
        }
        for j in 0..JOINTS {
            for (set, bits) in [
                (s.encoder_fault[j], f::ENCODER_FAULT),
                (s.limit_stop[j], f::LIMIT_STOP),
                (s.runaway_stop[j], f::RUNAWAY_STOP),
            ] {
                if set {
                    flags |= bits[j];
                }
            }
        }
        flags
    }

    /// The joint servo pulses to write when everything else has failed (the board's panic
    /// handler): stop on every joint.
    pub fn panic_pulses_us(&self) -> [f32; JOINTS] {
        stop_pulses_us(&self.params)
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
            out.slots[r::DRIVE[j]] = s.command[j];
        }
        out.slots[r::FLAGS] = self.flags() as f32;
        out.slots[r::GRIPPER_COMMAND] = if s.gripper_open { 1.0 } else { 0.0 };
        out.slots[r::UPTIME] = self.hw.now_ms() as f32 * 1e-3;
        out
    }

    fn setpoint(&mut self, request: &Report) -> Result<Report, Reject> {
        use spec::setpoint::request as r;
        request.validate(r::FIELDS)?;
        let rad_per_tick = self.params.rad_per_tick();
        // A micro-tick of slack so a limit converted on the host still passes.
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
            let speed = libm::fabsf(request.slots[r::VELOCITY[j]]);
            if speed > joint.max_velocity_rad_s / rad_per_tick + slack {
                return Err(Reject::new(
                    request.id,
                    spec::reasons::OUT_OF_RANGE,
                    Some(r::VELOCITY[j]),
                ));
            }
        }
        let enable = request.slots[r::ENABLE] == 1.0;
        if enable && !self.state.calibrated {
            return Err(Reject::new(
                request.id,
                spec::reasons::NOT_CALIBRATED,
                Some(r::ENABLE),
            ));
        }
        let now = self.hw.now_ms();
        let s = &mut self.state;
        for j in 0..JOINTS {
            s.setpoint_rad[j] = request.slots[r::POSITION[j]] * rad_per_tick;
            s.feedforward_rad_s[j] = request.slots[r::VELOCITY[j]] * rad_per_tick;
            if s.last_reading[j].is_ok() {
                s.encoder_fault[j] = false;
            }
            // A runaway latch outlives setpoints (a host re-sends them every few ms, which
            // would release it and let a reversed joint run on); only a fresh enable clears it.
        }
        s.setpoint_ms = now;
        s.feedforward_expired = false;
        s.watchdog_hold = false;
        if enable && !s.enabled {
            for pid in s.pid.iter_mut() {
                pid.reset();
            }
            s.runaway_stop = [false; JOINTS];
            for guard in s.runaway.iter_mut() {
                guard.reset();
            }
        }
        s.enabled = enable;
        if !enable {
            self.stop_outputs();
        }
        Ok(self.state_reply(request.id))
    }

    fn pid_config(&mut self, request: &Report) -> Result<Report, Reject> {
        use spec::pid_config::request as r;
        request.validate(r::FIELDS)?;
        let slot = |i: usize| request.slots[i];
        let mask = slot(r::POLARITY_MASK) as u32;
        let before = self.state.config;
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
            s.config.motor_reversed[j] = mask & (1 << j) != 0;
            s.config.encoder_reversed[j] = mask & (1 << (JOINTS + j)) != 0;
        }
        s.config.gravity_compensation = slot(r::GRAVITY_COMPENSATION) != 0.0;
        s.config.load_cell_samples = slot(r::LOAD_CELL_SAMPLES) as u32;
        s.config.watchdog_ms = slot(r::WATCHDOG_MS) as u32;
        s.config.feedforward_ttl_ms = slot(r::FEEDFORWARD_TTL_MS) as u32;
        s.config.payload_kg = slot(r::PAYLOAD_KG);
        if s.config.encoder_reversed != before.encoder_reversed {
            // The home offsets were taken with the other polarity: they mean nothing now.
            s.calibrated = false;
            s.stored = false;
            s.home_offset_ticks = [0.0; JOINTS];
            let now = self.hw.now_ms();
            for j in 0..JOINTS {
                self.state.position_ticks[j] = self.position_from_raw(j);
                self.state.velocity[j] = TickIntervalVelocity::new(self.polarised_ticks(j), now);
            }
        }
        if self.state.config.polarity_mask() != before.polarity_mask() {
            self.disable();
        }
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
        out.slots[r::FEEDFORWARD_TTL_MS] = c.feedforward_ttl_ms as f32;
        out.slots[r::PAYLOAD_KG] = c.payload_kg;
        out.slots[r::POLARITY_MASK] = c.polarity_mask() as f32;
        out
    }

    /// Take a stored calibration at power-up if flash holds a good one for this encoder setup.
    fn load_calibration(&mut self) {
        let page = self.hw.read_page();
        if let Ok(record) = CalibrationRecord::decode(&page) {
            if record.ticks_per_rev == self.params.ticks_per_rev
                && record.encoder_polarity_mask == self.state.config.encoder_mask()
            {
                self.state.home_offset_ticks = record.home_offset_ticks;
                self.state.calibrated = true;
                self.state.stored = true;
            }
        }
    }

    fn calibration(&mut self, request: &Report) -> Result<Report, Reject> {
        use spec::calibration::request as r;
        request.validate(r::FIELDS)?;
        let ticks_per_rev = self.params.ticks_per_rev as f32;
        let mode = request.slots[r::MODE];
        let store = request.slots[r::STORE] == 1.0;
        let mut home = self.state.home_offset_ticks;
        if mode == r::MODE_RELATIVE {
            // A fresh reading of every encoder: never home on a stale or faulted one.
            let mut fresh = [0u32; JOINTS];
            for j in 0..JOINTS {
                match encoder::read_angle(&mut self.hw, j) {
                    Ok(counts) => {
                        fresh[j] = encoder::counts_to_ticks(counts, self.params.ticks_per_rev)
                    }
                    Err(_) => {
                        return Err(Reject::new(
                            request.id,
                            spec::reasons::ENCODER_FAULT,
                            Some(r::POSITION[j]),
                        ))
                    }
                }
            }
            self.state.raw_ticks = fresh;
            for j in 0..JOINTS {
                let shifted = libm::fmodf(home[j] + request.slots[r::POSITION[j]], ticks_per_rev);
                home[j] = if shifted < 0.0 {
                    shifted + ticks_per_rev
                } else {
                    shifted
                };
            }
        } else if mode == r::MODE_ABSOLUTE {
            for j in 0..JOINTS {
                let offset = request.slots[r::POSITION[j]];
                if !(0.0..ticks_per_rev).contains(&offset) {
                    return Err(Reject::new(
                        request.id,
                        spec::reasons::OUT_OF_RANGE,
                        Some(r::POSITION[j]),
                    ));
                }
                home[j] = offset;
            }
        } else {
            home = [0.0; JOINTS];
        }
        let calibrated = mode != r::MODE_CLEAR;
        self.state.home_offset_ticks = home;
        self.state.calibrated = calibrated;
        self.state.stored = false;
        for j in 0..JOINTS {
            self.state.position_ticks[j] = self.position_from_raw(j);
        }
        // The pose now reads differently: never drive on the old setpoint.
        self.disable();
        if store {
            let page = if calibrated {
                CalibrationRecord {
                    home_offset_ticks: home,
                    ticks_per_rev: self.params.ticks_per_rev,
                    encoder_polarity_mask: self.state.config.encoder_mask(),
                }
                .encode()
            } else {
                storage::ERASED
            };
            self.state.stored = self.hw.write_page(&page).is_ok() && calibrated;
        }
        use spec::calibration::reply as out_slots;
        let mut out = Report::empty(request.id);
        for j in 0..JOINTS {
            out.slots[out_slots::HOME_OFFSET[j]] = home[j];
        }
        out.slots[out_slots::CALIBRATED] = if calibrated { 1.0 } else { 0.0 };
        out.slots[out_slots::STORED] = if self.state.stored { 1.0 } else { 0.0 };
        Ok(out)
    }

    fn gripper(&mut self, request: &Report) -> Result<Report, Reject> {
        use spec::gripper::request as r;
        request.validate(r::FIELDS)?;
        let command = request.slots[r::COMMAND];
        let open = command == r::COMMAND_OPEN;
        self.state.gripper_open = open;
        let pulse = if open {
            self.params.gripper_open_us
        } else {
            self.params.gripper_closed_us
        };
        self.hw.set_gripper_pulse_us(pulse);
        let mut out = Report::empty(request.id);
        out.slots[spec::gripper::reply::COMMAND] = command;
        Ok(out)
    }
}
