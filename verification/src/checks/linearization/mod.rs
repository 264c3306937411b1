//! Check 3 of docs/SPEC.md §4: the closed loop linearised about hover at the plant's initial
//! configuration.
//!
//! **The map.** `F` advances the closed loop by one controller period `h`: from a state `x`
//! (plant `(xi, xi')` and the controller's dynamic state), build the exact (noise-free)
//! measurement `Measurement::exact(xi, xi')`, run `Controller::evaluate` with the held reference
//! and `Controller::commit`, then advance an `aerial_arm_sim::Plant` (noise off) by `h` with the
//! command held (the plant's own RK4 sub-steps), and read the new state. The adaptive estimate is
//! frozen at zero (`adaptive_enabled = false` on a copy of the configuration); the reference is
//! held constant (see [`hover_reference`]).
//!
//! **The state.** Always: the plant's `xi`, `xi'` (22), the filtered differentiators of `p_b`
//! and `q` (previous sample and output) and of the roll/pitch references (previous sample and
//! output). Only when the configuration reads them: the differentiator of the measured roll/pitch
//! rates (`ClikTilt::Measured`), the second differentiator of the roll/pitch references
//! (`AttitudeLaw::FeedForward`), the low-pass of the measured tilt (`ClikTilt::Filtered`), the
//! low-pass of the roll/pitch references (`reference_lowpass_time_constant > 0`). A state that
//! nothing reads is decoupled: leaving it out removes only its own (stable) filter pole, which
//! would otherwise show among the "slowest modes" without meaning anything.
//!
//! **The top layer.** The CLIK's reference state `(zeta_r, zeta_r')` is part of `x` in every
//! mode, so the loop that runs is linearised whole: with the measured or filtered tilt
//! (`ClikTilt::Measured`, `Filtered`) the CLIK closes a loop through the plant; with the
//! predicted tilt (`ClikTilt::Predicted`, the `default` preset) it feeds back its own last
//! `zeta_r''` (then part of `x` too) through the tilt it predicts from it; level
//! (`ClikTilt::Level`) it is a cascade driven only by the reference, whose internal motions
//! (null-space damping, the posture term) still belong to the loop. The reference is held.
//! Check: scaling the predicted tilt by a test-only factor, the linearisation turns unstable at
//! k* = 9.11, and the nonlinear simulation agrees (10 % below k* an offset dies out, 10 % above
//! it grows; verification/tests/checks.rs).
//!
//! **The numbers.** The equilibrium `x*` is the state after one controller period at hover
//! (filters primed), with the CLIK set to its equilibrium; `||F(x*) - x*||` is reported. The
//! Jacobian is a central difference with per-coordinate step `fd_step * max(1, |x*_i|)`; its
//! eigenvalues come from nalgebra's real Schur form after a diagonal balancing (powers of two,
//! Parlett and Reinsch 1969: the state mixes metres, radians and filter states, so the rows and
//! columns of the Jacobian differ by orders of magnitude).
//!
//! **Marginal by structure.** A mode with `|lambda - 1| <= marginal_tolerance` may belong to a
//! set of equilibria (docs/SPEC.md §4): with the paper preset (no posture term) every configuration of
//! the redundancy's null space that places the end effector on the reference is an equilibrium,
//! a continuum of dimension `n + 4 - 6 = 3`. For a cluster of `m` such eigenvalues, the `m`
//! right singular vectors of `J - I` with the smallest singular values span the candidate
//! directions. A direction `v` (unit norm) is an equilibrium direction when the nonlinear map
//! leaves `x* + eps v` in place to second order: `r(eps) = ||F(x* + eps v) - (x* + eps v)|| /
//! eps` is small (`<= equilibrium_ratio`) and shrinks with `eps` (`r(eps/10) <= 0.2 r(eps)`, or
//! is at the round-off floor). A straight line through `x*` leaves a curved set of equilibria at
//! second order, so `r = O(eps)` along its tangent, whereas along a mode that is not an
//! equilibrium `r ~ ||(J - I) v||` does not shrink. Those modes are reported as marginal by
//! structure and left out of the verdict. (To first order any eigenvalue within the tolerance of
//! 1 moves `x*` by at most the tolerance per period: the test confirms on the nonlinear map that
//! the direction is one of equilibria, not an artefact of the finite differences.)
//!
//! **Verdict.** The spectral radius of the remaining modes is below 1; the report gives it also
//! as the largest continuous rate `ln|lambda| / h` (1/s).

