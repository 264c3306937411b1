//! The conditions of SPEC §4, each decided for a gain set with its numbers.
//!
//! Pure functions of configurations, on the model and controller libraries (never the FMUs):
//! - [`hurwitz`]: check 1, every inner-loop channel's `Omega` and the CLIK error dynamics;
//! - [`condition_48`]: check 2, the sufficient condition (48) on the CLIK orientation gains;
//! - [`linearization`]: check 3, the closed loop linearised about hover (one controller period);
//! - [`lyapunov`]: check 4, `Q`, `P_z` positive definite and the `V_o`, `V_i` series of a run
//!   ([`lyapunov_matrices`], [`lyapunov_series`]).

use serde::Serialize;

mod condition48;
mod format;
mod hurwitz;
mod linearization;
mod lyapunov;

pub use condition48::condition_48;
pub use hurwitz::{ChannelEigen, clik_orientation_matrix, hurwitz, hurwitz_channels};
pub use linearization::{
    EquilibriumDirection, Linearization, LinearizationOptions, Mode, hover_reference,
    linearization, linearization_with, linearize, try_hover_reference,
};
pub use lyapunov::{
    GROWTH_FACTOR, LyapunovMatrices, LyapunovSeries, SignalAnalysis, lyapunov, lyapunov_matrices,
    lyapunov_matrix_figures, lyapunov_series,
};

/// The verdict of one check, with its figures.
#[derive(Debug, Clone, Serialize)]
pub struct CheckResult {
    /// Short identifier: `hurwitz`, `condition48`, `linearization`, `lyapunov`, `tracking`.
    pub id: &'static str,
    /// Title for reports.
    pub title: String,
    /// Whether the condition holds.
    pub passed: bool,
    /// Whether the scenario requires it (set by the caller).
    pub required: bool,
    /// One-sentence verdict with the key figure(s).
    pub summary: String,
    /// Notes for the report (what was linearised, "sufficient, not necessary", ...).
    pub notes: Vec<String>,
    /// Table rows `(quantity, value)` for the Markdown report.
    pub rows: Vec<(String, String)>,
    /// Machine-readable figures for the JSON report.
    pub details: serde_json::Value,
}
