//! The GUID is a hash of the whole declaration: any change to any field changes it, nothing
//! else does. The XML of a builder-made declaration reads back through an independent parser
//! (`fmi_schema`) with the exact start values (shortest round-trip formatting), escaped text and
//! the variability of each parameter; the documentation marks the tunable ones.

use std::str::FromStr;

use aerial_arm_modeldescription::{
    Builder, Causality, Declaration, LogCategory, Start, Variability, model_description,
};
use fmi_schema::fmi2::{
    Causality as XCausality, Fmi2ModelDescription, Initial as XInitial, ScalarVariableElement,
    Variability as XVariability,
};

/// Awkward values for the shortest round-trip formatting of `xs:double`.
const STARTS: [f64; 9] = [
    0.1 + 0.2,
    -0.0,
    1e-300,
    1.7976931348623157e308,
    5e-324,
    f64::MIN_POSITIVE,
    123456789.125,
    -2.5e-7,
    1.0 / 3.0,
];

fn declaration() -> Declaration {
    let mut b = Builder::new(
        "Test",
        "TestId",
        "A test: <tags> & \"quotes\" 'apostrophes'",
    );
    b.default_experiment(0.0, 1.0, 0.01);
    b.enumeration(
        "Mode",
        "A choice",
        &[("a", "first"), ("b", "second & last")],
    );
    for (k, s) in STARTS.iter().enumerate() {
        b.parameter(&format!("p{k}"), "m", *s, "a length");
    }
    b.parameter_in("bounded", "kg", 1.0, Some(0.0), Some(1e3), "a bounded mass");
    b.tunable_parameter_in("gain", "1/s", 2.0, Some(0.0), None, "a gain");
    b.inputs("u", "N", &[1.5, -2.0], "forces <input>");
    b.outputs("y", 2, "m/s", false, "velocities");
    b.output("z", "1", true, "a ratio");
    b.bool_parameter("flag", true, "a switch");
    b.int_parameter("seed", 42, 0, i32::MAX, "a seed");
    b.enum_parameter("mode", "Mode", 2, "the mode");
    b.bool_output("hit", false, "a flag");
    b.finish()
}

#[test]
fn guid_is_deterministic() {
    let a = declaration();
    let b = declaration();
    assert_eq!(a.guid(), b.guid());
    assert_eq!(a.guid(), a.clone().guid());
    let g = a.guid();
    // {8-4-4-4-12} hex.
    let parts: Vec<&str> = g
        .trim_matches(|c| c == '{' || c == '}')
        .split('-')
        .collect();
    assert_eq!(
        parts.iter().map(|p| p.len()).collect::<Vec<_>>(),
        [8, 4, 4, 4, 12],
        "{g}"
    );
    assert!(g.starts_with('{') && g.ends_with('}'));
    assert!(parts.iter().all(|p| {
        p.chars()
            .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
    }));
}

