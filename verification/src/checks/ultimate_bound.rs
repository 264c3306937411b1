//! The Lyapunov decision of docs/SPEC.md §4.4 for the inner loop: `V_i` on a FIXED ideal weight, the
//! residual it leaves, the ultimate bound that residual implies, and whether the run keeps the
//! theory's promise outside it. Decided per channel `i` of `xi` (each channel has its own
//! weights, `Q_i` and `P_i`, so `V_i` is a sum of channel functions).
//!
//! **Quantities**, at the controller samples `t_k` of the window after the transient, with
//! `z = [xi~; xi~']`, `xi~ = xi_r - xi` on the TRUE state (the plant's, not the measurement):
//! - the effective uncertainty of the interval `[t_k, t_k+1]`, defined so that the corrected
//!   error dynamics (38) hold over it: `delta~ = (xi~'(k+1) - xi~'(k)) / h + k_V zbar_2 + k_P
//!   zbar_1` (`zbar` the interval's midpoint). It holds everything the ideal dynamics leave out:
//!   model error, noise, sampling, filters, the attitude cascade;
//! - the uncertainty itself, `delta = delta~ + delta_hat_k` (`delta_hat = Lambda chi_hat`, the
//!   estimate the controller applied over the interval). With the mass regressor on, its part
//!   `W theta_hat` of the estimate counts as applied control: `delta` is what remains for the
//!   weights `chi_hat` after it, and the decision decides their law (37); the mass regressor's
//!   own law is not decided here (its effect is inside the residual);
//! - the ideal weight `chi*_i`: the least-squares fit of `delta_i` onto the regressor `Lambda`
//!   over the window (the best any fixed weight does along this run; minimum norm, because basis
//!   functions far from the path are numerically zero along it);
//! - the residual `eps = delta - Lambda chi*` (what no weight can represent), `chi~ = chi* -
//!   chi_hat`, and `V_i = 1/2 z^T Q z + beta/2 |chi~|^2` (40, with the factor 1/2 of docs/SPEC.md §2.5) with its
//!   difference quotient `V_i'`.
//!
//! **Theory.** Over an interval, exactly (algebra of the quadratic forms and of the forward-Euler
//! update the controller integrates):
//! `V_i' = -1/2 zbar^T P zbar + s eps + (Lambda chi~)(s - s_c) + (Q zbar)_1 mu + h s_c^2
//! |Lambda|^2 / (2 beta)` under the update law (37), with `s = b zbar_1 + zbar_2`, `s_c` the
//! controller's `s` (from the measured, filtered errors its law uses), `mu = (xi~(k+1) -
//! xi~(k)) / h - zbar_2` (the part of the error's rate that `xi_r'` misses: the roll/pitch
//! references' rates are filtered). The last three terms are the price of sampling and
//! measuring; the second is the residual's. Where `1/2 zbar^T P zbar > MARGIN (|s eps| + d)`
//! (`d` the last three terms' magnitude) the theory promises `V_i' <= -1/4 zbar^T P zbar < 0`;
//! that region lies outside the radius `r(eps, d)` in `|z|`. A wrong update law breaks the
//! cancellation of `chi~`: with the sign reversed `V_i'` gains `2 (Lambda chi~) s`.
//!
//! **Decision**, per channel:
//! - *fails* when at some interval where the theory promises a decrease `V_i'` is not negative,
//!   or when `|z|`, once inside the ultimate bound `r(max eps, max d)`, leaves the smallest ball
//!   holding the sublevel set of `1/2 z^T Q z` through that bound (`sqrt(cond Q)` times it);
//! - is *not yet decided* when there is no violation but `|z|` never enters the bound;
//! - *passes* otherwise. The run's verdict: failed if a channel fails, else not yet decided if
//!   one is, else passed.
//!
//! Taking `eps` against `chi_hat` instead of a fixed `chi*` would make the identity hold for any
//! update law, so the check could not fail. Without adaptation there is no regressor: `eps =
//! delta` and `V_i = 1/2 z^T Q z`. The bound is only as small as the residual: with the case
//! study's measurement noise, `eps` holds the noise that the roll/pitch references pass on, and
//! the bound is far above the tracking limits (the report says so with its figures).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use aerial_arm_control::ChannelGains;
use aerial_arm_model::NDOF;
use aerial_arm_sim::{InnerSample, after_transient};

