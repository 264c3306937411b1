//! In-process simulation of the quadrotor with its arm: the [`Plant`] (rigid-body model,
//! RK4 between communication points, seeded measurement noise) and the closed loop with the
//! controller ([`simulate`]). No FMI: the Plant FMU wraps [`Plant`], and the FMU co-simulation is
//! checked against [`simulate`]. The error figures of Figs. 4-5 ([`ErrorNorms`],
//! [`after_transient`], [`ErrorStats`]) and how a run ends ([`Outcome`], [`DivergenceLimits`])
//! are defined here once, for both.

mod closed_loop;
mod errors;
mod outcome;
mod plant;

pub use closed_loop::{InnerSample, Run, Sample, Scenario, SetupError, csv_header, simulate};
pub use errors::{
    ErrorNorms, ErrorStats, Stat, WINDOW_TOLERANCE, after_transient, orientation_error,
};
pub use outcome::{DivergenceLimits, Outcome};
pub use plant::{
    Gaussian, MAX_SENSOR_INSTANTS_PER_CALL, MAX_STEPS_PER_CALL, MIN_MEAN_STEP, NoiseConfig,
    PayloadConfig, Plant, PlantConfig, PlantError, PlantState, case_study_initial_xi,
    steps_allowed,
};
