//! `modelDescription.xml` (FMI 2.0 Co-Simulation) from a [`Declaration`], through serde structs
//! that mirror the FMI 2.0 schema and quick-xml's serializer.

use serde::Serialize;

use crate::declaration::{Causality, Declaration, Initial, SimpleType, Start, Unit, Variability};

/// Formats a float in the shortest form that reads back to the same value (`{:?}`: `0.1`,
/// `2.1e-5`), which is a valid `xs:double`.
fn num(x: f64) -> String {
    format!("{x:?}")
}

#[derive(Serialize)]
#[serde(rename = "fmiModelDescription")]
struct Md {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: String,
    #[serde(rename = "@guid")]
    guid: String,
    #[serde(rename = "@description")]
    description: String,
    #[serde(rename = "@author")]
    author: &'static str,
    #[serde(rename = "@version")]
    version: String,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "@variableNamingConvention")]
    naming: &'static str,
    #[serde(rename = "@numberOfEventIndicators")]
    event_indicators: u32,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSim,
    #[serde(rename = "UnitDefinitions")]
    units: Units,
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Types::is_empty")]
    types: Types,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment", skip_serializing_if = "Option::is_none")]
    default_experiment: Option<DefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    structure: ModelStructure,
}

#[derive(Serialize)]
struct CoSim {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: String,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@canInterpolateInputs")]
    interpolate: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    asynchronous: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    no_memory_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    directional_derivative: bool,
}

#[derive(Serialize)]
struct Units {
    #[serde(rename = "Unit")]
    units: Vec<UnitXml>,
}

#[derive(Serialize)]
struct UnitXml {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "BaseUnit")]
    base: BaseUnit,
}

/// The attributes of a `BaseUnit` element: the same in FMI 2.0's `modelDescription.xml`
/// (`BaseUnit`) and SSP 1.0's SSD (`ssc:BaseUnit`), so both writers serialise this one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaseUnit {
    #[serde(rename = "@kg", skip_serializing_if = "is_zero")]
    kg: i32,
    #[serde(rename = "@m", skip_serializing_if = "is_zero")]
    m: i32,
    #[serde(rename = "@s", skip_serializing_if = "is_zero")]
    s: i32,
    #[serde(rename = "@rad", skip_serializing_if = "is_zero")]
    rad: i32,
}

impl From<&Unit> for BaseUnit {
    fn from(u: &Unit) -> Self {
        BaseUnit {
            kg: u.kg,
            m: u.m,
            s: u.s,
            rad: u.rad,
        }
    }
}

fn is_zero(x: &i32) -> bool {
    *x == 0
}

#[derive(Serialize)]
struct Types {
    #[serde(rename = "SimpleType")]
    types: Vec<SimpleTypeXml>,
}

impl Types {
    fn is_empty(&self) -> bool {
        self.types.is_empty()
    }
}

#[derive(Serialize)]
struct SimpleTypeXml {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    description: Option<String>,
    #[serde(rename = "$value")]
    kind: SimpleKind,
}

#[derive(Serialize)]
enum SimpleKind {
    Real {
        #[serde(rename = "@quantity")]
        quantity: String,
        #[serde(rename = "@unit")]
        unit: String,
    },
    Enumeration {
        #[serde(rename = "Item")]
        items: Vec<Item>,
    },
}

#[derive(Serialize)]
struct Item {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@value")]
    value: i32,
    #[serde(rename = "@description")]
    description: String,
}

#[derive(Serialize)]
struct LogCategories {
    #[serde(rename = "Category")]
    categories: Vec<Category>,
}

#[derive(Serialize)]
struct Category {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@description")]
    description: String,
}

#[derive(Serialize)]
struct DefaultExperiment {
    #[serde(rename = "@startTime")]
    start: String,
    #[serde(rename = "@stopTime")]
    stop: String,
    #[serde(rename = "@stepSize")]
    step: String,
}

#[derive(Serialize)]
struct ModelVariables {
    #[serde(rename = "ScalarVariable")]
    variables: Vec<ScalarVariable>,
}

#[derive(Serialize)]
struct ScalarVariable {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description")]
    description: String,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    initial: Option<&'static str>,
    #[serde(rename = "$value")]
    kind: VarKind,
}

#[derive(Serialize)]
enum VarKind {
    Real {
        #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none")]
        declared_type: Option<String>,
        #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
        unit: Option<String>,
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<String>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<String>,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<String>,
    },
    Integer {
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<i64>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<i64>,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<i32>,
    },
    Boolean {
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<bool>,
    },
    Enumeration {
        #[serde(rename = "@declaredType")]
        declared_type: String,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<i32>,
    },
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "Outputs")]
    outputs: Unknowns,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Unknowns,
}

#[derive(Serialize)]
struct Unknowns {
    #[serde(rename = "Unknown")]
    unknowns: Vec<Unknown>,
}

#[derive(Serialize)]
struct Unknown {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
}

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
    }
}

pub(crate) fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Constant => "constant",
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