use super::format::g4;
use super::hurwitz::CHANNEL_NAMES;
use super::{Criterion, Relation};

/// An interval is tested where the theory promises at least half the nominal decrease: `1/2 z^T
/// P z > MARGIN (|s eps| + M)`, so that `V_i' <= -1/2 (1/2 z^T P z)`; a violation is `V_i' > 0`
/// there (an error of the difference quotients above half the promised decrease).
pub const MARGIN: f64 = 2.0;

/// Singular values of the regressor's Gram matrix below this fraction of the largest are left
/// out of `chi*` (the minimum-norm least-squares weight: basis functions far from the path are
/// numerically zero along it).
const RCOND: f64 = 1e-12;

/// The verdict of the decision.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Verdict {
    /// `V_i' < 0` wherever the theory says so, and the error inside the bound from some time on.
    Passed,
    /// A violation or an exit from the bound.
    Failed(String),
    /// No violation, but the error has not entered the bound within the window.
    NotYetDecided,
}

/// The decision of one channel.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelDecision {
    /// The channel's name.
    pub name: &'static str,
    /// The verdict.
    pub verdict: Verdict,
    /// `|chi*_i|`.
    pub chi_star_norm: f64,
    /// Fraction of the variance of `delta_i` that `Lambda chi*_i` explains.
    pub explained: f64,
    /// Largest `|eps_i|` over the window (the channel's acceleration unit).
    pub eps_max: f64,
    /// RMS of `eps_i`.
    pub eps_rms: f64,
    /// The ultimate bound `r_i(eps_max)` on `|z_i|`.
    pub bound: f64,
    /// Time `|z_i|` first is inside the bound (s).
    pub entered: Option<f64>,
    /// Time it first leaves it after entering (s): `|z_i|` above [`ChannelDecision::exit_bound`].
    pub left: Option<f64>,
    /// The bound an error that has entered must stay within: `kappa * bound`, `kappa =
    /// sqrt(lambda_max(Q_i) / lambda_min(Q_i))` (the smallest ball containing the sublevel set of
    /// `1/2 z^T Q_i z` that contains the bound's ball).
    pub exit_bound: f64,
    /// Largest `|z_i|` after entering.
    pub max_z_after_entry: f64,
    /// Largest `|z_i|` over the window.
    pub max_z: f64,
    /// Intervals outside their residual's bound.
    pub tested: usize,
    /// Of those, intervals with `V_i' > 0`.
    pub violations: usize,
    /// The worst relative `V_i' / (1/2 z_i^T P_i z_i)` among the tested intervals.
    pub worst: Option<Violation>,
    /// `|z_i| / bound` at every sample of the window (for the plot).
    #[serde(skip)]
    pub z_over_bound: Vec<f64>,
}

/// Figures and series of the decision.
#[derive(Debug, Clone, Serialize)]
pub struct InnerDecision {
    /// The verdict over the channels: failed if one fails, else not yet decided if one is,
    /// else passed.
    pub verdict: Verdict,
    /// First time of the window (s).
    pub window_start: f64,
    /// Intervals analysed.
    pub intervals: usize,
    /// The channels.
    pub channels: Vec<ChannelDecision>,
    /// Largest `|delta_hat - Lambda chi_hat|` (the estimate the controller reported against
    /// its weights and the regressor: they must agree, or the adaptation is not the update law
    /// the theory assumes, or the regressor here is not the controller's).
    pub estimate_mismatch: f64,
    /// Largest `|delta_hat|` (the scale of the mismatch).
    pub estimate_scale: f64,
    /// The window's sample times (s) (for the plot).
    #[serde(skip)]
    pub time: Vec<f64>,
}

/// The worst tested interval of a channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Violation {
    /// Midpoint of the interval (s).
    pub time: f64,
    /// `V_i'` there (units of `V_i` per second).
    pub v_dot: f64,
    /// `V_i' / (1/2 z^T P_z z)`.
    pub relative: f64,
    /// `|z|`.
    pub z: f64,
    /// `r(eps_k)`.
    pub bound: f64,
}

