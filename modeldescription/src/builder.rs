//! A builder that assigns dense value references per base type and keeps the unit and type
//! tables in step with the variables that use them.

use std::collections::BTreeSet;

use crate::declaration::{
    BaseType, Capabilities, Causality, Declaration, DefaultExperiment, Initial, SimpleType, Start,
    Unit, Variability, Variable, standard_log_categories,
};

/// The units this project uses: name and exponents of (kg, m, s, rad), with the quantity of the
/// `SimpleType` generated for it, if any.
const UNITS: &[(&str, [i32; 4], Option<&str>)] = &[
    ("1", [0, 0, 0, 0], None),
    ("m", [0, 1, 0, 0], Some("Length")),
    ("m/s", [0, 1, -1, 0], Some("Velocity")),
    ("m/s2", [0, 1, -2, 0], Some("Acceleration")),
    ("rad", [0, 0, 0, 1], Some("Angle")),
    ("rad/s", [0, 0, -1, 1], Some("AngularVelocity")),
    ("rad/s2", [0, 0, -2, 1], Some("AngularAcceleration")),
    ("N", [1, 1, -2, 0], Some("Force")),
    ("N.m", [1, 2, -2, 0], Some("Torque")),
    ("N.s/m", [1, 0, -1, 0], Some("DampingCoefficient")),
    ("kg", [1, 0, 0, 0], Some("Mass")),
    ("kg.m2", [1, 2, 0, 0], Some("MomentOfInertia")),
    ("s", [0, 0, 1, 0], Some("Time")),
    ("1/s", [0, 0, -1, 0], None),
    ("1/s2", [0, 0, -2, 0], None),
    ("1/s3", [0, 0, -3, 0], None),
    ("J", [1, 2, -2, 0], Some("Energy")),
];

fn type_name(quantity: &str) -> String {
    quantity.to_owned()
}

/// Builds a [`Declaration`].
#[derive(Debug)]
pub struct Builder {
    decl: Declaration,
    units: BTreeSet<&'static str>,
    next: [u32; 3],
}

fn slot(t: BaseType) -> usize {
    match t {
        BaseType::Real => 0,
        BaseType::Integer => 1,
        BaseType::Boolean => 2,
    }
}

/// Name of the `k`-th element (1-based) of array `name`.
pub fn element(name: &str, k: usize) -> String {
    format!("{name}[{k}]")
}

impl Builder {
    /// A new declaration with the standard log categories.
    pub fn new(model_name: &str, model_identifier: &str, description: &str) -> Self {
        Builder {
            decl: Declaration {
                model_name: model_name.into(),
                model_identifier: model_identifier.into(),
                description: description.into(),
                version: env!("CARGO_PKG_VERSION").into(),
                variables: Vec::new(),
                units: Vec::new(),
                types: Vec::new(),
                log_categories: standard_log_categories(),
                default_experiment: None,
                capabilities: Capabilities {
                    variable_step: true,
                },
            },
            units: BTreeSet::new(),
            next: [0; 3],
        }
    }

    /// Sets the default experiment.
    pub fn default_experiment(&mut self, start: f64, stop: f64, step: f64) -> &mut Self {
        self.decl.default_experiment = Some(DefaultExperiment {
            start_time: start,
            stop_time: stop,
            step_size: step,
        });
        self
    }

    /// Whether `fmi2DoStep` accepts any step size.
    pub fn variable_step(&mut self, yes: bool) -> &mut Self {
        self.decl.capabilities.variable_step = yes;
        self
    }

    /// Declares an enumeration type with items `(name, description)`, values 1..=n.
    pub fn enumeration(&mut self, name: &str, description: &str, items: &[(&str, &str)]) {
        self.decl.types.push(SimpleType::Enumeration {
            name: name.into(),
            description: description.into(),
            items: items
                .iter()
                .map(|(a, b)| ((*a).into(), (*b).into()))
                .collect(),
        });
    }

