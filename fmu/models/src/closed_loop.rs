//! `AerialArmClosedLoop`: the case study's closed loop as one FMU, for masters that run one FMU
//! at a time (`fmpy.simulate_fmu`, a system-level model that takes the loop as a block).
//!
//! It holds one instance of each of the three FMUs (`trajectory`, `controller`, `plant`),
//! driven in-process through the same FMI instance layer as their `.fmu` files
//! ([`Embedded`]: calling sequence, value checks, the controller's sampled-data semantics),
//! wired by the connections of `AerialArm.ssp` ([`connections`]) and stepped the way a
//! feedthrough-aware master steps them (docs/SPEC.md §5): at each point set the controller's inputs
//! from the trajectory's and the plant's outputs, read the controller's outputs, set the
//! plant's inputs, then step all three. Internal points are the controller's sample instants
//! and the master's communication points, so any communication step gives the loop of the
//! controller's period.
//!
//! Why a closed-loop FMU rather than `fmpy.ssp.simulate_ssp` on `AerialArm.ssp`: that function
//! starts every connection at 0.0 and moves values only after every FMU has stepped (a Jacobi
//! sweep). The controller's first sample would see a desired orientation `q_ed = (0, 0, 0, 0)`
//! and a vehicle at the origin, the plant a zero command: a wiring that is wrong, which the
//! controller reports as an error rather than hiding it.
//!
//! Parameters: every parameter of the three FMUs under `trajectory.`, `controller.`, `plant.`
//! (the names of the SSP's parameter paths), with the same start values, units, bounds and
//! variability; `controller.preset` rewrites the controller gains that are not set, as in the
//! Controller FMU. Outputs: the end-effector errors of Figs. 4-5 (`e_p`, `e_o`, their norms
//! and maxima after `transient`), then every output of the three FMUs under its prefix.

use aerial_arm_fmi2::{Described, Embedded, Slave, SlaveError, Status, Values, time_matches};
use aerial_arm_modeldescription::{BaseType, Builder, Causality, Declaration, SimpleType};
use aerial_arm_params::{NamedValue, preset_config};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;

use crate::controller::MAX_SAMPLES_PER_STEP;
use crate::{Controller, Model, Plant, Trajectory, once};

/// The component names (as in `AerialArm.ssp`) and their FMUs' model identifiers.
pub const COMPONENTS: [(&str, &str); 3] = [
    ("trajectory", "AerialArmTrajectory"),
    ("controller", "AerialArmController"),
    ("plant", "AerialArmPlant"),
];

/// The connections of the closed loop `(from, to)` as `(component, variable)` pairs: every
/// input of the controller from the same-named output of the trajectory or the plant, every
/// input of the plant from the same-named output of the controller. The SSP and the
/// closed-loop FMU are wired by this one list.
pub fn connections(decls: &[&Declaration]) -> Vec<((String, String), (String, String))> {
    let find = |id: &str| {
        decls
            .iter()
            .find(|d| d.model_identifier == id)
            .expect("all three FMUs are given")
    };
    let (traj, ctrl, plant) = (
        find("AerialArmTrajectory"),
        find("AerialArmController"),
        find("AerialArmPlant"),
    );
    let outputs = |d: &Declaration, name: &str| {
        d.variable(name)
            .is_some_and(|v| v.causality == Causality::Output)
    };
    let mut out = Vec::new();
    let to_controller: &[(&str, &&Declaration)] = &[("trajectory", traj), ("plant", plant)];
    let to_plant: &[(&str, &&Declaration)] = &[("controller", ctrl)];
    for (to_name, to, sources) in [
        ("controller", ctrl, to_controller),
        ("plant", plant, to_plant),
    ] {
        for v in to
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Input)
        {
            if let Some((from_name, _)) = sources.iter().find(|(_, d)| outputs(d, &v.name)) {
                out.push((
                    ((*from_name).to_owned(), v.name.clone()),
                    (to_name.to_owned(), v.name.clone()),
                ));
            }
        }
    }
    out
}

const TRAJECTORY: usize = 0;
const CONTROLLER: usize = 1;
const PLANT: usize = 2;

/// A variable of a component and its copy in the closed loop.
#[derive(Debug, Clone, Copy)]
struct Link {
    t: BaseType,
    /// Value reference in the closed loop.
    outer: u32,
    /// Value reference in the component.
    inner: u32,
    /// Tunable: may change after initialisation.
    tunable: bool,
}