/// The decision over `samples` (one per controller period, in time order) for the channels'
/// gains and `beta`; samples before the transient's end `transient` (s) are left out. `None`
/// when fewer than 3 intervals remain or the weights and regressors do not fit together.
pub fn inner_decision(
    samples: &[InnerSample],
    channels: &[ChannelGains; NDOF],
    beta: &[f64; NDOF],
    adaptive: bool,
    projection: Option<f64>,
    transient: f64,
) -> Option<InnerDecision> {
    let start = samples
        .iter()
        .position(|s| after_transient(s.time, transient))?;
    let w = &samples[start..];
    if w.len() < 4 {
        return None;
    }
    let n = w[0].basis.len();
    if adaptive
        && (n == 0
            || w.iter()
                .any(|s| s.basis.len() != n || s.chi_hat.len() != NDOF * n))
    {
        return None;
    }
    let (mut mismatch, mut scale) = (0.0f64, 0.0f64);
    for s in w {
        for i in 0..NDOF {
            let est: f64 = if adaptive {
                (0..n).map(|j| s.chi_hat[i * n + j] * s.basis[j]).sum()
            } else {
                0.0
            };
            let applied = s.delta_hat[i] - s.delta_hat_mass[i];
            mismatch = mismatch.max((est - applied).abs());
            scale = scale.max(applied.abs());
        }
    }
    let decisions = (0..NDOF)
        .map(|i| channel(w, i, &channels[i], beta[i], adaptive, projection))
        .collect::<Vec<_>>();
    let verdict = if let Some(f) = decisions
        .iter()
        .find(|d| matches!(d.verdict, Verdict::Failed(_)))
    {
        let Verdict::Failed(why) = &f.verdict else {
            unreachable!()
        };
        Verdict::Failed(format!("{}: {why}", f.name))
    } else if decisions
        .iter()
        .any(|d| d.verdict == Verdict::NotYetDecided)
    {
        Verdict::NotYetDecided
    } else {
        Verdict::Passed
    };
    Some(InnerDecision {
        verdict,
        window_start: w[0].time,
        intervals: w.len() - 1,
        channels: decisions,
        estimate_mismatch: mismatch,
        estimate_scale: scale,
        time: w.iter().map(|s| s.time).collect(),
    })
}

