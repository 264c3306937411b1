//! The map `F` that advances the closed loop by one controller period (module docs of
//! [`super`], "The map"), on the state vector of a [`Layout`](super::layout::Layout).

use nalgebra::DVector;

use aerial_arm_control::{Controller, ControllerConfig, Measurement, Output, Reference};
use aerial_arm_model::Vector11;
use aerial_arm_sim::{Plant, PlantConfig, PlantState};

use super::equilibrium::hover_snapshot;
use super::layout::{Part, Snapshot};

/// The one-controller-period map of the closed loop.
pub(super) struct OnePeriodMap {
    /// The controller (its state is restored from the snapshot at every application).
    controller: Controller,
    /// The plant, noise off.
    plant: Plant,
    /// The plant state the snapshot's `xi`, `xi'` are written into.
    template: PlantState,
    /// The snapshot the parts that are not linearised are taken from.
    base: Snapshot,
    /// The linearised parts, in the order of the state vector.
    parts: Vec<Part>,
    /// The reference, held.
    reference: Reference,
    /// The controller period `h` (s).
    period: f64,
}

impl OnePeriodMap {
    /// The map of the loop with `cfg` about hover at `plant.initial_xi`, at rest, noise off,
    /// with the reference held: the controller primed at hover with the CLIK at its
    /// equilibrium ([`hover_snapshot`]); `parts` are linearised.
    pub(super) fn at_hover(
        cfg: &ControllerConfig,
        plant: &PlantConfig,
        reference: &Reference,
        parts: Vec<Part>,
    ) -> Result<Self, String> {
        let mut plant_cfg = plant.clone();
        plant_cfg.noise.enabled = false;
        // A fixed-step integrator (RK4, 2 ms): the one-period map must be smooth in the state
        // for central differences, which step-size control is not (its step choice jumps).
        plant_cfg.fixed_step = 2e-3;
        plant_cfg.initial_xi_dot = [0.0; 11];
        let plant = Plant::new(plant_cfg).map_err(|e| format!("plant: {e}"))?;
        let template = plant.save();
        let mut controller =
            Controller::new(cfg.clone()).map_err(|e| format!("controller configuration: {e}"))?;
        let xi0 = Vector11::from(plant.config().initial_xi);
        let base = hover_snapshot(&mut controller, xi0, reference)?;
        Ok(OnePeriodMap {
            controller,
            plant,
            template,
            base,
            parts,
            reference: *reference,
            period: cfg.period,
        })
    }

    /// The state vector at hover.
    pub(super) fn hover(&self) -> Result<DVector<f64>, String> {
        self.pack(&self.base)
    }

    /// The state vector of a snapshot.
    fn pack(&self, s: &Snapshot) -> Result<DVector<f64>, String> {
        let mut v = Vec::new();
        for p in &self.parts {
            p.read(s, &mut v)?;
        }
        Ok(DVector::from_vec(v))
    }

    /// The snapshot of a state vector (the base with the linearised parts overwritten).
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
    pub(super) fn apply_with_output(
        &mut self,
        x: &DVector<f64>,
    ) -> Result<(DVector<f64>, Output), String> {
        let s = self.unpack(x);
        if !self.controller.restore(&s.c) {
            return Err("the controller rejected a perturbed state (non-finite)".into());
        }
        let mut ps = self.template.clone();
        ps.set_euler(&s.xi, &s.xi_dot)
            .map_err(|e| format!("plant: {e}"))?;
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

    /// `F(x)`.
    pub(super) fn apply(&mut self, x: &DVector<f64>) -> Result<DVector<f64>, String> {
        self.apply_with_output(x).map(|(v, _)| v)
    }
}
