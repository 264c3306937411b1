//! An FMU instance driven in-process by Rust code: the components of a composite FMU (the
//! closed loop of the three FMUs in one `.fmu`). The calls go through the same [`Instance`]
//! as the C entry points, under the same calling-sequence table, with the same checks (value
//! references, ranges, finiteness, state transitions on errors), without pointers or
//! `catch_unwind` (a panic here is one of the driving model, and the driving FMU's own guard
//! catches it). Errors are returned, named after the instance; warnings and events are kept
//! for the driver ([`Embedded::messages`]).

use aerial_arm_modeldescription::BaseType;

use crate::Status;
use crate::instance::Instance;
use crate::logger::Logger;
use crate::slave::{Described, Slave, SlaveError};
use crate::state::{Function, State};

/// One in-process instance of the FMU of model `M`.
pub struct Embedded<M: Slave> {
    inst: Instance<M>,
    name: String,
}

impl<M: Slave> Embedded<M> {
    /// `fmi2Instantiate` (Co-Simulation) of the instance `name`.
    pub fn new(name: &str) -> Self {
        let categories: Vec<String> = M::described()
            .declaration
            .log_categories
            .iter()
            .map(|c| c.name.clone())
            .collect();
        Embedded {
            inst: Instance::new(Logger::collecting(name, &categories)),
            name: name.to_owned(),
        }
    }

    /// The declaration of `M`.
    pub fn described(&self) -> &'static Described {
        self.inst.described
    }

    /// The instance's state in the FMI state machine.
    pub fn state(&self) -> State {
        self.inst.state
    }

    /// The instance's time (s): where its last step ended, the start time before any step
    /// (what `fmi2GetRealStatus(fmi2LastSuccessfulTime)` returns).
    pub fn time(&self) -> f64 {
        self.inst.time()
    }

    /// Runs `body` as the function `f`: the calling sequence checked first; an error moves the
    /// instance to its error state (as behind the C ABI) and is returned with the instance's
    /// name and the function's.
    fn call(
        &mut self,
        f: Function,
        body: impl FnOnce(&mut Instance<M>) -> Result<(), SlaveError>,
    ) -> Result<(), SlaveError> {
        let inst = &mut self.inst;
        inst.worst = Status::Ok;
        inst.allowed(f).and_then(|()| body(inst)).map_err(|e| {
            inst.failed(f, e.status);
            SlaveError {
                status: e.status,
                message: format!("{}: {}: {}", self.name, f.name(), e.message),
            }
        })
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), SlaveError> {
        self.call(Function::SetupExperiment, |i| {
            i.setup_experiment(tolerance, start, stop)
        })
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Result<(), SlaveError> {
        self.call(Function::EnterInitializationMode, |i| {
            i.enter_initialization_mode()
        })
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Result<(), SlaveError> {
        self.call(Function::ExitInitializationMode, |i| {
            i.exit_initialization_mode()
        })
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Result<(), SlaveError> {
        self.call(Function::Terminate, |i| i.terminate())
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), SlaveError> {
        check_len(vrs.len(), out.len())?;
        self.call(Function::GetReal, |i| {
            i.get(BaseType::Real, vrs, out, |v, r| v.real[r as usize])
        })
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), SlaveError> {
        check_len(vrs.len(), out.len())?;
        self.call(Function::GetInteger, |i| {
            i.get(BaseType::Integer, vrs, out, |v, r| v.integer[r as usize])
        })
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), SlaveError> {
        check_len(vrs.len(), out.len())?;
        self.call(Function::GetBoolean, |i| {
            i.get(BaseType::Boolean, vrs, out, |v, r| v.boolean[r as usize])
        })
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], x: &[f64]) -> Result<(), SlaveError> {
        check_len(vrs.len(), x.len())?;
        self.call(Function::SetReal, |i| {
            i.set(
                BaseType::Real,
                vrs,
                x,
                |x| x,
                |v, r, x| v.real[r as usize] = x,
            )
        })
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vrs: &[u32], x: &[i32]) -> Result<(), SlaveError> {
        check_len(vrs.len(), x.len())?;
        self.call(Function::SetInteger, |i| {
            i.set(BaseType::Integer, vrs, x, f64::from, |v, r, x| {
                v.integer[r as usize] = x
            })
        })
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vrs: &[u32], x: &[bool]) -> Result<(), SlaveError> {
        check_len(vrs.len(), x.len())?;
        self.call(Function::SetBoolean, |i| {
            i.set(
                BaseType::Boolean,
                vrs,
                x,
                |_| 0.0,
                |v, r, x| v.boolean[r as usize] = x,
            )
        })
    }

    /// `fmi2DoStep` from `t` by `h` (s).
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), SlaveError> {
        self.call(Function::DoStep, |i| i.do_step(t, h))
    }

    /// `fmi2GetFMUstate` then `fmi2SerializeFMUstate` without the header: the instance's whole
    /// state as its JSON payload, to be nested in the enclosing FMU's state (whose header,
    /// checksum and read-back check cover it: a component state that would not read back makes
    /// the enclosing serialisation fail). Refused after a fatal error. Changes nothing.
    pub fn save(&self) -> Result<String, SlaveError> {
        self.inst
            .allowed(Function::SerializeFMUstate)
            .map(|()| self.inst.save_json())
            .map_err(|e| SlaveError {
                status: e.status,
                message: format!("{}: fmi2SerializeFMUstate: {}", self.name, e.message),
            })
    }

    /// `fmi2DeSerializeFMUstate` then `fmi2SetFMUstate` of a [`Embedded::save`] payload: the
    /// payload is validated completely (GUID, dimensions, values, the model state) before
    /// anything changes, and the model is built once.
    pub fn restore(&mut self, json: &str) -> Result<(), SlaveError> {
        self.call(Function::SetFMUstate, |i| i.restore_json(json))
    }

    /// [`Embedded::restore`] into a new instance (of [`Embedded::new`]), building its model like
    /// that of `like`, an instance of the same FMU ([`Slave::build_like`]), when given (else
    /// afresh): the same result, for less, when a composite restores its components in place of
    /// those it has.
    pub fn restore_like(
        &mut self,
        json: &str,
        like: Option<&Embedded<M>>,
    ) -> Result<(), SlaveError> {
        let model = like.and_then(|l| l.inst.model());
        self.call(Function::SetFMUstate, |i| i.restore_json_like(json, model))
    }

    /// The warnings and events the instance logged since the last call, with its name.
    pub fn messages(&mut self) -> Vec<(Status, String)> {
        self.inst
            .logger
            .take()
            .into_iter()
            .map(|(s, m)| (s, format!("{}: {m}", self.name)))
            .collect()
    }
}

fn check_len(n: usize, m: usize) -> Result<(), SlaveError> {
    if n == m {
        Ok(())
    } else {
        Err(SlaveError::error(format!(
            "{n} value references but {m} values"
        )))
    }
}