use std::time::Instant;

use nalgebra::DMatrix;
use serde::Serialize;

use aerial_arm_control::{ControllerConfig, Reference};
use aerial_arm_model::index;
use aerial_arm_sim::PlantConfig;

mod equilibrium;
mod jacobian;
mod layout;
mod map;
mod report;
mod spectrum;
mod structural;

pub use equilibrium::{PointsCache, hover_reference, points_along_reference, try_hover_reference};
pub use report::{
    linearization, linearization_along, linearization_along_cached, linearization_with,
};
pub use spectrum::Mode;
pub use structural::EquilibriumDirection;

use equilibrium::{find_equilibrium, largest_offsets, largest_residual};
use layout::Layout;
use map::OnePeriodMap;
use spectrum::{fill_dominant, modes};
use structural::mark_structural;

/// The numerical settings of the linearisation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearizationOptions {
    /// Relative central-difference step: coordinate `i` moves by `fd_step * max(1, |x*_i|)`.
    pub fd_step: f64,
    /// Modes with `| |lambda| - 1 | <= marginal_tolerance` are marginal.
    pub marginal_tolerance: f64,
    /// Amplitude `eps` of the equilibrium-direction test along a unit direction.
    pub equilibrium_step: f64,
    /// `v` is an equilibrium direction when `r(eps) = ||F(x* + eps v) - (x* + eps v)|| / eps
    /// <= equilibrium_ratio` and the residual is of second order: `r(eps/10) <= 0.2 r(eps)`
    /// (or at the round-off floor, `r(eps/10) <= marginal_tolerance`).
    pub equilibrium_ratio: f64,
    /// How many of the slowest (largest `|lambda|`) modes to report.
    pub slowest: usize,
    /// Largest number of Newton iterations of the equilibrium search.
    pub newton_iterations: usize,
    /// `x*` counts as an equilibrium when `||F(x*) - x*||_inf <= equilibrium_tolerance`;
    /// otherwise the check fails (a linearisation about a point that moves means nothing).
    pub equilibrium_tolerance: f64,
}

impl Default for LinearizationOptions {
    /// `fd_step = 1e-6`, `marginal_tolerance = 1e-6`, `equilibrium_step = 1e-4`,
    /// `equilibrium_ratio = 1e-2`, 5 slowest modes, `equilibrium_tolerance = 1e-9`.
    fn default() -> Self {
        LinearizationOptions {
            fd_step: 1e-6,
            marginal_tolerance: 1e-6,
            equilibrium_step: 1e-4,
            equilibrium_ratio: 1e-2,
            slowest: 5,
            equilibrium_tolerance: 1e-9,
            newton_iterations: 12,
        }
    }
}

/// The linearised closed loop and its figures.
#[derive(Debug, Clone, Serialize)]
pub struct Linearization {
    /// Controller period `h` (s).
    pub period: f64,
    /// Options used.
    pub options: LinearizationOptions,
    /// Names of the state coordinates, in order.
    pub state_labels: Vec<String>,
    /// The parts of the state that were linearised.
    pub linearised_parts: Vec<&'static str>,
    /// The parts nothing reads in this configuration, left out.
    pub unread_parts: Vec<&'static str>,
    /// `||F(x*) - x*||_inf` at nominal hover, before the equilibrium search: non-zero when the
    /// controller's model differs from the plant (e.g. in a campaign), whose loop then settles
    /// at an offset.
    pub hover_residual: f64,
    /// Newton iterations that moved `x*` from nominal hover to the loop's equilibrium.
    pub newton_iterations: usize,
    /// The largest offsets of the equilibrium from nominal hover `(coordinate, offset)`.
    pub equilibrium_offset: Vec<(String, f64)>,
    /// `||F(x*) - x*||_2`.
    pub equilibrium_residual: f64,
    /// `||F(x*) - x*||_inf` and the coordinate that attains it.
    pub equilibrium_residual_max: (f64, String),
    /// Total thrust at hover `||u_f||` (N).
    pub hover_thrust: f64,
    /// Weight `m g` of the controller's model (N).
    pub weight: f64,
    /// Roll/pitch references `(theta_r, phi_r)` at hover (rad).
    pub hover_tilt_reference: (f64, f64),
    /// All modes, largest `|lambda|` first.
    pub modes: Vec<Mode>,
    /// The candidate equilibrium directions near `lambda = 1`.
    pub equilibrium_directions: Vec<EquilibriumDirection>,
    /// Spectral radius of all modes.
    pub spectral_radius_all: f64,
    /// Spectral radius without the structural modes (the verdict's figure).
    pub spectral_radius: f64,
    /// `ln(spectral_radius) / h` (1/s).
    pub max_rate: f64,
    /// Wall-clock time of the linearisation (s).
    pub elapsed: f64,
    /// The Jacobian of the one-period map.
    #[serde(skip)]
    pub jacobian: DMatrix<f64>,
}

