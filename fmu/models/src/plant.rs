//! `AerialArmPlant`: the quadrotor + arm dynamics with the case study's measurement noise
//! (docs/SPEC.md §1, §3, §5), wrapping [`aerial_arm_sim::Plant`] unchanged.

use aerial_arm_control::{Command, Measurement};
use aerial_arm_fmi2::{Described, Slave, SlaveError, Values};
use aerial_arm_model::{Model as Dynamics, Params, Pose, State, Vector11};
use aerial_arm_params::{Table, field};
use aerial_arm_sim::{Plant as SimPlant, PlantConfig, PlantState};

use crate::bound::{Bound, Declaring};
use crate::signals::{array, part, wxyz};
use crate::{Model, once, signals};

/// The variables of the Plant FMU.
struct Vars {
    inputs: Bound<Command>,
    params: Bound<PlantConfig>,
    outputs: Bound<Observed>,
}

/// What the plant's outputs are computed from at a communication point.
struct Observed {
    /// The measurement (noisy when noise is on).
    measurement: Measurement,
    /// The true state `xi`, `xi'` (m, rad; m/s, rad/s).
    state: State,
    /// The true end-effector pose (m).
    pose: Pose,
    /// Whether a thrust or torque limit clipped a command during the last step.
    limited: bool,
    /// True and measured body rates `omega_b` (rad/s).
    omega_b: [f64; 3],
    measured_omega_b: [f64; 3],
    /// Whether the payload is held.
    payload_held: bool,
}

/// Rotor forces and joint torques that hold the case study's initial configuration (the start
/// values of the inputs, so the plant hovers until a controller is connected) (N, N m).
fn hover_inputs(params: &Params, xi: &Vector11) -> Command {
    let model = Dynamics::new(params.clone()).expect("default parameters are valid");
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
    Command {
        rotor_thrust: f,
        joint_torque: g.fixed_rows::<5>(6).into_owned(),
    }
}

/// The inputs: the actuator commands.
fn inputs() -> Table<Command> {
    let mut f: Table<Command> = Table::default();
    f.array_field(
        "rotor_thrust",
        "N",
        "Rotor force f_i of eq. (12); start: hover",
        field!(rotor_thrust),
    )
    .array_field(
        "joint_torque",
        "N.m",
        "Arm joint torque tau_i; start: holds q0",
        field!(joint_torque),
    );
    f
}

/// The outputs: the measurement, the true state, the end-effector pose, the thrust limit.
fn outputs() -> Table<Observed> {
    let mut f: Table<Observed> = Table::default();
    f.embed(
        signals::measurement(),
        |o: &Observed| &o.measurement,
        |o| &mut o.measurement,
    )
    .array_out("true_p_b", "m", "True vehicle position (noise-free)", |o| {
        part::<3>(o.state.xi.as_slice(), 0)
    })
    .array_out("true_phi_b", "rad", "True ZYX angles (noise-free)", |o| {
        part::<3>(o.state.xi.as_slice(), 3)
    })
    .array_out("true_q", "rad", "True joint positions (noise-free)", |o| {
        part::<5>(o.state.xi.as_slice(), 6)
    })
    .array_out("true_v_b", "m/s", "True vehicle velocity", |o| {
        part::<3>(o.state.xi_dot.as_slice(), 0)
    })
    .array_out("true_dphi_b", "rad/s", "True Euler-angle rates", |o| {
        part::<3>(o.state.xi_dot.as_slice(), 3)
    })
    .array_out("true_dq", "rad/s", "True joint velocities", |o| {
        part::<5>(o.state.xi_dot.as_slice(), 6)
    })
    .array_out("p_e", "m", "True end-effector position", |o| {
        array(&o.pose.translation)
    })
    .array_out(
        "q_e",
        "1",
        "True end-effector orientation, unit quaternion (w, x, y, z)",
        |o| wxyz(&o.pose.quaternion()),
    )
    .array_out(
        "omega_b",
        "rad/s",
        "Measured body angular velocity (body axes; defined at every attitude, unlike dphi_b)",
        |o| o.measured_omega_b,
    )
    .array_out(
        "true_omega_b",
        "rad/s",
        "True body angular velocity (body axes, noise-free)",
        |o| o.omega_b,
    )
    .boolean_out(
        "thrust_limited",
        "A thrust or joint torque limit clipped a command during the last step",
        |o| o.limited,
    )
    .boolean_out("payload_held", "The end effector holds the payload", |o| {
        o.payload_held
    });
    f
}

