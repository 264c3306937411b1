//! In-process test kit of the FMUs of aerial-arm. The FMU crates are `cdylib` + `rlib`, so a
//! test binary links one of them and calls its exported `fmi2*` functions directly, exactly as
//! an importer would through `dlsym`.
//!
//! - [`Api`]: the 34 FMI 2.0 Co-Simulation functions as C function pointers, from an FMU
//!   crate ([`api!`]) or, for the partner FMUs of a closed loop, from the generic entry points
//!   ([`Api::of`]; two FMU crates cannot share a binary: same C symbols).
//! - [`Logbook`] and the recording logger ([`log`]): every call of the importer's logger with
//!   its environment pointer, instance name, status, category, format and message.
//! - [`Kit`] and [`Instance`]: instantiation with the right GUID, get/set by variable name,
//!   runs recording every output bit for bit, FMU state helpers.
//! - [`checks`]: the generic checks (calling-sequence table, bad arguments, FMU state, reset,
//!   threads), run for each FMU by [`generic_tests!`].
//! - [`closed_loop`]: the case study's closed loop of the three FMUs, as a master runs it.
//! - [`Probe`]: a test slave that panics or discards on request, to reach the Fatal and Step
//!   Failed states that the real FMUs never enter.
#![allow(unsafe_code)]
// The helpers pass `fmi2FMUstate` handles through to the FMU, which checks them (NULL, magic);
// the tests hand them only NULL or handles the FMUs created.
#![allow(clippy::not_unsafe_ptr_arg_deref)]

mod api;
#[doc(hidden)]
pub use aerial_arm_fmi2 as fmi2;
pub mod blob;
pub mod checks;
pub mod closed_loop;
mod kit;
pub mod log;
mod probe;

pub use aerial_arm_fmi2::ffi;
pub use aerial_arm_fmi2::{Function, State, Status};
pub use aerial_arm_modeldescription::{BaseType, Causality};
pub use api::Api;
pub use kit::{Args, Drive, Instance, Kit, cstr};
pub use log::{Logbook, Record};
pub use probe::Probe;

/// `fmi2OK` as passed through the C ABI.
#[allow(non_upper_case_globals)]
pub const fmi2OK: ffi::fmi2Status = 0;
/// `fmi2Error` as passed through the C ABI.
#[allow(non_upper_case_globals)]
pub const fmi2Error: ffi::fmi2Status = 3;

/// The [`Status`] of a raw `fmi2Status` (panics on a value that is none).
pub fn status(raw: ffi::fmi2Status) -> Status {
    match raw {
        0 => Status::Ok,
        1 => Status::Warning,
        2 => Status::Discard,
        3 => Status::Error,
        4 => Status::Fatal,
        other => panic!("{other} is not an fmi2Status"),
    }
}

/// One `#[test]` per generic check, for the FMU of `$kit` (a [`Kit`] expression; `$foreign`
/// is the kit of another FMU, for foreign-state checks):
/// `testkit::generic_tests!(kit(), plant_kit());`
#[macro_export]
macro_rules! generic_tests {
    ($kit:expr, $foreign:expr) => {
        mod generic {
            #[allow(unused_imports)]
            use super::*;
            use $crate::checks;

            #[test]
            fn types_platform_and_version() {
                checks::types_platform_and_version(&$kit);
            }
            #[test]
            fn calling_sequence_table() {
                let unreachable = checks::calling_sequence_table(&$kit);
                // Fatal needs a panic; none is reachable through this FMU's API.
                assert_eq!(unreachable, [$crate::State::Fatal]);
            }
            #[test]
            fn null_instance() {
                checks::null_instance(&$kit);
            }
            #[test]
            fn null_arrays() {
                checks::null_arrays(&$kit);
            }
            #[test]
            fn instantiate_arguments() {
                checks::instantiate_arguments(&$kit);
            }
            #[test]
            fn logger_contract() {
                checks::logger_contract(&$kit);
            }
            #[test]
            fn debug_logging() {
                checks::debug_logging(&$kit);
            }
            #[test]
            fn input_validation() {
                checks::input_validation(&$kit);
            }
            #[test]
            fn failed_outputs_stay_finite() {
                checks::failed_outputs_stay_finite(&$kit);
            }
            #[test]
            fn step_validation() {
                checks::step_validation(&$kit);
            }
            #[test]
            fn status_queries() {
                checks::status_queries(&$kit);
            }
            #[test]
            fn error_state() {
                checks::error_state(&$kit);
            }
            #[test]
            fn state_round_trip() {
                checks::state_round_trip(&$kit, 25, 25);
            }
            #[test]
            fn state_overwrite_and_free() {
                checks::state_overwrite_and_free(&$kit);
            }
            #[test]
            // Regression: switching one category off used to switch every category off.
            fn debug_logging_category_off() {
                checks::debug_logging_category_off(&$kit);
            }
            #[test]
            fn corrupt_states() {
                checks::corrupt_states(&$kit, &$foreign);
            }
        }
    };
}
