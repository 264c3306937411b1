//! The one declaration of an FMU's variables. Value references, start values, the get/set
//! dispatch of the FMI layer, `modelDescription.xml` and the HTML documentation all come from it.

use serde::{Deserialize, Serialize};

/// FMI 2.0 causality (FMI 2.0.4 §2.2.7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Causality {
    /// Independently settable parameter.
    Parameter,
    /// Parameter computed from other parameters.
    CalculatedParameter,
    /// Input.
    Input,
    /// Output.
    Output,
    /// Local variable, exposed for inspection.
    Local,
}

/// FMI 2.0 variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Fixed after initialisation.
    Fixed,
    /// Changeable at communication points (parameters only).
    Tunable,
    /// Changes only at communication points.
    Discrete,
    /// Changes continuously.
    Continuous,
}

/// FMI 2.0 `initial` attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Initial {
    /// The start value is the value.
    Exact,
    /// The start value is a guess.
    Approx,
    /// Computed by the FMU.
    Calculated,
}

/// The base type of a variable and its start value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Start {
    /// `Real` (unit in [`Variable::unit`]).
    Real(Option<f64>),
    /// `Integer`.
    Integer(Option<i32>),
    /// `Boolean`.
    Boolean(Option<bool>),
    /// `Enumeration` of the named simple type (values 1..=n).
    Enumeration {
        /// Name of the `SimpleType`.
        declared_type: String,
        /// Start value.
        start: Option<i32>,
    },
}

/// The four FMI 2.0 value-reference spaces (value references are unique per base type).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BaseType {
    /// `fmi2GetReal`/`fmi2SetReal`.
    Real,
    /// `fmi2GetInteger`/`fmi2SetInteger` (also enumerations).
    Integer,
    /// `fmi2GetBoolean`/`fmi2SetBoolean`.
    Boolean,
}

impl Start {
    /// The value-reference space.
    pub fn base_type(&self) -> BaseType {
        match self {
            Start::Real(_) => BaseType::Real,
            Start::Integer(_) | Start::Enumeration { .. } => BaseType::Integer,
            Start::Boolean(_) => BaseType::Boolean,
        }
    }
}

/// One scalar variable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variable {
    /// Structured name (`p_b[1]`, `gains.K_pP[2]`).
    pub name: String,
    /// Value reference within its base type.
    pub value_reference: u32,
    /// What it is, with its unit.
    pub description: String,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// `initial`, when the combination allows one.
    pub initial: Option<Initial>,
    /// Type and start value.
    pub start: Start,
    /// Unit (`Real` only), one of the declaration's units.
    pub unit: Option<String>,
    /// `SimpleType` of a `Real` (physical quantity).
    pub declared_type: Option<String>,
    /// Smallest allowed value.
    pub min: Option<f64>,
    /// Largest allowed value.
    pub max: Option<f64>,
    /// For outputs: whether the value at a communication point depends on the inputs at that
    /// point (direct feedthrough). Drives `ModelStructure/Outputs` dependencies.
    pub feedthrough: bool,
}

impl Variable {
    /// The value-reference space.
    pub fn base_type(&self) -> BaseType {
        self.start.base_type()
    }
}

/// A unit as SI base-unit exponents (FMI 2.0 `BaseUnit`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unit {
    /// Name (`m/s2`, `N.m`).
    pub name: String,
    /// Exponents of kg, m, s, rad.
    pub kg: i32,
    /// Exponent of m.
    pub m: i32,
    /// Exponent of s.
    pub s: i32,
    /// Exponent of rad.
    pub rad: i32,
}

/// A `SimpleType`: a physical quantity of `Real` type, or an enumeration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SimpleType {
    /// A `Real` quantity with its unit.
    Real {
        /// Type name.
        name: String,
        /// Quantity (`Length`).
        quantity: String,
        /// Unit.
        unit: String,
    },
    /// An enumeration whose items have values 1..=n.
    Enumeration {
        /// Type name.
        name: String,
        /// What it selects.
        description: String,
        /// `(name, description)` of each item, in value order from 1.
        items: Vec<(String, String)>,
    },
}

impl SimpleType {
    /// The type's name.
    pub fn name(&self) -> &str {
        match self {
            SimpleType::Real { name, .. } | SimpleType::Enumeration { name, .. } => name,
        }
    }
}

/// `DefaultExperiment`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DefaultExperiment {
    /// Start time (s).
    pub start_time: f64,
    /// Stop time (s).
    pub stop_time: f64,
    /// Communication step (s).
    pub step_size: f64,
}

/// A log category (FMI 2.0 `LogCategories/Category`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogCategory {
    /// Name.
    pub name: String,
    /// What is logged under it.
    pub description: String,
}

/// The log categories every FMU of this project declares.
pub fn standard_log_categories() -> Vec<LogCategory> {
    [
        ("logStatusError", "Errors: calls that return fmi2Error."),
        ("logStatusFatal", "Fatal errors: caught panics (fmi2Fatal)."),
        ("logStatusWarning", "Warnings (fmi2Warning)."),
        ("logStatusDiscard", "Discarded calls (fmi2Discard)."),
        (
            "logEvents",
            "Mode changes: initialisation, reset, termination, state restore.",
        ),
        ("logCalls", "Every call of an FMI function."),
        ("logAll", "Everything."),
    ]
    .into_iter()
    .map(|(n, d)| LogCategory {
        name: n.into(),
        description: d.into(),
    })
    .collect()
}