/// One channel's decision over the window `w` (module docs).
fn channel(
    w: &[InnerSample],
    i: usize,
    c: &ChannelGains,
    beta: f64,
    adaptive: bool,
    projection: Option<f64>,
) -> ChannelDecision {
    // Without adaptation there is no regressor: chi* is empty, eps = delta, V_i = 1/2 z^T Q z.
    let n = if adaptive { w[0].basis.len() } else { 0 };
    let m = w.len() - 1;
    let z = |k: usize| (w[k].xi_err[i], w[k].xi_err_dot[i]);
    let h = |k: usize| w[k + 1].time - w[k].time;
    // delta over [t_k, t_k+1]: (38) at the midpoint, plus the estimate applied over it.
    let delta: Vec<f64> = (0..m)
        .map(|k| {
            let ((e0, d0), (e1, d1)) = (z(k), z(k + 1));
            let applied = w[k].delta_hat[i] - w[k].delta_hat_mass[i];
            (d1 - d0) / h(k) + c.kv * 0.5 * (d0 + d1) + c.kp * 0.5 * (e0 + e1) + applied
        })
        .collect();
    // chi*_i: least squares of delta onto the regressor over the window (minimum norm).
    let mut gram = DMatrix::<f64>::zeros(n, n);
    let mut rhs = DVector::<f64>::zeros(n);
    for (s, d) in w.iter().zip(&delta) {
        let l = DVector::from_column_slice(&s.basis[..n]);
        gram += &l * l.transpose();
        rhs += &l * *d;
    }
    let chi_star = if n == 0 {
        DVector::zeros(0)
    } else {
        ideal_weight(gram, &rhs, projection)
    };
    let lambda_dot =
        |k: usize, x: &dyn Fn(usize) -> f64| -> f64 { (0..n).map(|j| x(j) * w[k].basis[j]).sum() };
    let eps: Vec<f64> = (0..m)
        .map(|k| delta[k] - lambda_dot(k, &|j| chi_star[j]))
        .collect();
    let mean_delta = delta.iter().sum::<f64>() / m as f64;
    let ss_tot: f64 = delta.iter().map(|d| (d - mean_delta).powi(2)).sum();
    let ss_res: f64 = eps.iter().map(|e| e * e).sum();
    let eps_max = eps.iter().map(|e| e.abs()).fold(0.0, f64::max);
    let eps_rms = (ss_res / m as f64).sqrt();
    let (p_z, q) = (c.p_z(), c.q());
    // V_i and |z| at every sample of the window.
    let v: Vec<f64> = (0..=m)
        .map(|k| {
            let (e, d) = z(k);
            let zz = nalgebra::Vector2::new(e, d);
            let chi2: f64 = (0..n)
                .map(|j| (chi_star[j] - w[k].chi_hat[i * n + j]).powi(2))
                .sum();
            0.5 * zz.dot(&(q * zz)) + 0.5 * beta * chi2
        })
        .collect();
    let norms: Vec<f64> = (0..=m)
        .map(|k| {
            let (e, d) = z(k);
            e.hypot(d)
        })
        .collect();
    // The discrete identity of an interval, z at its midpoint (zbar, s = b zbar_1 + zbar_2):
    //   V_i' = -1/2 zbar^T P zbar + s eps + (Lambda chi~)(s - s_c) + (Q zbar)_1 mu
    //          + h s_c^2 |Lambda|^2 / (2 beta)
    // exactly, under the update law (37) integrated by forward Euler (as the controller does;
    // the projection only shortens chi~ when chi* is inside its ball), where s_c is the
    // controller's s (measured, filtered errors) and mu = (xi~(k+1) - xi~(k)) / h - zbar_2 the
    // part of the rate that xi_r' misses (the roll/pitch references' rates are filtered).
    // Outside the region where the last four terms can cancel half the decrease, the theory
    // promises V_i' <= -1/4 zbar^T P zbar < 0; a wrong update law breaks the cancellation.
    let (mut tested, mut violations) = (0usize, 0usize);
    let mut worst: Option<Violation> = None;
    let mut disturbance_max = 0.0f64;
    let p_min = (2.0 * c.b * c.kp).min(2.0 * (c.kv - c.b));
    let cb = (c.b * c.b + 1.0).sqrt();
    for k in 0..m {
        let ((e0, d0), (e1, d1)) = (z(k), z(k + 1));
        let zbar = nalgebra::Vector2::new(0.5 * (e0 + e1), 0.5 * (d0 + d1));
        let decrease = 0.5 * zbar.dot(&(p_z * zbar));
        let s = c.b * zbar[0] + zbar[1];
        let s_c = c.b * w[k].measured_err[i] + w[k].measured_err_dot[i];
        let chi_tilde_lambda = lambda_dot(k, &|j| chi_star[j] - w[k].chi_hat[i * n + j]);
        let mu = (e1 - e0) / h(k) - zbar[1];
        let basis2: f64 = w[k].basis.iter().take(n).map(|x| x * x).sum();
        let law = (chi_tilde_lambda * (s - s_c)).abs();
        let kinematic = ((q * zbar)[0] * mu).abs();
        let euler = h(k) * s_c * s_c * basis2 / (2.0 * beta);
        let disturbance = law + kinematic + euler;
        disturbance_max = disturbance_max.max(disturbance);
        let v_dot = (v[k + 1] - v[k]) / h(k);
        if decrease > MARGIN * ((s * eps[k]).abs() + disturbance) {
            tested += 1;
            let relative = v_dot / decrease;
            if v_dot > 0.0 {
                violations += 1;
            }
            if worst.is_none_or(|x| relative > x.relative) {
                worst = Some(Violation {
                    time: 0.5 * (w[k].time + w[k + 1].time),
                    v_dot,
                    relative,
                    z: zbar.norm(),
                    bound: radius(p_min, cb, eps[k], disturbance),
                });
            }
        }
    }
    let bound = radius(p_min, cb, eps_max, disturbance_max);
    // The smallest ball containing the sublevel set of 1/2 z^T Q z that contains the bound.
    let q_eig = q.symmetric_eigenvalues();
    let kappa = (q_eig.max() / q_eig.min()).sqrt();
    let entered_k = norms.iter().position(|&zn| zn <= bound);
    let entered = entered_k.map(|k| w[k].time);
    let after = &norms[entered_k.unwrap_or(norms.len())..];
    let max_after = after.iter().copied().fold(0.0, f64::max);
    let left = entered_k.and_then(|k0| {
        after
            .iter()
            .position(|&zn| zn > kappa * bound)
            .map(|k| w[k0 + k].time)
    });
    let max_z = norms.iter().copied().fold(0.0, f64::max);
    let verdict = if violations > 0 {
        let x = worst.expect("a violation is a tested interval");
        Verdict::Failed(format!(
            "V_i' > 0 outside the bound in {violations} of {tested} intervals (worst at t = {} s: \
             V_i' = {}, {} x the theory's decrease, |z| = {} > r(eps) = {})",
            g4(x.time),
            g4(x.v_dot),
            g4(x.relative),
            g4(x.z),
            g4(x.bound)
        ))
    } else if let Some(t) = left {
        Verdict::Failed(format!(
            "the error entered the bound |z| <= {} at t = {} s and left it at t = {} s (max |z| \
             after entry {})",
            g4(bound),
            g4(entered.expect("left after entering")),
            g4(t),
            g4(max_after)
        ))
    } else if entered.is_none() {
        Verdict::NotYetDecided
    } else {
        Verdict::Passed
    };
    ChannelDecision {
        name: CHANNEL_NAMES[i],
        verdict,
        chi_star_norm: chi_star.norm(),
        explained: if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else {
            f64::NAN
        },
        eps_max,
        eps_rms,
        bound,
        entered,
        left,
        exit_bound: kappa * bound,
        max_z_after_entry: max_after,
        max_z,
        tested,
        violations,
        worst,
        z_over_bound: norms.iter().map(|zn| zn / bound).collect(),
    }
}

