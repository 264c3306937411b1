//! Check 1 of docs/SPEC.md §4: the inner-loop error dynamics of every channel and the CLIK error
//! dynamics are Hurwitz.
//!
//! **Inner loop.** Per channel (docs/SPEC.md §2, the corrected (38)-(39)):
//! `xi~'' = -k_V xi~' - k_P xi~ + delta~`, i.e. `z' = Omega z + B delta~` with
//! `Omega = [[0, 1], [-k_P, -k_V]]` ([`aerial_arm_control::ChannelGains::omega`]); 11 channels in
//! `xi` order `p_x, p_y, p_z, psi, theta, phi, q1..q5`.
//!
//! **CLIK.** In the CLIK's own kinematics `v_e = J_zeta zeta_r' (+ J_sigma sigma')` and, with
//! `J_zeta J+ = I` (full rank) and `J_zeta (I - J+ J_zeta) = 0` (the null-space terms do not
//! reach the end effector), eq. (14) gives `v_e' = v_d' + K_v (v_d - v_e) + K_p e`. With
//! `e_v = v_d - v_e`:
//! - position, per axis: `e_P' = e_v,P`, `e_v,P' = -K_v e_v,P - K_p e_P`, characteristic
//!   polynomial `s^2 + K_v s + K_p` (matrix `[[0, 1], [-K_p, -K_v]]`);
//! - orientation, per axis: the quaternion error `e_O = eta_e eps_d - eta_d eps_e - S(eps_d)
//!   eps_e` is the vector part of `Q_d Q_e^-1`, the rotation `R_d R_e^T` by the angle-axis
//!   `theta_err`: `e_O = sin(|theta_err|/2) theta_err/|theta_err| ~ theta_err / 2`. Its rate, from
//!   the quaternion propagation `eps' = 1/2 (eta I - S(eps)) omega~` at `eta ~ 1`, `eps ~ 0`, is
//!   `e_O' ~ omega~ / 2` with `omega~ = omega_d - omega_e` (world frame). So, linearised,
//!   `[e_O; omega~]' = [[0, 1/2], [-K_p, -K_v]] [e_O; omega~]`, whose characteristic polynomial
//!   is `det([[s, -1/2], [K_p, s + K_v]]) = s^2 + K_v s + K_p / 2` per axis (diagonal gains).
//!
//! Eigenvalues are computed with nalgebra (`complex_eigenvalues` of each 2x2 matrix).

use nalgebra::Matrix2;
use serde::Serialize;
use serde_json::json;

use aerial_arm_control::ControllerConfig;

use super::format::g4;
use super::{Check, CheckResult, Criterion, Relation};

/// Names of the inner-loop channels in `xi` order.
pub(crate) const CHANNEL_NAMES: [&str; 11] = [
    "p_x", "p_y", "p_z", "psi", "theta", "phi", "q1", "q2", "q3", "q4", "q5",
];

/// The eigenvalues of one 2x2 error-dynamics matrix.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelEigen {
    /// Group: `position`, `attitude`, `joints`, `clik_position`, `clik_orientation`.
    pub group: &'static str,
    /// Channel: `p_x`, ..., `q5`, or `x`, `y`, `z` for the CLIK axes.
    pub channel: &'static str,
    /// Proportional gain (1/s^2).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kv: f64,
    /// The two eigenvalues `(re, im)` (1/s).
    pub eigenvalues: [(f64, f64); 2],
    /// `max Re(lambda)` (1/s).
    pub max_re: f64,
}

/// The CLIK's linearised orientation error dynamics per axis, `[e_O; omega~]' = A [e_O;
/// omega~]` with `A = [[0, 1/2], [-K_p, -K_v]]` (characteristic polynomial
/// `s^2 + K_v s + K_p/2`; derivation in the module docs).
pub fn clik_orientation_matrix(kp: f64, kv: f64) -> Matrix2<f64> {
    Matrix2::new(0.0, 0.5, -kp, -kv)
}

fn eigen(
    group: &'static str,
    channel: &'static str,
    kp: f64,
    kv: f64,
    a: &Matrix2<f64>,
) -> ChannelEigen {
    let ev = a.complex_eigenvalues();
    let eigenvalues = [(ev[0].re, ev[0].im), (ev[1].re, ev[1].im)];
    // A NaN gain gives NaN eigenvalues: propagate it so that the verdict fails.
    let max_re = if ev[0].re.is_nan() || ev[1].re.is_nan() {
        f64::NAN
    } else {
        ev[0].re.max(ev[1].re)
    };
    ChannelEigen {
        group,
        channel,
        kp,
        kv,
        eigenvalues,
        max_re,
    }
}

/// Every error-dynamics matrix of check 1 with its eigenvalues: the 11 inner-loop channels
/// (from `cfg.gains.channels(cfg.lyapunov_b_ratio)`), then the CLIK position axes and the CLIK
/// orientation axes.
pub fn hurwitz_channels(cfg: &ControllerConfig) -> Vec<ChannelEigen> {
    let channels = cfg.gains.channels(cfg.lyapunov_b_ratio);
    let mut out = Vec::with_capacity(17);
    for (i, c) in channels.iter().enumerate() {
        let group = match i {
            0..3 => "position",
            3..6 => "attitude",
            _ => "joints",
        };
        out.push(eigen(group, CHANNEL_NAMES[i], c.kp, c.kv, &c.omega()));
    }
    let axes = ["x", "y", "z"];
    let g = &cfg.gains;
    for (k, axis) in axes.iter().enumerate() {
        let (kp, kv) = (g.clik_p[k], g.clik_v[k]);
        out.push(eigen(
            "clik_position",
            axis,
            kp,
            kv,
            &Matrix2::new(0.0, 1.0, -kp, -kv),
        ));
    }
    for (k, axis) in axes.iter().enumerate() {
        let (kp, kv) = (g.clik_p[3 + k], g.clik_v[3 + k]);
        out.push(eigen(
            "clik_orientation",
            axis,
            kp,
            kv,
            &clik_orientation_matrix(kp, kv),
        ));
    }
    out
}