    /// Declares a copy of `v` (another FMU's variable) under `name`, with a value reference of
    /// this declaration and `description`; for a composite FMU that exposes its components'
    /// variables. An enumeration's type must be declared first ([`Builder::simple_type`]).
    pub fn variable_like(&mut self, name: &str, v: &Variable, description: &str) -> u32 {
        let mut v = v.clone();
        v.name = name.into();
        v.description = description.into();
        v.declared_type = None;
        self.push(v)
    }

    /// Declares another declaration's enumeration type, once (a second declaration of the
    /// same name is ignored if equal; it panics if it differs).
    pub fn simple_type(&mut self, t: &SimpleType) {
        if let Some(old) = self.decl.types.iter().find(|x| x.name() == t.name()) {
            assert_eq!(old, t, "two different types named `{}`", t.name());
            return;
        }
        self.decl.types.push(t.clone());
    }

    fn push(&mut self, mut v: Variable) -> u32 {
        let s = slot(v.base_type());
        v.value_reference = self.next[s];
        self.next[s] += 1;
        if let Some(u) = &v.unit {
            let (name, _, quantity) = UNITS
                .iter()
                .find(|(n, _, _)| n == u)
                .unwrap_or_else(|| panic!("unit `{u}` of `{}` is not in the unit table", v.name));
            self.units.insert(name);
            if let Some(q) = quantity {
                v.declared_type = Some(type_name(q));
            }
        }
        let vr = v.value_reference;
        self.decl.variables.push(v);
        vr
    }

    #[allow(clippy::too_many_arguments)]
    fn real(
        &mut self,
        name: String,
        causality: Causality,
        variability: Variability,
        initial: Option<Initial>,
        unit: &str,
        start: Option<f64>,
        description: &str,
        feedthrough: bool,
    ) -> u32 {
        self.push(Variable {
            name,
            value_reference: 0,
            description: description.into(),
            causality,
            variability,
            initial,
            start: Start::Real(start),
            unit: Some(unit.into()),
            declared_type: None,
            min: None,
            max: None,
            feedthrough,
        })
    }

    /// A fixed `Real` parameter.
    pub fn parameter(&mut self, name: &str, unit: &str, start: f64, description: &str) -> u32 {
        self.real(
            name.into(),
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            unit,
            Some(start),
            description,
            false,
        )
    }

    /// A fixed `Real` parameter with bounds.
    pub fn parameter_in(
        &mut self,
        name: &str,
        unit: &str,
        start: f64,
        min: Option<f64>,
        max: Option<f64>,
        description: &str,
    ) -> u32 {
        let vr = self.parameter(name, unit, start, description);
        let v = self.decl.variables.last_mut().expect("just pushed");
        v.min = min;
        v.max = max;
        vr
    }

    /// A tunable `Real` parameter with bounds: the importer may also set it in Step Complete,
    /// between communication steps (FMI 2.0.4 §2.2.7, variability `tunable`; causality
    /// `parameter`, initial `exact`).
    pub fn tunable_parameter_in(
        &mut self,
        name: &str,
        unit: &str,
        start: f64,
        min: Option<f64>,
        max: Option<f64>,
        description: &str,
    ) -> u32 {
        let vr = self.parameter_in(name, unit, start, min, max, description);
        let v = self.decl.variables.last_mut().expect("just pushed");
        v.variability = Variability::Tunable;
        vr
    }

    /// Fixed `Real` parameters `name[1..=n]`.
    pub fn parameters(
        &mut self,
        name: &str,
        unit: &str,
        start: &[f64],
        description: &str,
    ) -> Vec<u32> {
        start
            .iter()
            .enumerate()
            .map(|(k, s)| {
                self.parameter(
                    &element(name, k + 1),
                    unit,
                    *s,
                    &format!("{description} [{}]", k + 1),
                )
            })
            .collect()
    }

    /// `Real` inputs `name[1..=n]` with start values.
    pub fn inputs(&mut self, name: &str, unit: &str, start: &[f64], description: &str) -> Vec<u32> {
        start
            .iter()
            .enumerate()
            .map(|(k, s)| {
                self.real(
                    element(name, k + 1),
                    Causality::Input,
                    Variability::Continuous,
                    None,
                    unit,
                    Some(*s),
                    &format!("{description} [{}]", k + 1),
                    false,
                )
            })
            .collect()
    }