/// The radius outside which `1/2 p_min |z|^2 > MARGIN (cb |z| |eps| + d)`.
fn radius(p_min: f64, cb: f64, eps: f64, d: f64) -> f64 {
    let (a, b) = (MARGIN * cb * eps.abs(), MARGIN * d);
    (a + (a * a + 2.0 * p_min * b).sqrt()) / p_min
}

/// The estimate the controller applied may differ from the update law's weights times the
/// regressor by round-off only (relative to the largest estimate, plus this floor in m/s^2 or
/// rad/s^2).
pub const ESTIMATE_TOLERANCE: f64 = 1e-9;

impl InnerDecision {
    /// Whether the controller's estimate is the update law's (within [`ESTIMATE_TOLERANCE`]).
    pub fn estimate_is_the_laws(&self) -> bool {
        self.estimate_mismatch <= ESTIMATE_TOLERANCE * (1.0 + self.estimate_scale)
    }

    /// Passed: the verdict passed and the estimate is the law's.
    pub fn passed(&self) -> bool {
        self.verdict == Verdict::Passed && self.estimate_is_the_laws()
    }

    /// The comparisons [`InnerDecision::passed`] rests on: the estimate is the law's, and per
    /// channel no interval with `V_i' > 0` where the theory promises a decrease, the error
    /// entered its ultimate bound, and stayed within the exit bound after it.
    pub fn criteria(&self) -> Vec<Criterion> {
        let mut c = vec![
            Criterion::new(
                "inner decision: max |delta_hat - Lambda chi_hat|",
                self.estimate_mismatch,
                Relation::Le,
                ESTIMATE_TOLERANCE * (1.0 + self.estimate_scale),
                "",
            )
            .named("ESTIMATE_TOLERANCE x (1 + max |delta_hat|)"),
        ];
        for d in &self.channels {
            let n = d.name;
            c.push(
                Criterion::new(
                    format!(
                        "inner decision, {n}: intervals with V_i' > 0 where a decrease is promised"
                    ),
                    d.violations as f64,
                    Relation::Le,
                    0.0,
                    "",
                )
                .named(format!("of {} tested", d.tested)),
            );
            c.push(Criterion::flag(
                format!(
                    "inner decision, {n}: |z| entered its ultimate bound {}",
                    g4(d.bound)
                ),
                d.entered.is_some(),
            ));
            if d.entered.is_some() {
                c.push(
                    Criterion::new(
                        format!("inner decision, {n}: max |z| after entering the bound"),
                        d.max_z_after_entry,
                        Relation::Le,
                        d.exit_bound,
                        "",
                    )
                    .named("kappa x the ultimate bound"),
                );
            }
        }
        c
    }