/// The channel with the largest `Re(lambda)` (NaN counts as the largest).
fn worst<'a>(it: impl Iterator<Item = &'a ChannelEigen>) -> Option<&'a ChannelEigen> {
    it.fold(None, |best: Option<&ChannelEigen>, c| match best {
        None => Some(c),
        Some(b) if c.max_re.is_nan() || (!b.max_re.is_nan() && c.max_re > b.max_re) => Some(c),
        Some(b) => Some(b),
    })
}

/// Check 1 of docs/SPEC.md §4 (id `hurwitz`): every inner-loop channel's `Omega = [[0, 1], [-k_P,
/// -k_V]]` and the CLIK error dynamics (per position axis `s^2 + K_v s + K_p`, per orientation
/// axis `s^2 + K_v s + K_p/2`) have all eigenvalues in the open left half-plane. Reports the
/// largest real part overall and per group with the channel that attains it.
pub fn hurwitz(cfg: &ControllerConfig) -> CheckResult {
    let all = hurwitz_channels(cfg);
    let groups = [
        ("position", "vehicle position (p_x, p_y, p_z)"),
        ("attitude", "attitude (psi, theta, phi)"),
        ("joints", "joints (q1..q5)"),
        ("clik_position", "CLIK position (s^2 + Kv s + Kp)"),
        ("clik_orientation", "CLIK orientation (s^2 + Kv s + Kp/2)"),
    ];
    let mut rows = Vec::new();
    let mut criteria = Vec::new();
    let mut per_group = serde_json::Map::new();
    for (id, label) in groups {
        if let Some(w) = worst(all.iter().filter(|c| c.group == id)) {
            criteria.push(Criterion::new(
                format!("max Re(lambda), {label} ({})", w.channel),
                w.max_re,
                Relation::Lt,
                0.0,
                "1/s",
            ));
            rows.push((
                format!("max Re(lambda), {label}"),
                format!(
                    "{} 1/s ({}: kP = {}, kV = {})",
                    g4(w.max_re),
                    w.channel,
                    g4(w.kp),
                    g4(w.kv)
                ),
            ));
            per_group.insert(
                id.to_owned(),
                json!({ "max_re": w.max_re, "channel": w.channel, "kp": w.kp, "kv": w.kv }),
            );
        }
    }
    let overall = worst(all.iter()).expect("17 channels");
    let passed = overall.max_re < 0.0;
    rows.insert(
        0,
        (
            "max Re(lambda), overall".to_owned(),
            format!(
                "{} 1/s ({} {})",
                g4(overall.max_re),
                overall.group,
                overall.channel
            ),
        ),
    );
    let summary = if passed {
        format!(
            "All 11 inner-loop channels and the 6 CLIK axes are Hurwitz: max Re(lambda) = {} 1/s \
             ({} {}).",
            g4(overall.max_re),
            overall.group,
            overall.channel
        )
    } else {
        let bad: Vec<String> = all
            .iter()
            .filter(|c| c.max_re.is_nan() || c.max_re >= 0.0)
            .map(|c| format!("{} {}", c.group, c.channel))
            .collect();
        format!(
            "Not Hurwitz: max Re(lambda) = {} 1/s ({} {}); failing: {}.",
            g4(overall.max_re),
            overall.group,
            overall.channel,
            bad.join(", ")
        )
    };
    CheckResult {
        passed,
        summary,
        notes: vec![
            "Inner loop per channel (docs/SPEC.md §2, corrected (38)-(39)): Omega = [[0, 1], [-k_P, -k_V]], \
             11 channels p_x, p_y, p_z, psi, theta, phi, q1..q5."
                .to_owned(),
            "CLIK position per axis: e_P'' + Kv e_P' + Kp e_P = 0 (J_zeta J+ = I, the null-space \
             terms do not reach the end effector)."
                .to_owned(),
            "CLIK orientation per axis, linearised: e_O ~ theta_err/2 and e_O' ~ omega~/2, so \
             [e_O; omega~]' = [[0, 1/2], [-Kp, -Kv]] [e_O; omega~], characteristic polynomial \
             s^2 + Kv s + Kp/2."
                .to_owned(),
            "What this covers: each layer's continuous-time error dynamics on its own. Every \
             matrix here is second order with positive-definite structure, so it is Hurwitz \
             exactly when the gains are positive: the check catches a zero or negative gain and \
             nothing else. The cascade, the sampling at the controller period, the measurement \
             and reference filters and the delay they add are decided by the linearisation \
             check."
                .to_owned(),
        ],
        criteria,
        rows,
        details: json!({
            "max_re": overall.max_re,
            "max_re_group": overall.group,
            "max_re_channel": overall.channel,
            "groups": per_group,
            "channels": all,
        }),
        ..CheckResult::new(Check::Hurwitz)
    }
}
