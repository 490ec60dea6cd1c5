//! The simulated NUCLEO board: the firmware's hardware traits (`arborist_core::hal`) answered at
//! chip level around the plant. SPI frames go to emulated AS5055A encoders that answer one frame
//! late, the servo pulse widths drive the plant's servos, the ADC converts the load cells' bridge
//! output into counts (offset, scale, noise), and a flash page persists. So the simulator runs
//! the very decode, drive and storage code that the board runs.

use crate::encoder_chip::{ChipFault, EncoderChip};
use crate::flash::FlashPage;
use crate::plant::Plant;
use arborist_core::drivers::adc::MAX_COUNTS;
use arborist_core::hal::{
    BusError, Clock, EncoderBus, LoadCellAdc, ResetCause, ServoOutputs, Storage, StorageError,
    STORAGE_BYTES,
};
use arborist_description::Description;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

/// The pose the simulated arm powers up in: DH zero, the calibration pose (upper arm
/// horizontal, forearm straight down), where a team puts the arm before powering it.
pub const POWER_UP_RAD: [f64; 3] = [0.0; 3];

/// How one simulated arm is built and wired (what differs between physical arms).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ArmBuild {
    /// Picks the magnets' random angles (and the serial number): the same arm_seed is the same
    /// physical arm, whose calibration stays valid between runs.
    pub arm_seed: u64,
    /// Joints whose servo is wired opposite to the description's motor_polarity.
    pub reversed_motor: [bool; 3],
    /// Joints whose encoder is mounted opposite to the description's encoder_polarity.
    pub reversed_encoder: [bool; 3],
    /// Load-cell noise per joint, counts (standard deviation), instead of the description's.
    pub load_cell_noise_counts: Option<[f64; 3]>,
    /// The flash page's contents at power-up (`None`: erased, a new board).
    pub flash: Option<FlashPage>,
}

impl ArmBuild {
    /// The raw encoder counts each joint's magnet gives at q = 0, uniform in 0..4096.
    pub fn magnet_offsets_counts(&self) -> [f64; 3] {
        let mut rng = Pcg64Mcg::seed_from_u64(self.arm_seed ^ 0x6d61_676e_6574); // "magnet"
        [0; 3].map(|_| rng.gen_range(0.0..4096.0))
    }

    /// The board's USB serial number: "SIM-" and 8 hex digits drawn from the arm_seed.
    pub fn serial(&self) -> String {
        let mut rng = Pcg64Mcg::seed_from_u64(self.arm_seed ^ 0x7365_7269_616c); // "serial"
        format!("SIM-{:08X}", rng.gen::<u32>())
    }
}

fn sign(polarity: i32, reversed: bool) -> f64 {
    let s = f64::from(polarity);
    if reversed {
        -s
    } else {
        s
    }
}

/// The board's peripherals and the arm they are wired to.
#[derive(Debug, Clone)]
pub struct SimBoard {
    plant: Plant,
    chips: [EncoderChip; 3],
    offset_counts: [f64; 3],
    counts_per_nm: [f64; 3],
    noise_counts: [f64; 3],
    /// The load cells read noise-free until the first step, so a fresh board's replies are
    /// the same for every run seed (the shared protocol vectors rely on it).
    stepped: bool,
    rng: Pcg64Mcg,
    flash: FlashPage,
}

