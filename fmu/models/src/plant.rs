//! `AerialArmPlant`: the quadrotor + arm dynamics with the case study's measurement noise
//! (SPEC §1, §3, §5), wrapping [`aerial_arm_sim::Plant`] unchanged.

use std::sync::OnceLock;

use aerial_arm_fmi2::{Described, Slave, SlaveError, Values};
use aerial_arm_model::{ARM_DOF, Model, Params, Vector11};
use aerial_arm_modeldescription::Builder;
use aerial_arm_sim::{Plant as SimPlant, PlantConfig, PlantState};
use nalgebra::{SVector, Vector4};

use crate::fields::{Fields, physical};
use crate::{case_study_experiment, overview};

/// The variables of the Plant FMU.
pub struct Vars {
    physical: Fields<Params>,
    config: Fields<PlantConfig>,
    noise_enabled: u32,
    noise_seed: u32,
    thrust_limits_enabled: u32,
    rotor_thrust: Vec<u32>,
    joint_torque: Vec<u32>,
    p_b: Vec<u32>,
    phi_b: Vec<u32>,
    dphi_b: Vec<u32>,
    q: Vec<u32>,
    true_p_b: Vec<u32>,
    true_phi_b: Vec<u32>,
    true_q: Vec<u32>,
    true_v_b: Vec<u32>,
    true_dphi_b: Vec<u32>,
    true_dq: Vec<u32>,
    p_e: Vec<u32>,
    q_e: Vec<u32>,
    thrust_limited: u32,
}

struct Fmu {
    described: Described,
    vars: Vars,
}

/// Rotor forces and joint torques that hold the case study's initial configuration (the start
/// values of the inputs, so the plant hovers until a controller is connected) (N, N m).
fn hover_inputs(params: &Params, xi: &Vector11) -> ([f64; 4], [f64; 5]) {
    let model = Model::new(params.clone()).expect("default parameters are valid");
    let g = model
        .gravity_forces(xi)
        .expect("the initial state is valid");
    let t = aerial_arm_model::euler_rate_matrix(&xi.fixed_rows::<3>(3).into_owned());
    let world = t
        .transpose()
        .lu()
        .solve(&g.fixed_rows::<3>(3).into_owned())
        .expect("T(phi) is regular at a level attitude");
    let r = aerial_arm_model::rotation_zyx(&xi.fixed_rows::<3>(3).into_owned());
    let f = aerial_arm_model::RotorAllocation::from_params(params).rotor_forces(
        &aerial_arm_model::Wrench {
            thrust: g.fixed_rows::<3>(0).norm(),
            torque: r.transpose() * world,
        },
    );
    (f.into(), g.fixed_rows::<5>(6).into_owned().into())
}

fn xi_part<const N: usize>(x: &[f64; 11], from: usize) -> [f64; N] {
    std::array::from_fn(|k| x[from + k])
}

fn set_part<const N: usize>(x: &mut [f64; 11], from: usize, v: [f64; N]) {
    x[from..from + N].copy_from_slice(&v);
}

