//! `Probe`: a tiny [`Slave`] that can be told to panic or to discard a step, to reach the
//! states that the three real FMUs never enter through their public API (`Fatal`: no panic is
//! reachable; `StepFailed`: no step returns `fmi2Discard`) and to check the guard's handling of
//! panics. It runs through the same generic entry points as the real FMUs ([`crate::Api::of`]).
//!
//! Variables: Integer parameter `mode` (0 normal, 1 panic in `fmi2DoStep`, 2 `fmi2Discard` from
//! `fmi2DoStep`, 3 panic when outputs are calculated, 4 panic while building the model at
//! `fmi2ExitInitializationMode`, 5 an `fmi2Fatal` error returned by `fmi2DoStep`, 6 an event
//! reported by each calculation of the outputs and each step), Real input `u`, Real output `y = u + time`, a Real parameter
//! `gain` in [0, 10].

use std::sync::OnceLock;

use aerial_arm_fmi2::{Described, Slave, SlaveError, Status, Values};
use aerial_arm_modeldescription::Builder;

struct Vars {
    mode: u32,
    u: u32,
    y: u32,
    gain: u32,
}

fn vars() -> &'static (Described, Vars) {
    static V: OnceLock<(Described, Vars)> = OnceLock::new();
    V.get_or_init(|| {
        let mut b = Builder::new("Probe", "Probe", "Test slave of the aerial-arm testkit");
        b.default_experiment(0.0, 1.0, 0.004);
        let mode = b.int_parameter("mode", 0, 0, 6, "What to do wrong");
        let gain = b.parameter_in("gain", "1", 1.0, Some(0.0), Some(10.0), "A gain");
        let u = b.inputs("u", "1", &[0.0], "Input")[0];
        let y = b.output("y", "1", true, "u + time");
        (Described::new(b.finish()), Vars { mode, u, y, gain })
    })
}

/// The probe slave.
#[derive(Debug)]
pub struct Probe {
    mode: i32,
    gain: f64,
    /// Events since the last [`Slave::events`] (mode 6).
    events: Vec<String>,
}

impl Slave for Probe {
    fn described() -> &'static Described {
        &vars().0
    }

    fn build(values: &Values, _start_time: f64) -> Result<Self, SlaveError> {
        let v = &vars().1;
        let mode = values.integer(v.mode);
        if mode == 4 {
            panic!("probe: panic while building");
        }
        Ok(Probe {
            mode,
            gain: values.real(v.gain),
            events: Vec::new(),
        })
    }

    fn calculate(&mut self, values: &mut Values, time: f64) -> Result<(), SlaveError> {
        let v = &vars().1;
        if self.mode == 3 {
            panic!("probe: panic in calculate");
        }
        values.real[v.y as usize] = self.gain * values.real(v.u) + time;
        if self.mode == 6 {
            self.events
                .push(format!("probe: outputs calculated at t = {time} s"));
        }
        Ok(())
    }

    fn events(&mut self) -> Vec<String> {
        std::mem::take(&mut self.events)
    }

    fn do_step(&mut self, _values: &mut Values, time: f64, h: f64) -> Result<(), SlaveError> {
        match self.mode {
            1 => panic!("probe: panic in do_step"),
            2 => Err(SlaveError {
                status: Status::Discard,
                message: "probe: step discarded".into(),
            }),
            5 => Err(SlaveError {
                status: Status::Fatal,
                message: "probe: the model cannot go on".into(),
            }),
            6 => {
                self.events
                    .push(format!("probe: stepped from {time} s by {h} s"));
                Ok(())
            }
            _ => Ok(()),
        }
    }

    fn save(&self) -> Vec<u8> {
        vec![self.mode as u8]
    }

    fn restore(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        match state {
            [m] if i32::from(*m) == self.mode => Ok(()),
            _ => Err(SlaveError::error("probe: bad model state")),
        }
    }
}
