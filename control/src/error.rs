//! Errors of the controller.

use aerial_arm_model::ModelError;
use thiserror::Error;

/// A rejected configuration value.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid controller parameter `{name}`: {reason}")]
pub struct ConfigError {
    /// The parameter (path in [`crate::ControllerConfig`]).
    pub name: String,
    /// Why.
    pub reason: String,
}

impl ConfigError {
    pub(crate) fn new(name: &str, reason: String) -> Self {
        ConfigError {
            name: name.to_owned(),
            reason,
        }
    }

    /// `Ok` if `v` is finite and > 0; else the error naming `name`.
    pub(crate) fn positive(name: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(ConfigError::new(
                name,
                format!("must be finite and > 0, got {v}"),
            ))
        }
    }
}

/// Why a controller step produced no output. After an error the controller's state is the one
/// before the step: the caller may stop, or retry with other inputs.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A measurement or reference holds NaN or an infinity.
    #[error("non-finite input {name}[{index}] = {value}")]
    NonFiniteInput {
        /// Signal name as in docs/SPEC.md §5 (`p_b`, `phi_b`, `dphi_b`, `q`, `p_ed`, ...).
        name: &'static str,
        /// Element index (0-based).
        index: usize,
        /// The value.
        value: f64,
    },
    /// `||u_f||` fell below the configured minimum: eqs. (23)-(25) are undefined at zero thrust
    /// (Remark 1).
    #[error(
        "vanishing thrust: ||u_f|| = {thrust} N < {min} N, roll/pitch references undefined (Remark 1)"
    )]
    VanishingThrust {
        /// `||u_f||` (N).
        thrust: f64,
        /// The threshold (N).
        min: f64,
    },
    /// The model rejected the configuration (Euler singularity, ...).
    #[error("model: {0}")]
    Model(#[from] ModelError),
    /// The step is not one controller period after the previous one.
    #[error("time {time} s is not the next sample (expected {expected} s)")]
    TimeMismatch {
        /// Requested time (s).
        time: f64,
        /// Expected time (s).
        expected: f64,
    },
    /// A computed output is not finite: a numerical breakdown (the loop has diverged).
    #[error("non-finite output {name}: the closed loop has diverged")]
    NonFiniteOutput {
        /// Which output.
        name: &'static str,
    },
    /// The controller's state after the sample would not be finite (an update overflowed):
    /// the sample fails and the state stays as it was.
    #[error("non-finite state {name} after the sample: the closed loop has diverged")]
    NonFiniteState {
        /// Which part of the state (`zeta_r`, `zeta_r'`, `zeta_r''`, `chi_hat`, `theta_hat`,
        /// `filters`).
        name: &'static str,
    },
}