fn fmu() -> &'static Fmu {
    static FMU: OnceLock<Fmu> = OnceLock::new();
    FMU.get_or_init(|| {
        let mut b = Builder::new(
            "AerialArmPlant",
            "AerialArmPlant",
            "Quadrotor carrying a 5-DOF arm (Caccavale et al., IFAC 2014): exact rigid-body dynamics (CRBA/RNEA on an 11-joint chain), RK4 between communication points, the case study's seeded Gaussian measurement noise.",
        );
        case_study_experiment(&mut b);
        let defaults = PlantConfig::default();
        let (f0, tau0) = hover_inputs(&defaults.params, &Vector11::from(defaults.initial_xi));
        let rotor_thrust = b.inputs("rotor_thrust", "N", &f0, "Rotor force f_i of eq. (12); start: hover");
        let joint_torque =
            b.inputs("joint_torque", "N.m", &tau0, "Arm joint torque tau_i; start: holds q0");
        let mut phys = physical("");
        phys.declare(&mut b, &defaults.params);
        let mut config: Fields<PlantConfig> = Fields::default();
        config
            .array("initial_p_b", "m", "Initial vehicle position", |c: &PlantConfig| xi_part::<3>(&c.initial_xi, 0), |c, v| set_part(&mut c.initial_xi, 0, v))
            .array("initial_phi_b", "rad", "Initial ZYX angles (psi, theta, phi)", |c: &PlantConfig| xi_part::<3>(&c.initial_xi, 3), |c, v| set_part(&mut c.initial_xi, 3, v))
            .array("initial_q", "rad", "Initial joint positions", |c: &PlantConfig| xi_part::<5>(&c.initial_xi, 6), |c, v| set_part(&mut c.initial_xi, 6, v))
            .array("initial_v_b", "m/s", "Initial vehicle velocity", |c: &PlantConfig| xi_part::<3>(&c.initial_xi_dot, 0), |c, v| set_part(&mut c.initial_xi_dot, 0, v))
            .array("initial_dphi_b", "rad/s", "Initial Euler-angle rates", |c: &PlantConfig| xi_part::<3>(&c.initial_xi_dot, 3), |c, v| set_part(&mut c.initial_xi_dot, 3, v))
            .array("initial_dq", "rad/s", "Initial joint velocities", |c: &PlantConfig| xi_part::<5>(&c.initial_xi_dot, 6), |c, v| set_part(&mut c.initial_xi_dot, 6, v))
            .scalar("noise.position.mean", "m", "Mean of the position noise", |c| c.noise.position.mean, |c, v| c.noise.position.mean = v)
            .scalar("noise.position.std", "m", "Standard deviation of the position noise", |c| c.noise.position.std, |c, v| c.noise.position.std = v)
            .min(0.0)
            .scalar("noise.orientation.mean", "rad", "Mean of the Euler-angle noise", |c| c.noise.orientation.mean, |c, v| c.noise.orientation.mean = v)
            .scalar("noise.orientation.std", "rad", "Standard deviation of the Euler-angle noise", |c| c.noise.orientation.std, |c, v| c.noise.orientation.std = v)
            .min(0.0)
            .scalar("noise.rates.mean", "rad/s", "Mean of the Euler-rate noise", |c| c.noise.rates.mean, |c, v| c.noise.rates.mean = v)
            .scalar("noise.rates.std", "rad/s", "Standard deviation of the Euler-rate noise", |c| c.noise.rates.std, |c, v| c.noise.rates.std = v)
            .min(0.0)
            .scalar("noise.joints.mean", "rad", "Mean of the joint-position noise", |c| c.noise.joints.mean, |c, v| c.noise.joints.mean = v)
            .scalar("noise.joints.std", "rad", "Standard deviation of the joint-position noise", |c| c.noise.joints.std, |c, v| c.noise.joints.std = v)
            .min(0.0)
            .scalar("max_internal_step", "s", "Largest internal RK4 step; each communication step is split evenly", |c| c.max_internal_step, |c, v| c.max_internal_step = v)
            .min(1e-9)
            .scalar("drag_coefficient", "N.s/m", "Linear aerodynamic drag on the vehicle, F = -c (v - wind); 0: off", |c| c.drag_coefficient, |c, v| c.drag_coefficient = v)
            .min(0.0)
            .array("wind_velocity", "m/s", "Wind velocity, world frame", |c: &PlantConfig| c.wind_velocity, |c, v| c.wind_velocity = v)
            .scalar("thrust_min", "N", "Smallest rotor force when thrust limits are on", |c| c.thrust_min, |c, v| c.thrust_min = v)
            .scalar("thrust_max", "N", "Largest rotor force when thrust limits are on", |c| c.thrust_max, |c, v| c.thrust_max = v);
        config.declare(&mut b, &defaults);
        let noise_enabled = b.bool_parameter("noise_enabled", defaults.noise.enabled, "Adds the case study's measurement noise to the measured outputs");
        let noise_seed = b.int_parameter("noise_seed", defaults.noise.seed as i32, 0, i32::MAX, "Seed of the noise generator (PCG64); the same seed gives the same run");
        let thrust_limits_enabled = b.bool_parameter("thrust_limits_enabled", defaults.thrust_limits_enabled, "Clamps each rotor force to [thrust_min, thrust_max]");
        let vars = Vars {
            physical: phys,
            config,
            noise_enabled,
            noise_seed,
            thrust_limits_enabled,
            rotor_thrust,
            joint_torque,
            p_b: b.outputs("p_b", 3, "m", false, "Measured vehicle position"),
            phi_b: b.outputs("phi_b", 3, "rad", false, "Measured ZYX angles (psi, theta, phi)"),
            dphi_b: b.outputs("dphi_b", 3, "rad/s", false, "Measured Euler-angle rates"),
            q: b.outputs("q", 5, "rad", false, "Measured joint positions"),
            true_p_b: b.outputs("true_p_b", 3, "m", false, "True vehicle position (noise-free)"),
            true_phi_b: b.outputs("true_phi_b", 3, "rad", false, "True ZYX angles (noise-free)"),
            true_q: b.outputs("true_q", 5, "rad", false, "True joint positions (noise-free)"),
            true_v_b: b.outputs("true_v_b", 3, "m/s", false, "True vehicle velocity"),
            true_dphi_b: b.outputs("true_dphi_b", 3, "rad/s", false, "True Euler-angle rates"),
            true_dq: b.outputs("true_dq", 5, "rad/s", false, "True joint velocities"),
            p_e: b.outputs("p_e", 3, "m", false, "True end-effector position"),
            q_e: b.outputs("q_e", 4, "1", false, "True end-effector orientation, unit quaternion (w, x, y, z)"),
            thrust_limited: b.bool_output("thrust_limited", false, "A thrust limit clipped a rotor force during the last step"),
        };
        Fmu {
            described: Described::new(b.finish()),
            vars,
        }
    })
}