/// The links of one component, and its outputs' value references for one get per base type.
#[derive(Debug, Default)]
struct Part {
    params: Vec<Link>,
    real_outputs: Vec<Link>,
    bool_outputs: Vec<Link>,
    /// `real_outputs`' inner references, in order.
    real_vrs: Vec<u32>,
    bool_vrs: Vec<u32>,
}

/// An input of the controller or the plant and where its value comes from (all `Real`).
#[derive(Debug, Clone, Copy)]
struct Wire {
    from: usize,
    /// Index in the source's `real_outputs`.
    from_index: usize,
    to: usize,
    /// Value reference of the input in the destination.
    to_vr: u32,
}

/// The value references of the closed loop's own variables.
struct Vars {
    parts: [Part; 3],
    /// Wires into the controller, then into the plant.
    wires: Vec<Wire>,
    /// `Real` parameter `transient` (s).
    transient: u32,
    /// Outputs `e_p[1..3]` (m), `e_o[1..3]` (1), `e_p_norm` (m), `e_o_norm` (1), `max_e_p`
    /// (m), `max_e_o` (1).
    e_p: [u32; 3],
    e_o: [u32; 3],
    e_p_norm: u32,
    e_o_norm: u32,
    max_e_p: u32,
    max_e_o: u32,
    /// Indices of `p_ed`, `q_ed` in the trajectory's and `p_e`, `q_e` in the plant's
    /// `real_outputs`.
    p_ed: [usize; 3],
    q_ed: [usize; 4],
    p_e: [usize; 3],
    q_e: [usize; 4],
    /// `controller.preset` (Integer) and the controller parameters that follow it: the index
    /// of each in the controller's parameter table and its link.
    preset: u32,
    preset_followers: Vec<(usize, Link)>,
}

fn prefixed(component: &str, name: &str) -> String {
    format!("{component}.{name}")
}