#[test]
fn guid_changes_with_every_field() {
    let base = declaration();
    let g0 = base.guid();
    type Change = Box<dyn Fn(&mut Declaration)>;
    let var = |name: &'static str| {
        move |d: &mut Declaration| -> usize {
            d.variables
                .iter()
                .position(|v| v.name == name)
                .expect("declared")
        }
    };
    let changes: Vec<(&str, Change)> = vec![
        (
            "a start value by one ulp",
            Box::new(move |d| {
                let i = var("p0")(d);
                if let Start::Real(Some(x)) = &mut d.variables[i].start {
                    *x = f64::from_bits(x.to_bits() + 1);
                }
            }),
        ),
        (
            "-0.0 to 0.0",
            Box::new(move |d| {
                let i = var("p1")(d);
                d.variables[i].start = Start::Real(Some(0.0));
            }),
        ),
        (
            "a name",
            Box::new(move |d| {
                let i = var("u[1]")(d);
                d.variables[i].name = "u[3]".into();
            }),
        ),
        (
            "a unit",
            Box::new(move |d| {
                let i = var("bounded")(d);
                d.variables[i].unit = Some("m".into());
            }),
        ),
        (
            "a description",
            Box::new(move |d| {
                let i = var("z")(d);
                d.variables[i].description.push('.');
            }),
        ),
        (
            "a causality",
            Box::new(move |d| {
                let i = var("z")(d);
                d.variables[i].causality = Causality::Local;
            }),
        ),
        (
            "a variability",
            Box::new(move |d| {
                let i = var("flag")(d);
                d.variables[i].variability = Variability::Tunable;
            }),
        ),
        (
            "a value reference",
            Box::new(move |d| {
                let (a, b) = (var("y[1]")(d), var("y[2]")(d));
                let (ra, rb) = (
                    d.variables[a].value_reference,
                    d.variables[b].value_reference,
                );
                d.variables[a].value_reference = rb;
                d.variables[b].value_reference = ra;
            }),
        ),
        (
            "a min",
            Box::new(move |d| {
                let i = var("bounded")(d);
                d.variables[i].min = Some(-1.0);
            }),
        ),
        (
            "a max",
            Box::new(move |d| {
                let i = var("seed")(d);
                d.variables[i].max = Some(7.0);
            }),
        ),
        (
            "a feedthrough flag",
            Box::new(move |d| {
                let i = var("y[1]")(d);
                d.variables[i].feedthrough = true;
            }),
        ),
        (
            "an integer start",
            Box::new(move |d| {
                let i = var("seed")(d);
                d.variables[i].start = Start::Integer(Some(43));
            }),
        ),
        (
            "a boolean start",
            Box::new(move |d| {
                let i = var("flag")(d);
                d.variables[i].start = Start::Boolean(Some(false));
            }),
        ),
        (
            "an enumeration start",
            Box::new(move |d| {
                let i = var("mode")(d);
                d.variables[i].start = Start::Enumeration {
                    declared_type: "Mode".into(),
                    start: Some(1),
                };
            }),
        ),
        ("the variable order", Box::new(|d| d.variables.swap(0, 1))),
        (
            "a removed variable",
            Box::new(|d| {
                d.variables.pop();
            }),
        ),
        ("a unit's exponent", Box::new(|d| d.units[0].s += 1)),
        (
            "an enumeration item",
            Box::new(|d| {
                for t in &mut d.types {
                    if let aerial_arm_modeldescription::SimpleType::Enumeration { items, .. } = t {
                        items[0].0 = "c".into();
                    }
                }
            }),
        ),
        (
            "a log category",
            Box::new(|d| {
                d.log_categories.push(LogCategory {
                    name: "logMore".into(),
                    description: "more".into(),
                })
            }),
        ),
        (
            "the default experiment",
            Box::new(|d| {
                if let Some(e) = &mut d.default_experiment {
                    e.step_size = 0.02;
                }
            }),
        ),
        (
            "the capabilities",
            Box::new(|d| d.capabilities.variable_step = !d.capabilities.variable_step),
        ),
        ("the model name", Box::new(|d| d.model_name.push('2'))),
        (
            "the model identifier",
            Box::new(|d| d.model_identifier.push('2')),
        ),
        ("the description", Box::new(|d| d.description.clear())),
        ("the version", Box::new(|d| d.version.push_str("-dev"))),
    ];
    let mut seen = std::collections::HashSet::from([g0.clone()]);
    for (what, change) in changes {
        let mut d = base.clone();
        change(&mut d);
        // (Debug text, not PartialEq: -0.0 == 0.0.)
        assert!(
            format!("{d:?}") != format!("{base:?}"),
            "{what}: the change must change the declaration"
        );
        let g = d.guid();
        assert_ne!(g, g0, "{what}: the GUID did not change");
        assert!(
            seen.insert(g),
            "{what}: the GUID collides with another change's"
        );
    }
}

