//! The `AerialArmClosedLoop` FMU: the FMI 2.0 Co-Simulation API of
//! [`aerial_arm_fmus::ClosedLoop`] (the three FMUs of the case study in one), exported by
//! [`aerial_arm_fmi2::export_fmu!`] (the one place with `extern "C"`).
#![allow(unsafe_code)]

aerial_arm_fmi2::export_fmu!(aerial_arm_fmus::ClosedLoop);