fn declare() -> Model<Vars> {
    let decls: [&'static Declaration; 3] = [
        &Trajectory::described().declaration,
        &Controller::described().declaration,
        &Plant::described().declaration,
    ];
    let mut b = Builder::new(
        "AerialArmClosedLoop",
        "AerialArmClosedLoop",
        "The case study's closed loop in one FMU: AerialArmTrajectory, AerialArmController and AerialArmPlant wired as in AerialArm.ssp and co-simulated at the controller's period; the end-effector errors as outputs.",
    );
    b.default_experiment(0.0, 60.0, 0.004);
    b.variable_step(true);
    for d in decls {
        for t in &d.types {
            if matches!(t, SimpleType::Enumeration { .. }) {
                b.simple_type(t);
            }
        }
    }
    let mut parts: [Part; 3] = Default::default();
    for (k, d) in decls.iter().enumerate() {
        let (component, _) = COMPONENTS[k];
        for v in d
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
        {
            let outer = b.variable_like(&prefixed(component, &v.name), v, &v.description);
            parts[k].params.push(Link {
                t: v.base_type(),
                outer,
                inner: v.value_reference,
                tunable: v.variability == aerial_arm_modeldescription::Variability::Tunable,
            });
        }
    }
    let transient = b.parameter_in(
        "transient",
        "s",
        2.0,
        Some(0.0),
        None,
        "max_e_p and max_e_o count the points at t >= transient (the paper's figures leave out the first 2 s)",
    );
    let e_p = b.outputs(
        "e_p",
        3,
        "m",
        false,
        "End-effector position error p_e,d - p_e (true pose; Fig. 4(a))",
    );
    let e_o = b.outputs(
        "e_o",
        3,
        "1",
        false,
        "End-effector orientation error, vector part of the quaternion error (docs/SPEC.md §2; Fig. 4(b))",
    );
    let e_p_norm = b.output("e_p_norm", "m", false, "||e_p|| (m)");
    let e_o_norm = b.output("e_o_norm", "1", false, "||e_o||");
    let max_e_p = b.output(
        "max_e_p",
        "m",
        false,
        "Largest ||e_p|| over the controller's sample points at t >= transient (0 before)",
    );
    let max_e_o = b.output(
        "max_e_o",
        "1",
        false,
        "Largest ||e_o|| over the controller's sample points at t >= transient (0 before)",
    );
    for (k, d) in decls.iter().enumerate() {
        let (component, _) = COMPONENTS[k];
        for v in d
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
        {
            let mut copy = v.clone();
            // The closed loop has no inputs: nothing feeds through.
            copy.feedthrough = false;
            let outer = b.variable_like(&prefixed(component, &v.name), &copy, &v.description);
            let link = Link {
                t: v.base_type(),
                outer,
                inner: v.value_reference,
                tunable: false,
            };
            match link.t {
                BaseType::Real => {
                    parts[k].real_outputs.push(link);
                    parts[k].real_vrs.push(link.inner);
                }
                BaseType::Boolean => {
                    parts[k].bool_outputs.push(link);
                    parts[k].bool_vrs.push(link.inner);
                }
                BaseType::Integer => panic!("integer output `{}` is not wired", v.name),
            }
        }
    }
    let declaration = b.finish();

    let index = |k: usize, name: &str| -> usize {
        let vr = decls[k]
            .variable(name)
            .unwrap_or_else(|| panic!("{} has no `{name}`", COMPONENTS[k].0))
            .value_reference;
        parts[k]
            .real_outputs
            .iter()
            .position(|l| l.inner == vr)
            .unwrap_or_else(|| panic!("`{name}` is not a real output of {}", COMPONENTS[k].0))
    };
    let element = |k: usize, name: &str, i: usize| index(k, &format!("{name}[{i}]"));
    let p_ed = std::array::from_fn(|i| element(TRAJECTORY, "p_ed", i + 1));
    let q_ed = std::array::from_fn(|i| element(TRAJECTORY, "q_ed", i + 1));
    let p_e = std::array::from_fn(|i| element(PLANT, "p_e", i + 1));
    let q_e = std::array::from_fn(|i| element(PLANT, "q_e", i + 1));
    let component = |name: &str| {
        COMPONENTS
            .iter()
            .position(|(c, _)| *c == name)
            .expect("a component of the loop")
    };
    let wires: Vec<Wire> = connections(&decls)
        .into_iter()
        .map(|((from, name), (to, input))| {
            let (from, to) = (component(&from), component(&to));
            Wire {
                from,
                from_index: index(from, &name),
                to,
                to_vr: decls[to]
                    .variable(&input)
                    .expect("connections name existing inputs")
                    .value_reference,
            }
        })
        .collect();
    let preset_name = prefixed("controller", aerial_arm_params::PRESET);
    let preset = declaration
        .variable(&preset_name)
        .expect("the controller has a preset")
        .value_reference;
    let preset_followers = aerial_arm_params::controller()
        .table
        .variables()
        .enumerate()
        .filter(|(_, v)| v.follows_preset)
        .map(|(i, v)| {
            let outer = declaration
                .variable(&prefixed("controller", &v.name))
                .unwrap_or_else(|| panic!("controller parameter `{}` is not declared", v.name));
            let link = parts[CONTROLLER]
                .params
                .iter()
                .find(|l| l.outer == outer.value_reference && l.t == outer.base_type())
                .copied()
                .expect("every controller parameter is linked");
            (i, link)
        })
        .collect();
    let vars = Vars {
        parts,
        wires,
        transient,
        e_p: e_p.try_into().expect("three elements"),
        e_o: e_o.try_into().expect("three elements"),
        e_p_norm,
        e_o_norm,
        max_e_p,
        max_e_o,
        p_ed,
        q_ed,
        p_e,
        q_e,
        preset,
        preset_followers,
    };
    Model {
        described: Described::new(declaration),
        vars,
    }
}

once!(Vars, declare);

/// The documentation's overview paragraph (HTML).
pub const OVERVIEW: &str = "The case study's closed loop in one FMU, for masters that run one FMU at a time (e.g. <code>fmpy.simulate_fmu</code>): one instance each of AerialArmTrajectory, AerialArmController and AerialArmPlant, driven through the same FMI instance layer as their own .fmu files and wired as in AerialArm.ssp. At each controller sample instant and each communication point it sets the controller's inputs from the trajectory's and the plant's outputs, reads the controller's outputs, sets the plant's inputs and steps all three (a feedthrough-aware master), so any communication step gives the loop of the controller's period (at most 100000 samples per step, as the controller alone). Parameters: every parameter of the three FMUs under <code>trajectory.</code>, <code>controller.</code>, <code>plant.</code>; tunable ones may be changed between steps. Outputs: the end-effector errors (<code>e_p</code>, <code>e_o</code>, their norms, their maxima after <code>transient</code>) and every output of the three FMUs under its prefix. Why not <code>fmpy.ssp.simulate_ssp</code> on AerialArm.ssp: it starts every connection at 0, so the controller's first sample would see a zero desired quaternion (an error), and it moves values only after every FMU has stepped.";

