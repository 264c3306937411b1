//! The co-simulation master: loads each `.fmu` through the `fmi` crate (unzip, parse
//! `modelDescription.xml`, load the shared library), checks the interface of docs/SPEC.md §5,
//! instantiates, connects trajectory -> controller, plant -> controller, controller -> plant, and
//! steps at the controller period with the controller's outputs held over each step.
//!
//! Order within a communication point (Gauss-Seidel, from the ModelStructure): the trajectory's
//! and the plant's outputs (no direct feedthrough) are read, the controller's inputs set and its
//! outputs (direct feedthrough) read, the plant's inputs set; then all three step. The same
//! exchange initialises the loop in Initialization Mode, so the controller starts at the plant's
//! first measurement.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use fmi::CS;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, Instance};
use fmi::fmi2::schema::{Causality, ScalarVariableElement};
use fmi::traits::FmiImport;

use crate::HarnessError;

/// The base type of a variable as the importer sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// Real.
    Real,
    /// Integer.
    Integer,
    /// Boolean.
    Boolean,
    /// Enumeration with its item names in value order from 1.
    Enumeration(Vec<String>),
    /// String (unused by these FMUs).
    String,
}

/// One variable of a loaded FMU.
#[derive(Debug, Clone)]
pub struct Var {
    /// Name.
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Type.
    pub kind: Kind,
    /// Causality.
    pub causality: Causality,
    /// Unit (`Real` only).
    pub unit: Option<String>,
}

/// A loaded (unzipped, parsed) FMU.
pub struct LoadedFmu {
    /// The `.fmu` file.
    pub path: PathBuf,
    /// The `fmi` crate's import.
    pub import: Fmi2Import,
    /// `modelIdentifier`.
    pub identifier: String,
    /// Variables in `ModelVariables` order.
    pub vars: Vec<Var>,
    by_name: HashMap<String, usize>,
    /// Whether some output depends on inputs at the same communication point.
    pub feedthrough: bool,
}

fn fmu_error(path: &Path, problem: impl Into<String>) -> HarnessError {
    HarnessError::Fmu {
        path: path.to_owned(),
        problem: problem.into(),
    }
}

/// `(variable -> unit, enumeration type -> items, variable -> enumeration type)`.
type XmlExtras = (
    HashMap<String, String>,
    HashMap<String, Vec<String>>,
    HashMap<String, String>,
);

/// Units and enumeration items from the XML (the `fmi` crate's schema does not keep the `unit`
/// attribute of `Real` nor the enumeration items of a variable): `name -> unit` and
/// `type name -> items`.
fn read_units(xml: &str) -> Result<XmlExtras, String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut units = HashMap::new();
    let mut enum_types: HashMap<String, Vec<String>> = HashMap::new();
    let mut var_types = HashMap::new();
    let mut current_var: Option<String> = None;
    let mut current_type: Option<String> = None;
    loop {
        match reader.read_event().map_err(|e| e.to_string())? {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let attr = |k: &str| -> Option<String> {
                    e.attributes()
                        .flatten()
                        .find(|a| AsRef::<str>::as_ref(&a.key) == k)
                        .and_then(|a| {
                            a.normalized_value(quick_xml::XmlVersion::default())
                                .ok()
                                .map(|v| v.into_owned())
                        })
                };
                match e.name().as_ref() {
                    "ScalarVariable" => current_var = attr("name"),
                    "SimpleType" => current_type = attr("name"),
                    "Real" => {
                        if let (Some(v), Some(u)) = (&current_var, attr("unit")) {
                            units.insert(v.clone(), u);
                        }
                    }
                    "Enumeration" => {
                        if let (Some(v), Some(t)) = (&current_var, attr("declaredType")) {
                            var_types.insert(v.clone(), t);
                        }
                    }
                    "Item" => {
                        if let (Some(t), Some(n)) = (&current_type, attr("name")) {
                            enum_types.entry(t.clone()).or_default().push(n);
                        }
                    }
                    _ => {}
                }
            }
            Event::End(e) => match e.name().as_ref() {
                "ScalarVariable" => current_var = None,
                "SimpleType" => current_type = None,
                _ => {}
            },
            _ => {}
        }
    }
    Ok((units, enum_types, var_types))
}