fn declare() -> Model<Vars> {
    let mut d = Declaring::new(
        "AerialArmPlant",
        "Quadrotor carrying a 5-DOF arm (Caccavale et al., IFAC 2014): exact rigid-body dynamics of a floating base (unit-quaternion attitude: any attitude, CRBA/RNEA), an error-controlled Dormand-Prince 5(4) integrator honouring the master's tolerance, the case study's seeded Gaussian measurement noise on a sensor grid, an optional payload.",
    );
    let params = aerial_arm_params::plant();
    let c = &params.defaults;
    let hover = hover_inputs(&c.params, &Vector11::from(c.initial_xi));
    let vars = Vars {
        inputs: d.inputs(inputs(), hover),
        params: d.parameters(params),
        outputs: d.outputs(outputs(), false),
    };
    d.finish(vars)
}

once!(Vars, declare);

/// The documentation's overview paragraph (HTML).
pub const OVERVIEW: &str = "Integrates the vehicle and arm as a floating base (unit-quaternion attitude, body twist; the same bodies as the controller's model M(xi) xi'' + C xi' + g = u, eqs. 10-12) with an error-controlled Dormand-Prince 5(4) integrator at the relative tolerance of fmi2SetupExperiment (default_tolerance when none is given), rotor forces and joint torques held over each step. Any attitude is simulated: phi_b is the ZYX decomposition of the attitude; near pitch +-90 deg the Euler rates dphi_b are undefined, are returned finite (cos(theta) held at 1e-3) with fmi2Warning and a message, and omega_b gives the body rates. Measured outputs carry the case study's Gaussian noise (seeded; switch noise_enabled), drawn on the sensor grid (sensor_period) and held in between; true_* outputs are noise-free. A payload (payload_*) is picked up and released at the given times; the controller is not told. A step that cannot be taken (a tolerance that cannot be met, a state blowing up, dynamics so fast that the step would need more than one internal step per microsecond of it, at least 1000, a step spanning more than 100000 sensor instants) is fmi2Error with the time and the reason, and the state is left as before the step. The noise generators, the rotor lag and the integrator's step size are part of the FMU state.";

/// The Plant FMU.
pub struct Plant {
    plant: SimPlant,
    /// The warning about the outputs [`Slave::calculate`] just computed, if any.
    warning: Option<String>,
}

impl Slave for Plant {
    fn described() -> &'static Described {
        &fmu().described
    }

    fn built() -> Vec<&'static dyn aerial_arm_fmi2::Release> {
        crate::built()
    }

    fn build(values: &Values, _start_time: f64) -> Result<Self, SlaveError> {
        let config = fmu().vars.params.read(values);
        let plant = SimPlant::new(config).map_err(|e| SlaveError::error(e.to_string()))?;
        Ok(Plant {
            plant,
            warning: None,
        })
    }

    fn calculate(&mut self, values: &mut Values, _time: f64) -> Result<(), SlaveError> {
        let (state, rates_defined) = self.plant.euler();
        self.warning = (!rates_defined).then(|| {
            format!(
                "t = {} s: pitch {:.6} rad is within acos(1e-3) of +-pi/2, where the Euler rates \
                 dphi_b and true_dphi_b are undefined: they are returned finite with cos(theta) \
                 held at 1e-3; omega_b and true_omega_b are exact",
                self.plant.time(),
                state.xi[4]
            )
        });
        let observed = Observed {
            measurement: *self.plant.measurement(),
            state,
            pose: self.plant.end_effector_pose(),
            limited: self.plant.limited(),
            omega_b: self.plant.omega_b().into(),
            measured_omega_b: self.plant.measured_omega_b().into(),
            payload_held: self.plant.payload_held(),
        };
        fmu().vars.outputs.write(&observed, values);
        Ok(())
    }

    fn set_tolerance(&mut self, tolerance: Option<f64>) -> Result<(), SlaveError> {
        self.plant
            .set_tolerance(tolerance)
            .map_err(|e| SlaveError::error(e.to_string()))
    }

    fn warning(&mut self) -> Option<String> {
        self.warning.take()
    }

    fn do_step(&mut self, values: &mut Values, _time: f64, h: f64) -> Result<(), SlaveError> {
        let u = fmu().vars.inputs.read(values);
        self.plant
            .step(&u.rotor_thrust, &u.joint_torque, h)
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
