//! The Python class `arborist._firmware.Firmware`.

use crate::board::ArmBuild;
use crate::flash::FlashPage;
use crate::sim;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyDict};

/// The firmware core driving a simulated arm. Deterministic for a seed and an arm_seed.
#[pyclass(name = "Firmware", module = "arborist._firmware")]
struct PyFirmware {
    sim: sim::Simulator,
    seed: u64,
    arm_seed: u64,
}

/// The joints named in an option such as `reversed_motor=[0, 2]`, as a mask.
fn joint_mask(option: &str, joints: Vec<i64>) -> PyResult<[bool; 3]> {
    let mut mask = [false; 3];
    for j in joints {
        let k = usize::try_from(j).ok().filter(|k| *k < 3).ok_or_else(|| {
            PyValueError::new_err(format!("{option}: joints are 0, 1 or 2, got {j}"))
        })?;
        mask[k] = true;
    }
    Ok(mask)
}

/// One noise value for every joint, or three.
fn noise_counts(value: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let noise = if let Ok(x) = value.extract::<f64>() {
        [x; 3]
    } else if let Ok(v) = value.extract::<[f64; 3]>() {
        v
    } else {
        return Err(PyValueError::new_err(
            "load_cell_noise_counts: expected a number or 3 numbers (counts)",
        ));
    };
    sim::check_noise(&noise).map_err(PyValueError::new_err)?;
    Ok(noise)
}

/// The `robot_yaml` argument as text: anything else, or text that is not valid Unicode (a lone
/// surrogate), is a ValueError naming the argument, like every other problem with it.
fn robot_yaml_text(value: &Bound<'_, PyAny>) -> PyResult<String> {
    value.extract::<String>().map_err(|error| {
        PyValueError::new_err(format!(
            "robot_yaml: expected the text of a robot description file or a path to one \
             ({error})"
        ))
    })
}