impl LoadedFmu {
    /// Unzips and parses an FMU; a malformed one gives a message naming the file and problem.
    pub fn load(path: &Path) -> Result<Self, HarnessError> {
        if !path.exists() {
            return Err(fmu_error(
                path,
                "no such file (a relative path in [fmus] is resolved against the scenario \
                 file's folder, which gives the path shown; the shipped FMUs are written to \
                 target/fmu/ by scripts/build-fmus)",
            ));
        }
        let import: Fmi2Import = fmi::import::from_path(path)
            .map_err(|e| fmu_error(path, format!("cannot import: {e}")))?;
        let md = import.model_description();
        let identifier = md
            .co_simulation
            .as_ref()
            .ok_or_else(|| fmu_error(path, "not a Co-Simulation FMU"))?
            .model_identifier
            .clone();
        let xml = std::fs::read_to_string(import.archive_path().join("modelDescription.xml"))
            .map_err(|e| fmu_error(path, format!("cannot read modelDescription.xml: {e}")))?;
        let (units, enum_types, var_types) =
            read_units(&xml).map_err(|e| fmu_error(path, format!("modelDescription.xml: {e}")))?;
        let vars: Vec<Var> = md
            .model_variables
            .variables
            .iter()
            .map(|v| Var {
                name: v.name.clone(),
                vr: v.value_reference,
                kind: match &v.elem {
                    ScalarVariableElement::Real(_) => Kind::Real,
                    ScalarVariableElement::Integer(_) => Kind::Integer,
                    ScalarVariableElement::Boolean(_) => Kind::Boolean,
                    ScalarVariableElement::String => Kind::String,
                    ScalarVariableElement::Enumeration => Kind::Enumeration(
                        var_types
                            .get(&v.name)
                            .and_then(|t| enum_types.get(t))
                            .cloned()
                            .unwrap_or_default(),
                    ),
                },
                causality: v.causality.clone(),
                unit: units.get(&v.name).cloned(),
            })
            .collect();
        let by_name = vars
            .iter()
            .enumerate()
            .map(|(i, v)| (v.name.clone(), i))
            .collect();
        let feedthrough = md
            .model_structure
            .outputs
            .unknowns
            .iter()
            .any(|u| !u.dependencies.is_empty());
        Ok(LoadedFmu {
            path: path.to_owned(),
            import,
            identifier,
            vars,
            by_name,
            feedthrough,
        })
    }

    /// A variable by name.
    pub fn var(&self, name: &str) -> Option<&Var> {
        self.by_name.get(name).map(|&i| &self.vars[i])
    }

    /// A variable by name, or an error naming the FMU.
    pub fn require(&self, name: &str) -> Result<&Var, HarnessError> {
        self.var(name)
            .ok_or_else(|| fmu_error(&self.path, format!("has no variable `{name}`")))
    }