fn initial(i: Initial) -> &'static str {
    match i {
        Initial::Exact => "exact",
        Initial::Approx => "approx",
        Initial::Calculated => "calculated",
    }
}

/// The `modelDescription.xml` of a declaration.
pub fn model_description(d: &Declaration) -> String {
    let inputs: Vec<usize> = d
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Input)
        .map(|(i, _)| i + 1)
        .collect();
    let input_list = inputs
        .iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(" ");
    let outputs = d
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, v)| Unknown {
            index: i + 1,
            // FMI 2.0 §2.2.8: the inputs this output depends on at a communication point;
            // "" when it depends on none.
            dependencies: Some(if v.feedthrough {
                input_list.clone()
            } else {
                String::new()
            }),
        })
        .collect();
    // Every output and calculated parameter is computed in Initialization Mode; without a
    // dependencies attribute it may depend on every known.
    let initial_unknowns = d
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| {
            (v.causality == Causality::Output
                && matches!(v.initial, Some(Initial::Calculated) | Some(Initial::Approx)))
                || v.causality == Causality::CalculatedParameter
        })
        .map(|(i, _)| Unknown {
            index: i + 1,
            dependencies: None,
        })
        .collect();
    let md = Md {
        fmi_version: "2.0",
        model_name: d.model_name.clone(),
        guid: d.guid(),
        description: d.description.clone(),
        author: "aerial-arm developers",
        version: d.version.clone(),
        generation_tool: format!("aerial-arm-modeldescription {}", env!("CARGO_PKG_VERSION")),
        naming: "structured",
        event_indicators: 0,
        co_simulation: CoSim {
            model_identifier: d.model_identifier.clone(),
            needs_execution_tool: false,
            variable_step: d.capabilities.variable_step,
            interpolate: false,
            max_output_derivative_order: 0,
            asynchronous: false,
            once_per_process: false,
            no_memory_functions: true,
            get_set_state: true,
            serialize_state: true,
            directional_derivative: false,
        },
        units: Units {
            units: d
                .units
                .iter()
                .map(|u| UnitXml {
                    name: u.name.clone(),
                    base: u.into(),
                })
                .collect(),
        },
        types: Types {
            types: d
                .types
                .iter()
                .map(|t| match t {
                    SimpleType::Real {
                        name,
                        quantity,
                        unit,
                    } => SimpleTypeXml {
                        name: name.clone(),
                        description: None,
                        kind: SimpleKind::Real {
                            quantity: quantity.clone(),
                            unit: unit.clone(),
                        },
                    },
                    SimpleType::Enumeration {
                        name,
                        description,
                        items,
                    } => SimpleTypeXml {
                        name: name.clone(),
                        description: Some(description.clone()),
                        kind: SimpleKind::Enumeration {
                            items: items
                                .iter()
                                .enumerate()
                                .map(|(k, (n, desc))| Item {
                                    name: n.clone(),
                                    value: k as i32 + 1,
                                    description: desc.clone(),
                                })
                                .collect(),
                        },
                    },
                })
                .collect(),
        },
        log_categories: LogCategories {
            categories: d
                .log_categories
                .iter()
                .map(|c| Category {
                    name: c.name.clone(),
                    description: c.description.clone(),
                })
                .collect(),
        },
        default_experiment: d.default_experiment.map(|e| DefaultExperiment {
            start: num(e.start_time),
            stop: num(e.stop_time),
            step: num(e.step_size),
        }),
        variables: ModelVariables {
            variables: d
                .variables
                .iter()
                .map(|v| ScalarVariable {
                    name: v.name.clone(),
                    value_reference: v.value_reference,
                    description: v.description.clone(),
                    causality: causality(v.causality),
                    variability: variability(v.variability),
                    initial: v
                        .initial
                        .filter(|_| v.causality != Causality::Input)
                        .map(initial),
                    kind: match &v.start {
                        Start::Real(s) => VarKind::Real {
                            declared_type: v.declared_type.clone(),
                            unit: v.unit.clone(),
                            min: v.min.map(num),
                            max: v.max.map(num),
                            start: s.map(num),
                        },
                        Start::Integer(s) => VarKind::Integer {
                            min: v.min.map(|x| x as i64),
                            max: v.max.map(|x| x as i64),
                            start: *s,
                        },
                        Start::Boolean(s) => VarKind::Boolean { start: *s },
                        Start::Enumeration {
                            declared_type,
                            start,
                        } => VarKind::Enumeration {
                            declared_type: declared_type.clone(),
                            start: *start,
                        },
                    },
                })
                .collect(),
        },
        structure: ModelStructure {
            outputs: Unknowns { unknowns: outputs },
            initial_unknowns: Unknowns {
                unknowns: initial_unknowns,
            },
        },
    };
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let mut ser = quick_xml::se::Serializer::new(&mut out);
    ser.indent(' ', 2);
    md.serialize(ser).expect("the model description serialises");
    out.push('\n');
    out
}
