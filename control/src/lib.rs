//! The two-layer adaptive controller of Caccavale, Giglio, Muscio and Pierri, "Adaptive control
//! for UAVs equipped with a robotic arm" (IFAC 2014), with the corrections of docs/SPEC.md
//! §2.5, and the case-study reference of docs/SPEC.md §3.
//!
//! - Top layer ([`Clik`]): second-order CLIK (13)-(14) with the corrected quaternion error and
//!   null-space damping.
//! - Bottom layer ([`Controller`]): auxiliary inputs (17)-(19), thrust and roll/pitch references
//!   (21)-(25), attitude (26)-(29), torques (30)-(32), rotor forces by inverting (12).
//! - Adaptive term ([`Adaptive`]): RBF regressor (36) and update law (37).
//!
//! No FMI here: the Controller FMU wraps [`Controller`] unchanged.

mod adaptive;
mod clik;
mod config;
mod controller;
mod error;
mod filters;
mod trajectory;

pub use adaptive::{
    Adaptive, CONFIGURATION_INPUTS, ChannelGains, ConfigurationRbf, DEFAULT_CONFIGURATION_CENTRES,
    MassAdaptation, MassRegressor, MassVector, RbfConfig, RbfInput, euclidean_norm, inner_lyapunov,
};
pub use clik::{Clik, ClikGains, ClikOutput, Sigma, TiltInput, Zeta, orientation_error};
pub use config::{
    ActuatorLimits, AttitudeLaw, ClikTilt, ControllerConfig, DEFAULT_BETA_FACTORS, Gains, Preset,
    vehicle_offset,
};
pub use controller::{
    Command, Controller, ControllerState, Diagnostics, FilterState, Measurement, Output, Pending,
    Withheld, anti_windup_errors, anti_windup_frozen, thrust_and_tilt, thrust_vector, wrap_angle,
};
pub use error::{ConfigError, ControlError};
pub use filters::{FilteredDerivative, LowPass};
pub use trajectory::{CaseStudy, CaseStudyParams, Reference, Shape, default_initial_orientation};
