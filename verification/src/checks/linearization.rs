//! Check 3 of SPEC §4: the closed loop linearised about hover at the plant's initial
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
//! **The top layer.** When the CLIK reads the measured tilt (`ClikTilt::Measured` or
//! `Filtered`), its reference state `(zeta_r, zeta_r')` is part of `x` and the whole two-layer
//! loop is linearised. Otherwise (`Level`, `Predicted`) the CLIK is an autonomous system driven
//! only by the reference (a cascade: its own stability is check 1), and it is held at its
//! equilibrium (`zeta_r` the initial `zeta`, `zeta_r' = 0`, last `zeta_r'' = 0`) every period:
//! the linearisation is then that of the bottom layer with the plant and the filters. The last
//! `zeta_r''` is read only by `ClikTilt::Predicted`, whose CLIK is held, so it is never a state.
//!
//! **The numbers.** The equilibrium `x*` is the state after one controller period at hover
//! (filters primed), with the CLIK set to its equilibrium; `||F(x*) - x*||` is reported. The
//! Jacobian is a central difference with per-coordinate step `fd_step * max(1, |x*_i|)`; its
//! eigenvalues come from nalgebra's real Schur form after a diagonal balancing (powers of two,
//! Parlett and Reinsch 1969: the state mixes metres, radians and filter states, so the rows and
//! columns of the Jacobian differ by orders of magnitude).
//!
//! **Marginal by structure.** A mode with `|lambda - 1| <= marginal_tolerance` may belong to a
//! set of equilibria (SPEC §4): with the paper preset (no posture term) every configuration of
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

use nalgebra::{Complex, DMatrix, DVector, SVD, SVector, Schur};
use serde::Serialize;
use serde_json::json;

use aerial_arm_control::{
    AttitudeLaw, ClikTilt, Controller, ControllerConfig, ControllerState, FilteredDerivative,
    LowPass, Measurement, Reference,
};
use aerial_arm_model::{Model, ModelError, Params, Vector11, index};
use aerial_arm_sim::{Plant, PlantConfig, PlantState};

use super::format::g4;
use super::hurwitz::CHANNEL_NAMES;
use super::{Check, CheckResult};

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

/// One eigenvalue of the one-period map.
#[derive(Debug, Clone, Serialize)]
pub struct Mode {
    /// Real part of `lambda`.
    pub re: f64,
    /// Imaginary part of `lambda`.
    pub im: f64,
    /// `|lambda|`.
    pub modulus: f64,
    /// Continuous rate `ln|lambda| / h` (1/s); `-inf` (JSON `null`) for `lambda = 0`.
    pub rate: f64,
    /// `|arg(lambda)| / (2 pi h)` (Hz).
    pub frequency: f64,
    /// Within `marginal_tolerance` of the unit circle.
    pub marginal: bool,
    /// Marginal by structure (an equilibrium direction), excluded from the verdict.
    pub structural: bool,
    /// The largest components of the (unit) eigenvector, `(state, |v_i|)`, filled for the
    /// reported modes only.
    pub dominant: Vec<(String, f64)>,
}

/// A candidate equilibrium direction near `lambda = 1`.
#[derive(Debug, Clone, Serialize)]
pub struct EquilibriumDirection {
    /// Singular value of `J - I` for this direction (0 for an exact eigenvector).
    pub singular_value: f64,
    /// `||F(x* + eps v) - (x* + eps v)|| / eps` at `eps = equilibrium_step`.
    pub residual_ratio: f64,
    /// The same at `eps / 10`: an equilibrium direction's ratio shrinks with `eps` (the
    /// residual is of second order), a mode's does not.
    pub residual_ratio_fine: f64,
    /// Whether it passed the test.
    pub equilibrium: bool,
    /// The largest components of `v`.
    pub dominant: Vec<(String, f64)>,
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
    /// The parts held at their equilibrium every period (the CLIK when it does not read the
    /// measured tilt).
    pub held_parts: Vec<&'static str>,
    /// The parts nothing reads in this configuration, left out.
    pub unread_parts: Vec<&'static str>,
    /// Whether the CLIK's reference state is part of the linearised loop.
    pub clik_linearised: bool,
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

/// The end-effector pose of `plant.initial_xi`, from a model with `params`, held still: the
/// reference of the linearisation. Pass the controller's parameters to make hover at the initial
/// configuration an exact equilibrium of the CLIK (by default they equal the plant's).
pub fn try_hover_reference(plant: &PlantConfig, params: &Params) -> Result<Reference, ModelError> {
    let model = Model::new(params.clone())?;
    let xi = Vector11::from(plant.initial_xi);
    // The same path as the CLIK: Kinematics::end_effector_pose, then Pose::quaternion.
    let pose = model.kinematics(&xi)?.end_effector_pose();
    Ok(Reference::hold(pose.translation, pose.quaternion()))
}

/// [`try_hover_reference`] for valid parameters.
///
/// # Panics
///
/// If `params` are invalid or `plant.initial_xi` is not a valid configuration (non-finite,
/// Euler-singular).
pub fn hover_reference(plant: &PlantConfig, params: &Params) -> Reference {
    try_hover_reference(plant, params)
        .unwrap_or_else(|e| panic!("hover reference at the plant's initial configuration: {e}"))
}

/// The parts of the state of the one-period map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    Xi,
    XiDot,
    PDot,
    QDot,
    SigmaDdot,
    SigmaRDot,
    SigmaRDdot,
    TiltLowPass,
    SigmaRLowPass,
    ClikZeta,
    ClikZetaDot,
}