/// The documentation's overview paragraph.
pub fn overview_html() -> String {
    overview(
        "Integrates M(xi) xi'' + C xi' + g + d = u (eqs. 10-12) between communication points with RK4 (max_internal_step), rotor forces and joint torques held. Measured outputs carry the case study's Gaussian noise (seeded; switch noise_enabled); true_* outputs are noise-free. The noise generator's state is part of the FMU state.",
    )
}

/// The plant configuration that the parameter values describe.
pub(crate) fn config_from(values: &Values) -> PlantConfig {
    let v = &fmu().vars;
    let mut cfg = PlantConfig::default();
    v.physical.read(values, &mut cfg.params);
    v.config.read(values, &mut cfg);
    cfg.noise.enabled = values.boolean(v.noise_enabled);
    cfg.noise.seed = values.integer(v.noise_seed) as u64;
    cfg.thrust_limits_enabled = values.boolean(v.thrust_limits_enabled);
    cfg
}

/// The Plant FMU.
pub struct Plant {
    plant: SimPlant,
}

impl Slave for Plant {
    fn described() -> &'static Described {
        &fmu().described
    }

    fn build(values: &Values, _start_time: f64) -> Result<Self, SlaveError> {
        let plant =
            SimPlant::new(config_from(values)).map_err(|e| SlaveError::error(e.to_string()))?;
        Ok(Plant { plant })
    }

    fn calculate(&mut self, values: &mut Values, _time: f64) -> Result<(), SlaveError> {
        let v = &fmu().vars;
        let m = self.plant.measurement();
        values.set_reals(&v.p_b, m.p_b.as_slice());
        values.set_reals(&v.phi_b, m.phi_b.as_slice());
        values.set_reals(&v.dphi_b, m.dphi_b.as_slice());
        values.set_reals(&v.q, m.q.as_slice());
        let x = self.plant.state();
        values.set_reals(&v.true_p_b, &x.xi.as_slice()[0..3]);
        values.set_reals(&v.true_phi_b, &x.xi.as_slice()[3..6]);
        values.set_reals(&v.true_q, &x.xi.as_slice()[6..11]);
        values.set_reals(&v.true_v_b, &x.xi_dot.as_slice()[0..3]);
        values.set_reals(&v.true_dphi_b, &x.xi_dot.as_slice()[3..6]);
        values.set_reals(&v.true_dq, &x.xi_dot.as_slice()[6..11]);
        let pose = self.plant.end_effector_pose();
        let q = pose.quaternion();
        values.set_reals(&v.p_e, pose.translation.as_slice());
        values.set_reals(&v.q_e, &[q.w, q.i, q.j, q.k]);
        values.boolean[v.thrust_limited as usize] = self.plant.limited();
        Ok(())
    }

    fn do_step(&mut self, values: &mut Values, _time: f64, h: f64) -> Result<(), SlaveError> {
        let v = &fmu().vars;
        let f = Vector4::from(values.reals::<4>(&v.rotor_thrust));
        let tau = SVector::<f64, ARM_DOF>::from(values.reals::<5>(&v.joint_torque));
        self.plant
            .step(&f, &tau, h)
            .map_err(|e| SlaveError::error(format!("the plant cannot advance: {e}")))
    }

    fn save(&self) -> Vec<u8> {
        serde_json::to_vec(&self.plant.save()).expect("a plant state always serialises")
    }

    fn restore(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        let s: PlantState = serde_json::from_slice(state)
            .map_err(|e| SlaveError::error(format!("plant state does not parse: {e}")))?;
        self.plant
            .restore(&s)
            .map_err(|e| SlaveError::error(format!("plant state rejected: {e}")))
    }
}