    /// A `Real` output.
    pub fn output(&mut self, name: &str, unit: &str, feedthrough: bool, description: &str) -> u32 {
        self.real(
            name.into(),
            Causality::Output,
            Variability::Continuous,
            Some(Initial::Calculated),
            unit,
            None,
            description,
            feedthrough,
        )
    }

    /// `Real` outputs `name[1..=n]`.
    pub fn outputs(
        &mut self,
        name: &str,
        n: usize,
        unit: &str,
        feedthrough: bool,
        description: &str,
    ) -> Vec<u32> {
        (1..=n)
            .map(|k| {
                self.output(
                    &element(name, k),
                    unit,
                    feedthrough,
                    &format!("{description} [{k}]"),
                )
            })
            .collect()
    }

    /// A `Boolean` output.
    pub fn bool_output(&mut self, name: &str, feedthrough: bool, description: &str) -> u32 {
        self.push(Variable {
            name: name.into(),
            value_reference: 0,
            description: description.into(),
            causality: Causality::Output,
            variability: Variability::Discrete,
            initial: Some(Initial::Calculated),
            start: Start::Boolean(None),
            unit: None,
            declared_type: None,
            min: None,
            max: None,
            feedthrough,
        })
    }

    /// A fixed `Boolean` parameter.
    pub fn bool_parameter(&mut self, name: &str, start: bool, description: &str) -> u32 {
        self.push(Variable {
            name: name.into(),
            value_reference: 0,
            description: description.into(),
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            start: Start::Boolean(Some(start)),
            unit: None,
            declared_type: None,
            min: None,
            max: None,
            feedthrough: false,
        })
    }

    /// A fixed `Integer` parameter in `[min, max]`.
    pub fn int_parameter(
        &mut self,
        name: &str,
        start: i32,
        min: i32,
        max: i32,
        description: &str,
    ) -> u32 {
        self.push(Variable {
            name: name.into(),
            value_reference: 0,
            description: description.into(),
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            start: Start::Integer(Some(start)),
            unit: None,
            declared_type: None,
            min: Some(min.into()),
            max: Some(max.into()),
            feedthrough: false,
        })
    }

    /// A fixed enumeration parameter of a declared enumeration type (value reference in the
    /// `Integer` space).
    pub fn enum_parameter(
        &mut self,
        name: &str,
        declared_type: &str,
        start: i32,
        description: &str,
    ) -> u32 {
        let n = self
            .decl
            .types
            .iter()
            .find_map(|t| match t {
                SimpleType::Enumeration { name, items, .. } if name == declared_type => {
                    Some(items.len())
                }
                _ => None,
            })
            .unwrap_or_else(|| panic!("enumeration `{declared_type}` is not declared"));
        self.push(Variable {
            name: name.into(),
            value_reference: 0,
            description: description.into(),
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            start: Start::Enumeration {
                declared_type: declared_type.into(),
                start: Some(start),
            },
            unit: None,
            declared_type: None,
            min: Some(1.0),
            max: Some(n as f64),
            feedthrough: false,
        })
    }

    /// The finished declaration; panics if it is inconsistent (a programming error that the
    /// FMU crates' tests catch).
    pub fn finish(mut self) -> Declaration {
        for (name, e, quantity) in UNITS {
            if self.units.contains(name) {
                self.decl.units.push(Unit {
                    name: (*name).into(),
                    kg: e[0],
                    m: e[1],
                    s: e[2],
                    rad: e[3],
                });
                if let Some(q) = quantity {
                    self.decl.types.push(SimpleType::Real {
                        name: type_name(q),
                        quantity: (*q).into(),
                        unit: (*name).into(),
                    });
                }
            }
        }
        if let Err(e) = self.decl.check() {
            panic!("inconsistent declaration of {}: {e}", self.decl.model_name);
        }
        self.decl
    }
}
