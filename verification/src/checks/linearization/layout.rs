//! The state of the one-period map: which parts of the closed loop's state are linearised
//! (module docs of [`super`], "The state"), their labels, and how each is read from and written
//! to a snapshot of the plant and the controller.

use nalgebra::SVector;

use aerial_arm_control::{
    AttitudeLaw, ClikTilt, ControllerConfig, ControllerState, FilteredDerivative, LowPass,
};
use aerial_arm_model::Vector11;

use crate::checks::hurwitz::CHANNEL_NAMES;

/// The parts of the state of the one-period map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Part {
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
    ClikLastZetaDdot,
}

/// The state of the closed loop.
#[derive(Debug, Clone)]
pub(super) struct Snapshot {
    /// The plant's `xi` (m, rad).
    pub(super) xi: Vector11,
    /// The plant's `xi'` (m/s, rad/s).
    pub(super) xi_dot: Vector11,
    /// The controller's dynamic state.
    pub(super) c: ControllerState,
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
    pub(super) fn name(self) -> &'static str {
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
            Part::ClikLastZetaDdot => "CLIK zeta_r'' of the previous sample (ClikTilt::Predicted)",
        }
    }

    pub(super) fn labels(self) -> Vec<String> {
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
            Part::ClikLastZetaDdot => ZETA_NAMES
                .iter()
                .map(|n| format!("zeta_r''(k-1).{n}"))
                .collect(),
        }
    }

    pub(super) fn read(self, s: &Snapshot, out: &mut Vec<f64>) -> Result<(), String> {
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
            Part::ClikLastZetaDdot => out.extend(s.c.last_zeta_ddot.iter()),
        }
        Ok(())
    }

    pub(super) fn write(self, s: &mut Snapshot, x: &[f64]) {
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
            Part::ClikLastZetaDdot => s.c.last_zeta_ddot.copy_from_slice(x),
        }
    }

    pub(super) fn len(self) -> usize {
        self.labels().len()
    }
}

/// Which parts of the state are linearised, and which are left out because nothing reads them.
pub(super) struct Layout {
    /// The linearised parts, in the order of the state vector.
    pub(super) parts: Vec<Part>,
    /// The parts nothing reads in this configuration.
    pub(super) unread: Vec<Part>,
}

impl Layout {
    /// The layout for a configuration.
    pub(super) fn of(cfg: &ControllerConfig) -> Layout {
        // The CLIK's state is linearised in every mode: with the measured or filtered tilt it
        // closes the loop through the plant; with the predicted tilt it feeds back its own last
        // acceleration reference; level, it is a cascade whose internal motions (null-space
        // damping and posture) still belong to the loop that runs.
        let mut used = vec![
            Part::Xi,
            Part::XiDot,
            Part::PDot,
            Part::QDot,
            Part::SigmaRDot,
            Part::ClikZeta,
            Part::ClikZetaDot,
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
        pick(
            matches!(cfg.clik_tilt, ClikTilt::Predicted),
            Part::ClikLastZetaDdot,
        );
        Layout {
            parts: used,
            unread,
        }
    }

    /// The labels of the state's coordinates, in order.
    pub(super) fn labels(&self) -> Vec<String> {
        self.parts.iter().flat_map(|p| p.labels()).collect()
    }
}