/// The three components.
struct Components {
    trajectory: Embedded<Trajectory>,
    controller: Embedded<Controller>,
    plant: Embedded<Plant>,
}

impl Components {
    /// The components' time (s): they step together, so the plant's is theirs.
    fn time(&self) -> f64 {
        self.plant.time()
    }

    fn get_reals(&mut self, k: usize, vrs: &[u32], out: &mut [f64]) -> Result<(), SlaveError> {
        match k {
            TRAJECTORY => self.trajectory.get_real(vrs, out),
            CONTROLLER => self.controller.get_real(vrs, out),
            _ => self.plant.get_real(vrs, out),
        }
    }

    fn get_booleans(&mut self, k: usize, vrs: &[u32], out: &mut [bool]) -> Result<(), SlaveError> {
        match k {
            TRAJECTORY => self.trajectory.get_boolean(vrs, out),
            CONTROLLER => self.controller.get_boolean(vrs, out),
            _ => self.plant.get_boolean(vrs, out),
        }
    }

    fn set_reals(&mut self, k: usize, vrs: &[u32], x: &[f64]) -> Result<(), SlaveError> {
        match k {
            TRAJECTORY => self.trajectory.set_real(vrs, x),
            CONTROLLER => self.controller.set_real(vrs, x),
            _ => self.plant.set_real(vrs, x),
        }
    }

    /// Sets the parameter behind `link` to its value in `values`.
    fn set_param(&mut self, k: usize, link: &Link, values: &Values) -> Result<(), SlaveError> {
        let vr = [link.inner];
        match (k, link.t) {
            (_, BaseType::Real) => self.set_reals(k, &vr, &[values.real(link.outer)]),
            (TRAJECTORY, BaseType::Integer) => self
                .trajectory
                .set_integer(&vr, &[values.integer(link.outer)]),
            (CONTROLLER, BaseType::Integer) => self
                .controller
                .set_integer(&vr, &[values.integer(link.outer)]),
            (_, BaseType::Integer) => self.plant.set_integer(&vr, &[values.integer(link.outer)]),
            (TRAJECTORY, BaseType::Boolean) => self
                .trajectory
                .set_boolean(&vr, &[values.boolean(link.outer)]),
            (CONTROLLER, BaseType::Boolean) => self
                .controller
                .set_boolean(&vr, &[values.boolean(link.outer)]),
            (_, BaseType::Boolean) => self.plant.set_boolean(&vr, &[values.boolean(link.outer)]),
        }
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), SlaveError> {
        self.trajectory.do_step(t, h)?;
        self.controller.do_step(t, h)?;
        self.plant.do_step(t, h)
    }

    fn messages(&mut self) -> Vec<(Status, String)> {
        let mut m = self.trajectory.messages();
        m.extend(self.controller.messages());
        m.extend(self.plant.messages());
        m
    }
}

/// The outputs of the three components at one point.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct Exchanged {
    /// Time of the point (s).
    time: f64,
    reals: [Vec<f64>; 3],
    booleans: [Vec<bool>; 3],
    /// `e_p` (m) and `e_o` (1).
    e_p: [f64; 3],
    e_o: [f64; 3],
}

/// The closed loop's state beyond its components'.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Saved {
    /// The components' states as their JSON payloads, nested as JSON (not as byte arrays: a
    /// byte array costs about four characters a byte to write and parse); `None` when they
    /// were never started.
    components: Option<[Box<RawValue>; 3]>,
    exchanged: Option<Exchanged>,
    max_e_p: f64,
    max_e_o: f64,
    forwarded: Vec<f64>,
}

