//! `documentation/index.html`: the variables and parameters of an FMU, from its declaration.

use crate::declaration::{Causality, Declaration, SimpleType, Start};
use crate::xml::variability;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The items `(name, description)` of the enumeration type `name`, values 1..=n.
fn items<'a>(d: &'a Declaration, name: &str) -> &'a [(String, String)] {
    d.types
        .iter()
        .find_map(|t| match t {
            SimpleType::Enumeration { name: n, items, .. } if n == name => Some(items.as_slice()),
            _ => None,
        })
        .unwrap_or(&[])
}

fn start_text(d: &Declaration, s: &Start) -> String {
    match s {
        Start::Real(Some(x)) => format!("{x:?}"),
        Start::Integer(Some(x)) => x.to_string(),
        Start::Boolean(Some(x)) => x.to_string(),
        Start::Enumeration {
            start: Some(x),
            declared_type,
        } => {
            let item = usize::try_from(*x)
                .ok()
                .and_then(|k| items(d, declared_type).get(k.wrapping_sub(1)));
            match item {
                Some((name, _)) => format!("{x} = {name}"),
                None => x.to_string(),
            }
        }
        _ => String::new(),
    }
}

/// The type column: the base type, and for an enumeration its type name.
fn type_text(v: &crate::declaration::Variable) -> String {
    match &v.start {
        Start::Enumeration { declared_type, .. } => format!("Enumeration {declared_type}"),
        _ => format!("{:?}", v.base_type()),
    }
}

/// The range column: `[min, max]`, or for an enumeration each item with its value (what a
/// master sets through fmi2SetInteger) and description.
fn range_text(d: &Declaration, v: &crate::declaration::Variable) -> String {
    if let Start::Enumeration { declared_type, .. } = &v.start {
        return items(d, declared_type)
            .iter()
            .enumerate()
            .map(|(k, (name, desc))| format!("{} = {name}: {desc}", k + 1))
            .collect::<Vec<_>>()
            .join("; ");
    }
    match (v.min, v.max) {
        (None, None) => String::new(),
        (a, b) => format!(
            "[{}, {}]",
            a.map(|x| format!("{x}")).unwrap_or_default(),
            b.map(|x| format!("{x}")).unwrap_or_default()
        ),
    }
}

/// The HTML page of a declaration: a description, then one table per causality (parameters with
/// their variability: fixed or tunable).
pub fn documentation(d: &Declaration, overview_html: &str) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    h.push_str(&format!("<title>{}</title>", esc(&d.model_name)));
    h.push_str("<style>body{font-family:sans-serif;max-width:70em;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}code{font-size:95%}</style>");
    h.push_str("</head><body>\n");
    h.push_str(&format!(
        "<h1>{}</h1>\n<p>{}</p>\n",
        esc(&d.model_name),
        esc(&d.description)
    ));
    h.push_str(overview_html);
    h.push_str(&format!(
        "<p>FMI 2.0 Co-Simulation, model identifier <code>{}</code>, GUID <code>{}</code>, version {}.",
        esc(&d.model_identifier),
        esc(&d.guid()),
        esc(&d.version)
    ));
    if let Some(e) = d.default_experiment {
        h.push_str(&format!(
            " Default experiment: {} s to {} s, communication step {} s.",
            e.start_time, e.stop_time, e.step_size
        ));
    }
    h.push_str(&format!(
        " Variable communication step: {}.</p>\n",
        if d.capabilities.variable_step {
            "yes"
        } else {
            "no (use the step of the default experiment)"
        }
    ));
    for (title, c) in [
        ("Inputs", Causality::Input),
        ("Outputs", Causality::Output),
        ("Parameters", Causality::Parameter),
    ] {
        let vars: Vec<_> = d.variables.iter().filter(|v| v.causality == c).collect();
        if vars.is_empty() {
            continue;
        }
        // Parameters say whether they are fixed at initialisation or tunable while the model
        // runs (FMI 2.0.4 §2.2.7).
        let parameters = c == Causality::Parameter;
        let variability_header = if parameters {
            "<th>variability</th>"
        } else {
            ""
        };
        h.push_str(&format!("<h2>{title} ({})</h2>\n<table><tr><th>name</th><th>type</th><th>unit</th><th>start</th><th>range</th>{variability_header}<th>description</th></tr>\n", vars.len()));
        for v in vars {
            let ty = type_text(v);
            let range = range_text(d, v);
            let variability = if parameters {
                format!("<td>{}</td>", variability(v.variability))
            } else {
                String::new()
            };
            h.push_str(&format!(
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>{variability}<td>{}</td></tr>\n",
                esc(&v.name),
                ty,
                esc(v.unit.as_deref().unwrap_or("")),
                esc(&start_text(d, &v.start)),
                esc(&range),
                esc(&v.description)
            ));
        }
        h.push_str("</table>\n");
    }
    h.push_str("</body></html>\n");
    h
}
