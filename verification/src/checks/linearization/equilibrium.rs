//! The point the loop is linearised about: the reference (the end-effector pose at the plant's
//! initial configuration, held), the primed hover state with the CLIK at its equilibrium, and
//! the loop's equilibrium near hover by Newton's method (module docs of [`super`], "The
//! numbers").

use nalgebra::{DMatrix, DVector, SVD};

use aerial_arm_control::{Controller, Measurement, Reference};
use aerial_arm_model::{
    Model, ModelError, Params, Vector11, xi_from_zeta_sigma, zeta_sigma_from_xi,
};
use aerial_arm_sim::PlantConfig;

use super::LinearizationOptions;
use super::jacobian::jacobian;
use super::layout::Snapshot;
use super::map::OnePeriodMap;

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

/// The hover state at `xi0` (at rest): the controller started there, one period to prime the
/// reference filters, then the CLIK at its equilibrium (`zeta_r` the initial `zeta`,
/// `zeta_r' = 0`, last `zeta_r'' = 0`, posture `zeta0`).
pub(super) fn hover_snapshot(
    controller: &mut Controller,
    xi0: Vector11,
    reference: &Reference,
) -> Result<Snapshot, String> {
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
    let zeta0: [f64; 9] = zeta_sigma_from_xi(&xi0).0.into();
    c.zeta = zeta0;
    c.zeta_dot = [0.0; 9];
    c.last_zeta_ddot = [0.0; 9];
    c.posture = zeta0;
    Ok(Snapshot {
        xi: xi0,
        xi_dot: zero,
        c,
    })
}

/// The loop's equilibrium near hover and the Jacobian there.
pub(super) struct Equilibrium {
    /// `x*`.
    pub(super) x: DVector<f64>,
    /// `dF/dx` at `x*`.
    pub(super) jacobian: DMatrix<f64>,
    /// Newton iterations from hover.
    pub(super) iterations: usize,
}

/// The loop's equilibrium near hover: nominal hover itself when the controller's model is the
/// plant's; otherwise the loop settles at an offset (a sag under a thrust deficit, joint offsets
/// under a gravity-torque error). Newton on `F(x) - x = 0` from `x_hover`, with minimum-norm
/// steps (SVD) so that the structural equilibrium directions (singular `J - I`) do not stall
/// it; stops at `||F(x) - x||_inf <= equilibrium_tolerance` or after `newton_iterations`.
pub(super) fn find_equilibrium(
    map: &mut OnePeriodMap,
    x_hover: &DVector<f64>,
    options: &LinearizationOptions,
) -> Result<Equilibrium, String> {
    let n = x_hover.len();
    let inf = |v: &DVector<f64>| v.amax();
    let mut x_star = x_hover.clone();
    let mut newton_iterations = 0;
    let mut jac = jacobian(map, &x_star, options.fd_step)?;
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
        jac = jacobian(map, &x_star, options.fd_step)?;
    }
    Ok(Equilibrium {
        x: x_star,
        jacobian: jac,
        iterations: newton_iterations,
    })
}

/// The five largest offsets `x*_i - x_hover_i` above 1e-12, with their labels, largest first.
pub(super) fn largest_offsets(
    x_star: &DVector<f64>,
    x_hover: &DVector<f64>,
    labels: &[String],
) -> Vec<(String, f64)> {
    let mut offsets: Vec<(String, f64)> = (0..x_star.len())
        .map(|i| (labels[i].clone(), x_star[i] - x_hover[i]))
        .filter(|(_, d)| d.abs() > 1e-12)
        .collect();
    offsets.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    offsets.truncate(5);
    offsets
}

/// `||r||_inf` and the label of the first coordinate that attains it.
pub(super) fn largest_residual(r: &DVector<f64>, labels: &[String]) -> (f64, String) {
    let (imax, rmax) = r.iter().enumerate().fold((0, 0.0f64), |(bi, bv), (i, v)| {
        if v.abs() > bv { (i, v.abs()) } else { (bi, bv) }
    });
    (rmax, labels[imax].clone())
}

/// Configurations along the reference to linearise about (docs/SPEC.md §4.3, "several points along the
/// reference"): the CLIK of `cfg` run on its own (level tilt, the controller's model) along the
/// case-study reference `trajectory` from the plant's initial configuration, and its `zeta_r` at
/// each time of `times` (s) turned into a hover configuration (the vehicle level: roll and
/// pitch 0). Each is the configuration the top layer commands at that point of the path.
pub fn points_along_reference(
    cfg: &aerial_arm_control::ControllerConfig,
    plant: &PlantConfig,
    trajectory: &aerial_arm_control::CaseStudyParams,
    times: &[f64],
) -> Result<Vec<(f64, [f64; 11])>, String> {
    use aerial_arm_control::{CaseStudy, Clik, Sigma, TiltInput};
    let model = Model::new(cfg.params.clone()).map_err(|e| e.to_string())?;
    let traj = CaseStudy::new(trajectory.clone()).ok_or("invalid trajectory parameters")?;
    let (zeta0, _) = zeta_sigma_from_xi(&Vector11::from(plant.initial_xi));
    let mut clik = Clik::new(model, cfg.clik_gains(), zeta0);
    let h = cfg.period;
    let mut out = Vec::with_capacity(times.len());
    let mut t = 0.0;
    for &target in times {
        while t + 0.5 * h < target {
            let o = clik
                .evaluate(&traj.at(t), &TiltInput::default())
                .map_err(|e| format!("CLIK along the reference at t = {t} s: {e}"))?;
            clik.advance(&o.zeta_ddot, h);
            t += h;
        }
        let (zeta, _) = clik.state();
        out.push((t, xi_from_zeta_sigma(&zeta, &Sigma::zeros()).into()));
    }
    Ok(out)
}

/// The points along the reference ([`points_along_reference`]) of the runs of one campaign,
/// computed once per distinct input: they depend on the controller's configuration, the
/// plant's initial configuration, the reference and the times, none of which a campaign
/// perturbs (its runs perturb the plant's masses and inertias), so its runs share them. Keyed
/// by those inputs exactly (their JSON), so a run with other inputs gets its own.
#[derive(Debug, Default)]
pub struct PointsCache {
    entries: std::sync::Mutex<Vec<(String, Points)>>,
}

/// The result of [`points_along_reference`].
type Points = Result<Vec<(f64, [f64; 11])>, String>;

impl PointsCache {
    /// [`points_along_reference`] of these inputs, computed the first time they are asked for.
    pub fn points(
        &self,
        cfg: &aerial_arm_control::ControllerConfig,
        plant: &PlantConfig,
        trajectory: &aerial_arm_control::CaseStudyParams,
        times: &[f64],
    ) -> Points {
        let Ok(key) = serde_json::to_string(&(cfg, plant.initial_xi, trajectory, times)) else {
            return points_along_reference(cfg, plant, trajectory, times);
        };
        let lock = || self.entries.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, p)) = lock().iter().find(|(k, _)| *k == key) {
            return p.clone();
        }
        // Computed outside the lock: two threads asking at once both compute it, which costs
        // time, not correctness.
        let p = points_along_reference(cfg, plant, trajectory, times);
        lock().push((key, p.clone()));
        p
    }

    /// How many distinct inputs it holds.
    pub fn len(&self) -> usize {
        self.entries.lock().map_or(0, |e| e.len())
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
