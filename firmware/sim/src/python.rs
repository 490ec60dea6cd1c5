//! The Python class `arborist._firmware.Firmware`.

use crate::sim;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyDict};

/// The firmware core driving a simulated arm. Deterministic for a seed.
#[pyclass(name = "Firmware", module = "arborist._firmware")]
struct PyFirmware {
    sim: sim::Simulator,
    seed: u64,
}

#[pymethods]
impl PyFirmware {
    /// `robot_yaml`: the text of a robot description file (a path to one is accepted too);
    /// default: the built-in RBE 3001.
    #[new]
    #[pyo3(signature = (seed = 0, robot_yaml = None))]
    fn new(seed: u64, robot_yaml: Option<&str>) -> PyResult<Self> {
        let sim = sim::Simulator::new(seed, robot_yaml).map_err(|e| PyValueError::new_err(e.0))?;
        Ok(PyFirmware { sim, seed })
    }

    /// Send one report (64 bytes; any other length gets the bad_length error reply) and return
    /// the 64-byte reply.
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
        Ok(PyBytes::new(py, &reply))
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
            "Firmware(seed={}, time_ms={}, payload_kg={})",
            self.seed,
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