/// The closed-loop FMU.
pub struct ClosedLoop {
    /// `None` until the first computation, which instantiates and initialises the components
    /// (the master's tolerance arrives after [`Slave::build`]).
    components: Option<Components>,
    /// Parameter values, start time (s) and tolerance, for the components' initialisation.
    values: Values,
    start_time: f64,
    tolerance: Option<f64>,
    /// The controller's period (s): the internal step.
    period: f64,
    /// `transient` (s).
    transient: f64,
    /// The outputs exchanged at the current point, if the exchange was done.
    exchanged: Option<Exchanged>,
    /// Largest `||e_p||` (m) and `||e_o||` at points `t >= transient`.
    max_e_p: f64,
    max_e_o: f64,
    /// The values of the tunable `Real` parameters as last given to the components (in the
    /// order of the parts' tunable links).
    forwarded: Vec<f64>,
    /// A parameter may have been set since the last exchange.
    params_set: bool,
    /// The components' warnings and events not yet reported.
    warnings: Vec<String>,
    events: Vec<String>,
}

/// The tunable `Real` parameter links of every part, in order.
fn tunable_links() -> impl Iterator<Item = (usize, &'static Link)> {
    fmu().vars.parts.iter().enumerate().flat_map(|(k, p)| {
        p.params
            .iter()
            .filter(|l| l.tunable && l.t == BaseType::Real)
            .map(move |l| (k, l))
    })
}

impl ClosedLoop {
    /// How far from a sample instant a time still is that instant (s), as in the controller.
    fn resolution(&self) -> f64 {
        1e-6 * self.period
    }

    /// The components, instantiated and initialised at the first call.
    fn components(&mut self) -> Result<&mut Components, SlaveError> {
        if self.components.is_none() {
            let c = self.start()?;
            self.components = Some(c);
        }
        Ok(self.components.as_mut().expect("just set"))
    }

    fn start(&mut self) -> Result<Components, SlaveError> {
        let mut c = Components {
            trajectory: Embedded::new("trajectory"),
            controller: Embedded::new("controller"),
            plant: Embedded::new("plant"),
        };
        let (tol, t0) = (self.tolerance, self.start_time);
        c.trajectory.setup_experiment(tol, t0, None)?;
        c.controller.setup_experiment(tol, t0, None)?;
        c.plant.setup_experiment(tol, t0, None)?;
        c.trajectory.enter_initialization_mode()?;
        c.controller.enter_initialization_mode()?;
        c.plant.enter_initialization_mode()?;
        // Every parameter as the closed loop holds it (its own preset already applied), in
        // declaration order (the controller's preset first).
        for (k, part) in fmu().vars.parts.iter().enumerate() {
            for link in &part.params {
                c.set_param(k, link, &self.values)?;
            }
        }
        c.trajectory.exit_initialization_mode()?;
        c.controller.exit_initialization_mode()?;
        c.plant.exit_initialization_mode()?;
        self.forwarded = tunable_links()
            .map(|(_, l)| self.values.real(l.outer))
            .collect();
        Ok(c)
    }

    /// Gives the components the tunable parameters the master changed since the last point.
    fn forward_tuned(&mut self, values: &Values) -> Result<(), SlaveError> {
        if !std::mem::take(&mut self.params_set) {
            return Ok(());
        }
        if self.components.is_none() {
            // They start from the current values.
            return Ok(());
        }
        let changed: Vec<(usize, usize, &Link)> = tunable_links()
            .enumerate()
            .filter(|(i, (_, l))| values.real(l.outer).to_bits() != self.forwarded[*i].to_bits())
            .map(|(i, (k, l))| (i, k, l))
            .collect();
        for (i, k, l) in changed {
            self.components()?.set_param(k, l, values)?;
            self.forwarded[i] = values.real(l.outer);
        }
        Ok(())
    }