/// The state of the closed loop.
#[derive(Debug, Clone)]
struct Snapshot {
    xi: Vector11,
    xi_dot: Vector11,
    c: ControllerState,
}

fn fd_read<const N: usize>(f: &FilteredDerivative<N>, out: &mut Vec<f64>) -> Result<(), String> {
    let prev = f
        .previous()
        .ok_or("a filtered differentiator has no previous sample")?;
    out.extend(prev.iter());
    out.extend(f.output().iter());
    Ok(())
}

fn fd_write<const N: usize>(f: &mut FilteredDerivative<N>, x: &[f64]) {
    let prev = SVector::<f64, N>::from_column_slice(&x[..N]);
    let out = SVector::<f64, N>::from_column_slice(&x[N..2 * N]);
    f.reset_to(&prev, &out);
}

fn lp_read<const N: usize>(f: &LowPass<N>, out: &mut Vec<f64>) -> Result<(), String> {
    let y = f.output().ok_or("a low-pass has no output")?;
    out.extend(y.iter());
    Ok(())
}

fn lp_write<const N: usize>(f: &mut LowPass<N>, x: &[f64]) {
    f.reset_to(&SVector::<f64, N>::from_column_slice(&x[..N]));
}

const ZETA_NAMES: [&str; 9] = ["p_x", "p_y", "p_z", "psi", "q1", "q2", "q3", "q4", "q5"];

