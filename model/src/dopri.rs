//! An error-controlled integrator: the Dormand-Prince 5(4) embedded Runge-Kutta pair with the
//! step-size control of Hairer, Norsett and Wanner, "Solving Ordinary Differential Equations I"
//! (2nd ed., Springer 1993): coefficients Table II.5.2 (DOPRI5, FSAL), error norm eq. (II.4.11),
//! step-size update eqs. (II.4.12)-(II.4.13), starting step §II.4 "Starting Step Size".
//!
//! Why not a crate: `ode_solvers` (the maintained DOPRI5 in Rust) takes an infallible right-hand
//! side, stores every step in a `Vec` and depends on an older nalgebra than this workspace, so
//! its vectors are not ours; the plant needs a fallible right-hand side (the model refuses
//! non-finite states with a typed error), no allocation per step, and its communication points
//! hit exactly. The pair is 60 lines; it is tested against a closed-form solution for its order
//! and its tolerance proportionality (`model/tests/dopri.rs`).

use nalgebra::SVector;

/// Local error tolerance: a component's error `e_i` is accepted when
/// `|e_i| <= relative * max(|y_i|, |y_i,new|, floor_i)`, i.e. an absolute tolerance of
/// `relative * floor_i` for components near zero (eq. (II.4.10) with `Atol_i = relative * floor_i`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance<const N: usize> {
    /// Relative tolerance (dimensionless), > 0.
    pub relative: f64,
    /// Per-component magnitude below which the tolerance is absolute (unit of the component).
    pub floor: SVector<f64, N>,
}

/// Why a step could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrationError<E> {
    /// The right-hand side failed at `time` (s).
    #[error("the right-hand side failed at t = {time} s: {source}")]
    Rhs {
        /// Time of the failed evaluation (s).
        time: f64,
        /// The right-hand side's error.
        source: E,
    },
    /// The step size fell below the resolution of `time` before the tolerance was met: the
    /// solution is not smooth there (or is blowing up).
    #[error("step size {step:e} s at t = {time} s is too small to meet the tolerance")]
    StepTooSmall {
        /// Time reached (s).
        time: f64,
        /// The rejected step (s).
        step: f64,
    },
    /// More than the allowed number of steps in one call.
    #[error(
        "more than {max_steps} steps needed between t = {start} s and {end} s (reached {time} s)"
    )]
    TooManySteps {
        /// The limit.
        max_steps: usize,
        /// Start of the interval (s).
        start: f64,
        /// End of the interval (s).
        end: f64,
        /// Time reached (s).
        time: f64,
    },
}

/// Counters of an integration (for benchmarks and reports).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// The integrator's memory between calls: the next step size and the derivative at the current
/// point (FSAL), both valid only for the state they were computed at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5<const N: usize> {
    /// Step size to try next (s); 0 before the first step.
    pub next_step: f64,
    /// Largest step (s).
    pub max_step: f64,
    /// Largest number of steps per call of [`Dopri5::integrate`].
    pub max_steps: usize,
    /// Counters since construction.
    pub stats: Stats,
}

// Table II.5.2 (Dormand & Prince 1980).
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// `b - b_hat`: the fifth-order weights (the last row of A, FSAL) minus the embedded fourth-order
/// ones.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

impl<const N: usize> Dopri5<N> {
    /// An integrator with steps no longer than `max_step` (s) and at most `max_steps` steps per
    /// call.
    pub fn new(max_step: f64, max_steps: usize) -> Self {
        Dopri5 {
            next_step: 0.0,
            max_step,
            max_steps,
            stats: Stats::default(),
        }
    }

    /// Forgets the step size (after a discontinuity of the right-hand side: the next call
    /// starts with Hairer's starting-step estimate).
    pub fn restart(&mut self) {
        self.next_step = 0.0;
    }

    /// Integrates `y' = f(t, y)` from `t0` to exactly `t1` (s), updating `y`. The first step
    /// tries the step size the previous call ended with ([`Dopri5::next_step`]), so a caller that
    /// integrates interval after interval keeps its step size; `f` is evaluated afresh at `t0`
    /// (the caller may have changed the right-hand side's inputs between calls).
    ///
    /// Every evaluation of `f` counts in [`Dopri5::stats`], whether the call succeeds or ends
    /// on an error.
    pub fn integrate<Err, F>(
        &mut self,
        t0: f64,
        t1: f64,
        y: &mut SVector<f64, N>,
        tol: &Tolerance<N>,
        mut f: F,
    ) -> Result<(), IntegrationError<Err>>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, Err>,
    {
        let mut evaluations = 0;
        let result = self.steps(t0, t1, y, tol, |t, y| {
            evaluations += 1;
            f(t, y)
        });
        self.stats.evaluations += evaluations;
        result
    }

