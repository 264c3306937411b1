//! Time integration of eq. (10) with the input held over the step.

use nalgebra::SVector;

use crate::error::ModelError;
use crate::model::{Model, Vector11};

/// Mechanical state `(xi, xi')`: coordinates (m, rad) and their rates (m/s, rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Generalised coordinates `xi = [p_b, phi_b, q]` (m, rad).
    pub xi: Vector11,
    /// Generalised velocities `xi'` (m/s, rad/s).
    pub xi_dot: Vector11,
}

impl State {
    /// The state at rest at `xi`.
    pub fn at_rest(xi: Vector11) -> Self {
        State {
            xi,
            xi_dot: Vector11::zeros(),
        }
    }
}

impl Model {
    /// Time derivative of the state, `(xi', xi'')`, under generalised input `u` and disturbance
    /// `d` (N, N m): eq. (10).
    pub fn state_derivative(
        &self,
        x: &State,
        u: &Vector11,
        d: &Vector11,
    ) -> Result<State, ModelError> {
        let xi_ddot = self.forward_dynamics(&x.xi, &x.xi_dot, u, d)?;
        Ok(State {
            xi: x.xi_dot,
            xi_dot: xi_ddot,
        })
    }

    /// One classical fourth-order Runge-Kutta step of length `dt` (s) with `u` and `d` held
    /// constant over the step (zero-order hold, as a sampled controller applies them).
    pub fn rk4_step(
        &self,
        x: &State,
        u: &Vector11,
        d: &Vector11,
        dt: f64,
    ) -> Result<State, ModelError> {
        self.rk4_step_with(x, dt, |_| Ok((*u, *d)))
    }

    /// One classical RK4 step of length `dt` (s) where the generalised input and disturbance
    /// `(u, d)` (N, N m) are functions of the state: e.g. rotor thrust held constant in the body
    /// frame turns with the vehicle through the input map (11).
    pub fn rk4_step_with<F>(&self, x: &State, dt: f64, forces: F) -> Result<State, ModelError>
    where
        F: Fn(&State) -> Result<(Vector11, Vector11), ModelError>,
    {
        let f = |s: &State| -> Result<State, ModelError> {
            let (u, d) = forces(s)?;
            self.state_derivative(s, &u, &d)
        };
        let add = |a: &State, k: &State, h: f64| State {
            xi: a.xi + k.xi * h,
            xi_dot: a.xi_dot + k.xi_dot * h,
        };
        let k1 = f(x)?;
        let k2 = f(&add(x, &k1, dt / 2.0))?;
        let k3 = f(&add(x, &k2, dt / 2.0))?;
        let k4 = f(&add(x, &k3, dt))?;
        Ok(State {
            xi: x.xi + (k1.xi + (k2.xi + k3.xi) * 2.0 + k4.xi) * (dt / 6.0),
            xi_dot: x.xi_dot + (k1.xi_dot + (k2.xi_dot + k3.xi_dot) * 2.0 + k4.xi_dot) * (dt / 6.0),
        })
    }
}

/// One classical fourth-order Runge-Kutta step of length `h` (s) of `y' = f(t, y)` from `(t, y)`
/// (Hairer, Norsett, Wanner, "Solving ODEs I", Table II.1.2, left): the fixed-step integrator
/// for maps that must be smooth in the state (finite-difference linearisation).
pub fn rk4<const N: usize, E>(
    t: f64,
    y: &SVector<f64, N>,
    h: f64,
    mut f: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
) -> Result<SVector<f64, N>, E> {
    let k1 = f(t, y)?;
    let k2 = f(t + h / 2.0, &(y + k1 * (h / 2.0)))?;
    let k3 = f(t + h / 2.0, &(y + k2 * (h / 2.0)))?;
    let k4 = f(t + h, &(y + k3 * h))?;
    Ok(y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0))
}
