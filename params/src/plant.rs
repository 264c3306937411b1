//! The parameters of `AerialArmPlant` (docs/SPEC.md §1, §3, §5): the physical parameters, the initial
//! state, the measurement noise and its sensor grid, the integrator, drag, wind, thrust and
//! joint torque limits, the rotor lag and the payload, over [`PlantConfig`].

use aerial_arm_sim::PlantConfig;

use crate::field;
use crate::physical::{inertia, physical};
use crate::table::{Parameters, Table};

/// The parameters of the Plant FMU, in declaration order, with the case study's start values.
pub fn parameters() -> Parameters<PlantConfig> {
    let mut f: Table<PlantConfig> = Table::default();
    f.embed(physical(""), |c: &PlantConfig| &c.params, |c| &mut c.params)
        .part_field(
            "initial_p_b",
            "m",
            "Initial vehicle position",
            field!(initial_xi),
            0..3,
        )
        .part_field(
            "initial_phi_b",
            "rad",
            "Initial ZYX angles (psi, theta, phi)",
            field!(initial_xi),
            3..6,
        )
        .part_field(
            "initial_q",
            "rad",
            "Initial joint positions",
            field!(initial_xi),
            6..11,
        )
        .part_field(
            "initial_v_b",
            "m/s",
            "Initial vehicle velocity",
            field!(initial_xi_dot),
            0..3,
        )
        .part_field(
            "initial_dphi_b",
            "rad/s",
            "Initial Euler-angle rates",
            field!(initial_xi_dot),
            3..6,
        )
        .part_field(
            "initial_dq",
            "rad/s",
            "Initial joint velocities",
            field!(initial_xi_dot),
            6..11,
        )
        .scalar_field(
            "noise.position.mean",
            "m",
            "Mean of the position noise",
            field!(noise.position.mean),
        )
        .scalar_field(
            "noise.position.std",
            "m",
            "Standard deviation of the position noise",
            field!(noise.position.std),
        )
        .min(0.0)
        .scalar_field(
            "noise.orientation.mean",
            "rad",
            "Mean of the Euler-angle noise",
            field!(noise.orientation.mean),
        )
        .scalar_field(
            "noise.orientation.std",
            "rad",
            "Standard deviation of the Euler-angle noise",
            field!(noise.orientation.std),
        )
        .min(0.0)
        .scalar_field(
            "noise.rates.mean",
            "rad/s",
            "Mean of the Euler-rate noise",
            field!(noise.rates.mean),
        )
        .scalar_field(
            "noise.rates.std",
            "rad/s",
            "Standard deviation of the Euler-rate noise",
            field!(noise.rates.std),
        )
        .min(0.0)
        .scalar_field(
            "noise.joints.mean",
            "rad",
            "Mean of the joint-position noise",
            field!(noise.joints.mean),
        )
        .scalar_field(
            "noise.joints.std",
            "rad",
            "Standard deviation of the joint-position noise",
            field!(noise.joints.std),
        )
        .min(0.0)
        .scalar_field(
            "default_tolerance",
            "1",
            "Relative tolerance of the error-controlled integrator (Dormand-Prince 5(4)) when fmi2SetupExperiment gives none; absolute floor: this times one unit of each state component",
            field!(tolerance),
        )
        .min(1e-15)
        .scalar_field(
            "max_internal_step",
            "s",
            "Largest internal step of the integrator",
            field!(max_internal_step),
        )
        .min(1e-9)
        .scalar_field(
            "sensor_period",
            "s",
            "Sampling period of the sensors: measurements and their noise are drawn at k sensor_period and held in between, whatever the master's step",
            field!(sensor_period),
        )
        .min(1e-9)
        .scalar_field(
            "drag_coefficient",
            "N.s/m",
            "Linear aerodynamic drag on the vehicle, F = -c (v - wind); 0: off",
            field!(drag_coefficient),
        )
        .min(0.0)
        .array_field(
            "wind_velocity",
            "m/s",
            "Wind velocity, world frame",
            field!(wind_velocity),
        )
        .scalar_field(
            "thrust_min",
            "N",
            "Smallest rotor force when thrust limits are on",
            field!(thrust_min),
        )
        .scalar_field(
            "thrust_max",
            "N",
            "Largest rotor force when thrust limits are on",
            field!(thrust_max),
        )
        .scalar_field(
            "joint_torque_max",
            "N.m",
            "Largest joint torque magnitude when joint torque limits are on",
            field!(joint_torque_max),
        )
        .min(0.0)
        .scalar_field(
            "rotor_time_constant",
            "s",
            "Time constant of a first-order lag from commanded to produced rotor force; 0: no lag",
            field!(rotor_time_constant),
        )
        .min(0.0)
        .scalar_field(
            "payload_mass",
            "kg",
            "Mass of the payload the end effector picks up (0: none); the controller is not told",
            field!(payload.mass),
        )
        .min(0.0)
        .array_field(
            "payload_com",
            "m",
            "Payload centre of mass in the end-effector frame",
            field!(payload.com),
        )
        .scalar_field(
            "payload_pick_time",
            "s",
            "When the end effector picks the payload up (negative: never); it attaches moving with the end effector",
            field!(payload.pick_time),
        )
        .scalar_field(
            "payload_release_time",
            "s",
            "When the payload is released (negative: never)",
            field!(payload.release_time),
        );
    f.embed(
        inertia(
            "payload_inertia",
            "Payload inertia about its centre of mass, end-effector axes",
        ),
        |c: &PlantConfig| &c.payload.inertia,
        |c| &mut c.payload.inertia,
    );
    f.boolean_field(
        "noise_enabled",
        "Adds the case study's measurement noise to the measured outputs",
        field!(noise.enabled),
    )
    .integer(
        "noise_seed",
        (0, i32::MAX),
        "Seed of the noise generator (PCG64); the same seed gives the same run",
        |c| c.noise.seed as i32,
        |c, v| c.noise.seed = v as u64,
    )
    .boolean_field(
        "thrust_limits_enabled",
        "Clamps each rotor force to [thrust_min, thrust_max]",
        field!(thrust_limits_enabled),
    )
    .boolean_field(
        "joint_torque_limits_enabled",
        "Clamps each joint torque to [-joint_torque_max, joint_torque_max]",
        field!(joint_torque_limits_enabled),
    );
    Parameters {
        model: "AerialArmPlant",
        table: f,
        defaults: PlantConfig::default(),
    }
}