impl Part {
    fn name(self) -> &'static str {
        match self {
            Part::Xi => "plant xi",
            Part::XiDot => "plant xi'",
            Part::PDot => "p_b' differentiator (previous sample, output)",
            Part::QDot => "q' differentiator (previous sample, output)",
            Part::SigmaDdot => "measured roll/pitch acceleration differentiator",
            Part::SigmaRDot => "roll/pitch reference rate differentiator",
            Part::SigmaRDdot => "roll/pitch reference acceleration differentiator",
            Part::TiltLowPass => "measured tilt low-pass (ClikTilt::Filtered)",
            Part::SigmaRLowPass => "roll/pitch reference low-pass",
            Part::ClikZeta => "CLIK zeta_r",
            Part::ClikZetaDot => "CLIK zeta_r'",
        }
    }

    fn labels(self) -> Vec<String> {
        let fd = |pre: &str, names: &[&str]| -> Vec<String> {
            let mut v: Vec<String> = names.iter().map(|n| format!("{pre}.prev.{n}")).collect();
            v.extend(names.iter().map(|n| format!("{pre}.out.{n}")));
            v
        };
        let tilt = ["theta", "phi"];
        match self {
            Part::Xi => CHANNEL_NAMES.iter().map(|n| format!("xi.{n}")).collect(),
            Part::XiDot => CHANNEL_NAMES.iter().map(|n| format!("xi'.{n}")).collect(),
            Part::PDot => fd("p_dot", &CHANNEL_NAMES[0..3]),
            Part::QDot => fd("q_dot", &CHANNEL_NAMES[6..11]),
            Part::SigmaDdot => fd("sigma_ddot", &tilt),
            Part::SigmaRDot => fd("sigma_r_dot", &tilt),
            Part::SigmaRDdot => fd("sigma_r_ddot", &tilt),
            Part::TiltLowPass => tilt.iter().map(|n| format!("tilt_lp.{n}")).collect(),
            Part::SigmaRLowPass => tilt.iter().map(|n| format!("sigma_r_lp.{n}")).collect(),
            Part::ClikZeta => ZETA_NAMES.iter().map(|n| format!("zeta_r.{n}")).collect(),
            Part::ClikZetaDot => ZETA_NAMES.iter().map(|n| format!("zeta_r'.{n}")).collect(),
        }
    }

    fn read(self, s: &Snapshot, out: &mut Vec<f64>) -> Result<(), String> {
        let f = &s.c.filters;
        match self {
            Part::Xi => out.extend(s.xi.iter()),
            Part::XiDot => out.extend(s.xi_dot.iter()),
            Part::PDot => fd_read(&f.p_dot, out)?,
            Part::QDot => fd_read(&f.q_dot, out)?,
            Part::SigmaDdot => fd_read(&f.sigma_ddot, out)?,
            Part::SigmaRDot => fd_read(&f.sigma_r_dot, out)?,
            Part::SigmaRDdot => fd_read(&f.sigma_r_ddot, out)?,
            Part::TiltLowPass => lp_read(&f.tilt, out)?,
            Part::SigmaRLowPass => lp_read(&f.sigma_r, out)?,
            Part::ClikZeta => out.extend(s.c.zeta.iter()),
            Part::ClikZetaDot => out.extend(s.c.zeta_dot.iter()),
        }
        Ok(())
    }

    fn write(self, s: &mut Snapshot, x: &[f64]) {
        let f = &mut s.c.filters;
        match self {
            Part::Xi => s.xi.copy_from_slice(x),
            Part::XiDot => s.xi_dot.copy_from_slice(x),
            Part::PDot => fd_write(&mut f.p_dot, x),
            Part::QDot => fd_write(&mut f.q_dot, x),
            Part::SigmaDdot => fd_write(&mut f.sigma_ddot, x),
            Part::SigmaRDot => fd_write(&mut f.sigma_r_dot, x),
            Part::SigmaRDdot => fd_write(&mut f.sigma_r_ddot, x),
            Part::TiltLowPass => lp_write(&mut f.tilt, x),
            Part::SigmaRLowPass => lp_write(&mut f.sigma_r, x),
            Part::ClikZeta => s.c.zeta.copy_from_slice(x),
            Part::ClikZetaDot => s.c.zeta_dot.copy_from_slice(x),
        }
    }

    fn len(self) -> usize {
        self.labels().len()
    }
}

/// Which parts are linearised, which are left out because nothing reads them, whether the CLIK
/// is part of the loop.
fn layout(cfg: &ControllerConfig) -> (Vec<Part>, Vec<Part>, bool) {
    let clik = matches!(
        cfg.clik_tilt,
        ClikTilt::Measured | ClikTilt::Filtered { .. }
    );
    let mut used = vec![
        Part::Xi,
        Part::XiDot,
        Part::PDot,
        Part::QDot,
        Part::SigmaRDot,
    ];
    let mut unread = Vec::new();
    let mut pick = |cond: bool, p: Part| {
        if cond {
            used.push(p);
        } else {
            unread.push(p);
        }
    };
    pick(matches!(cfg.clik_tilt, ClikTilt::Measured), Part::SigmaDdot);
    pick(
        cfg.attitude_law == AttitudeLaw::FeedForward,
        Part::SigmaRDdot,
    );
    pick(
        matches!(cfg.clik_tilt, ClikTilt::Filtered { .. }),
        Part::TiltLowPass,
    );
    pick(
        cfg.reference_lowpass_time_constant > 0.0,
        Part::SigmaRLowPass,
    );
    if clik {
        used.push(Part::ClikZeta);
        used.push(Part::ClikZetaDot);
    }
    (used, unread, clik)
}

/// The one-controller-period map of the closed loop.
struct OnePeriodMap {
    controller: Controller,
    plant: Plant,
    template: PlantState,
    base: Snapshot,
    parts: Vec<Part>,
    reference: Reference,
    period: f64,
}

impl OnePeriodMap {
    fn pack(&self, s: &Snapshot) -> Result<DVector<f64>, String> {
        let mut v = Vec::new();
        for p in &self.parts {
            p.read(s, &mut v)?;
        }
        Ok(DVector::from_vec(v))
    }

