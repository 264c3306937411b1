//! Check 4 of docs/SPEC.md §4: the Lyapunov functions of the two layers.
//!
//! **Matrices.** The inner-loop Lyapunov function `V_i = 1/2 z^T Q z + beta/2 chi~^T chi~` (40,
//! with the factor 1/2 of docs/SPEC.md §2) has `Q = blockdiag(Q_1..Q_11)`, `Q_i = [[k_P + b k_V, b], [b,
//! 1]]`, and `P_z = -(Q Omega + Omega^T Q) = blockdiag(diag(2 b k_P, 2 (k_V - b)))`
//! ([`aerial_arm_control::ChannelGains::q`], [`aerial_arm_control::ChannelGains::p_z`], `b =
//! lyapunov_b_ratio * k_V`). Both must be positive definite: decided by a Cholesky factorisation
//! of the 22x22 block-diagonal matrices; the smallest eigenvalues are reported.
//!
//! The identity under the update law (37) is `V_i' = -1/2 z^T P_z z` (the paper's (42)
//! writes `-z^T P_z z`; the factor 1/2 follows from `V_i = 1/2 z^T Q z + ...` and `Q Omega + Omega^T Q =
//! -P_z`). It is established by the control crate's property test
//! `control/tests/adaptive.rs::lyapunov_identity` over random `z`, `Lambda`, `chi~`.
//!
//! **Series.** Along a run the harness records `V_o` (45) and `V_i` from the Controller FMU's
//! outputs. [`lyapunov_series`] analyses them over the window after the transient:
//! - the fraction of steps where each does not increase (a step where both samples are at or
//!   below the floor `FLOOR_RELATIVE * max + FLOOR_ABSOLUTE` counts as not increasing: round-off
//!   around zero is not an increase), the largest increase (absolute, and relative to the
//!   previous value or the floor), the maxima and the final value;
//! - boundedness: every sample finite, and either no growth (the maximum over the last third of
//!   the window is at most [`GROWTH_FACTOR`] times the maximum over its first two thirds, plus
//!   the floor) or the whole window below the series' *limit level*, when it has one. A signal
//!   that settles or stays stationary passes; one that keeps growing (exponentially at any rate
//!   above `ln(GROWTH_FACTOR) / (window / 3)`, or by blowing up at the end of a diverging run)
//!   past its level fails.
//!
//! **The limit level of `V_o`** ([`v_o_level`]). `V_o` (45) is driven by the reference: it
//! rises while the reference accelerates and falls when it slows down, so a growth test alone
//! decides on where the run stops (the case study cut at 30 s, in the middle of the helix's
//! acceleration, failed it). What boundedness must exclude is the CLIK diverging, in the sense
//! the harness stops a run for (`divergence_position`, 1 m; `divergence_tilt`, 1.2 rad):
//! `V_o >= |q_d - q_e|^2 + sum_k e_P,k^T Q_P,k e_P,k`, `|q_d - q_e|^2 = 2 (1 - cos(theta/2))`
//! for the error angle `theta` (same hemisphere), so below
//! `c_o = min(2 (1 - cos(divergence_tilt / 2)), min_k lambda_min(Q_P,k) divergence_position^2)`
//! the CLIK's own orientation error is under `divergence_tilt` and its position error under
//! `divergence_position`: provably not diverged, wherever the run stops. A series that stays
//! below `c_o` is bounded; one that grows past it is decided by the growth test. (A level on
//! the tracking limits instead is too tight to be useful: `V_o` carries the CLIK's velocity
//! errors too, and the case study's `V_o` peaks at 3 times the level of `e_p_max`.)
//!
//! **The limit level of `V_i`** ([`v_i_level`]). The `V_i` the Controller FMU reports is `1/2
//! z^T Q z + sum_i beta_i/2 |chi_hat_i|^2 + 1/2 theta_hat^T Gamma^-1 theta_hat` (the ideal
//! weight taken as 0: the FMU cannot know it). Its estimate part rises while the estimates
//! converge from 0 to what the plant needs: in the case study's campaign the mass estimate's
//! energy rises steadily over the whole 60 s (run 257: 0.2 at 2 s, 3.2 at 42 s, 6.3 at 60 s),
//! and 3 of 1000 healthy runs failed the growth test on it alone (13.47 against the bound
//! 13.45) while the inner decision passed. That part is bounded by the controller's own
//! constraints: `|chi_hat_i| <= R` under the projection, `theta_hat` clipped to its box. So
//! `c_i = c_z + c_est`: `c_est` the largest estimate part the constraints allow, `c_z` the error
//! part at which a position or tilt error reaches the divergence limits (as for `c_o`). Below
//! `c_i`, `V_i` is bounded by construction whatever the run does next; the error part's own
//! behaviour is decided, per channel and far more tightly, by the inner decision
//! ([`super::ultimate_bound`]). Without projection (adaptive term on) there is no such level and
//! the growth test decides, as it must for parameter drift. With the `default` preset `c_est`
//! is about 2e5 against a `V_i` of about 10: the series then decides finiteness only, and says
//! so in its row.
//!
//! With the exact model and no noise (`nominal_factor = 1`, noise off) the decrease fractions
//! are the test of the theory; otherwise only boundedness is claimed. The verdict of the check is
//! the matrices plus, if series are given, finiteness and boundedness: the theory's `V' <= 0`
//! holds in continuous time with exact velocities and an attitude that tracks its reference
//! instantly, while the controller samples at 250 Hz, filters the velocities (0.03 s) and closes
//! the position loop through the attitude cascade, so a decrease fraction below 1 is reported,
//! not failed.

