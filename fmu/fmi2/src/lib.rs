//! The generic FMI 2.0 Co-Simulation layer shared by the three FMUs of this project.
//!
//! An FMU implements the safe [`Slave`] trait over a [`Values`] store and its [`Described`]
//! declaration; [`export_fmu!`] then exports every FMI 2.0 Co-Simulation function with the C ABI
//! as a call of its generic form in [`cabi`] (the functions, their signatures and their
//! forwards into [`api`] are listed once, in `functions.rs`), where one guard does the rest:
//! null-instance and null-array checks, the calling sequence from one table ([`Function::allowed`]),
//! `catch_unwind` (a panic becomes `fmi2Fatal` with a message, never crosses the C ABI), the
//! worst status of the call, `fmi2Error` moving the instance to its error state, and logging
//! through the importer's logger with its environment under the declared categories.
//!
//! This is the only code of the project with `extern "C"` (the [`cabi`] functions and the
//! symbols `export_fmu!` emits from the same table) and raw pointers. [`Api`] points at the same
//! functions, for in-process tests and masters; [`Embedded`] drives an instance from safe Rust
//! through the same instance and calling-sequence table, for composite FMUs.

#![allow(unsafe_code)]

pub mod api;
mod built;
mod embedded;
pub mod ffi;
mod functions;
mod instance;
mod logger;
mod slave;
mod state;

pub use built::{Built, Release, release_all};
pub use embedded::Embedded;
pub use functions::{Api, cabi};
pub use instance::{Snapshot, time_matches};
pub use slave::{Described, Slave, SlaveError, Values};
pub use state::{Function, State, Status};

/// Exports the FMI 2.0 Co-Simulation API for the [`Slave`] type `$t`: the `#[no_mangle]` C
/// symbol of every function of the table in `functions.rs`, each a call of the [`cabi`] function of
/// the same name. Invoke once, in the FMU's `cdylib` crate.
#[macro_export]
macro_rules! export_fmu {
    ($t:ty) => {
        $crate::__fmi2_functions!(export $t);

        /// The library's unload hook (run by `dlclose` and at process exit): frees what the
        /// FMU built on first use, so that no memory is lost per load.
        #[cfg(any(target_os = "linux", target_os = "android", target_os = "freebsd"))]
        #[used]
        #[unsafe(link_section = ".fini_array")]
        static __AERIAL_ARM_FMI2_UNLOAD: extern "C" fn() = {
            extern "C" fn unload() {
                // SAFETY: the unload hook: no code of this library runs after it.
                unsafe { $crate::release_all::<$t>() }
            }
            unload
        };
    };
}