    fn unpack(&self, x: &DVector<f64>) -> Snapshot {
        let mut s = self.base.clone();
        let mut k = 0;
        for p in &self.parts {
            let n = p.len();
            p.write(&mut s, &x.as_slice()[k..k + n]);
            k += n;
        }
        s
    }

    /// One period from `x`; also returns the controller's output at `x`.
    fn apply_with_output(
        &mut self,
        x: &DVector<f64>,
    ) -> Result<(DVector<f64>, aerial_arm_control::Output), String> {
        let s = self.unpack(x);
        if !self.controller.restore(&s.c) {
            return Err("the controller rejected a perturbed state (non-finite)".into());
        }
        let mut ps = self.template.clone();
        ps.xi = s.xi.into();
        ps.xi_dot = s.xi_dot.into();
        self.plant.restore(&ps).map_err(|e| format!("plant: {e}"))?;
        let y = Measurement::exact(&s.xi, &s.xi_dot);
        let (out, pending) = self
            .controller
            .evaluate(&self.reference, &y)
            .map_err(|e| format!("controller: {e}"))?;
        self.controller.commit(pending);
        self.plant
            .step(
                &out.command.rotor_thrust,
                &out.command.joint_torque,
                self.period,
            )
            .map_err(|e| format!("plant: {e}"))?;
        let st = self.plant.state();
        let next = Snapshot {
            xi: st.xi,
            xi_dot: st.xi_dot,
            c: self.controller.state(),
        };
        Ok((self.pack(&next)?, out))
    }

    fn apply(&mut self, x: &DVector<f64>) -> Result<DVector<f64>, String> {
        self.apply_with_output(x).map(|(v, _)| v)
    }
}

