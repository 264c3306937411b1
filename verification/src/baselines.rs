//! Side-by-side baselines (issue 13): the scenario re-run with other adaptive terms, on the same
//! seeds and plant perturbations, so that the run and campaign reports show what each part of
//! the adaptive term buys. A baseline changes only Controller FMU parameters; every gain, filter
//! and the controller's model stay the scenario's.
//!
//! ```toml
//! [baselines]
//! variants = ["none", "bias", "rbf", "rbf+bias"]
//! [baselines.custom.slow-mass]
//! mass_adaptation_enabled = true
//! mass_adaptation_rate = 5.0
//! ```

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::master::Fmus;
use crate::report::{BaselineRun, RunSummary};
use crate::scenario::Scenario;

/// The `[baselines]` section of a scenario.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaselinesSection {
    /// Built-in variants by name ([`BUILTIN`]), in the order of the reports.
    pub variants: Vec<String>,
    /// Variants of one's own: a name, then Controller FMU parameters by variable name, set
    /// after the scenario's own (`[baselines.custom.NAME]`, `rbf_width = 0.5`).
    pub custom: BTreeMap<String, BTreeMap<String, toml::Value>>,
}

/// The RBF network of a built-in variant, by its input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rbf {
    /// The vehicle position, centres along the case-study path: the paper's (36), plain.
    VehiclePosition,
    /// The configuration (joints and tilt), centres covering the region `rbf_region_*`,
    /// normalised.
    Configuration,
}

/// The parts of the adaptive term a built-in variant switches on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Parts {
    /// The RBF network, if on.
    pub rbf: Option<Rbf>,
    /// The bias basis.
    pub bias: bool,
    /// The mass regressor.
    pub mass: bool,
}

impl Parts {
    /// The Controller FMU parameters that switch these parts (`None`: no adaptive term).
    fn parameters(parts: Option<Parts>) -> Vec<(String, toml::Value)> {
        let flag = |k: &str, b: bool| (k.to_owned(), toml::Value::Boolean(b));
        let Some(p) = parts else {
            return vec![flag("adaptive_enabled", false)];
        };
        let mut out = vec![
            flag("adaptive_enabled", true),
            flag("rbf_radial", p.rbf.is_some()),
        ];
        if let Some(rbf) = p.rbf {
            let (input, normalised) = match rbf {
                Rbf::VehiclePosition => ("vehicle_position", false),
                Rbf::Configuration => ("configuration", true),
            };
            out.push(("rbf_input".into(), toml::Value::String(input.into())));
            out.push(flag("rbf_normalised", normalised));
        }
        out.push(flag("rbf_bias_term", p.bias));
        out.push(flag("mass_adaptation_enabled", p.mass));
        out
    }
}

/// A built-in variant: its name, what it is, and the parts of the adaptive term it runs
/// (`None`: none).
pub type BuiltIn = (&'static str, &'static str, Option<Parts>);

const fn parts(rbf: Option<Rbf>, bias: bool, mass: bool) -> Option<Parts> {
    Some(Parts { rbf, bias, mass })
}

use Rbf::{Configuration, VehiclePosition};

/// The built-in variants. The RBF variants name their input: `rbf` reads the vehicle position
/// (centres along the case-study path, the paper's (36)), `qrbf` the configuration (joints and
/// tilt, centres covering the region `rbf_region_*`), normalised (the sum of the radial values
/// is 1: without it the adaptation gain grows with the width and the number of centres, and a
/// width of 1.6 diverged in 40 of 40 payload runs where the normalised network tracked in 33).
pub const BUILTIN: [BuiltIn; 10] = [
    (
        "none",
        "no adaptive term: the computed-torque law on the nominal model alone",
        None,
    ),
    (
        "bias",
        "bias basis only: an integrator per channel",
        parts(None, true, false),
    ),
    (
        "rbf",
        "the paper's RBF network (33)-(37) alone, no bias basis",
        parts(Some(VehiclePosition), false, false),
    ),
    (
        "rbf+bias",
        "RBF network and bias basis",
        parts(Some(VehiclePosition), true, false),
    ),
    (
        "mass",
        "mass regressor alone (beyond the paper)",
        parts(None, false, true),
    ),
    (
        "bias+mass",
        "bias basis and mass regressor (the default preset's term)",
        parts(None, true, true),
    ),
    (
        "rbf+bias+mass",
        "RBF network, bias basis and mass regressor",
        parts(Some(VehiclePosition), true, true),
    ),
    (
        "qrbf",
        "RBF network on the configuration (joints, tilt) alone, no bias basis",
        parts(Some(Configuration), false, false),
    ),
    (
        "qrbf+bias",
        "RBF network on the configuration and bias basis",
        parts(Some(Configuration), true, false),
    ),
    (
        "qrbf+bias+mass",
        "RBF network on the configuration, bias basis and mass regressor",
        parts(Some(Configuration), true, true),
    ),
];

/// One baseline: the scenario with some Controller FMU parameters changed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Baseline {
    /// Its name in the reports.
    pub name: String,
    /// What it is.
    pub description: String,
    /// The Controller FMU parameters it sets, by variable name.
    #[serde(skip)]
    pub parameters: Vec<(String, toml::Value)>,
}

impl Baseline {
    /// The scenario this baseline runs: the scenario's controller section with the baseline's
    /// parameters set last, no comparison run of its own and no baselines.
    pub fn apply(&self, s: &Scenario) -> Scenario {
        let mut sc = s.clone();
        sc.checks.compare_adaptive = false;
        sc.baselines = BaselinesSection::default();
        for (k, v) in &self.parameters {
            if k == "adaptive_enabled" {
                // The convenience field would be set before the parameters; let the baseline's
                // value be the one that counts.
                sc.controller.adaptive = None;
            }
            sc.controller.parameters.insert(k.clone(), v.clone());
        }
        sc
    }
}