impl SimBoard {
    /// The board on arm `build`, powered up at `POWER_UP_RAD`; `seed` drives the noise.
    pub fn new(d: Description, build: &ArmBuild, seed: u64) -> Self {
        let motor_sign =
            [0, 1, 2].map(|k| sign(d.joints[k].motor_polarity, build.reversed_motor[k]));
        let magnets = build.magnet_offsets_counts();
        let chips = [0, 1, 2].map(|k| {
            EncoderChip::new(
                magnets[k],
                sign(d.joints[k].encoder_polarity, build.reversed_encoder[k]),
            )
        });
        let cells = d.joints.clone().map(|j| j.load_cell);
        let noise_counts = build
            .load_cell_noise_counts
            .unwrap_or_else(|| [0, 1, 2].map(|k| cells[k].noise_counts));
        let mut plant = Plant::new(d, POWER_UP_RAD, motor_sign);
        plant.settle_at_rest();
        SimBoard {
            plant,
            chips,
            offset_counts: [0, 1, 2].map(|k| cells[k].offset_counts),
            counts_per_nm: [0, 1, 2].map(|k| 1.0 / cells[k].scale_nm_per_count),
            noise_counts,
            stepped: false,
            rng: Pcg64Mcg::seed_from_u64(seed),
            flash: build.flash.clone().unwrap_or_default(),
        }
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// Advance the arm by 1 ms.
    pub fn step_1ms(&mut self) {
        self.plant.step_1ms();
        self.stepped = true;
    }

    /// Make joint `joint`'s encoder produce `fault` on its next `readings` angle readings.
    pub fn inject_encoder_fault(&mut self, joint: usize, fault: ChipFault, readings: u32) {
        self.chips[joint].inject(fault, readings);
    }

    /// Freeze (or release) joint `joint`'s encoder at its present reading.
    pub fn set_stuck_encoder(&mut self, joint: usize, stuck: bool) {
        let q = self.plant.q_rad()[joint];
        self.chips[joint].set_stuck(stuck, q);
    }

    /// Load-cell noise per joint, counts (standard deviation).
    pub fn set_load_cell_noise_counts(&mut self, noise: [f64; 3]) {
        self.noise_counts = noise;
    }

    pub fn flash(&self) -> &FlashPage {
        &self.flash
    }
}

impl EncoderBus for SimBoard {
    fn transfer(&mut self, joint: usize, mosi: u16) -> Result<u16, BusError> {
        let q = *self.plant.q_rad().get(joint).ok_or(BusError)?;
        self.chips[joint].transfer(mosi, q)
    }
}

impl ServoOutputs for SimBoard {
    fn set_joint_pulses_us(&mut self, pulse_us: [f32; 3]) {
        self.plant.set_joint_pulses_us(pulse_us);
    }
    fn set_gripper_pulse_us(&mut self, pulse_us: f32) {
        self.plant.set_gripper_pulse_us(pulse_us);
    }
}

impl LoadCellAdc for SimBoard {
    fn convert(&mut self, joint: usize) -> Option<u16> {
        let torque = *self.plant.link_torque_nm().get(joint)?;
        let noise: f64 = if self.stepped {
            StandardNormal.sample(&mut self.rng)
        } else {
            0.0
        };
        let counts = self.offset_counts[joint]
            + torque * self.counts_per_nm[joint]
            + self.noise_counts[joint] * noise;
        Some(counts.round().clamp(0.0, f64::from(MAX_COUNTS)) as u16)
    }
}

impl Clock for SimBoard {
    fn now_ms(&self) -> u64 {
        self.plant.time_ms()
    }
}

impl Storage for SimBoard {
    fn read_page(&mut self) -> [u8; STORAGE_BYTES] {
        self.flash.bytes()
    }
    fn write_page(&mut self, page: &[u8; STORAGE_BYTES]) -> Result<(), StorageError> {
        self.flash.write(page);
        Ok(())
    }
}

impl ResetCause for SimBoard {
    /// The simulated board never resets while it runs: a new `Firmware` is a power-up.
    fn reset_by_watchdog(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arborist_core::drivers::encoder::{decode_angle, NOP, READ_ANGLE};

    fn board(build: &ArmBuild) -> SimBoard {
        let text = include_str!("../../../arborist/data/rbe3001.yaml");
        SimBoard::new(
            Description::from_yaml_str(text, "rbe3001.yaml").unwrap(),
            build,
            0,
        )
    }

    fn read(b: &mut SimBoard, joint: usize) -> u16 {
        b.transfer(joint, READ_ANGLE).unwrap();
        decode_angle(b.transfer(joint, NOP).unwrap()).unwrap()
    }

    #[test]
    fn each_arm_has_its_own_magnets_and_serial() {
        let arm = |seed| ArmBuild {
            arm_seed: seed,
            ..ArmBuild::default()
        };
        let (mut a, mut b) = (board(&arm(0)), board(&arm(1)));
        let raw_a = [0, 1, 2].map(|j| read(&mut a, j));
        assert_eq!(
            raw_a,
            [0, 1, 2].map(|j| read(&mut board(&arm(0)), j)),
            "same arm"
        );
        assert_ne!(raw_a, [0, 1, 2].map(|j| read(&mut b, j)), "another arm");
        assert_eq!(arm(7).serial(), arm(7).serial());
        assert_ne!(arm(7).serial(), arm(8).serial());
        assert!(arm(7).serial().starts_with("SIM-") && arm(7).serial().len() == 12);
        assert!(a.transfer(3, NOP).is_err(), "no fourth encoder");
    }

    #[test]
    fn the_adc_reads_the_gravity_torque_at_rest() {
        let mut b = board(&ArmBuild::default());
        let g = b.plant().gravity_nm();
        let cell = b.plant().description().joints[1].load_cell.clone();
        let fresh = b.convert(1).unwrap();
        assert_eq!(
            f64::from(fresh),
            (cell.offset_counts + g[1] / cell.scale_nm_per_count).round(),
            "noise-free before the first step"
        );
        b.set_joint_pulses_us([1500.0; 3]);
        let mut sum = 0.0;
        for _ in 0..2000 {
            b.step_1ms();
            sum += f64::from(b.convert(1).unwrap());
        }
        let measured = (sum / 2000.0 - cell.offset_counts) * cell.scale_nm_per_count;
        assert!((measured - g[1]).abs() < 0.003, "{measured} vs {}", g[1]);
        assert!(b.convert(3).is_none());
    }

    #[test]
    fn the_flash_page_survives_in_the_build() {
        let mut b = board(&ArmBuild::default());
        assert_eq!(b.read_page(), [0xFF; STORAGE_BYTES]);
        b.write_page(&[7; STORAGE_BYTES]).unwrap();
        let again = board(&ArmBuild {
            flash: Some(b.flash().clone()),
            ..ArmBuild::default()
        })
        .read_page();
        assert_eq!(again, [7; STORAGE_BYTES]);
    }
}
