//! The 34 functions of the FMI 2.0 Co-Simulation API as a table of C function pointers
//! ([`Api`], defined with the functions themselves in `aerial_arm_fmi2`): filled from an FMU
//! crate's exported `#[no_mangle]` functions by [`api!`](crate::api!), or from the generic
//! functions those symbols call, for any [`Slave`](aerial_arm_fmi2::Slave), by [`Api::of`] (for
//! the partner FMUs of a closed loop: two FMU crates cannot be linked into one test binary,
//! since both export the same C symbols).

pub use aerial_arm_fmi2::Api;

/// The [`Api`] of an FMU crate's exported functions: `testkit::api!(aerial_arm_plant)`.
#[macro_export]
macro_rules! api {
    ($k:ident) => {
        $crate::fmi2::exported_api!($k)
    };
}