impl BaselinesSection {
    /// Whether the scenario asks for baselines.
    pub fn is_empty(&self) -> bool {
        self.variants.is_empty() && self.custom.is_empty()
    }

    /// The baselines in report order: the built-in variants as listed, then the custom ones by
    /// name. Fails on an unknown built-in name or a name used twice.
    pub fn resolve(&self) -> Result<Vec<Baseline>, String> {
        let mut out: Vec<Baseline> = Vec::new();
        for v in &self.variants {
            let Some((name, what, parts)) = BUILTIN.iter().find(|(n, _, _)| n == v) else {
                return Err(format!(
                    "baselines.variants: unknown variant `{v}` (built in: {}; or define it under [baselines.custom.{v}])",
                    BUILTIN.map(|b| b.0).join(", ")
                ));
            };
            out.push(Baseline {
                name: (*name).to_owned(),
                description: (*what).to_owned(),
                parameters: Parts::parameters(*parts),
            });
        }
        for (name, params) in &self.custom {
            if params.is_empty() {
                return Err(format!(
                    "baselines.custom.{name}: sets no parameter (it would repeat the scenario)"
                ));
            }
            let description = params
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", ");
            out.push(Baseline {
                name: name.clone(),
                description,
                parameters: params.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
            });
        }
        for (k, b) in out.iter().enumerate() {
            if out[..k].iter().any(|o| o.name == b.name) {
                return Err(format!("baselines: `{}` is listed twice", b.name));
            }
        }
        Ok(out)
    }
}

/// Runs every baseline of the scenario once, on the scenario's seed and the plant `overrides`
/// (a campaign run's, when replaying one). A baseline that cannot run (a parameter the
/// Controller FMU rejects) is reported with its error; the others still run. `progress` is
/// called with the index of the baseline and the time now and then.
pub fn run_baselines(
    s: &Scenario,
    fmus: &Fmus,
    overrides: &[(String, f64)],
    progress: &dyn Fn(usize, f64),
) -> Result<Vec<BaselineRun>, crate::HarnessError> {
    let list = s
        .baselines
        .resolve()
        .map_err(|problem| crate::HarnessError::Scenario {
            path: s.path.clone(),
            problem,
        })?;
    Ok(list
        .into_iter()
        .enumerate()
        .map(|(k, b)| {
            let sc = b.apply(s);
            let tag = format!("-baseline-{}", b.name);
            match crate::run::run(&sc, fmus, None, overrides, false, &tag, &|t| progress(k, t)) {
                Ok(rec) => {
                    let summary = RunSummary::of(&rec, sc.experiment.transient_end(), &sc.checks);
                    BaselineRun {
                        tracking: crate::tracking_passed(&sc, &summary),
                        baseline: b,
                        summary: Some(summary),
                        error: None,
                    }
                }
                Err(e) => BaselineRun {
                    baseline: b,
                    summary: None,
                    error: Some(e.to_string()),
                    tracking: false,
                },
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_variants_differ_pairwise() {
        // Two built-in variants that set the same parameters would be one row twice.
        for (i, a) in BUILTIN.iter().enumerate() {
            for b in &BUILTIN[..i] {
                assert_ne!(a.2, b.2, "{} and {} set the same parameters", a.0, b.0);
            }
        }
    }

    #[test]
    fn builtin_parameters_switch_each_part() {
        let set = |name: &str| {
            let (_, _, parts) = BUILTIN.iter().find(|b| b.0 == name).unwrap();
            Parts::parameters(*parts)
                .into_iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
        };
        assert_eq!(set("none"), ["adaptive_enabled=false"]);
        assert_eq!(
            set("bias"),
            [
                "adaptive_enabled=true",
                "rbf_radial=false",
                "rbf_bias_term=true",
                "mass_adaptation_enabled=false"
            ]
        );
        assert_eq!(
            set("rbf+bias+mass"),
            [
                "adaptive_enabled=true",
                "rbf_radial=true",
                "rbf_input=\"vehicle_position\"",
                "rbf_normalised=false",
                "rbf_bias_term=true",
                "mass_adaptation_enabled=true"
            ]
        );
        assert_eq!(
            set("qrbf"),
            [
                "adaptive_enabled=true",
                "rbf_radial=true",
                "rbf_input=\"configuration\"",
                "rbf_normalised=true",
                "rbf_bias_term=false",
                "mass_adaptation_enabled=false"
            ]
        );
    }

    #[test]
    fn resolve_rejects_unknown_and_duplicate_names() {
        let s = BaselinesSection {
            variants: vec!["none".into(), "rfb".into()],
            ..Default::default()
        };
        assert!(s.resolve().unwrap_err().contains("unknown variant `rfb`"));
        let mut custom = BTreeMap::new();
        custom.insert(
            "none".to_owned(),
            BTreeMap::from([("beta".to_owned(), toml::Value::Float(2.0))]),
        );
        let s = BaselinesSection {
            variants: vec!["none".into()],
            custom,
        };
        assert!(s.resolve().unwrap_err().contains("listed twice"));
        let s = BaselinesSection {
            variants: vec!["none".into(), "bias".into()],
            ..Default::default()
        };
        let r = s.resolve().unwrap();
        assert_eq!(
            r.iter().map(|b| b.name.as_str()).collect::<Vec<_>>(),
            ["none", "bias"]
        );
    }
}