impl Linearization {
    /// Whether the CLIK's reference state is part of the linearised loop.
    pub fn clik_linearised(&self) -> bool {
        self.linearised_parts
            .contains(&layout::Part::ClikZeta.name())
    }

    /// The verdict: `x*` is an equilibrium and the spectral radius of the non-structural modes
    /// is below 1.
    pub fn stable(&self) -> bool {
        self.is_equilibrium() && self.spectral_radius < 1.0
    }

    /// `||F(x*) - x*||_inf <= options.equilibrium_tolerance`.
    pub fn is_equilibrium(&self) -> bool {
        self.equilibrium_residual_max.0 <= self.options.equilibrium_tolerance
    }

    /// Number of structural modes.
    pub fn structural_count(&self) -> usize {
        self.modes.iter().filter(|m| m.structural).count()
    }
}

/// Linearises the closed loop about hover at `plant.initial_xi` (at rest) with the reference
/// `reference` held, noise off and the adaptive estimate frozen at zero (module docs). Errors are
/// messages (an invalid configuration, or a step that fails at or near hover).
pub fn linearize(
    cfg: &ControllerConfig,
    plant: &PlantConfig,
    reference: &Reference,
    options: &LinearizationOptions,
) -> Result<Linearization, String> {
    let started = Instant::now();
    let mut cfg = cfg.clone();
    cfg.adaptive_enabled = false;
    let h = cfg.period;
    let layout = Layout::of(&cfg);
    let state_labels = layout.labels();
    let mut map = OnePeriodMap::at_hover(&cfg, plant, reference, layout.parts.clone())?;
    let x_hover = map.hover()?;
    let hover_residual = (map.apply(&x_hover)? - &x_hover).amax();
    let equilibrium = find_equilibrium(&mut map, &x_hover, options)?;
    let (x_star, jac) = (&equilibrium.x, &equilibrium.jacobian);
    let equilibrium_offset = largest_offsets(x_star, &x_hover, &state_labels);
    let (fx, out) = map.apply_with_output(x_star)?;
    let res = &fx - x_star;
    if jac.iter().any(|v| !v.is_finite()) {
        return Err("the Jacobian is not finite".into());
    }
    let mut modes = modes(jac, h, options.marginal_tolerance)?;
    let equilibrium_directions =
        mark_structural(&mut map, jac, x_star, &mut modes, &state_labels, options)?;
    let spectral_radius_all = modes.first().map_or(0.0, |m| m.modulus);
    let spectral_radius = modes
        .iter()
        .find(|m| !m.structural)
        .map_or(0.0, |m| m.modulus);
    fill_dominant(jac, &mut modes, &state_labels, options.slowest);
    let d = &out.diagnostics;
    Ok(Linearization {
        period: h,
        options: *options,
        linearised_parts: layout.parts.iter().map(|p| p.name()).collect(),
        unread_parts: layout.unread.iter().map(|p| p.name()).collect(),
        hover_residual,
        newton_iterations: equilibrium.iterations,
        equilibrium_offset,
        equilibrium_residual: res.norm(),
        equilibrium_residual_max: largest_residual(&res, &state_labels),
        hover_thrust: d.thrust,
        weight: cfg.params.total_mass() * cfg.params.gravity,
        hover_tilt_reference: (d.xi_r[index::THETA], d.xi_r[index::PHI]),
        state_labels,
        modes,
        equilibrium_directions,
        spectral_radius_all,
        spectral_radius,
        max_rate: spectral_radius.ln() / h,
        elapsed: started.elapsed().as_secs_f64(),
        jacobian: equilibrium.jacobian,
    })
}