    /// One sentence for the check's summary.
    pub fn sentence(&self) -> String {
        if !self.estimate_is_the_laws() {
            return format!(
                "the estimate the controller applied differs from the update law (37) by up to \
                 {} (the adaptation is not the law the theory assumes)",
                g4(self.estimate_mismatch)
            );
        }
        let worst_bound = self
            .channels
            .iter()
            .take(3)
            .map(|c| c.bound)
            .fold(0.0, f64::max);
        match &self.verdict {
            Verdict::Passed => format!(
                "the inner-loop decision passes: V_i' < 0 wherever the theory promises it, in all \
                 {} channels, and every channel's error inside its ultimate bound (position \
                 channels: |z| <= {})",
                self.channels.len(),
                g4(worst_bound)
            ),
            Verdict::Failed(why) => format!("the inner-loop decision FAILS: {why}"),
            Verdict::NotYetDecided => {
                let open: Vec<&str> = self
                    .channels
                    .iter()
                    .filter(|c| c.verdict == Verdict::NotYetDecided)
                    .map(|c| c.name)
                    .collect();
                format!(
                    "the inner-loop decision is NOT YET DECIDED: no violation, but the error of {} \
                     never entered its bound in the window",
                    open.join(", ")
                )
            }
        }
    }

    /// Table rows, one per channel.
    pub fn rows(&self) -> Vec<(String, String)> {
        let mut rows = vec![(
            "inner decision: estimate applied vs update law (37)".to_owned(),
            format!(
                "max |delta_hat - Lambda chi_hat| = {} ({})",
                g4(self.estimate_mismatch),
                if self.estimate_is_the_laws() {
                    "the law's"
                } else {
                    "NOT the law's"
                }
            ),
        )];
        for c in &self.channels {
            let verdict = match &c.verdict {
                Verdict::Passed => "passed".to_owned(),
                Verdict::Failed(_) => "FAILED".to_owned(),
                Verdict::NotYetDecided => "not yet decided".to_owned(),
            };
            rows.push((
                format!("inner decision, channel {}", c.name),
                format!(
                    "{verdict}: residual eps max {} (RMS {}, chi* explains {} of delta's \
                     variance); ultimate bound |z| <= {}, max |z| {}; V_i' > 0 in {} of {} \
                     intervals where the theory promises a decrease (worst {} x the decrease{})",
                    g4(c.eps_max),
                    g4(c.eps_rms),
                    g4(c.explained),
                    g4(c.bound),
                    g4(c.max_z),
                    c.violations,
                    c.tested,
                    c.worst.map_or("-".to_owned(), |w| g4(w.relative)),
                    c.worst
                        .map_or(String::new(), |w| format!(" at t = {} s", g4(w.time)))
                ),
            ));
        }
        rows
    }
}

/// The report's note on the decision.
pub const DECISION_NOTE: &str = "Inner-loop decision (docs/SPEC.md §4.4): per channel, V_i = 1/2 z^T Q z + beta/2 |chi* - chi_hat|^2 on the TRUE errors z, with chi* the fixed weight that fits the measured uncertainty delta (the error dynamics (38) solved for it, plus the estimate applied) best over the window, and the residual eps = delta - Lambda chi*. Over each controller period, exactly, V_i' = -1/2 z^T P z + s eps + the terms of sampling and measuring (the law's z is the controller's filtered one; the roll/pitch reference rates are filtered; forward Euler). Where 1/2 z^T P z exceeds twice those terms the theory promises V_i' <= -1/4 z^T P z: there V_i' must be negative. The error must enter its ultimate bound r(max eps) and stay within sqrt(cond Q) of it. The weights are those of the update law (37) integrated from the controller's errors; the estimate the Controller FMU applied must equal them (else the adaptation is not the theory's law). The bound is only as small as the residual: with measurement noise, eps carries the noise the roll/pitch references pass on, and the bound lies far above the tracking limits: the theory then does not promise the tracking, the tracking check decides it.";