    /// The steps of [`Dopri5::integrate`] (which counts the evaluations of `f`).
    fn steps<Err, F>(
        &mut self,
        t0: f64,
        t1: f64,
        y: &mut SVector<f64, N>,
        tol: &Tolerance<N>,
        mut f: F,
    ) -> Result<(), IntegrationError<Err>>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, Err>,
    {
        let mut eval = |t: f64, y: &SVector<f64, N>| {
            f(t, y).map_err(|source| IntegrationError::Rhs { time: t, source })
        };
        let mut t = t0;
        let mut k = [SVector::<f64, N>::zeros(); 7];
        k[0] = eval(t, y)?;
        let mut h = if self.next_step > 0.0 {
            self.next_step
        } else {
            starting_step(t, y, &k[0], tol, &mut eval)?
        };
        let mut steps = 0;
        let mut rejected_last = false;
        while t < t1 {
            if steps >= self.max_steps {
                return Err(IntegrationError::TooManySteps {
                    max_steps: self.max_steps,
                    start: t0,
                    end: t1,
                    time: t,
                });
            }
            steps += 1;
            h = h.min(self.max_step);
            // Land exactly on t1; stretch a step that would leave a sliver of < 1 % of it.
            let last = t + h * 1.01 >= t1;
            let h_try = if last { t1 - t } else { h };
            if h_try <= f64::EPSILON * 16.0 * t.abs().max(1.0) {
                return Err(IntegrationError::StepTooSmall {
                    time: t,
                    step: h_try,
                });
            }
            let mut y_new = *y;
            for s in 1..7 {
                let mut ys = *y;
                for (kj, a) in k.iter().zip(A[s].iter()).take(s) {
                    if *a != 0.0 {
                        ys += kj * (h_try * a);
                    }
                }
                k[s] = eval(t + C[s] * h_try, &ys)?;
                if s == 6 {
                    // The last row of A is the fifth-order solution's weights (FSAL).
                    y_new = ys;
                }
            }
            let mut err = SVector::<f64, N>::zeros();
            for (kj, e) in k.iter().zip(E.iter()) {
                err += kj * (h_try * e);
            }
            let norm = error_norm(&err, y, &y_new, tol);
            // Eqs. (II.4.12)-(II.4.13): fac = 0.9, facmin = 0.2, facmax = 10 (1 right after a
            // rejection).
            let fac_max = if rejected_last { 1.0 } else { 10.0 };
            let fac = if norm.is_nan() {
                0.2
            } else if norm == 0.0 {
                fac_max
            } else {
                (0.9 * norm.powf(-0.2)).clamp(0.2, fac_max)
            };
            let h_next = h_try * fac;
            if norm <= 1.0 {
                self.stats.accepted += 1;
                *y = y_new;
                t = if last { t1 } else { t + h_try };
                k[0] = k[6];
                rejected_last = false;
                // The proposal after a shortened last step is at least the step planned.
                h = if last { h_next.max(h) } else { h_next };
            } else {
                self.stats.rejected += 1;
                rejected_last = true;
                h = h_next;
            }
        }
        self.next_step = h;
        Ok(())
    }
}

/// Eq. (II.4.11): the root-mean-square of the error scaled by the tolerance; NaN or infinity
/// when a value is not finite (the step is then rejected).
fn error_norm<const N: usize>(
    err: &SVector<f64, N>,
    y0: &SVector<f64, N>,
    y1: &SVector<f64, N>,
    tol: &Tolerance<N>,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let sc = tol.relative * y0[i].abs().max(y1[i].abs()).max(tol.floor[i]);
        let r = err[i] / sc;
        if !r.is_finite() || !y1[i].is_finite() {
            return f64::INFINITY;
        }
        sum += r * r;
    }
    (sum / N as f64).sqrt()
}

/// The starting step size of Hairer et al. §II.4 ("Starting Step Size", steps a-f), for order 5.
fn starting_step<const N: usize, Err>(
    t0: f64,
    y0: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    tol: &Tolerance<N>,
    eval: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, IntegrationError<Err>>,
) -> Result<f64, IntegrationError<Err>> {
    let norm = |v: &SVector<f64, N>| {
        let mut sum = 0.0;
        for i in 0..N {
            let sc = tol.relative * y0[i].abs().max(tol.floor[i]);
            sum += (v[i] / sc).powi(2);
        }
        (sum / N as f64).sqrt()
    };
    let (d0, d1) = (norm(y0), norm(f0));
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    let f1 = eval(t0 + h0, &(y0 + f0 * h0))?;
    let d2 = norm(&(f1 - f0)) / h0;
    let dmax = d1.max(d2);
    let h1 = if dmax <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / dmax).powf(0.2)
    };
    Ok((100.0 * h0).min(h1))
}
