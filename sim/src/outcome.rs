//! How a run ends, for the in-process loop and the FMU co-simulation alike: [`Outcome`], and the
//! [`DivergenceLimits`] past which a run stops.

use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    /// Reached the stop time.
    Completed,
    /// Stopped early: divergence ([`DivergenceLimits`]), a controller or plant error, or (in a
    /// co-simulation) an FMU error or a non-finite output.
    Stopped {
        /// When (s).
        time: f64,
        /// Why.
        reason: String,
    },
}

/// The limits past which a run stops as diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits {
    /// Largest `||e_p||` (m).
    pub position: f64,
    /// Largest `|theta|` and `|phi|` (rad).
    pub tilt: f64,
}

impl Default for DivergenceLimits {
    /// 1 m of end-effector position error, 1.2 rad of pitch or roll.
    fn default() -> Self {
        DivergenceLimits {
            position: 1.0,
            tilt: 1.2,
        }
    }
}

impl DivergenceLimits {
    /// Why a sample with `||e_p|| = e_p` (m), pitch `theta` and roll `phi` (rad) is past the
    /// limits, or `None` when it is within them.
    pub fn exceeded(&self, e_p: f64, theta: f64, phi: f64) -> Option<String> {
        let tilt = theta.abs().max(phi.abs());
        (e_p > self.position || tilt > self.tilt).then(|| {
            format!(
                "diverged: ||e_p|| = {e_p:.3} m, tilt = {tilt:.3} rad (limits {} m, {} rad)",
                self.position, self.tilt
            )
        })
    }
}