/// `chi*_i`: the least-squares fit `argmin sum_k (delta_k - Lambda_k chi)^2` over the window,
/// minimum norm (eigenvalues of the Gram matrix `G` below `RCOND` of the largest left out),
/// and, with the controller's projection of radius `R`, constrained to `|chi| <= R` (the ideal
/// weight of the projected law lies in its ball: Ioannou and Sun 1996, 8.5.5; then the
/// projection never lengthens `chi~`). The constrained fit is the ridge solution `(G + mu I)^-1
/// b` with the `mu >= 0` that puts it on the sphere, found by bisection (`|chi(mu)|` decreases
/// in `mu`).
fn ideal_weight(gram: DMatrix<f64>, rhs: &DVector<f64>, radius: Option<f64>) -> DVector<f64> {
    let e = gram.symmetric_eigen();
    let top = e.eigenvalues.max().max(f64::MIN_POSITIVE);
    let c = e.eigenvectors.transpose() * rhs;
    let kept: Vec<bool> = e.eigenvalues.iter().map(|&l| l > RCOND * top).collect();
    let at = |mu: f64| {
        let scaled = DVector::from_iterator(
            c.len(),
            c.iter()
                .zip(e.eigenvalues.iter())
                .zip(&kept)
                .map(|((ci, l), k)| if *k { ci / (l + mu) } else { 0.0 }),
        );
        &e.eigenvectors * scaled
    };
    let free = at(0.0);
    let Some(r) = radius.filter(|r| r.is_finite() && *r > 0.0) else {
        return free;
    };
    if free.norm() <= r {
        return free;
    }
    let (mut lo, mut hi) = (0.0, c.norm() / r);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if at(mid).norm() > r {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    at(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every channel's error following its ideal dynamics exactly (matrix exponential of
    /// Omega), from `z(0) = [z0, 0]`, no adaptation: a run whose residual is only the
    /// difference quotients' error.
    fn ideal_run(seconds: f64, z0: f64) -> (Vec<InnerSample>, [ChannelGains; NDOF]) {
        let cfg = aerial_arm_control::ControllerConfig::default();
        let c = aerial_arm_control::Controller::new(cfg).expect("default controller");
        let channels = *c.channels();
        let h = 0.004;
        let steps = (seconds / h).round() as usize;
        let phi: Vec<nalgebra::Matrix2<f64>> =
            channels.iter().map(|g| (g.omega() * h).exp()).collect();
        let mut z = [nalgebra::Vector2::new(z0, 0.0); NDOF];
        let mut out = Vec::with_capacity(steps + 1);
        for k in 0..=steps {
            let mut s = InnerSample {
                time: k as f64 * h,
                xi_err: [0.0; NDOF],
                xi_err_dot: [0.0; NDOF],
                measured_err: [0.0; NDOF],
                measured_err_dot: [0.0; NDOF],
                delta_hat: [0.0; NDOF],
                delta_hat_mass: [0.0; NDOF],
                chi_hat: Vec::new(),
                basis: Vec::new(),
            };
            for i in 0..NDOF {
                s.xi_err[i] = z[i][0];
                s.xi_err_dot[i] = z[i][1];
                s.measured_err[i] = z[i][0];
                s.measured_err_dot[i] = z[i][1];
                z[i] = phi[i] * z[i];
            }
            out.push(s);
        }
        (out, channels)
    }

    /// The ideal dynamics pass once the error has entered its bound, and are "not yet decided"
    /// while it is still converging: a window too short to reach the bound decides nothing.
    #[test]
    fn converging_is_not_yet_decided_and_converged_passes() {
        let (run, ch) = ideal_run(20.0, 1.0);
        let d = inner_decision(&run, &ch, &[4.0; NDOF], false, None, 0.0).expect("decided");
        assert_eq!(d.verdict, Verdict::Passed, "{:?}", d.channels);
        let short: Vec<InnerSample> = run.iter().take(101).cloned().collect();
        let d = inner_decision(&short, &ch, &[4.0; NDOF], false, None, 0.0).expect("decided");
        assert_eq!(d.verdict, Verdict::NotYetDecided, "{:?}", d.channels);
        // Where it is decided, each channel was tested and nothing violated.
        assert!(d.channels.iter().all(|c| c.tested > 0 && c.violations == 0));
    }
}