    /// The exchange at the components' current time `t` (s): trajectory and plant outputs to
    /// the controller's inputs, the controller's outputs (its sample at `t`) to the plant's.
    fn exchange(&mut self, values: &Values, t: f64) -> Result<(), SlaveError> {
        // A tunable parameter set since the exchange at `t` makes it again (the controller's
        // sample at `t` is not committed until the step).
        if !self.params_set && self.exchanged.as_ref().is_some_and(|e| e.time == t) {
            return Ok(());
        }
        self.forward_tuned(values)?;
        let v = &fmu().vars;
        let mut e = Exchanged {
            time: t,
            reals: std::array::from_fn(|k| vec![0.0; v.parts[k].real_vrs.len()]),
            booleans: std::array::from_fn(|k| vec![false; v.parts[k].bool_vrs.len()]),
            ..Exchanged::default()
        };
        let c = self.components()?;
        for k in [TRAJECTORY, PLANT, CONTROLLER] {
            if k == CONTROLLER {
                set_inputs(c, &v.wires, &e.reals, CONTROLLER)?;
            }
            c.get_reals(k, &v.parts[k].real_vrs, &mut e.reals[k])?;
            c.get_booleans(k, &v.parts[k].bool_vrs, &mut e.booleans[k])?;
        }
        set_inputs(c, &v.wires, &e.reals, PLANT)?;
        let (traj, plant) = (&e.reals[TRAJECTORY], &e.reals[PLANT]);
        let p_ed = Vector3::from_fn(|i, _| traj[v.p_ed[i]]);
        let p_e = Vector3::from_fn(|i, _| plant[v.p_e[i]]);
        let quaternion = |r: &[f64], ix: &[usize; 4]| {
            UnitQuaternion::from_quaternion(Quaternion::new(r[ix[0]], r[ix[1]], r[ix[2]], r[ix[3]]))
        };
        let e_p = p_ed - p_e;
        let e_o = aerial_arm_sim::orientation_error(
            &quaternion(traj, &v.q_ed),
            &quaternion(plant, &v.q_e),
        );
        e.e_p = e_p.into();
        e.e_o = e_o.into();
        // The maxima over the sample instants only, so that they do not depend on the master's
        // communication points.
        let k = ((t - self.start_time) / self.period).round();
        let on_grid = (t - self.start_time - k * self.period).abs() <= self.resolution();
        if on_grid && t >= self.transient - self.resolution() {
            self.max_e_p = self.max_e_p.max(e_p.norm());
            self.max_e_o = self.max_e_o.max(e_o.norm());
        }
        self.exchanged = Some(e);
        self.collect();
        Ok(())
    }

    /// Keeps the components' warnings and events for [`Slave::warning`] and [`Slave::events`].
    fn collect(&mut self) {
        if let Some(c) = self.components.as_mut() {
            for (status, m) in c.messages() {
                if status == Status::Ok {
                    self.events.push(m);
                } else {
                    self.warnings.push(m);
                }
            }
        }
    }
}

/// Sets the inputs of component `to` from the outputs in `reals`.
fn set_inputs(
    c: &mut Components,
    wires: &[Wire],
    reals: &[Vec<f64>; 3],
    to: usize,
) -> Result<(), SlaveError> {
    let (vrs, x): (Vec<u32>, Vec<f64>) = wires
        .iter()
        .filter(|w| w.to == to)
        .map(|w| (w.to_vr, reals[w.from][w.from_index]))
        .unzip();
    c.set_reals(to, &vrs, &x)
}

