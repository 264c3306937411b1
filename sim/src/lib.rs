//! In-process simulation of the quadrotor with its arm: the [`Plant`] (rigid-body model,
//! RK4 between communication points, seeded measurement noise) and the closed loop with the
//! controller ([`simulate`]). No FMI: the Plant FMU wraps [`Plant`], and the FMU co-simulation is
//! checked against [`simulate`].

mod closed_loop;
mod plant;

pub use closed_loop::{
    ErrorStats, Outcome, Run, Sample, Scenario, SetupError, Stat, csv_header, orientation_error,
    simulate,
};
pub use plant::{Gaussian, NoiseConfig, Plant, PlantConfig, PlantState, case_study_initial_xi};