/// Diagonal similarity balancing by powers of two (Parlett and Reinsch 1969, as in EISPACK's
/// `balanc`): leaves the eigenvalues unchanged (exactly, in floating point) and makes row and
/// column norms comparable, which the unbalanced QR iteration needs for accuracy.
fn balance(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    let radix = 2.0f64;
    let sqrdx = radix * radix;
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / radix;
            while c < g {
                f *= radix;
                c *= sqrdx;
            }
            g = r * radix;
            while c > g {
                f /= radix;
                c /= sqrdx;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                let inv = 1.0 / f;
                for j in 0..n {
                    a[(i, j)] *= inv;
                }
                for j in 0..n {
                    a[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// The largest components of a vector of magnitudes, with their labels.
fn dominant(magnitudes: &[f64], labels: &[String], count: usize) -> Vec<(String, f64)> {
    let norm = magnitudes.iter().map(|m| m * m).sum::<f64>().sqrt();
    let mut idx: Vec<usize> = (0..magnitudes.len()).collect();
    idx.sort_by(|&a, &b| magnitudes[b].total_cmp(&magnitudes[a]));
    idx.into_iter()
        .take(count)
        .map(|i| {
            (
                labels[i].clone(),
                if norm > 0.0 {
                    magnitudes[i] / norm
                } else {
                    0.0
                },
            )
        })
        .collect()
}

/// The right singular vector of `J - lambda I` with the smallest singular value: the
/// eigenvector's magnitudes.
fn eigenvector_magnitudes(j: &DMatrix<f64>, lambda: Complex<f64>) -> Option<Vec<f64>> {
    let n = j.nrows();
    let a = DMatrix::<Complex<f64>>::from_fn(n, n, |r, c| {
        let v = Complex::new(j[(r, c)], 0.0);
        if r == c { v - lambda } else { v }
    });
    let svd = SVD::try_new(a, false, true, f64::EPSILON, 100_000)?;
    let v_t = svd.v_t?;
    // Sorted descending: the last row of V^H is the (conjugated) null vector.
    Some(v_t.row(n - 1).iter().map(|z| z.norm()).collect())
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
    let mut plant_cfg = plant.clone();
    plant_cfg.noise.enabled = false;
    plant_cfg.initial_xi_dot = [0.0; 11];
    let plant = Plant::new(plant_cfg).map_err(|e| format!("plant: {e}"))?;
    let template = plant.save();
    let mut controller =
        Controller::new(cfg.clone()).map_err(|e| format!("controller configuration: {e}"))?;

    // The equilibrium: start at hover, one period to prime the reference filters, then the CLIK
    // at its equilibrium.
    let xi0 = Vector11::from(plant.config().initial_xi);
    let zero = Vector11::zeros();
    let y0 = Measurement::exact(&xi0, &zero);
    controller
        .start(&y0)
        .map_err(|e| format!("controller start: {e}"))?;
    let (_, pending) = controller
        .evaluate(reference, &y0)
        .map_err(|e| format!("controller at hover: {e}"))?;
    controller.commit(pending);
    let mut c = controller.state();
    let mut zeta0 = [0.0; 9];
    for (k, &i) in index::ZETA.iter().enumerate() {
        zeta0[k] = xi0[i];
    }
    c.zeta = zeta0;
    c.zeta_dot = [0.0; 9];
    c.last_zeta_ddot = [0.0; 9];
    c.posture = zeta0;
    let base = Snapshot {
        xi: xi0,
        xi_dot: zero,
        c,
    };
    let (parts, unread, clik_linearised) = layout(&cfg);
    let held: Vec<&'static str> = if clik_linearised {
        vec![]
    } else {
        vec!["CLIK (zeta_r, zeta_r', last zeta_r'')"]
    };
    let state_labels: Vec<String> = parts.iter().flat_map(|p| p.labels()).collect();
    let mut map = OnePeriodMap {
        controller,
        plant,
        template,
        base: base.clone(),
        parts,
        reference: *reference,
        period: h,
    };
    let x_hover = map.pack(&base)?;
    let n = x_hover.len();
    let jacobian = |map: &mut OnePeriodMap, x: &DVector<f64>| -> Result<DMatrix<f64>, String> {
        // Central differences.
        let mut jac = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            let d = options.fd_step * x[i].abs().max(1.0);
            let mut xp = x.clone();
            xp[i] += d;
            let mut xm = x.clone();
            xm[i] -= d;
            let fp = map.apply(&xp)?;
            let fm = map.apply(&xm)?;
            jac.set_column(i, &((fp - fm) / (2.0 * d)));
        }
        Ok(jac)
    };
    let inf = |v: &DVector<f64>| v.amax();
    let hover_residual = inf(&(map.apply(&x_hover)? - &x_hover));

    // The loop's equilibrium near hover: nominal hover itself when the controller's model is
    // the plant's; otherwise the loop settles at an offset (a sag under a thrust deficit, joint
    // offsets under a gravity-torque error). Newton on F(x) - x = 0, with minimum-norm steps
    // (SVD) so that the structural equilibrium directions (singular J - I) do not stall it.
    let mut x_star = x_hover.clone();
    let mut newton_iterations = 0;
    let mut jac = jacobian(&mut map, &x_star)?;
    while inf(&(map.apply(&x_star)? - &x_star)) > options.equilibrium_tolerance
        && newton_iterations < options.newton_iterations
    {
        let g = map.apply(&x_star)? - &x_star;
        let a = &jac - DMatrix::<f64>::identity(n, n);
        let svd = SVD::try_new(a, true, true, f64::EPSILON, 1_000_000)
            .ok_or("the equilibrium search's SVD did not converge")?;
        let smax = svd.singular_values.max();
        let dx = svd
            .solve(&(-g), smax * 1e-9)
            .map_err(|e| format!("equilibrium search: {e}"))?;
        x_star += dx;
        newton_iterations += 1;
        jac = jacobian(&mut map, &x_star)?;
    }
    let mut offsets: Vec<(String, f64)> = (0..n)
        .map(|i| (state_labels[i].clone(), x_star[i] - x_hover[i]))
        .filter(|(_, d)| d.abs() > 1e-12)
        .collect();
    offsets.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    offsets.truncate(5);

    let (fx, out) = map.apply_with_output(&x_star)?;
    let res = &fx - &x_star;
    let (imax, rmax) = res
        .iter()
        .enumerate()
        .fold((0, 0.0f64), |(bi, bv), (i, v)| {
            if v.abs() > bv { (i, v.abs()) } else { (bi, bv) }
        });

    if jac.iter().any(|v| !v.is_finite()) {
        return Err("the Jacobian is not finite".into());
    }

    let mut balanced = jac.clone();
    balance(&mut balanced);
    let schur = Schur::try_new(balanced, f64::EPSILON, 1_000_000)
        .ok_or("the Schur decomposition did not converge")?;
    let ev = schur.complex_eigenvalues();
    let mut modes: Vec<Mode> = ev
        .iter()
        .map(|l| {
            let modulus = l.norm();
            Mode {
                re: l.re,
                im: l.im,
                modulus,
                rate: modulus.ln() / h,
                frequency: l.im.atan2(l.re).abs() / (2.0 * std::f64::consts::PI * h),
                marginal: (modulus - 1.0).abs() <= options.marginal_tolerance,
                structural: false,
                dominant: vec![],
            }
        })
        .collect();
    modes.sort_by(|a, b| b.modulus.total_cmp(&a.modulus));

    // Marginal by structure: the cluster at lambda = 1.
    let near_one: Vec<usize> = (0..n)
        .filter(|&k| {
            let m = &modes[k];
            Complex::new(m.re - 1.0, m.im).norm() <= options.marginal_tolerance
        })
        .collect();
    let mut equilibrium_directions = Vec::new();
    if !near_one.is_empty() {
        let a = &jac - DMatrix::<f64>::identity(n, n);
        let svd = SVD::try_new(a, false, true, f64::EPSILON, 1_000_000)
            .ok_or("the SVD of J - I did not converge")?;
        let v_t = svd.v_t.ok_or("no singular vectors")?;
        let m = near_one.len();
        for r in (n - m..n).rev() {
            let v = v_t.row(r).transpose();
            let eps = options.equilibrium_step;
            let mut ratio = |eps: f64| -> Result<f64, String> {
                let x = &x_star + &v * eps;
                Ok((map.apply(&x)? - &x).norm() / eps)
            };
            let (coarse, fine) = (ratio(eps)?, ratio(eps / 10.0)?);
            // Second order: the ratio shrinks with eps (to the round-off floor).
            let second_order = fine <= 0.2 * coarse || fine <= options.marginal_tolerance;
            let mags: Vec<f64> = v.iter().map(|z| z.abs()).collect();
            equilibrium_directions.push(EquilibriumDirection {
                singular_value: svd.singular_values[r],
                residual_ratio: coarse,
                residual_ratio_fine: fine,
                equilibrium: coarse <= options.equilibrium_ratio && second_order,
                dominant: dominant(&mags, &state_labels, 4),
            });
        }
        // The eigenvalues closest to 1 are structural, as many as directions passed.
        let passed = equilibrium_directions
            .iter()
            .filter(|d| d.equilibrium)
            .count();
        let mut by_distance = near_one.clone();
        by_distance.sort_by(|&a, &b| {
            let da = Complex::new(modes[a].re - 1.0, modes[a].im).norm();
            let db = Complex::new(modes[b].re - 1.0, modes[b].im).norm();
            da.total_cmp(&db)
        });
        for &k in by_distance.iter().take(passed) {
            modes[k].structural = true;
        }
    }

    let spectral_radius_all = modes.first().map_or(0.0, |m| m.modulus);
    let remaining: Vec<usize> = (0..n).filter(|&k| !modes[k].structural).collect();
    let spectral_radius = remaining.first().map_or(0.0, |&k| modes[k].modulus);
    // Eigenvector magnitudes for the reported modes (the slowest remaining, and the structural).
    let report: Vec<usize> = remaining
        .iter()
        .copied()
        .take(options.slowest)
        .chain((0..n).filter(|&k| modes[k].structural))
        .collect();
    for k in report {
        let l = Complex::new(modes[k].re, modes[k].im);
        if let Some(mags) = eigenvector_magnitudes(&jac, l) {
            modes[k].dominant = dominant(&mags, &state_labels, 3);
        }
    }
    let weight = cfg.params.total_mass() * cfg.params.gravity;
    let d = &out.diagnostics;
    Ok(Linearization {
        period: h,
        options: *options,
        linearised_parts: map.parts.iter().map(|p| p.name()).collect(),
        held_parts: held,
        unread_parts: unread.iter().map(|p| p.name()).collect(),
        clik_linearised,
        hover_residual,
        newton_iterations,
        equilibrium_offset: offsets,
        equilibrium_residual: res.norm(),
        equilibrium_residual_max: (rmax, state_labels[imax].clone()),
        hover_thrust: d.thrust,
        weight,
        hover_tilt_reference: (d.xi_r[index::THETA], d.xi_r[index::PHI]),
        state_labels,
        modes,
        equilibrium_directions,
        spectral_radius_all,
        spectral_radius,
        max_rate: spectral_radius.ln() / h,
        elapsed: started.elapsed().as_secs_f64(),
        jacobian: jac,
    })
}

fn describe_mode(m: &Mode) -> String {
    let dom: Vec<String> = m
        .dominant
        .iter()
        .map(|(l, v)| format!("{l} {:.2}", v))
        .collect();
    let freq = if m.im.abs() > 0.0 {
        format!(", {} Hz", g4(m.frequency))
    } else {
        String::new()
    };
    format!(
        "lambda = {}{}{}i, |lambda| = {}, rate {} 1/s{}{}",
        g4(m.re),
        if m.im < 0.0 { "-" } else { "+" },
        g4(m.im.abs()),
        g4(m.modulus),
        g4(m.rate),
        freq,
        if dom.is_empty() {
            String::new()
        } else {
            format!("; mostly {}", dom.join(", "))
        }
    )
}

/// Check 3 of SPEC §4 (id `linearization`) with the default [`LinearizationOptions`].
pub fn linearization(
    cfg: &ControllerConfig,
    plant: &PlantConfig,
    reference: &Reference,
) -> CheckResult {
    linearization_with(cfg, plant, reference, &LinearizationOptions::default())
}

/// Check 3 of SPEC §4 (id `linearization`): see the module docs. Passes when the spectral
/// radius of the one-period map, without the modes marginal by structure, is below 1.
pub fn linearization_with(
    cfg: &ControllerConfig,
    plant: &PlantConfig,
    reference: &Reference,
    options: &LinearizationOptions,
) -> CheckResult {
    let lin = match linearize(cfg, plant, reference, options) {
        Ok(l) => l,
        Err(e) => {
            return CheckResult {
                summary: format!("The linearisation could not be computed: {e}."),
                details: json!({ "error": e }),
                ..CheckResult::new(Check::Linearization)
            };
        }
    };
    let passed = lin.stable();
    let structural = lin.structural_count();
    let remaining: Vec<&Mode> = lin.modes.iter().filter(|m| !m.structural).collect();
    let summary = format!(
        "{}: spectral radius {} (max rate ln|lambda|/h = {} 1/s) over {} modes{}; equilibrium \
         residual {}.",
        if !lin.is_equilibrium() {
            "Hover is not an equilibrium (fails)"
        } else if passed {
            "Stable"
        } else {
            "Unstable"
        },
        g4(lin.spectral_radius),
        g4(lin.max_rate),
        remaining.len(),
        if structural > 0 {
            format!(", {structural} more marginal by structure (equilibrium directions) left out")
        } else {
            String::new()
        },
        g4(lin.equilibrium_residual),
    );
    let mut rows = vec![
        (
            "state dimension (number of eigenvalues)".to_owned(),
            lin.state_labels.len().to_string(),
        ),
        ("period h".to_owned(), format!("{} s", g4(lin.period))),
        (
            "spectral radius (verdict: < 1)".to_owned(),
            g4(lin.spectral_radius),
        ),
        (
            "max continuous rate ln|lambda|/h".to_owned(),
            format!("{} 1/s", g4(lin.max_rate)),
        ),
        (
            "spectral radius incl. structural modes".to_owned(),
            g4(lin.spectral_radius_all),
        ),
        (
            "modes marginal by structure".to_owned(),
            structural.to_string(),
        ),
        (
            "equilibrium residual ||F(x*) - x*||".to_owned(),
            format!(
                "{} (max {} at {})",
                g4(lin.equilibrium_residual),
                g4(lin.equilibrium_residual_max.0),
                lin.equilibrium_residual_max.1
            ),
        ),
        (
            "residual at nominal hover, Newton iterations to the equilibrium".to_owned(),
            format!(
                "{}, {}{}",
                g4(lin.hover_residual),
                lin.newton_iterations,
                if lin.equilibrium_offset.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; largest offsets from hover: {}",
                        lin.equilibrium_offset
                            .iter()
                            .map(|(k, d)| format!("{k} {}", g4(*d)))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                }
            ),
        ),
        (
            "hover thrust - weight".to_owned(),
            format!(
                "{} N (thrust {} N, weight {} N)",
                g4(lin.hover_thrust - lin.weight),
                g4(lin.hover_thrust),
                g4(lin.weight)
            ),
        ),
        (
            "roll/pitch references at hover".to_owned(),
            format!(
                "theta_r = {} rad, phi_r = {} rad",
                g4(lin.hover_tilt_reference.0),
                g4(lin.hover_tilt_reference.1)
            ),
        ),
    ];
    for (k, m) in remaining.iter().take(options.slowest).enumerate() {
        rows.push((format!("slowest mode {}", k + 1), describe_mode(m)));
    }
    for (k, d) in lin.equilibrium_directions.iter().enumerate() {
        rows.push((
            format!("equilibrium direction test {}", k + 1),
            format!(
                "||F(x*+eps v) - (x*+eps v)||/eps = {} (at eps/10: {}) ({}), sigma(J - I) = {}",
                g4(d.residual_ratio),
                g4(d.residual_ratio_fine),
                if d.equilibrium {
                    "equilibrium direction"
                } else {
                    "not an equilibrium"
                },
                g4(d.singular_value)
            ),
        ));
    }
    rows.push(("time".to_owned(), format!("{} ms", g4(lin.elapsed * 1e3))));

    let mut notes = vec![
        format!(
            "Linearised (one controller period, h = {} s): {}.",
            g4(lin.period),
            lin.linearised_parts.join("; ")
        ),
        if lin.clik_linearised {
            "The CLIK reads the measured roll/pitch: its reference state (zeta_r, zeta_r') is part \
             of the loop (both layers linearised)."
                .to_owned()
        } else {
            "The CLIK does not read the measurements (level or predicted tilt): it is an \
             autonomous cascade stage (its stability is check 1), held at its equilibrium \
             (zeta_r = initial zeta, zeta_r' = 0, last zeta_r'' = 0) every period; the bottom \
             layer, the filters and the plant are linearised."
                .to_owned()
        },
        "Noise off, measurement exact (Measurement::exact); adaptive estimate frozen at zero \
         (adaptive_enabled = false); reference held at the end-effector pose of the initial \
         configuration; nominal inertia factor as configured (the hover equilibrium does not \
         depend on it, the modes do)."
            .to_owned(),
        format!(
            "Jacobian by central differences (relative step {}), eigenvalues by nalgebra's Schur \
             form after power-of-two balancing.",
            g4(lin.options.fd_step)
        ),
        format!(
            "Marginal by structure: eigenvalues within {} of 1 whose directions (singular \
             vectors of J - I) are equilibrium directions of the nonlinear map: \
             ||F(x*+eps v) - (x*+eps v)|| <= {} eps at eps = {}, and of second order in eps. \
             The redundancy's internal motions form a set of equilibria when no posture term \
             pins them.",
            g4(lin.options.marginal_tolerance),
            g4(lin.options.equilibrium_ratio),
            g4(lin.options.equilibrium_step)
        ),
    ];
    if !lin.unread_parts.is_empty() {
        notes.push(format!(
            "Left out as read by nothing in this configuration (decoupled, their own stable \
             filter poles only): {}.",
            lin.unread_parts.join("; ")
        ));
    }
    let remaining_json: Vec<&Mode> = remaining.iter().take(options.slowest).copied().collect();
    let structural_json: Vec<&Mode> = lin.modes.iter().filter(|m| m.structural).collect();
    let eigenvalues: Vec<[f64; 2]> = lin.modes.iter().map(|m| [m.re, m.im]).collect();
    let details = json!({
        "spectral_radius": lin.spectral_radius,
        "spectral_radius_all": lin.spectral_radius_all,
        "max_rate": lin.max_rate,
        "period": lin.period,
        "state_dimension": lin.state_labels.len(),
        "mode_count": lin.modes.len(),
        "structural_count": structural,
        "equilibrium_residual": lin.equilibrium_residual,
        "equilibrium_residual_max": lin.equilibrium_residual_max.0,
        "equilibrium_residual_max_state": lin.equilibrium_residual_max.1,
        "hover_thrust": lin.hover_thrust,
        "weight": lin.weight,
        "hover_tilt_reference": [lin.hover_tilt_reference.0, lin.hover_tilt_reference.1],
        "clik_linearised": lin.clik_linearised,
        "linearised_parts": lin.linearised_parts,
        "held_parts": lin.held_parts,
        "unread_parts": lin.unread_parts,
        "slowest_modes": remaining_json,
        "structural_modes": structural_json,
        "equilibrium_directions": lin.equilibrium_directions,
        "eigenvalues": eigenvalues,
        "state_labels": lin.state_labels,
        "options": lin.options,
        "elapsed_s": lin.elapsed,
    });
    CheckResult {
        passed,
        summary,
        notes,
        rows,
        details,
        ..CheckResult::new(Check::Linearization)
    }
}
