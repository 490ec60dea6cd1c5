//! The gripper's hobby servo, as the world sees it: the pulse width sets the jaw's target
//! opening (the description's open and closed pulses, linear between them), the jaw travels
//! there at full-travel-per-`travel_time_s`, and an object between the jaws stops them. The board
//! has no sensor on it: only the simulated world (`true_state`) knows where the jaw stopped.

use arborist_description::Gripper;

/// The jaw of the gripper.
#[derive(Debug, Clone, PartialEq)]
pub struct Jaw {
    open_us: f64,
    closed_us: f64,
    /// Opening change per second at full travel speed, 1/s.
    rate_per_s: f64,
    /// Opening 0 closed .. 1 open.
    opening: f64,
    target: f64,
    /// Opening at which an object stops a closing jaw; 0 when nothing is between them.
    stop: f64,
}

impl Jaw {
    /// The jaw at `opening`, its servo not driven yet (it stays where it is).
    pub fn new(g: &Gripper, opening: f64) -> Self {
        Jaw {
            open_us: g.open_pulse_us,
            closed_us: g.closed_pulse_us,
            rate_per_s: 1.0 / g.travel_time_s,
            opening,
            target: opening,
            stop: 0.0,
        }
    }

    /// The servo receives `pulse_us`: its target opening, clamped to closed..open.
    pub fn set_pulse_us(&mut self, pulse_us: f64) {
        if pulse_us.is_finite() {
            self.target =
                ((pulse_us - self.closed_us) / (self.open_us - self.closed_us)).clamp(0.0, 1.0);
        }
    }

    /// Put an object between the jaws that stops them at `opening` (0 removes it).
    pub fn set_obstruction(&mut self, opening: f64) {
        self.stop = opening;
        if self.stop > 0.0 && self.opening < self.stop {
            self.opening = self.stop;
        }
    }

    pub fn obstruction(&self) -> f64 {
        self.stop
    }

    /// Advance by `dt_s`.
    pub fn step(&mut self, dt_s: f64) {
        let travel = self.rate_per_s * dt_s;
        let mut next = self.opening + (self.target - self.opening).clamp(-travel, travel);
        if self.stop > 0.0 && next < self.stop && self.opening >= self.stop {
            next = self.stop;
        }
        self.opening = next;
    }

    /// The jaw's true opening, 0 closed .. 1 open (the world's knowledge, not the board's).
    pub fn opening(&self) -> f64 {
        self.opening
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arborist_description::Description;

    fn jaw() -> Jaw {
        let text = include_str!("../../../arborist/data/rbe3001.yaml");
        let d = Description::from_yaml_str(text, "rbe3001.yaml").unwrap();
        Jaw::new(&d.gripper, 1.0)
    }

    #[test]
    fn the_jaw_travels_to_the_pulse_and_stops_on_an_object() {
        let mut j = jaw();
        j.set_pulse_us(1100.0);
        j.step(0.15);
        assert!(
            (j.opening() - 0.5).abs() < 1e-9,
            "half-way after half the travel time"
        );
        j.step(0.2);
        assert_eq!(j.opening(), 0.0);
        j.set_pulse_us(2000.0);
        j.set_obstruction(0.6);
        j.step(1.0);
        assert_eq!(j.opening(), 1.0);
        j.set_pulse_us(1100.0);
        j.step(1.0);
        assert!(
            (j.opening() - 0.6).abs() < 1e-12,
            "blocked at {}",
            j.opening()
        );
        j.set_obstruction(0.0);
        j.step(1.0);
        assert_eq!(j.opening(), 0.0);
    }
}