#[test]
fn xml_reads_back_exactly() {
    let d = declaration();
    let xml = model_description(&d);
    let md = Fmi2ModelDescription::from_str(&xml).expect("fmi_schema parses it");
    assert_eq!(md.guid, d.guid());
    assert_eq!(
        md.description.as_deref(),
        Some(d.description.as_str()),
        "escaped text"
    );
    assert_eq!(md.model_variables.variables.len(), d.variables.len());
    for (v, x) in d.variables.iter().zip(&md.model_variables.variables) {
        assert_eq!(x.name, v.name);
        assert_eq!(x.value_reference, v.value_reference);
        assert_eq!(x.description.as_deref(), Some(v.description.as_str()));
        match (&v.start, &x.elem) {
            (Start::Real(s), ScalarVariableElement::Real(r)) => {
                assert_eq!(
                    r.start.map(f64::to_bits),
                    s.map(f64::to_bits),
                    "`{}`: {s:?} vs {:?}",
                    v.name,
                    r.start
                );
            }
            (Start::Integer(s), ScalarVariableElement::Integer(i)) => assert_eq!(i.start, *s),
            (Start::Boolean(s), ScalarVariableElement::Boolean(b)) => assert_eq!(b.start, *s),
            (Start::Enumeration { .. }, ScalarVariableElement::Enumeration) => {}
            (s, e) => panic!("`{}`: {s:?} vs {e:?}", v.name),
        }
    }
    // `gain` is the one tunable parameter (causality parameter, initial exact); the other
    // parameters are fixed.
    for x in &md.model_variables.variables {
        if x.causality != XCausality::Parameter {
            continue;
        }
        let want = if x.name == "gain" {
            XVariability::Tunable
        } else {
            XVariability::Fixed
        };
        assert_eq!(x.variability, Some(want), "`{}`", x.name);
        assert_eq!(x.initial, Some(XInitial::Exact), "`{}`", x.name);
    }
    assert!(
        md.model_variables
            .variables
            .iter()
            .any(|x| x.name == "gain" && x.causality == XCausality::Parameter)
    );
    // The awkward starts round-trip bit for bit.
    for (k, s) in STARTS.iter().enumerate() {
        let v = d.variable(&format!("p{k}")).expect("declared");
        assert_eq!(v.start, Start::Real(Some(*s)));
    }
    // Outputs: `z` (feedthrough) depends on both inputs; `y[..]` and `hit` on none.
    let index = |n: &str| {
        d.variables
            .iter()
            .position(|v| v.name == n)
            .expect("declared") as u32
            + 1
    };
    let deps: Vec<(u32, Vec<u32>)> = md
        .model_structure
        .outputs
        .unknowns
        .iter()
        .map(|u| (u.index, u.dependencies.clone()))
        .collect();
    let inputs = vec![index("u[1]"), index("u[2]")];
    assert_eq!(
        deps,
        [
            (index("y[1]"), vec![]),
            (index("y[2]"), vec![]),
            (index("z"), inputs),
            (index("hit"), vec![]),
        ]
    );
}

/// The documentation's parameter table says which parameters are tunable: the row of `gain`
/// reads `tunable`, that of `bounded` `fixed`; inputs and outputs have no variability column.
#[test]
fn documentation_marks_tunable_parameters() {
    let html = aerial_arm_modeldescription::documentation(&declaration(), "");
    let row = |name: &str| {
        html.lines()
            .find(|l| l.starts_with(&format!("<tr><td><code>{name}</code>")))
            .unwrap_or_else(|| panic!("no row for `{name}`"))
            .to_owned()
    };
    assert!(row("gain").contains("<td>tunable</td>"), "{}", row("gain"));
    assert!(
        row("bounded").contains("<td>fixed</td>"),
        "{}",
        row("bounded")
    );
    assert!(!row("z").contains("<td>fixed</td>") && !row("z").contains("<td>tunable</td>"));
    let parameters = html.find("<h2>Parameters").expect("a parameter table");
    assert!(html[parameters..].contains("<th>variability</th>"));
    assert!(!html[..parameters].contains("<th>variability</th>"));
}

/// An enumeration parameter's row names its type, its start item and every item with the value
/// a master sets and the item's description (it showed `Integer` and `[1, 2]`).
#[test]
fn documentation_names_enumeration_items() {
    let html = aerial_arm_modeldescription::documentation(&declaration(), "");
    let row = html
        .lines()
        .find(|l| l.starts_with("<tr><td><code>mode</code>"))
        .expect("a row for `mode`");
    assert!(row.contains("<td>Enumeration Mode</td>"), "{row}");
    assert!(row.contains("<td>2 = b</td>"), "{row}");
    assert!(
        row.contains("1 = a: first; 2 = b: second &amp; last"),
        "{row}"
    );
    assert!(!row.contains("[1, 2]"), "{row}");
}