use nalgebra::DMatrix;
use serde::Serialize;
use serde_json::json;

use aerial_arm_control::ControllerConfig;
use aerial_arm_sim::after_transient;

use super::format::g4;
use super::hurwitz::CHANNEL_NAMES;
use super::{Check, CheckResult, Criterion, Relation};

/// Boundedness: the last third's maximum may exceed the first two thirds' by at most this
/// factor.
pub const GROWTH_FACTOR: f64 = 2.0;
/// The floor below which a value is round-off, relative to the window's maximum.
const FLOOR_RELATIVE: f64 = 1e-9;
/// ... plus this absolute floor (the units of `V`).
const FLOOR_ABSOLUTE: f64 = 1e-15;
/// Windows shorter than this many samples are not split into thirds.
const MIN_SAMPLES: usize = 6;

/// The figures of `Q` and `P_z`.
#[derive(Debug, Clone, Serialize)]
pub struct LyapunovMatrices {
    /// `Q` positive definite (Cholesky succeeds).
    pub q_positive_definite: bool,
    /// `P_z` positive definite.
    pub p_z_positive_definite: bool,
    /// Smallest eigenvalue of `Q`, and the channel it belongs to.
    pub q_min_eigenvalue: (f64, &'static str),
    /// Smallest eigenvalue of `P_z`, and the channel.
    pub p_z_min_eigenvalue: (f64, &'static str),
}

fn block_diagonal(blocks: &[nalgebra::Matrix2<f64>]) -> DMatrix<f64> {
    let n = 2 * blocks.len();
    let mut m = DMatrix::zeros(n, n);
    for (i, b) in blocks.iter().enumerate() {
        m.view_mut((2 * i, 2 * i), (2, 2)).copy_from(b);
    }
    m
}

fn min_eigenvalue(m: &DMatrix<f64>) -> (f64, &'static str) {
    if m.iter().any(|v| !v.is_finite()) {
        return (f64::NAN, "non-finite");
    }
    let e = m.clone().symmetric_eigen();
    let (k, v) = e
        .eigenvalues
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |(bk, bv), (k, &v)| if v < bv { (k, v) } else { (bk, bv) },
        );
    // The eigenvector of a block-diagonal matrix lives in one block: its channel.
    let col = e.eigenvectors.column(k);
    let (imax, _) = col
        .iter()
        .enumerate()
        .fold((0, 0.0f64), |(bi, bv), (i, x)| {
            if x.abs() > bv { (i, x.abs()) } else { (bi, bv) }
        });
    (v, CHANNEL_NAMES[imax / 2])
}

/// `Q`, `P_z` of the 11 channels: positive definiteness and smallest eigenvalues.
pub fn lyapunov_matrix_figures(cfg: &ControllerConfig) -> LyapunovMatrices {
    let channels = cfg.gains.channels(cfg.lyapunov_b_ratio);
    let q = block_diagonal(&channels.iter().map(|c| c.q()).collect::<Vec<_>>());
    let p_z = block_diagonal(&channels.iter().map(|c| c.p_z()).collect::<Vec<_>>());
    let finite = |m: &DMatrix<f64>| m.iter().all(|v| v.is_finite());
    LyapunovMatrices {
        q_positive_definite: finite(&q) && q.clone().cholesky().is_some(),
        p_z_positive_definite: finite(&p_z) && p_z.clone().cholesky().is_some(),
        q_min_eigenvalue: min_eigenvalue(&q),
        p_z_min_eigenvalue: min_eigenvalue(&p_z),
    }
}

/// The analysis of one series.
#[derive(Debug, Clone, Serialize)]
pub struct SignalAnalysis {
    /// `V_o` or `V_i`.
    pub name: &'static str,
    /// Samples in the run.
    pub samples: usize,
    /// First time of the analysed window (s): the first sample after the transient
    /// ([`after_transient`]; the whole run if that leaves fewer than 6 samples, and then the
    /// series is not [`SignalAnalysis::decided`]).
    pub window_start: f64,
    /// At least 6 samples after the transient: the boundedness verdict is decided on them.
    /// Otherwise the figures are the whole run's, for information, and the check is not
    /// evaluated.
    pub decided: bool,
    /// Samples after the transient.
    pub samples_after_transient: usize,
    /// Steps in the window.
    pub steps: usize,
    /// Every sample finite.
    pub finite: bool,
    /// Fraction of the window's steps where the value does not increase (or stays at the floor).
    pub decrease_fraction: f64,
    /// Fraction of the window's steps where both values are at or below the floor.
    pub floor_fraction: f64,
    /// The floor (units of `V`).
    pub floor: f64,
    /// Largest increase `V_{k+1} - V_k` in the window (0 if none).
    pub largest_increase: f64,
    /// Time of the sample after the largest increase (s).
    pub largest_increase_time: f64,
    /// Largest relative increase `(V_{k+1} - V_k) / max(V_k, floor)` in the window.
    pub largest_relative_increase: f64,
    /// Maximum over the whole run.
    pub max: f64,
    /// Maximum over the window.
    pub max_window: f64,
    /// Maximum over the first two thirds of the window.
    pub max_early: f64,
    /// Maximum over the last third of the window.
    pub max_late: f64,
    /// The last value.
    pub final_value: f64,
    /// The limit level (module docs; units of `V`), when the series has one.
    pub level: Option<f64>,
    /// Every sample of the window at or below [`SignalAnalysis::level`].
    pub within_level: bool,
    /// The last third's maximum above [`GROWTH_FACTOR`] times the first two thirds' (plus the
    /// floor).
    pub growing: bool,
    /// Decided, finite, and not growing or within its level (module docs).
    pub bounded: bool,
}

impl SignalAnalysis {
    /// The comparisons [`SignalAnalysis::bounded`] rests on, when decided: every sample finite,
    /// and the one that decides boundedness (the window's maximum against the limit level when
    /// it is within it, else the last third's maximum against the growth bound).
    pub fn criteria(&self) -> Vec<Criterion> {
        let n = self.name;
        let mut c = vec![Criterion::flag(
            format!("{n}: every sample finite"),
            self.finite,
        )];
        match self.level {
            Some(level) if self.within_level => c.push(
                Criterion::new(
                    format!("{n}: max over the window"),
                    self.max_window,
                    Relation::Le,
                    level,
                    "",
                )
                .named(if n == "V_o" {
                    "its limit level c_o"
                } else {
                    "its limit level c_i"
                }),
            ),
            _ => {
                let mut g = Criterion::new(
                    format!("{n}: max over the last third of the window"),
                    self.max_late,
                    Relation::Le,
                    GROWTH_FACTOR * self.max_early + self.floor,
                    "",
                )
                .named(format!(
                    "{GROWTH_FACTOR} x the first two thirds' max, plus the floor"
                ));
                g.holds = !self.growing;
                c.push(g);
            }
        }
        c
    }
}

fn analyse(
    name: &'static str,
    time: &[f64],
    v: &[f64],
    transient: f64,
    level: Option<f64>,
) -> SignalAnalysis {
    let n = time.len().min(v.len());
    let (time, v) = (&time[..n], &v[..n]);
    let finite = v.iter().all(|x| x.is_finite()) && n > 0;
    let mut start = time
        .iter()
        .position(|&t| after_transient(t, transient))
        .unwrap_or(n);
    let samples_after_transient = n - start;
    let decided = samples_after_transient >= MIN_SAMPLES;
    if !decided {
        start = 0;
    }
    let w = &v[start..];
    let tw = &time[start..];
    let fmax = |s: &[f64]| s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let max_window = fmax(w);
    let floor = FLOOR_RELATIVE * max_window.abs().max(0.0) + FLOOR_ABSOLUTE;
    let steps = w.len().saturating_sub(1);
    let (mut down, mut at_floor) = (0usize, 0usize);
    let (mut inc, mut inc_t, mut rel) = (0.0f64, f64::NAN, 0.0f64);
    for k in 0..steps {
        let (a, b) = (w[k], w[k + 1]);
        if a <= floor && b <= floor {
            at_floor += 1;
            down += 1;
            continue;
        }
        if b <= a {
            down += 1;
        } else {
            let d = b - a;
            if d > inc {
                inc = d;
                inc_t = tw[k + 1];
            }
            rel = rel.max(d / a.max(floor));
        }
    }
    let frac = |c: usize| {
        if steps > 0 {
            c as f64 / steps as f64
        } else {
            f64::NAN
        }
    };
    let (max_early, max_late, growing) = if w.len() >= MIN_SAMPLES {
        let (t0, t1) = (tw[0], tw[tw.len() - 1]);
        let split = t1 - (t1 - t0) / 3.0;
        let cut = tw
            .iter()
            .position(|&t| t >= split)
            .unwrap_or(tw.len())
            .max(1);
        let (early, late) = w.split_at(cut);
        let (me, ml) = (fmax(early), fmax(late));
        (me, ml, ml > GROWTH_FACTOR * me + floor)
    } else {
        (max_window, max_window, false)
    };
    let within_level = level.is_some_and(|l| max_window <= l);
    let bounded = decided && finite && (!growing || within_level);
    SignalAnalysis {
        name,
        samples: n,
        window_start: tw.first().copied().unwrap_or(f64::NAN),
        decided,
        samples_after_transient,
        steps,
        finite,
        decrease_fraction: frac(down),
        floor_fraction: frac(at_floor),
        floor,
        largest_increase: inc,
        largest_increase_time: inc_t,
        largest_relative_increase: rel,
        max: fmax(v),
        max_window,
        max_early,
        max_late,
        final_value: v.last().copied().unwrap_or(f64::NAN),
        level,
        within_level,
        growing,
        bounded,
    }
}

/// The analysis of `V_o` and `V_i` along a run.
#[derive(Debug, Clone, Serialize)]
pub struct LyapunovSeries {
    /// `V_o` (45).
    pub v_o: SignalAnalysis,
    /// `V_i` (40).
    pub v_i: SignalAnalysis,
    /// The run used the exact model and no noise: the decrease fractions test the theory.
    pub exact_and_noise_free: bool,
    /// The transient excluded from the window (s).
    pub transient: f64,
    /// [`GROWTH_FACTOR`].
    pub growth_factor: f64,
}

impl LyapunovSeries {
    /// Both series decided, finite and bounded (the check's verdict on the series).
    pub fn passed(&self) -> bool {
        self.v_o.bounded && self.v_i.bounded
    }