/// Co-Simulation capability flags.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Capabilities {
    /// `canHandleVariableCommunicationStepSize`.
    pub variable_step: bool,
}

/// The whole declaration of one FMU.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Declaration {
    /// `modelName`.
    pub model_name: String,
    /// `modelIdentifier`: the shared library's name.
    pub model_identifier: String,
    /// One-line description.
    pub description: String,
    /// Model version.
    pub version: String,
    /// Variables in `ModelVariables` order.
    pub variables: Vec<Variable>,
    /// Units used by the variables.
    pub units: Vec<Unit>,
    /// Simple types used by the variables.
    pub types: Vec<SimpleType>,
    /// Log categories.
    pub log_categories: Vec<LogCategory>,
    /// Default experiment.
    pub default_experiment: Option<DefaultExperiment>,
    /// Co-Simulation capabilities.
    pub capabilities: Capabilities,
}

impl Declaration {
    /// The variable with this name.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The variable with this base type and value reference.
    pub fn by_reference(&self, t: BaseType, vr: u32) -> Option<&Variable> {
        self.variables
            .iter()
            .find(|v| v.base_type() == t && v.value_reference == vr)
    }

    /// Number of value references of a base type (they are dense: 0..n).
    pub fn count(&self, t: BaseType) -> usize {
        self.variables.iter().filter(|v| v.base_type() == t).count()
    }

    /// The instantiation token: a SHA-256 of the whole declaration (names, references,
    /// causalities, start values, units, types, ...), formatted as a UUID. Any change to the
    /// interface changes it, so an importer cannot pair an XML with a binary of another build.
    pub fn guid(&self) -> String {
        use sha2::{Digest, Sha256};
        let canonical = serde_json::to_vec(self).expect("a declaration always serialises");
        let h = Sha256::digest(&canonical);
        let hex: String = h.iter().take(16).map(|b| format!("{b:02x}")).collect();
        format!(
            "{{{}-{}-{}-{}-{}}}",
            &hex[0..8],
            &hex[8..12],
            &hex[12..16],
            &hex[16..20],
            &hex[20..32]
        )
    }

    /// Checks the declaration's own consistency: unique names, dense value references per
    /// base type, units and types declared, valid causality/variability/initial combinations
    /// (FMI 2.0.4 Table in §2.2.7), start values where required.
    pub fn check(&self) -> Result<(), String> {
        let mut names = std::collections::HashSet::new();
        for v in &self.variables {
            if !names.insert(v.name.as_str()) {
                return Err(format!("duplicate variable name `{}`", v.name));
            }
            if let Some(u) = &v.unit
                && !self.units.iter().any(|x| &x.name == u)
            {
                return Err(format!("`{}` uses undeclared unit `{u}`", v.name));
            }
            let dt = match &v.start {
                Start::Enumeration { declared_type, .. } => Some(declared_type),
                _ => v.declared_type.as_ref(),
            };
            if let Some(t) = dt
                && !self.types.iter().any(|x| x.name() == t)
            {
                return Err(format!("`{}` uses undeclared type `{t}`", v.name));
            }
            let has_start = match &v.start {
                Start::Real(s) => s.is_some(),
                Start::Integer(s) => s.is_some(),
                Start::Boolean(s) => s.is_some(),
                Start::Enumeration { start, .. } => start.is_some(),
            };
            let needs_start = matches!(v.causality, Causality::Parameter | Causality::Input)
                || v.variability == Variability::Constant
                || matches!(v.initial, Some(Initial::Exact) | Some(Initial::Approx));
            if needs_start != has_start {
                return Err(format!(
                    "`{}`: a start value is {} for causality {:?}, initial {:?}",
                    v.name,
                    if needs_start {
                        "required"
                    } else {
                        "not allowed"
                    },
                    v.causality,
                    v.initial
                ));
            }
            use Causality as C;
            use Variability as V;
            let ok = match (v.causality, v.variability) {
                (C::Parameter, V::Fixed | V::Tunable) => v.initial == Some(Initial::Exact),
                (C::CalculatedParameter, V::Fixed | V::Tunable) => {
                    matches!(v.initial, Some(Initial::Calculated) | Some(Initial::Approx))
                }
                (C::Input, V::Discrete | V::Continuous) => v.initial.is_none(),
                (C::Output, V::Constant) => v.initial.is_none(),
                (C::Output | C::Local, V::Discrete | V::Continuous) => v.initial.is_some(),
                (C::Local, V::Constant) => v.initial.is_none(),
                _ => false,
            };
            if !ok {
                return Err(format!(
                    "`{}`: causality {:?} with variability {:?} and initial {:?} is not a valid FMI 2.0 combination",
                    v.name, v.causality, v.variability, v.initial
                ));
            }
        }
        for t in [BaseType::Real, BaseType::Integer, BaseType::Boolean] {
            let mut vrs: Vec<u32> = self
                .variables
                .iter()
                .filter(|v| v.base_type() == t)
                .map(|v| v.value_reference)
                .collect();
            vrs.sort_unstable();
            if vrs.iter().enumerate().any(|(i, &vr)| vr as usize != i) {
                return Err(format!("value references of {t:?} are not 0..n"));
            }
        }
        Ok(())
    }
}
