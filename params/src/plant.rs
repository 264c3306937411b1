//! The parameters of `AerialArmPlant` (SPEC §1, §3, §5): the physical parameters, the initial
//! state, the measurement noise, drag, wind and thrust limits, over [`PlantConfig`].

use aerial_arm_sim::PlantConfig;

use crate::physical::physical;
use crate::table::{Parameters, Table};

fn xi_part<const N: usize>(x: &[f64; 11], from: usize) -> [f64; N] {
    std::array::from_fn(|k| x[from + k])
}

fn set_part<const N: usize>(x: &mut [f64; 11], from: usize, v: [f64; N]) {
    x[from..from + N].copy_from_slice(&v);
}

/// The parameters of the Plant FMU, in declaration order, with the case study's start values.
pub fn parameters() -> Parameters<PlantConfig> {
    let mut f: Table<PlantConfig> = Table::default();
    f.embed(physical(""), |c: &PlantConfig| &c.params, |c| &mut c.params);
    f.array(
        "initial_p_b",
        "m",
        "Initial vehicle position",
        |c: &PlantConfig| xi_part::<3>(&c.initial_xi, 0),
        |c, v| set_part(&mut c.initial_xi, 0, v),
    )
    .array(
        "initial_phi_b",
        "rad",
        "Initial ZYX angles (psi, theta, phi)",
        |c: &PlantConfig| xi_part::<3>(&c.initial_xi, 3),
        |c, v| set_part(&mut c.initial_xi, 3, v),
    )
    .array(
        "initial_q",
        "rad",
        "Initial joint positions",
        |c: &PlantConfig| xi_part::<5>(&c.initial_xi, 6),
        |c, v| set_part(&mut c.initial_xi, 6, v),
    )
    .array(
        "initial_v_b",
        "m/s",
        "Initial vehicle velocity",
        |c: &PlantConfig| xi_part::<3>(&c.initial_xi_dot, 0),
        |c, v| set_part(&mut c.initial_xi_dot, 0, v),
    )
    .array(
        "initial_dphi_b",
        "rad/s",
        "Initial Euler-angle rates",
        |c: &PlantConfig| xi_part::<3>(&c.initial_xi_dot, 3),
        |c, v| set_part(&mut c.initial_xi_dot, 3, v),
    )
    .array(
        "initial_dq",
        "rad/s",
        "Initial joint velocities",
        |c: &PlantConfig| xi_part::<5>(&c.initial_xi_dot, 6),
        |c, v| set_part(&mut c.initial_xi_dot, 6, v),
    )
    .scalar(
        "noise.position.mean",
        "m",
        "Mean of the position noise",
        |c| c.noise.position.mean,
        |c, v| c.noise.position.mean = v,
    )
    .scalar(
        "noise.position.std",
        "m",
        "Standard deviation of the position noise",
        |c| c.noise.position.std,
        |c, v| c.noise.position.std = v,
    )
    .min(0.0)
    .scalar(
        "noise.orientation.mean",
        "rad",
        "Mean of the Euler-angle noise",
        |c| c.noise.orientation.mean,
        |c, v| c.noise.orientation.mean = v,
    )
    .scalar(
        "noise.orientation.std",
        "rad",
        "Standard deviation of the Euler-angle noise",
        |c| c.noise.orientation.std,
        |c, v| c.noise.orientation.std = v,
    )
    .min(0.0)
    .scalar(
        "noise.rates.mean",
        "rad/s",
        "Mean of the Euler-rate noise",
        |c| c.noise.rates.mean,
        |c, v| c.noise.rates.mean = v,
    )
    .scalar(
        "noise.rates.std",
        "rad/s",
        "Standard deviation of the Euler-rate noise",
        |c| c.noise.rates.std,
        |c, v| c.noise.rates.std = v,
    )
    .min(0.0)
    .scalar(
        "noise.joints.mean",
        "rad",
        "Mean of the joint-position noise",
        |c| c.noise.joints.mean,
        |c, v| c.noise.joints.mean = v,
    )
    .scalar(
        "noise.joints.std",
        "rad",
        "Standard deviation of the joint-position noise",
        |c| c.noise.joints.std,
        |c, v| c.noise.joints.std = v,
    )
    .min(0.0)
    .scalar(
        "max_internal_step",
        "s",
        "Largest internal RK4 step; each communication step is split evenly",
        |c| c.max_internal_step,
        |c, v| c.max_internal_step = v,
    )
    .min(1e-9)
    .scalar(
        "drag_coefficient",
        "N.s/m",
        "Linear aerodynamic drag on the vehicle, F = -c (v - wind); 0: off",
        |c| c.drag_coefficient,
        |c, v| c.drag_coefficient = v,
    )
    .min(0.0)
    .array(
        "wind_velocity",
        "m/s",
        "Wind velocity, world frame",
        |c: &PlantConfig| c.wind_velocity,
        |c, v| c.wind_velocity = v,
    )
    .scalar(
        "thrust_min",
        "N",
        "Smallest rotor force when thrust limits are on",
        |c| c.thrust_min,
        |c, v| c.thrust_min = v,
    )
    .scalar(
        "thrust_max",
        "N",
        "Largest rotor force when thrust limits are on",
        |c| c.thrust_max,
        |c, v| c.thrust_max = v,
    );
    f.boolean(
        "noise_enabled",
        "Adds the case study's measurement noise to the measured outputs",
        |c| c.noise.enabled,
        |c, v| c.noise.enabled = v,
    )
    .integer(
        "noise_seed",
        (0, i32::MAX),
        "Seed of the noise generator (PCG64); the same seed gives the same run",
        |c| c.noise.seed as i32,
        |c, v| c.noise.seed = v as u64,
    )
    .boolean(
        "thrust_limits_enabled",
        "Clamps each rotor force to [thrust_min, thrust_max]",
        |c| c.thrust_limits_enabled,
        |c, v| c.thrust_limits_enabled = v,
    );
    Parameters {
        model: "AerialArmPlant",
        table: f,
        defaults: PlantConfig::default(),
    }
}