    /// Both series have enough samples after the transient to decide.
    pub fn decided(&self) -> bool {
        self.v_o.decided && self.v_i.decided
    }
}

/// The limit level `c_o` of `V_o` (module docs; units of `V_o`) for the CLIK gains of `cfg`, a
/// position error `position` (m) and an orientation error angle `angle` (rad, at most pi): below
/// it the CLIK's own errors are inside both. `None` when the configuration is not a valid
/// controller.
pub fn v_o_level(cfg: &ControllerConfig, position: f64, angle: f64) -> Option<f64> {
    let c = aerial_arm_control::Controller::new(cfg.clone()).ok()?;
    let lambda = c
        .v_o_position_forms()
        .iter()
        .map(|q| q.symmetric_eigen().eigenvalues.min())
        .fold(f64::INFINITY, f64::min);
    let orientation = 2.0 * (1.0 - (0.5 * angle.min(std::f64::consts::PI)).cos());
    let level = orientation.min(lambda * position * position);
    (level.is_finite() && level > 0.0).then_some(level)
}

/// The limit level `c_i` of the `V_i` the Controller FMU reports (module docs; units of `V_i`)
/// for the configuration `cfg`, a position error `position` (m) and an angle `angle` (rad):
/// `c_i = c_z + c_est`, with `c_z = min(min_{p_x, p_y, p_z} 1/2 lambda_min(Q_i) position^2,
/// min_{theta, phi} 1/2 lambda_min(Q_i) angle^2)` (an error part `1/2 z^T Q z` below it keeps
/// the position and tilt errors inside the divergence limits) and `c_est` the largest estimate
/// part the controller's own constraints allow: `sum_i beta_i/2 R^2` under the projection of
/// radius `R` ((37) with projection) plus `sum_p 1/2 max(lower_p^2, upper_p^2) / Gamma_p` for the
/// mass regressor's clipped estimate (0 with the adaptive term off). `None` when the estimate
/// is not bounded by construction (adaptive term on without projection) or `cfg` is not a valid
/// controller.
pub fn v_i_level(cfg: &ControllerConfig, position: f64, angle: f64) -> Option<f64> {
    let c = aerial_arm_control::Controller::new(cfg.clone()).ok()?;
    let lambda = |i: usize| c.channels()[i].q().symmetric_eigen().eigenvalues.min();
    let angle = angle.min(std::f64::consts::PI);
    let c_z = (0..3)
        .map(|i| 0.5 * lambda(i) * position * position)
        .chain([4, 5].map(|i| 0.5 * lambda(i) * angle * angle))
        .fold(f64::INFINITY, f64::min);
    let a = c.adaptive();
    let c_est = if cfg.adaptive_enabled {
        let r = cfg.projection_radius?;
        let weights: f64 = a.beta().iter().map(|b| 0.5 * b * r * r).sum();
        let mass: f64 = a.mass().map_or(0.0, |m| {
            (0..m.lower.len())
                .map(|p| 0.5 * m.lower[p].powi(2).max(m.upper[p].powi(2)) / a.gamma()[p])
                .sum()
        });
        weights + mass
    } else {
        0.0
    };
    let level = c_z + c_est;
    (level.is_finite() && c_z > 0.0).then_some(level)
}

/// Analyses `V_o(t)` and `V_i(t)` sampled at `time` (s) (module docs). `exact_and_noise_free`:
/// the run had `nominal_factor = 1` and no noise. Samples before `transient` (s) are left out of
/// the window. `v_o_level`, `v_i_level`: their limit levels ([`v_o_level`], [`v_i_level`]), if
/// known. Series of different lengths are cut to the shortest.
pub fn lyapunov_series(
    time: &[f64],
    v_o: &[f64],
    v_i: &[f64],
    exact_and_noise_free: bool,
    transient: f64,
    v_o_level: Option<f64>,
    v_i_level: Option<f64>,
) -> LyapunovSeries {
    LyapunovSeries {
        v_o: analyse("V_o", time, v_o, transient, v_o_level),
        v_i: analyse("V_i", time, v_i, transient, v_i_level),
        exact_and_noise_free,
        transient,
        growth_factor: GROWTH_FACTOR,
    }
}

/// The matrix part of check 4 (id `lyapunov`): `Q` and `P_z` positive definite.
pub fn lyapunov_matrices(cfg: &ControllerConfig) -> CheckResult {
    lyapunov(cfg, None)
}

fn series_rows(s: &SignalAnalysis, exact: bool, rows: &mut Vec<(String, String)>) {
    let n = s.name;
    if exact {
        rows.push((
            format!("{n}: fraction of steps not increasing (theory: 1)"),
            format!(
                "{} (fraction of steps at the round-off floor {}: {})",
                g4(s.decrease_fraction),
                g4(s.floor),
                g4(s.floor_fraction)
            ),
        ));
    } else {
        rows.push((
            format!("{n}: fraction of steps not increasing"),
            g4(s.decrease_fraction),
        ));
    }
    rows.push((
        format!("{n}: largest increase"),
        if s.largest_increase > 0.0 {
            format!(
                "{} at t = {} s (relative {})",
                g4(s.largest_increase),
                g4(s.largest_increase_time),
                g4(s.largest_relative_increase)
            )
        } else {
            "none".to_owned()
        },
    ));
    rows.push((
        format!("{n}: max (run / window) and final"),
        format!(
            "{} / {}, final {}",
            g4(s.max),
            g4(s.max_window),
            g4(s.final_value)
        ),
    ));
    rows.push((
        format!("{n}: growing (max last third > {GROWTH_FACTOR} x max first two thirds)"),
        format!(
            "{} ({} vs {})",
            if s.growing { "yes" } else { "no" },
            g4(s.max_late),
            g4(s.max_early),
        ),
    ));
    if let Some(level) = s.level {
        rows.push((
            format!("{n}: window max within its limit level"),
            format!(
                "{} ({} vs level {})",
                if s.within_level { "yes" } else { "no" },
                g4(s.max_window),
                g4(level)
            ),
        ));
    }
    rows.push((
        format!("{n}: bounded (finite, and not growing or within its level)"),
        format!(
            "{} (finite: {})",
            if s.bounded { "yes" } else { "no" },
            s.finite
        ),
    ));
}

/// Check 4 of docs/SPEC.md §4 (id `lyapunov`): passes when `Q` and `P_z` are positive definite and, if
/// `series` is given (from [`lyapunov_series`]), both series are finite and bounded. The decrease
/// fractions are reported; with the exact model and no noise they are the test of the theory.
pub fn lyapunov(cfg: &ControllerConfig, series: Option<&LyapunovSeries>) -> CheckResult {
    let m = lyapunov_matrix_figures(cfg);
    let matrices = m.q_positive_definite && m.p_z_positive_definite;
    let series_ok = series.is_none_or(|s| s.passed());
    let passed = matrices && series_ok;
    let positive = |quantity: &str, (value, channel): (f64, &str), holds: bool| Criterion {
        holds,
        ..Criterion::new(
            format!("{quantity} (Cholesky; channel {channel})"),
            value,
            Relation::Gt,
            0.0,
            "",
        )
    };
    let mut criteria = vec![
        positive("lambda_min(Q)", m.q_min_eigenvalue, m.q_positive_definite),
        positive(
            "lambda_min(P_z)",
            m.p_z_min_eigenvalue,
            m.p_z_positive_definite,
        ),
    ];
    let mut not_evaluated = None;
    let mut rows = vec![
        (
            "Q positive definite (Cholesky)".to_owned(),
            format!(
                "{} (lambda_min = {}, channel {})",
                if m.q_positive_definite { "yes" } else { "no" },
                g4(m.q_min_eigenvalue.0),
                m.q_min_eigenvalue.1
            ),
        ),
        (
            "P_z positive definite (Cholesky)".to_owned(),
            format!(
                "{} (lambda_min = {}, channel {})",
                if m.p_z_positive_definite { "yes" } else { "no" },
                g4(m.p_z_min_eigenvalue.0),
                m.p_z_min_eigenvalue.1
            ),
        ),
    ];
    let mut notes = vec![
        format!(
            "Q = blockdiag([[k_P + b k_V, b], [b, 1]]), P_z = -(Q Omega + Omega^T Q) = \
             blockdiag(diag(2 b k_P, 2 (k_V - b))) over the 11 channels, b = {} k_V.",
            g4(cfg.lyapunov_b_ratio)
        ),
        "The paper's V_i' = -z^T P_z z (42) holds as V_i' = -1/2 z^T P_z z (V_i = 1/2 z^T Q z + beta/2 \
         |chi~|^2 and Q Omega + Omega^T Q = -P_z: the factor 1/2), established under the update \
         law (37) by the control crate's property test (control/tests/adaptive.rs, \
         lyapunov_identity)."
            .to_owned(),
    ];
    let mut summary = if matrices {
        format!(
            "Q and P_z positive definite (lambda_min {} and {})",
            g4(m.q_min_eigenvalue.0),
            g4(m.p_z_min_eigenvalue.0)
        )
    } else {
        format!(
            "Q or P_z not positive definite (lambda_min {} and {})",
            g4(m.q_min_eigenvalue.0),
            g4(m.p_z_min_eigenvalue.0)
        )
    };
    if let Some(s) = series.filter(|s| !s.decided()) {
        let why = format!(
            "fewer than {MIN_SAMPLES} samples of V_o and V_i after the {} s transient ({} of \
             the run's {})",
            g4(s.transient),
            s.v_o
                .samples_after_transient
                .min(s.v_i.samples_after_transient),
            s.v_o.samples.min(s.v_i.samples)
        );
        summary.push_str(&format!("; V_o and V_i NOT EVALUATED along the run: {why}"));
        if matrices {
            not_evaluated = Some(why);
        }
    }
    if let Some(s) = series.filter(|s| s.decided()) {
        criteria.extend(s.v_o.criteria());
        criteria.extend(s.v_i.criteria());
        series_rows(&s.v_o, s.exact_and_noise_free, &mut rows);
        series_rows(&s.v_i, s.exact_and_noise_free, &mut rows);
        summary.push_str(&format!(
            "; V_o {} and V_i {} along the run (not increasing in {} and {} of the steps after \
             {} s)",
            if s.v_o.bounded {
                "bounded"
            } else {
                "NOT bounded"
            },
            if s.v_i.bounded {
                "bounded"
            } else {
                "NOT bounded"
            },
            g4(s.v_o.decrease_fraction),
            g4(s.v_i.decrease_fraction),
            g4(s.v_o.window_start)
        ));
        notes.push(format!(
            "Bounded: every sample finite, and either the maximum over the last third of the \
             window (after the {} s transient) at most {GROWTH_FACTOR} times the maximum over \
             its first two thirds (plus a round-off floor of {:e} x max + {:e}), or the whole \
             window below the series' limit level. V_o's is c_o = min(2 (1 - cos(divergence_tilt \
             / 2)), min_k lambda_min(Q_P,k) divergence_position^2){}: below it the CLIK's own \
             errors are inside the divergence limits, so growth there (V_o follows the \
             reference's acceleration) is not divergence, and the verdict does not depend on \
             where the run stops. V_i's is c_i = c_z + c_est{}: c_est the largest estimate part \
             (sum beta_i/2 R^2 under the projection of radius R, plus the clipped mass \
             estimate's 1/2 max(lower^2, upper^2) / Gamma) and c_z the error part at which a \
             position or tilt error reaches the divergence limits; the estimates rise from 0 \
             while they converge, so growth below c_i is not divergence, and the error part is \
             decided per channel by the inner decision. Without projection there is no c_i and \
             the growth test decides (parameter drift).",
            g4(s.transient),
            FLOOR_RELATIVE,
            FLOOR_ABSOLUTE,
            s.v_o
                .level
                .map_or_else(|| " (unknown here)".to_owned(), |l| format!(" = {}", g4(l))),
            s.v_i.level.map_or_else(
                || " (none here: the estimate is not bounded by construction)".to_owned(),
                |l| format!(" = {}", g4(l))
            )
        ));
        if s.exact_and_noise_free {
            notes.push(
                "Exact model and no noise: the fractions of non-increasing steps are the test of \
                 the theory (V_o' <= 0 under (48), V_i' = -1/2 z^T P_z z <= 0). The theory is \
                 continuous-time with exact velocities and an attitude that tracks its reference; \
                 the controller samples at the controller period, filters the velocities and \
                 closes the position loop through the attitude cascade, so fractions below 1 are \
                 reported, not failed."
                    .to_owned(),
            );
        } else {
            notes.push(
                "Model uncertainty or noise: V_o and V_i need not decrease; only their \
                 boundedness is claimed and decided."
                    .to_owned(),
            );
        }
    }
    summary.push('.');
    CheckResult {
        passed,
        not_evaluated,
        summary,
        notes,
        criteria,
        rows,
        details: json!({
            "matrices": m,
            "series": series,
        }),
        ..CheckResult::new(Check::Lyapunov)
    }
}
