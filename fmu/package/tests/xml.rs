//! The three generated `modelDescription.xml`, read back with an independent parser
//! (`fmi_schema`, plus quick-xml's raw reader for the attributes `fmi_schema` does not model:
//! `unit`, `min`, `max` of `Real`, and enumeration starts), against their declarations.

use std::collections::{BTreeSet, HashMap};
use std::str::FromStr;

use aerial_arm_fmus::packages;
use aerial_arm_modeldescription::{
    Causality, Declaration, Initial, SimpleType, Start, Variability, model_description,
};
use fmi_schema::fmi2::{
    Causality as XCausality, Fmi2ModelDescription, Initial as XInitial, ScalarVariableElement,
    SimpleTypeElement, Variability as XVariability,
};
use quick_xml::events::Event;

/// The attributes of each ScalarVariable's type element (`Real`, `Integer`, ...), by variable
/// name, with the element's name under the key `"element"`.
fn type_attributes(xml: &str) -> HashMap<String, HashMap<String, String>> {
    let mut r = quick_xml::Reader::from_str(xml);
    let mut out = HashMap::new();
    let mut current: Option<String> = None;
    loop {
        match r.read_event().expect("well-formed XML") {
            Event::Start(e) | Event::Empty(e) => {
                let tag = e.name().as_ref().to_owned();
                let attrs: HashMap<String, String> = e
                    .attributes()
                    .map(|a| {
                        let a = a.expect("attribute");
                        (
                            a.key.as_ref().to_owned(),
                            a.normalized_value(quick_xml::XmlVersion::Implicit1_0)
                                .expect("value")
                                .into_owned(),
                        )
                    })
                    .collect();
                if tag == "ScalarVariable" {
                    current = Some(attrs["name"].clone());
                } else if let Some(name) = current.take() {
                    let mut attrs = attrs;
                    attrs.insert("element".into(), tag);
                    assert!(out.insert(name.clone(), attrs).is_none(), "`{name}` twice");
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    out
}

fn causality(c: Causality) -> XCausality {
    match c {
        Causality::Parameter => XCausality::Parameter,
        Causality::CalculatedParameter => XCausality::CalculatedParameter,
        Causality::Input => XCausality::Input,
        Causality::Output => XCausality::Output,
        Causality::Local => XCausality::Local,
    }
}

fn variability(v: Variability) -> XVariability {
    match v {
        Variability::Constant => XVariability::Constant,
        Variability::Fixed => XVariability::Fixed,
        Variability::Tunable => XVariability::Tunable,
        Variability::Discrete => XVariability::Discrete,
        Variability::Continuous => XVariability::Continuous,
    }
}

fn initial(i: Initial) -> XInitial {
    match i {
        Initial::Exact => XInitial::Exact,
        Initial::Approx => XInitial::Approx,
        Initial::Calculated => XInitial::Calculated,
    }
}

fn check(d: &Declaration, guid: &str) {
    let id = &d.model_identifier;
    let xml = model_description(d);
    let md = Fmi2ModelDescription::from_str(&xml)
        .unwrap_or_else(|e| panic!("{id}: fmi_schema cannot parse the XML: {e:?}"));
    let raw = type_attributes(&xml);
    // Header.
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.guid, guid, "{id}: guid");
    assert_eq!(md.guid, d.guid());
    assert_eq!(md.model_name, d.model_name);
    assert_eq!(md.description.as_deref(), Some(d.description.as_str()));
    assert_eq!(md.variable_naming_convention.as_deref(), Some("structured"));
    assert_eq!(md.number_of_event_indicators, Some(0));
    assert!(md.model_exchange.is_none(), "{id}: Co-Simulation only");
    let cs = md.co_simulation.as_ref().expect("CoSimulation");
    assert_eq!(&cs.model_identifier, id);
    assert_eq!(cs.can_get_and_set_fmu_state, Some(true));
    assert_eq!(cs.can_serialize_fmu_state, Some(true));
    assert_eq!(cs.provides_directional_derivative, Some(false));
    assert_eq!(cs.can_be_instantiated_only_once_per_process, Some(false));
    assert_eq!(cs.can_not_use_memory_management_functions, Some(true));
    assert_eq!(cs.can_interpolate_inputs, Some(false));
    assert_eq!(cs.max_output_derivative_order, Some(0));
    assert_eq!(cs.can_run_asynchronuously, Some(false));
    assert_eq!(cs.needs_execution_tool, Some(false));
    assert_eq!(
        cs.can_handle_variable_communication_step_size,
        Some(d.capabilities.variable_step)
    );
    // Default experiment: 0 to 60 s by 4 ms.
    let e = md.default_experiment.as_ref().expect("DefaultExperiment");
    assert_eq!(
        (e.start_time, e.stop_time, e.step_size),
        (Some(0.0), Some(60.0), Some(0.004))
    );
    // Log categories: exactly the declared ones, with the standard ones among them.
    let cats: Vec<&str> = md
        .log_categories
        .as_ref()
        .expect("LogCategories")
        .categories
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    let declared: Vec<&str> = d.log_categories.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(cats, declared, "{id}: log categories");
    for c in ["logStatusError", "logStatusWarning", "logEvents", "logAll"] {
        assert!(cats.contains(&c), "{id}: no log category {c}");
    }
    // Units: each defined once with the declared exponents; exactly the units used.
    let units = &md.unit_definitions.as_ref().expect("UnitDefinitions").units;
    let defined: HashMap<&str, _> = units.iter().map(|u| (u.name.as_str(), u)).collect();
    assert_eq!(defined.len(), units.len(), "{id}: a unit defined twice");
    for u in &d.units {
        let x = defined
            .get(u.name.as_str())
            .unwrap_or_else(|| panic!("{id}: unit {} undefined", u.name));
        let b = x.base_unit.as_ref().expect("BaseUnit");
        let e = |v: Option<i32>| v.unwrap_or(0);
        assert_eq!(
            (
                e(b.kg),
                e(b.m),
                e(b.s),
                e(b.rad),
                e(b.a),
                e(b.k),
                e(b.mol),
                e(b.cd)
            ),
            (u.kg, u.m, u.s, u.rad, 0, 0, 0, 0),
            "{id}: unit {}",
            u.name
        );
        assert_eq!((b.factor, b.offset), (None, None));
    }
    let used: BTreeSet<&str> = d
        .variables
        .iter()
        .filter_map(|v| v.unit.as_deref())
        .collect();
    let defined_names: BTreeSet<&str> = defined.keys().copied().collect();
    assert_eq!(used, defined_names, "{id}: units used vs defined");
    // Types.
    let types = md
        .type_definitions
        .as_ref()
        .map(|t| &t.types[..])
        .unwrap_or(&[]);
    let types: HashMap<&str, _> = types.iter().map(|t| (t.name.as_str(), t)).collect();
    assert_eq!(types.len(), d.types.len(), "{id}: simple types");
    for t in &d.types {
        let x = types
            .get(t.name())
            .unwrap_or_else(|| panic!("{id}: type {} missing", t.name()));
        match (t, &x.elem) {
            (SimpleType::Real { quantity, unit, .. }, SimpleTypeElement::Real(a)) => {
                assert_eq!(a.quantity.as_deref(), Some(quantity.as_str()));
                assert_eq!(a.unit.as_deref(), Some(unit.as_str()));
                assert!(
                    defined.contains_key(unit.as_str()),
                    "{id}: type {} unit {unit}",
                    t.name()
                );
            }
            (SimpleType::Enumeration { .. }, SimpleTypeElement::Enumeration) => {}
            (t, x) => panic!("{id}: type {} is {x:?}", t.name()),
        }
    }
    // Variables, in order, with every attribute.
    let vars = &md.model_variables.variables;
    assert_eq!(vars.len(), d.variables.len(), "{id}: number of variables");
    for (v, x) in d.variables.iter().zip(vars) {
        let n = &v.name;
        assert_eq!(&x.name, n);
        assert_eq!(
            x.value_reference, v.value_reference,
            "{id}: `{n}` valueReference"
        );
        assert_eq!(x.description.as_deref(), Some(v.description.as_str()));
        assert_eq!(x.causality, causality(v.causality), "{id}: `{n}` causality");
        assert_eq!(
            x.variability,
            Some(variability(v.variability)),
            "{id}: `{n}` variability"
        );
        assert_eq!(x.initial, v.initial.map(initial), "{id}: `{n}` initial");
        let a = &raw[n];
        let attr = |k: &str| a.get(k).map(String::as_str);
        let num = |k: &str| attr(k).map(|s| s.parse::<f64>().expect("a number").to_bits());
        match (&v.start, &x.elem) {
            (Start::Real(s), ScalarVariableElement::Real(r)) => {
                assert_eq!(
                    r.start.map(f64::to_bits),
                    s.map(f64::to_bits),
                    "{id}: `{n}` start"
                );
                assert_eq!(num("start"), s.map(f64::to_bits), "{id}: `{n}` start (raw)");
                assert_eq!(r.declared_type, v.declared_type, "{id}: `{n}` declaredType");
                assert_eq!(attr("unit"), v.unit.as_deref(), "{id}: `{n}` unit");
                let unit = v.unit.as_deref().expect("every Real has a unit");
                assert!(
                    defined.contains_key(unit),
                    "{id}: `{n}` unit {unit} undefined"
                );
                if let Some(t) = &v.declared_type {
                    match &types[t.as_str()].elem {
                        SimpleTypeElement::Real(ta) => {
                            assert_eq!(ta.unit.as_deref(), Some(unit), "{id}: `{n}` type unit");
                        }
                        other => panic!("{id}: `{n}` declaredType {t} is {other:?}"),
                    }
                }
                assert_eq!(num("min"), v.min.map(f64::to_bits), "{id}: `{n}` min");
                assert_eq!(num("max"), v.max.map(f64::to_bits), "{id}: `{n}` max");
            }
            (Start::Integer(s), ScalarVariableElement::Integer(i)) => {
                assert_eq!(i.start, *s, "{id}: `{n}` start");
                assert_eq!(attr("min").map(|m| m.parse::<f64>().expect("int")), v.min);
                assert_eq!(attr("max").map(|m| m.parse::<f64>().expect("int")), v.max);
            }
            (Start::Boolean(s), ScalarVariableElement::Boolean(b)) => {
                assert_eq!(b.start, *s, "{id}: `{n}` start");
            }
            (
                Start::Enumeration {
                    declared_type,
                    start,
                },
                ScalarVariableElement::Enumeration,
            ) => {
                assert_eq!(attr("declaredType"), Some(declared_type.as_str()));
                assert_eq!(
                    attr("start").map(|s| s.parse::<i32>().expect("int")),
                    *start
                );
                assert!(
                    types.contains_key(declared_type.as_str()),
                    "{id}: `{n}` type"
                );
            }
            (s, e) => panic!("{id}: `{n}` declared {s:?}, XML {e:?}"),
        }
    }
    // ModelStructure: Outputs are exactly the outputs; their dependencies are all inputs for
    // direct feedthrough, none otherwise.
    let index = |c: Causality| -> Vec<u32> {
        d.variables
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == c)
            .map(|(i, _)| i as u32 + 1)
            .collect()
    };
    let outputs = &md.model_structure.outputs.unknowns;
    assert_eq!(
        outputs.iter().map(|u| u.index).collect::<Vec<_>>(),
        index(Causality::Output)
    );
    let inputs = index(Causality::Input);
    for u in outputs {
        let v = &d.variables[u.index as usize - 1];
        let want = if v.feedthrough {
            inputs.clone()
        } else {
            Vec::new()
        };
        assert_eq!(u.dependencies, want, "{id}: dependencies of `{}`", v.name);
        assert!(u.dependencies_kind.is_empty());
    }
    assert!(md.model_structure.derivatives.unknowns.is_empty());
    // Every output is calculated in Initialization Mode: an InitialUnknown.
    let initial_unknowns: Vec<u32> = md
        .model_structure
        .initial_unknowns
        .unknowns
        .iter()
        .map(|u| u.index)
        .collect();
    assert_eq!(
        initial_unknowns,
        index(Causality::Output),
        "{id}: InitialUnknowns"
    );
}

#[test]
fn model_descriptions_match_declarations() {
    let ps = packages();
    let ids: Vec<&str> = ps
        .iter()
        .map(|p| p.described.declaration.model_identifier.as_str())
        .collect();
    assert_eq!(
        ids,
        [
            "AerialArmTrajectory",
            "AerialArmController",
            "AerialArmPlant"
        ]
    );
    for p in &ps {
        check(&p.described.declaration, &p.described.guid);
    }
}

/// The controller's outputs depend on all its inputs (direct feedthrough); the plant's and the
/// trajectory's on none (the feedthrough flags themselves, the XML follows them above).
#[test]
fn feedthrough_flags() {
    for p in packages() {
        let d = &p.described.declaration;
        let controller = d.model_identifier == "AerialArmController";
        for v in d
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
        {
            assert_eq!(
                v.feedthrough, controller,
                "{}: `{}`",
                d.model_identifier, v.name
            );
        }
    }
}

/// The three GUIDs differ and the names docs/SPEC.md §5 promises exist, with their types and defaults.
#[test]
fn guids_and_spec_names() {
    let ps = packages();
    let guids: BTreeSet<&str> = ps.iter().map(|p| p.described.guid.as_str()).collect();
    assert_eq!(guids.len(), 3);
    let var = |k: usize, n: &str| {
        ps[k]
            .described
            .declaration
            .variable(n)
            .unwrap_or_else(|| panic!("{}: no `{n}`", ps[k].described.declaration.model_identifier))
            .clone()
    };
    assert_eq!(var(2, "noise_enabled").start, Start::Boolean(Some(true)));
    assert!(matches!(
        var(2, "noise_seed").start,
        Start::Integer(Some(_))
    ));
    assert_eq!(var(1, "adaptive_enabled").start, Start::Boolean(Some(true)));
    assert_eq!(var(1, "nominal_factor").start, Start::Real(Some(0.9)));
    assert!(matches!(var(1, "preset").start, Start::Enumeration { .. }));
    for n in [
        "true_p_b[3]",
        "true_phi_b[3]",
        "true_q[5]",
        "p_e[3]",
        "q_e[4]",
        "p_b[1]",
        "q[5]",
    ] {
        assert_eq!(var(2, n).causality, Causality::Output, "{n}");
    }
    for n in ["rotor_thrust[4]", "joint_torque[5]"] {
        assert_eq!(var(2, n).causality, Causality::Input, "{n}");
        assert_eq!(var(1, n).causality, Causality::Output, "{n}");
    }
    for n in [
        "p_ed[3]", "v_ed[3]", "a_ed[3]", "q_ed[4]", "w_ed[3]", "dw_ed[3]",
    ] {
        assert_eq!(var(0, n).causality, Causality::Output, "{n}");
        assert_eq!(var(1, n).causality, Causality::Input, "{n}");
    }
}

/// In the generated XML exactly the controller's gains are `tunable` (docs/SPEC.md §5): the PD gains
/// of every channel, the CLIK gains K_p, K_v, k_N, k_NP and beta, each a Real parameter with
/// initial exact; every other parameter of the three FMUs (period, the RBF layout, preset, ...)
/// is fixed.
#[test]
fn exactly_the_controller_gains_are_tunable() {
    let elements = |n: &'static str, k: usize| (1..=k).map(move |i| format!("{n}[{i}]"));
    let mut gains: BTreeSet<String> = [("K_pP", 3), ("K_pV", 3), ("K_qP", 5), ("K_qV", 5)]
        .into_iter()
        .chain([("K_p", 6), ("K_v", 6)])
        .flat_map(|(n, k)| elements(n, k))
        .collect();
    gains.extend(
        [
            "k_psiP", "k_psiV", "k_thetaP", "k_thetaV", "k_phiP", "k_phiV", "k_N", "k_NP", "beta",
        ]
        .map(String::from),
    );
    for p in packages() {
        let d = &p.described.declaration;
        let xml = model_description(d);
        let md = Fmi2ModelDescription::from_str(&xml).expect("fmi_schema parses it");
        let raw = type_attributes(&xml);
        let tunable: BTreeSet<String> = md
            .model_variables
            .variables
            .iter()
            .filter(|x| x.variability == Some(XVariability::Tunable))
            .map(|x| {
                assert_eq!(x.causality, XCausality::Parameter, "`{}`", x.name);
                assert_eq!(x.initial, Some(XInitial::Exact), "`{}`", x.name);
                assert_eq!(raw[&x.name]["element"], "Real", "`{}`", x.name);
                x.name.clone()
            })
            .collect();
        let want = if d.model_identifier == "AerialArmController" {
            gains.clone()
        } else {
            BTreeSet::new()
        };
        assert_eq!(tunable, want, "{}", d.model_identifier);
    }
}
