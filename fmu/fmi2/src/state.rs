//! The FMI 2.0 Co-Simulation state machine (FMI 2.0.4 §4.2.4) as ONE table of the states in
//! which each function may be called, after the Reference FMUs' `MASK_fmi2*` table.

use crate::ffi::fmi2Status;

/// `fmi2Status`, ordered from best to worst.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(i32)]
pub enum Status {
    /// `fmi2OK`.
    Ok = 0,
    /// `fmi2Warning`.
    Warning = 1,
    /// `fmi2Discard`.
    Discard = 2,
    /// `fmi2Error`.
    Error = 3,
    /// `fmi2Fatal`.
    Fatal = 4,
}

impl Status {
    /// The C value.
    pub fn raw(self) -> fmi2Status {
        self as fmi2Status
    }

    /// The log category of a status.
    pub fn category(self) -> &'static str {
        match self {
            Status::Ok => "logEvents",
            Status::Warning => "logStatusWarning",
            Status::Discard => "logStatusDiscard",
            Status::Error => "logStatusError",
            Status::Fatal => "logStatusFatal",
        }
    }
}

/// The states of a Co-Simulation slave (bit flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u16)]
pub enum State {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated = 1 << 0,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode = 1 << 1,
    /// Ready for `fmi2DoStep`.
    StepComplete = 1 << 2,
    /// A step returned `fmi2Discard`.
    StepFailed = 1 << 3,
    /// After `fmi2Terminate`.
    Terminated = 1 << 4,
    /// After `fmi2Error`: only inspection, state restore, reset and free.
    Error = 1 << 5,
    /// After `fmi2Fatal` (a caught panic): only free.
    Fatal = 1 << 6,
}

pub use crate::functions::Function;

use State as S;

const fn mask(states: &[State]) -> u16 {
    let mut m = 0;
    let mut i = 0;
    while i < states.len() {
        m |= states[i] as u16;
        i += 1;
    }
    m
}

const ALL_BUT_FATAL: u16 = mask(&[
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::Terminated,
    S::Error,
]);
const INSPECT: u16 = mask(&[
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::Terminated,
    S::Error,
]);
const STATUS: u16 = mask(&[S::StepComplete, S::StepFailed, S::Terminated]);

impl Function {
    /// THE calling-sequence table: the states in which the function may be called.
    /// `fmi2FreeInstance` is also accepted in `Fatal`, so an instance is always safe to free.
    pub const fn allowed(self) -> u16 {
        use Function::*;
        match self {
            SetDebugLogging => ALL_BUT_FATAL,
            FreeInstance => ALL_BUT_FATAL | S::Fatal as u16,
            SetupExperiment | EnterInitializationMode => S::Instantiated as u16,
            ExitInitializationMode => S::InitializationMode as u16,
            Terminate => mask(&[S::StepComplete, S::StepFailed]),
            Reset => ALL_BUT_FATAL,
            GetReal | GetInteger | GetBoolean | GetString => INSPECT,
            SetReal | SetInteger | SetBoolean | SetString => {
                mask(&[S::Instantiated, S::InitializationMode, S::StepComplete])
            }
            GetFMUstate
            | SetFMUstate
            | FreeFMUstate
            | SerializedFMUstateSize
            | SerializeFMUstate
            | DeSerializeFMUstate => ALL_BUT_FATAL,
            GetDirectionalDerivative => INSPECT,
            SetRealInputDerivatives => {
                mask(&[S::Instantiated, S::InitializationMode, S::StepComplete])
            }
            GetRealOutputDerivatives => {
                mask(&[S::StepComplete, S::StepFailed, S::Terminated, S::Error])
            }
            DoStep => S::StepComplete as u16,
            // No asynchronous steps: there is never a step in progress to cancel.
            CancelStep => 0,
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                STATUS
            }
        }
    }

    /// Whether the function may be called in `state`.
    pub fn allowed_in(self, state: State) -> bool {
        self.allowed() & state as u16 != 0
    }
}

impl State {
    /// Every state, for exhaustive tests.
    pub const ALL: [State; 7] = [
        S::Instantiated,
        S::InitializationMode,
        S::StepComplete,
        S::StepFailed,
        S::Terminated,
        S::Error,
        S::Fatal,
    ];
}