    /// Checks that `name[1..=n]` exist with the causality and unit.
    fn check_array(
        &self,
        name: &str,
        n: usize,
        causality: Causality,
        unit: &str,
    ) -> Result<(), HarnessError> {
        for k in 1..=n {
            let full = format!("{name}[{k}]");
            let v = self.require(&full)?;
            if v.causality != causality {
                return Err(fmu_error(
                    &self.path,
                    format!(
                        "`{full}` has causality {:?}, expected {causality:?}",
                        v.causality
                    ),
                ));
            }
            if v.kind != Kind::Real || v.unit.as_deref() != Some(unit) {
                return Err(fmu_error(
                    &self.path,
                    format!(
                        "`{full}` must be a Real in `{unit}`, found {:?} in {:?}",
                        v.kind, v.unit
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The three loaded FMUs, checked against docs/SPEC.md §5.
pub struct Fmus {
    /// AerialArmTrajectory.
    pub trajectory: LoadedFmu,
    /// AerialArmController.
    pub controller: LoadedFmu,
    /// AerialArmPlant.
    pub plant: LoadedFmu,
}

/// The signals of docs/SPEC.md §5 with their units.
const REFERENCE: [(&str, usize, &str); 6] = [
    ("p_ed", 3, "m"),
    ("v_ed", 3, "m/s"),
    ("a_ed", 3, "m/s2"),
    ("q_ed", 4, "1"),
    ("w_ed", 3, "rad/s"),
    ("dw_ed", 3, "rad/s2"),
];
const MEASURED: [(&str, usize, &str); 4] = [
    ("p_b", 3, "m"),
    ("phi_b", 3, "rad"),
    ("dphi_b", 3, "rad/s"),
    ("q", 5, "rad"),
];
const COMMANDS: [(&str, usize, &str); 2] = [("rotor_thrust", 4, "N"), ("joint_torque", 5, "N.m")];

impl Fmus {
    /// Loads the three FMUs and checks their interfaces.
    pub fn load(trajectory: &Path, controller: &Path, plant: &Path) -> Result<Self, HarnessError> {
        let f = Fmus {
            trajectory: LoadedFmu::load(trajectory)?,
            controller: LoadedFmu::load(controller)?,
            plant: LoadedFmu::load(plant)?,
        };
        for (fmu, id) in [
            (&f.trajectory, "AerialArmTrajectory"),
            (&f.controller, "AerialArmController"),
            (&f.plant, "AerialArmPlant"),
        ] {
            if fmu.identifier != id {
                return Err(fmu_error(
                    &fmu.path,
                    format!("modelIdentifier is `{}`, expected `{id}`", fmu.identifier),
                ));
            }
        }
        for (name, n, unit) in REFERENCE {
            f.trajectory.check_array(name, n, Causality::Output, unit)?;
            f.controller.check_array(name, n, Causality::Input, unit)?;
        }
        for (name, n, unit) in MEASURED {
            f.plant.check_array(name, n, Causality::Output, unit)?;
            f.controller.check_array(name, n, Causality::Input, unit)?;
        }
        for (name, n, unit) in COMMANDS {
            f.controller.check_array(name, n, Causality::Output, unit)?;
            f.plant.check_array(name, n, Causality::Input, unit)?;
        }
        f.plant.check_array("p_e", 3, Causality::Output, "m")?;
        f.plant.check_array("q_e", 4, Causality::Output, "1")?;
        f.plant.check_array("true_p_b", 3, Causality::Output, "m")?;
        f.plant
            .check_array("true_phi_b", 3, Causality::Output, "rad")?;
        f.plant.check_array("true_q", 5, Causality::Output, "rad")?;
        Ok(f)
    }
}

/// A parameter value to set, typed by the variable.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Real.
    Real(f64),
    /// Integer or enumeration.
    Integer(i32),
    /// Boolean.
    Boolean(bool),
}

/// Converts a scenario value for a variable of this FMU (enumeration items by name).
pub fn typed(fmu: &LoadedFmu, name: &str, v: &toml::Value) -> Result<Value, HarnessError> {
    let var = fmu.require(name)?;
    let bad = || {
        fmu_error(
            &fmu.path,
            format!("`{name}` is {:?}; the scenario gives {v}", var.kind),
        )
    };
    Ok(match (&var.kind, v) {
        (Kind::Real, toml::Value::Float(x)) => Value::Real(*x),
        (Kind::Real, toml::Value::Integer(x)) => Value::Real(*x as f64),
        (Kind::Integer, toml::Value::Integer(x)) => {
            Value::Integer(i32::try_from(*x).map_err(|_| bad())?)
        }
        (Kind::Boolean, toml::Value::Boolean(b)) => Value::Boolean(*b),
        (Kind::Enumeration(items), toml::Value::String(s)) => Value::Integer(
            items
                .iter()
                .position(|i| i == s)
                .map(|p| p as i32 + 1)
                .ok_or_else(|| {
                    fmu_error(
                        &fmu.path,
                        format!("`{name}`: `{s}` is not one of {}", items.join(", ")),
                    )
                })?,
        ),
        (Kind::Enumeration(_), toml::Value::Integer(x)) => {
            Value::Integer(i32::try_from(*x).map_err(|_| bad())?)
        }
        _ => return Err(bad()),
    })
}

/// One running instance with its connections.
pub struct Slave {
    /// Component name (`trajectory`, `controller`, `plant`).
    pub name: &'static str,
    /// Instance name (the component name and the run's tag): the FMU's log target.
    instance_name: String,
    /// Whether a call failed (the instance is then only freed, not terminated).
    failed: bool,
    instance: Instance<CS>,
    /// Inputs: `(own vr, source slave index, index into the source's exported outputs)`.
    inputs: Vec<(u32, usize, usize)>,
    /// The outputs other slaves read.
    pub exported: Vec<u32>,
    /// Their names.
    exported_names: Vec<String>,
    /// The last values of `exported`.
    pub exported_values: Vec<f64>,
    input_vrs: Vec<u32>,
    input_values: Vec<f64>,
    feedthrough: bool,
}

/// A call's result as a `HarnessError`, with what the instance logged about it.
fn fmi_call<T>(
    instance_name: &str,
    component: &str,
    what: &str,
    r: Result<T, fmi::fmi2::Fmi2Error>,
) -> Result<T, HarnessError> {
    r.map_err(|e| HarnessError::Fmi {
        component: component.to_owned(),
        call: what.to_owned(),
        status: e.to_string(),
        message: crate::fmu_log::take(instance_name),
    })
}

impl Slave {
    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), HarnessError> {
        fmi_call(
            &self.instance_name,
            self.name,
            "fmi2GetReal",
            self.instance.get_real(vrs, out),
        )
        .map(|_| ())
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), HarnessError> {
        fmi_call(
            &self.instance_name,
            self.name,
            "fmi2GetInteger",
            self.instance.get_integer(vrs, out),
        )
        .map(|_| ())
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), HarnessError> {
        fmi_call(
            &self.instance_name,
            self.name,
            "fmi2GetBoolean",
            self.instance.get_boolean(vrs, out),
        )
        .map(|_| ())
    }

    fn set(&mut self, name: &str, vr: u32, v: &Value) -> Result<(), HarnessError> {
        let (call, r) = match v {
            Value::Real(x) => ("fmi2SetReal", self.instance.set_real(&[vr], &[*x])),
            Value::Integer(x) => ("fmi2SetInteger", self.instance.set_integer(&[vr], &[*x])),
            Value::Boolean(x) => (
                "fmi2SetBoolean",
                self.instance.set_boolean(&[vr], &[i32::from(*x)]),
            ),
        };
        let what = format!("{call} `{name}` = {v:?}");
        fmi_call(&self.instance_name, self.name, &what, r).map(|_| ())
    }
}

/// The connected loop of three instances.
pub struct Loop {
    /// trajectory, controller, plant.
    pub slaves: Vec<Slave>,
    order: Vec<usize>,
    time: f64,
    step: f64,
}

impl Drop for Loop {
    fn drop(&mut self) {
        crate::fmu_log::forget(self.slaves.iter().map(|s| s.instance_name.as_str()));
    }
}

/// Indices of the slaves in [`Loop::slaves`].
pub const TRAJECTORY: usize = 0;
/// Controller.
pub const CONTROLLER: usize = 1;
/// Plant.
pub const PLANT: usize = 2;

impl Loop {
    /// Instantiates the three FMUs, applies the parameters (by name, in Initialization Mode,
    /// after `fmi2SetupExperiment`), initialises the connected loop and leaves Initialization
    /// Mode. `tag` distinguishes instance names (campaign runs).
    pub fn new(
        fmus: &Fmus,
        parameters: [&[(String, Value)]; 3],
        start: f64,
        stop: f64,
        step: f64,
        tag: &str,
    ) -> Result<Self, HarnessError> {
        crate::fmu_log::install();
        // Unique in the process: the messages of this run's instances are this run's only.
        let tag = format!("{tag}{}", crate::fmu_log::unique_tag());
        let loaded = [&fmus.trajectory, &fmus.controller, &fmus.plant];
        let names = ["trajectory", "controller", "plant"];
        let mut slaves = Vec::new();
        for (k, fmu) in loaded.iter().enumerate() {
            let name = format!("{}{tag}", names[k]);
            let instance = fmu
                .import
                .instantiate_cs(&name, false, false)
                .map_err(|e| {
                    let why =
                        crate::fmu_log::take(&name).map_or(String::new(), |m| format!(": {m}"));
                    fmu_error(&fmu.path, format!("fmi2Instantiate failed: {e}{why}"))
                })?;
            slaves.push(Slave {
                name: names[k],
                instance_name: format!("{}{tag}", names[k]),
                failed: false,
                instance,
                inputs: Vec::new(),
                exported: Vec::new(),
                exported_names: Vec::new(),
                exported_values: Vec::new(),
                input_vrs: Vec::new(),
                input_values: Vec::new(),
                feedthrough: fmu.feedthrough,
            });
        }
        // Connections: every controller input from the same-named output of the trajectory
        // or the plant; every plant input from the controller (docs/SPEC.md §5).
        for (to, sources) in [
            (CONTROLLER, &[TRAJECTORY, PLANT][..]),
            (PLANT, &[CONTROLLER][..]),
        ] {
            for v in loaded[to]
                .vars
                .iter()
                .filter(|v| v.causality == Causality::Input)
            {
                let found: Vec<(usize, &Var)> = sources
                    .iter()
                    .filter_map(|&s| {
                        loaded[s]
                            .var(&v.name)
                            .filter(|x| x.causality == Causality::Output)
                            .map(|x| (s, x))
                    })
                    .collect();
                let (from, src_var) = match found.as_slice() {
                    [one] => *one,
                    [] => {
                        return Err(fmu_error(
                            &loaded[to].path,
                            format!("input `{}` has no source", v.name),
                        ));
                    }
                    _ => {
                        return Err(fmu_error(
                            &loaded[to].path,
                            format!("input `{}` has more than one source", v.name),
                        ));
                    }
                };
                if v.kind != Kind::Real || src_var.kind != Kind::Real {
                    return Err(fmu_error(
                        &loaded[to].path,
                        format!("input `{}` and its source must both be Real", v.name),
                    ));
                }
                let src = src_var.vr;
                let idx = match slaves[from].exported.iter().position(|&x| x == src) {
                    Some(i) => i,
                    None => {
                        slaves[from].exported.push(src);
                        slaves[from].exported_names.push(v.name.clone());
                        slaves[from].exported.len() - 1
                    }
                };
                slaves[to].inputs.push((v.vr, from, idx));
            }
        }
        for s in &mut slaves {
            s.exported_values = vec![0.0; s.exported.len()];
            s.input_vrs = s.inputs.iter().map(|i| i.0).collect();
            s.input_values = vec![0.0; s.inputs.len()];
        }
        let mut order: Vec<usize> = (0..3).collect();
        order.sort_by_key(|&i| slaves[i].feedthrough);
        let mut lp = Loop {
            slaves,
            order,
            time: start,
            step,
        };
        for (k, s) in lp.slaves.iter_mut().enumerate() {
            fmi_call(
                &s.instance_name,
                s.name,
                "fmi2SetupExperiment",
                s.instance.setup_experiment(None, start, Some(stop)),
            )?;
            fmi_call(
                &s.instance_name,
                s.name,
                "fmi2EnterInitializationMode",
                s.instance.enter_initialization_mode(),
            )?;
            for (name, value) in parameters[k] {
                let vr = loaded[k].require(name)?.vr;
                s.set(name, vr, value)?;
            }
        }
        lp.exchange()?;
        for s in &mut lp.slaves {
            fmi_call(
                &s.instance_name,
                s.name,
                "fmi2ExitInitializationMode",
                s.instance.exit_initialization_mode(),
            )?;
        }
        Ok(lp)
    }

    fn set_inputs(&mut self, i: usize) -> Result<(), HarnessError> {
        let n = self.slaves[i].inputs.len();
        for k in 0..n {
            let (_, from, idx) = self.slaves[i].inputs[k];
            self.slaves[i].input_values[k] = self.slaves[from].exported_values[idx];
        }
        let s = &mut self.slaves[i];
        if n > 0 {
            fmi_call(
                &s.instance_name,
                s.name,
                "fmi2SetReal",
                s.instance.set_real(&s.input_vrs, &s.input_values),
            )?;
        }
        Ok(())
    }

    fn get_outputs(&mut self, i: usize) -> Result<(), HarnessError> {
        let s = &mut self.slaves[i];
        if !s.exported.is_empty() {
            fmi_call(
                &s.instance_name,
                s.name,
                "fmi2GetReal",
                s.instance.get_real(&s.exported, &mut s.exported_values),
            )?;
            if let Some(k) = s.exported_values.iter().position(|x| !x.is_finite()) {
                return Err(HarnessError::NonFinite {
                    component: s.name.to_owned(),
                    name: s.exported_names[k].clone(),
                    value: s.exported_values[k],
                });
            }
        }
        Ok(())
    }

    /// The exchange at a communication point: outputs without feedthrough, then the
    /// feedthrough slave after its inputs, then the remaining inputs.
    pub fn exchange(&mut self) -> Result<(), HarnessError> {
        for k in 0..self.order.len() {
            let i = self.order[k];
            if self.slaves[i].feedthrough {
                self.set_inputs(i)?;
            }
            self.get_outputs(i)?;
        }
        for k in 0..self.order.len() {
            let i = self.order[k];
            if !self.slaves[i].feedthrough {
                self.set_inputs(i)?;
            }
        }
        Ok(())
    }

    /// Steps every slave from the current time by the step.
    pub fn do_step(&mut self) -> Result<(), HarnessError> {
        for &i in &self.order {
            let s = &mut self.slaves[i];
            fmi_call(
                &s.instance_name,
                s.name,
                "fmi2DoStep",
                s.instance.do_step(self.time, self.step, true),
            )?;
        }
        self.time += self.step;
        Ok(())
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Marks the slave an error came from as failed: it is in its error state, where
    /// fmi2Terminate is not allowed.
    pub fn mark_failed(&mut self, e: &HarnessError) {
        if let HarnessError::Fmi { component, .. } | HarnessError::NonFinite { component, .. } = e {
            for s in self.slaves.iter_mut().filter(|s| s.name == component) {
                s.failed = true;
            }
        }
    }

    /// Terminates the instances that did not fail (all are freed on drop).
    pub fn terminate(&mut self) {
        for s in self.slaves.iter_mut().filter(|s| !s.failed) {
            let _ = s.instance.terminate();
        }
    }
}