#[pymethods]
impl PyFirmware {
    /// `robot_yaml`: the text of a robot description file (a path to one is accepted too);
    /// default: the built-in RBE 3001. `seed` drives the noise of this run; `arm_seed` picks the
    /// physical arm (its magnets' angles and serial number), so a calibration stays valid for
    /// the same arm_seed. `flash`: the bytes `flash()` returned (a board that kept its flash).
    /// `reversed_motor` / `reversed_encoder`: joints wired opposite to the description;
    /// `stuck_encoder`: joints whose encoder never changes; `load_cell_noise_counts`: one or
    /// three noise levels instead of the description's; `silent`: the board never answers.
    #[new]
    #[pyo3(signature = (
        seed = 0, robot_yaml = None, *, arm_seed = 0, flash = None, reversed_motor = vec![],
        reversed_encoder = vec![], stuck_encoder = vec![], load_cell_noise_counts = None,
        silent = false
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        seed: u64,
        robot_yaml: Option<&Bound<'_, PyAny>>,
        arm_seed: u64,
        flash: Option<Vec<u8>>,
        reversed_motor: Vec<i64>,
        reversed_encoder: Vec<i64>,
        stuck_encoder: Vec<i64>,
        load_cell_noise_counts: Option<&Bound<'_, PyAny>>,
        silent: bool,
    ) -> PyResult<Self> {
        let build = ArmBuild {
            arm_seed,
            reversed_motor: joint_mask("reversed_motor", reversed_motor)?,
            reversed_encoder: joint_mask("reversed_encoder", reversed_encoder)?,
            load_cell_noise_counts: load_cell_noise_counts.map(noise_counts).transpose()?,
            flash: flash
                .map(|bytes| FlashPage::from_bytes(&bytes))
                .transpose()
                .map_err(PyValueError::new_err)?,
        };
        let stuck = joint_mask("stuck_encoder", stuck_encoder)?;
        let robot_yaml = robot_yaml.map(robot_yaml_text).transpose()?;
        let mut sim = sim::Simulator::new(seed, robot_yaml.as_deref(), &build)
            .map_err(|e| PyValueError::new_err(e.0))?;
        for (joint, stuck) in stuck.iter().enumerate() {
            if *stuck {
                sim.set_stuck_encoder(joint, true)
                    .map_err(PyValueError::new_err)?;
            }
        }
        sim.set_silent(silent);
        Ok(PyFirmware {
            sim,
            seed,
            arm_seed,
        })
    }

    /// Send one report (64 bytes; any other length gets the bad_length error reply) and return
    /// the 64-byte reply; `b""` (no reply) while the board is silent.
    fn exchange<'py>(
        &mut self,
        py: Python<'py>,
        report: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let reply = if let Ok(bytes) = report.downcast::<PyBytes>() {
            self.sim.exchange(bytes.as_bytes())
        } else if let Ok(array) = report.downcast::<PyByteArray>() {
            self.sim.exchange(&array.to_vec())
        } else {
            return Err(PyTypeError::new_err(format!(
                "exchange() takes bytes or bytearray, got {}",
                report.get_type().name()?
            )));
        };
        Ok(match reply {
            Some(reply) => PyBytes::new(py, &reply),
            None => PyBytes::new(py, b""),
        })
    }

    /// The flash page's contents now (32 bytes): pass them as `flash=` to a new Firmware to
    /// power the same board up again.
    fn flash<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.sim.flash())
    }

    /// The board's USB serial number ("SIM-" and 8 hex digits from the arm_seed).
    #[getter]
    fn serial(&self) -> String {
        self.sim.serial().to_string()
    }

    /// The physical arm this board is wired to.
    #[getter]
    fn arm_seed(&self) -> u64 {
        self.arm_seed
    }

    /// Joint `joint`'s encoder produces `kind` ("parity", "alarm_high", "alarm_low",
    /// "error_flag", "bus") on its next `frames` angle readings (one reading per 1 ms tick).
    fn inject_encoder_fault(&mut self, joint: usize, kind: &str, frames: u32) -> PyResult<()> {
        self.sim
            .inject_encoder_fault(joint, kind, frames)
            .map_err(PyValueError::new_err)
    }

    /// Freeze joint `joint`'s encoder at its present reading (`stuck=False` releases it).
    #[pyo3(signature = (joint, stuck = true))]
    fn set_stuck_encoder(&mut self, joint: usize, stuck: bool) -> PyResult<()> {
        self.sim
            .set_stuck_encoder(joint, stuck)
            .map_err(PyValueError::new_err)
    }

    /// Load-cell noise, counts (standard deviation): one number for all joints, or three.
    fn set_load_cell_noise_counts(&mut self, noise: &Bound<'_, PyAny>) -> PyResult<()> {
        self.sim
            .set_load_cell_noise_counts(noise_counts(noise)?)
            .map_err(PyValueError::new_err)
    }

    /// The board stops answering (True) or answers again (False); it keeps running.
    #[getter]
    fn silent(&self) -> bool {
        self.sim.silent()
    }

    #[setter]
    fn set_silent(&mut self, silent: bool) {
        self.sim.set_silent(silent);
    }

    /// Advance the firmware and the plant by `ms` 1 ms ticks (ms >= 0).
    fn step(&mut self, py: Python<'_>, ms: i64) -> PyResult<()> {
        let ms = u64::try_from(ms)
            .map_err(|_| PyValueError::new_err(format!("step(ms): ms must be >= 0, got {ms}")))?;
        if ms > 200 {
            let sim = &mut self.sim;
            py.allow_threads(|| sim.step(ms));
        } else {
            self.sim.step(ms);
        }
        Ok(())
    }

    /// Hang a payload of `mass_kg` (0..=5 kg) on the tool; 0 drops it.
    fn set_payload(&mut self, mass_kg: f64) -> PyResult<()> {
        self.sim.set_payload(mass_kg).map_err(PyValueError::new_err)
    }

    /// The payload on the tool, kg.
    #[getter]
    fn payload_kg(&self) -> f64 {
        self.sim.payload_kg()
    }

    /// Block the gripper's jaws at `opening` (0..=1): an object between them; 0 removes it.
    fn set_gripper_obstruction(&mut self, opening: f64) -> PyResult<()> {
        self.sim
            .set_gripper_obstruction(opening)
            .map_err(PyValueError::new_err)
    }

    /// The opening at which the jaws are blocked (0: nothing between them).
    #[getter]
    fn gripper_obstruction(&self) -> f64 {
        self.sim.gripper_obstruction()
    }

    /// Simulated time since reset, ms.
    #[getter]
    fn time_ms(&self) -> u64 {
        self.sim.time_ms()
    }

    /// The seed of the load-cell noise.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The plant's true state: q_rad, qd_rad_s (lists of 3), time_s, gripper_opening (0..1).
    /// For the simulated world only: the board cannot sense these (no host decision may).
    fn true_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.sim.true_state();
        let dict = PyDict::new(py);
        dict.set_item("q_rad", s.q_rad.to_vec())?;
        dict.set_item("qd_rad_s", s.qd_rad_s.to_vec())?;
        dict.set_item("time_s", s.time_s)?;
        dict.set_item("gripper_opening", s.gripper_opening)?;
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        format!(
            "Firmware(seed={}, arm_seed={}, time_ms={}, payload_kg={})",
            self.seed,
            self.arm_seed,
            self.sim.time_ms(),
            self.sim.payload_kg()
        )
    }
}

#[pymodule]
fn _firmware(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFirmware>()?;
    m.add("PROTOCOL_VERSION", arborist_core::spec::VERSION)?;
    m.add("REPORT_BYTES", arborist_core::spec::REPORT_BYTES)?;
    Ok(())
}