impl Slave for ClosedLoop {
    fn described() -> &'static Described {
        &fmu().described
    }

    fn built() -> Vec<&'static dyn aerial_arm_fmi2::Release> {
        crate::built()
    }

    fn build(values: &Values, start_time: f64) -> Result<Self, SlaveError> {
        let v = &fmu().vars;
        let period_vr = fmu()
            .described
            .declaration
            .variable(&prefixed("controller", "period"))
            .expect("the controller has a period")
            .value_reference;
        let period = values.real(period_vr);
        if !(period.is_finite() && period > 0.0) {
            return Err(SlaveError::error(format!(
                "controller.period = {period} s must be finite and > 0"
            )));
        }
        Ok(ClosedLoop {
            components: None,
            values: values.clone(),
            start_time,
            tolerance: None,
            period,
            transient: values.real(v.transient),
            exchanged: None,
            max_e_p: 0.0,
            max_e_o: 0.0,
            forwarded: Vec::new(),
            params_set: false,
            warnings: Vec::new(),
            events: Vec::new(),
        })
    }

    fn set_tolerance(&mut self, tolerance: Option<f64>) -> Result<(), SlaveError> {
        self.tolerance = tolerance;
        Ok(())
    }

    fn calculate(&mut self, values: &mut Values, time: f64) -> Result<(), SlaveError> {
        self.exchange(values, time)?;
        let v = &fmu().vars;
        let e = self.exchanged.as_ref().expect("just exchanged");
        for (k, part) in v.parts.iter().enumerate() {
            for (l, x) in part.real_outputs.iter().zip(&e.reals[k]) {
                values.real[l.outer as usize] = *x;
            }
            for (l, x) in part.bool_outputs.iter().zip(&e.booleans[k]) {
                values.boolean[l.outer as usize] = *x;
            }
        }
        values.set_reals(&v.e_p, &e.e_p);
        values.set_reals(&v.e_o, &e.e_o);
        values.real[v.e_p_norm as usize] = Vector3::from(e.e_p).norm();
        values.real[v.e_o_norm as usize] = Vector3::from(e.e_o).norm();
        values.real[v.max_e_p as usize] = self.max_e_p;
        values.real[v.max_e_o as usize] = self.max_e_o;
        Ok(())
    }

    fn warning(&mut self) -> Option<String> {
        if self.warnings.is_empty() {
            None
        } else {
            Some(std::mem::take(&mut self.warnings).join("; "))
        }
    }

    fn events(&mut self) -> Vec<String> {
        std::mem::take(&mut self.events)
    }

    fn inputs_set(&mut self) {
        self.params_set = true;
    }

    fn do_step(&mut self, values: &mut Values, time: f64, h: f64) -> Result<(), SlaveError> {
        let end = time + h;
        let eps = self.resolution();
        // From the components' own time: a step that ends less than the resolution past it
        // leaves them there, and the next step takes them on from there, so that such steps
        // add up. (From `time` instead, the components would refuse the next step once they
        // lag by more than their time check allows, 1e-9 (1 + |t|) s: below 4 ns near t = 0.)
        let mut t = self.components()?.time();
        // At most the controller's MAX_SAMPLES_PER_STEP samples, as the controller alone takes:
        // the closed loop steps it a sample at a time, so its own limit never applies, and a
        // period far below the step (1e-300 s, which the declaration allows) would run for ever.
        let samples = ((end - eps - t) / self.period).ceil();
        if samples > MAX_SAMPLES_PER_STEP as f64 {
            return Err(SlaveError::error(format!(
                "a step of {h} s spans {samples} samples of the controller's period {} s, more \
                 than {MAX_SAMPLES_PER_STEP}: take shorter communication steps",
                self.period
            )));
        }
        while t < end - eps {
            // The next sample instant strictly inside the step, else the step's end.
            let k = ((t + eps - self.start_time) / self.period).floor() + 1.0;
            let grid = self.start_time + k * self.period;
            let t1 = if grid < end - eps { grid } else { end };
            // A period below the time's resolution at t (its ulp) puts the next instant at t
            // itself: the components would be stepped by 0 s (and the trajectory refuse it, with
            // a message that does not say why).
            if t1 <= t {
                return Err(SlaveError::error(format!(
                    "the controller's period {} s is below the time's resolution at t = {t} s: \
                     its next sample instant cannot be told from t",
                    self.period
                )));
            }
            self.exchange(values, t)?;
            let r = self.components()?.do_step(t, t1 - t);
            self.collect();
            r?;
            self.exchanged = None;
            t = t1;
        }
        Ok(())
    }

    fn on_set(values: &mut Values, t: BaseType, vr: u32) {
        let v = &fmu().vars;
        if t != BaseType::Integer || vr != v.preset {
            return;
        }
        let named = aerial_arm_params::controller()
            .table
            .get(&preset_config(values.integer(vr)));
        for (i, l) in &v.preset_followers {
            if values.was_set(l.t, l.outer) {
                continue;
            }
            let o = l.outer as usize;
            match named[*i] {
                NamedValue::Real(x) => values.real[o] = x,
                NamedValue::Integer(x) => values.integer[o] = x,
                NamedValue::Boolean(x) => values.boolean[o] = x,
            }
        }
    }

    fn save(&self) -> Vec<u8> {
        // A closed loop that never computed has no components yet: it is saved without them
        // and starts them from its values when restored (at the start time, where it is). A
        // component that cannot be saved (after a fatal error) is saved as not started: the
        // state of a failed closed loop, which restores but cannot step.
        let saved = match self.save_components() {
            Some(Ok(components)) => Saved {
                components: Some(components),
                exchanged: self.exchanged.clone(),
                max_e_p: self.max_e_p,
                max_e_o: self.max_e_o,
                forwarded: self.forwarded.clone(),
            },
            None | Some(Err(_)) => Saved {
                components: None,
                exchanged: None,
                max_e_p: self.max_e_p,
                max_e_o: self.max_e_o,
                forwarded: Vec::new(),
            },
        };
        serde_json::to_vec(&saved).expect("a closed-loop state always serialises")
    }

    /// The components step together from the plant's time, and are at the closed loop's time
    /// or behind it by what a step leaves (at most the resolution, by `do_step`'s own test, so
    /// that the rounding agrees); not started, they start at the start time, so the closed loop
    /// must be there.
    fn check_time(&self, time: f64) -> Result<(), SlaveError> {
        if let Some(c) = &self.components {
            let t = c.time();
            if !(time_matches(t, c.trajectory.time()) && time_matches(t, c.controller.time())) {
                return Err(SlaveError::error(format!(
                    "closed-loop state rejected: its components are at different times \
                     (trajectory {} s, controller {} s, plant {t} s)",
                    c.trajectory.time(),
                    c.controller.time()
                )));
            }
        }
        let at = self
            .components
            .as_ref()
            .map_or(self.start_time, Components::time);
        let left_behind = at <= time && at >= time - self.resolution();
        if left_behind || time_matches(time, at) {
            return Ok(());
        }
        Err(SlaveError::error(format!(
            "closed-loop state rejected: its components are at {at} s, the closed loop at {time} s"
        )))
    }

    fn restore(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        self.restore_with(state, None)
    }

    /// Builds the components like those of `like` (the controller's mass scale is costly).
    fn restore_like(&mut self, state: &[u8], like: &Self) -> Result<(), SlaveError> {
        self.restore_with(state, like.components.as_ref())
    }
}

