//! The generic FMI checks every FMU crate runs (through [`generic_tests!`](crate::generic_tests!)
//! or one by one). Each panics with a message naming the FMU, the function and what was
//! expected.

mod arguments;
mod fmu_state;
mod logging;
mod reset;
mod sequence;
mod states;
mod threads;
mod validation;

pub use arguments::*;
pub use fmu_state::*;
pub use logging::*;
pub use reset::*;
pub use sequence::*;
pub use states::*;
pub use threads::*;
pub use validation::*;

use std::ffi::c_char;
use std::sync::Mutex;

use aerial_arm_fmi2::ffi::*;
use aerial_arm_fmi2::{Function, State, Status};
use aerial_arm_modeldescription::{BaseType, Causality, Start, Variability, Variable};

use crate::kit::{Instance, Kit, cstr, from_c};
use crate::{blob, fmi2Error, fmi2OK, status};

/// Whether a logged error says "illegal call sequence".
fn illegal(inst: &Instance<'_>) -> bool {
    inst.errors()
        .iter()
        .any(|m| m.contains("illegal call sequence"))
}

/// A variable's start value as `f64` (0 when there is none).
pub fn start_f64(v: &Variable) -> f64 {
    match &v.start {
        Start::Real(s) => s.unwrap_or(0.0),
        Start::Integer(s) => f64::from(s.unwrap_or(0)),
        Start::Boolean(s) => f64::from(u8::from(s.unwrap_or(false))),
        Start::Enumeration { start, .. } => f64::from(start.unwrap_or(1)),
    }
}