impl ClosedLoop {
    /// [`Slave::restore`], the components' models built like those of `like` when given
    /// ([`Embedded::restore_like`]).
    fn restore_with(&mut self, state: &[u8], like: Option<&Components>) -> Result<(), SlaveError> {
        let s: Saved = serde_json::from_slice(state)
            .map_err(|e| SlaveError::error(format!("closed-loop state does not parse: {e}")))?;
        if let Some(states) = &s.components {
            let mut c = Components {
                trajectory: Embedded::new("trajectory"),
                controller: Embedded::new("controller"),
                plant: Embedded::new("plant"),
            };
            c.trajectory
                .restore_like(states[TRAJECTORY].get(), like.map(|l| &l.trajectory))?;
            c.controller
                .restore_like(states[CONTROLLER].get(), like.map(|l| &l.controller))?;
            c.plant
                .restore_like(states[PLANT].get(), like.map(|l| &l.plant))?;
            let v = &fmu().vars;
            if let Some(e) = &s.exchanged {
                let ok = (0..3).all(|k| {
                    e.reals[k].len() == v.parts[k].real_vrs.len()
                        && e.booleans[k].len() == v.parts[k].bool_vrs.len()
                });
                if !ok || !e.time.is_finite() {
                    return Err(SlaveError::error(
                        "closed-loop state rejected: its exchanged outputs do not fit the components",
                    ));
                }
            }
            if s.forwarded.len() != tunable_links().count() {
                return Err(SlaveError::error(
                    "closed-loop state rejected: wrong number of tunable parameters",
                ));
            }
            self.components = Some(c);
            self.exchanged = s.exchanged;
            self.forwarded = s.forwarded;
        } else {
            // Not started: they start from the restored values (which sets `forwarded`).
            self.components = None;
            self.exchanged = None;
            self.forwarded = Vec::new();
        }
        if !(s.max_e_p.is_finite() && s.max_e_o.is_finite()) {
            return Err(SlaveError::error(
                "closed-loop state rejected: non-finite error maxima",
            ));
        }
        self.max_e_p = s.max_e_p;
        self.max_e_o = s.max_e_o;
        // The restored values may hold other tunable values than the components.
        self.params_set = true;
        Ok(())
    }

    /// The serialised state of each component (`None` when they were never started).
    fn save_components(&self) -> Option<Result<[Box<RawValue>; 3], SlaveError>> {
        let c = self.components.as_ref()?;
        let raw = |json: String| {
            RawValue::from_string(json).expect("a component state is JSON (serde_json made it)")
        };
        Some((|| {
            Ok([
                raw(c.trajectory.save()?),
                raw(c.controller.save()?),
                raw(c.plant.save()?),
            ])
        })())
    }
}
