//! The scenario format as documented: `scenarios/TEMPLATE.toml` names every key the harness
//! reads, with the defaults the harness really uses; the TOML examples of the README parse;
//! conflicting settings are refused; a misplaced FMU parameter says where it goes.

use std::path::{Path, PathBuf};

use aerial_arm_verification::scenario::Scenario;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn template_text() -> String {
    std::fs::read_to_string(root().join("scenarios/TEMPLATE.toml")).unwrap()
}

const MINIMAL: &str = "name = \"template\"\n[fmus]\ntrajectory = \"a.fmu\"\ncontroller = \"b.fmu\"\nplant = \"c.fmu\"\n";

/// Parses `text` as a scenario file in a temporary folder.
fn parse(text: &str) -> Result<Scenario, String> {
    let dir = tempfile::Builder::new()
        .prefix("aerial-arm-docs-")
        .tempdir()
        .unwrap();
    let path = dir.path().join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    Scenario::load(&path).map_err(|e| e.to_string())
}

/// The keys the harness accepts in `section` (`""`: the top level), from its own "unknown
/// field, expected one of ..." message: the list serde derives from the structs.
fn accepted_keys(section: &str) -> Vec<String> {
    let text = if section.is_empty() {
        format!("zzz_unknown = 1\n{MINIMAL}")
    } else if section == "fmus" {
        "name = \"x\"\n[fmus]\nzzz_unknown = 1\n".to_owned()
    } else {
        format!("{MINIMAL}[{section}]\nzzz_unknown = 1\n")
    };
    let e = parse(&text).expect_err("an unknown key is refused");
    let list = e
        .split(", expected")
        .nth(1)
        .unwrap_or_else(|| panic!("[{section}]: {e}"));
    // Up to the harness's own hint after the list.
    let list = list.split(" (").next().unwrap_or(list);
    list.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .collect()
}

/// The template's lines of `[section]` (up to the next section that is not a sub-table of it).
fn template_section(text: &str, section: &str) -> String {
    let mut out = String::new();
    let mut current = String::new();
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            current = t.trim_matches(|c| c == '[' || c == ']').to_owned();
        }
        let inside = if section.is_empty() {
            current.is_empty()
        } else {
            current == section || current.starts_with(&format!("{section}."))
        };
        if inside {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

#[test]
fn the_template_names_every_key_the_harness_reads() {
    let text = template_text();
    let sections = [
        "",
        "fmus",
        "experiment",
        "controller",
        "plant",
        "plant.initial",
        "trajectory",
        "checks",
        "campaign",
        "baselines",
    ];
    let mut missing = Vec::new();
    for sec in sections {
        let body = template_section(&text, sec);
        let keys = accepted_keys(sec);
        assert!(!keys.is_empty(), "[{sec}]");
        for k in keys {
            let sub = if sec.is_empty() {
                format!("[{k}")
            } else {
                format!("[{sec}.{k}")
            };
            let named = body.lines().any(|l| {
                let l = l.trim().trim_start_matches('#').trim();
                l.starts_with(&format!("{k} =")) || l.starts_with(&sub)
            }) || (sec.is_empty() && text.contains(&format!("\n[{k}")));
            if !named {
                missing.push(format!("[{sec}] {k}"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "keys missing from TEMPLATE.toml: {missing:?}"
    );
}

#[test]
fn the_templates_values_are_the_defaults() {
    // Every key the template sets is at its default: the template and a scenario with only
    // the required keys resolve to the same scenario (but for the FMU paths, the description
    // and the plant's noise and seed, which the template sets to the FMU's own defaults).
    let mut t = parse(&template_text()).expect("the template parses");
    let mut m = parse(MINIMAL).expect("the minimal scenario parses");
    assert_eq!(t.plant.noise, Some(true));
    assert_eq!(t.plant.seed, Some(1));
    t.plant.noise = None;
    t.plant.seed = None;
    t.description.clear();
    t.fmus = m.fmus.clone();
    t.path = PathBuf::new();
    m.path = PathBuf::new();
    assert_eq!(t, m);
}

#[test]
fn the_readme_toml_examples_parse() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut n = 0;
    for block in readme.split("```toml").skip(1) {
        let body = block.split("```").next().unwrap();
        // A whole scenario parses alone; a fragment after the required keys.
        let text = if body.trim_start().starts_with("name =") {
            body.to_owned()
        } else {
            format!("{MINIMAL}{body}")
        };
        parse(&text).unwrap_or_else(|e| panic!("{body}\n{e}"));
        n += 1;
    }
    assert!(n >= 2, "the README's TOML examples: {n}");
}

#[test]
fn a_setting_is_set_in_one_place() {
    for (extra, key, instead) in [
        (
            "[controller]\nadaptive = true\n[controller.parameters]\nadaptive_enabled = false\n",
            "adaptive_enabled",
            "[controller] adaptive",
        ),
        (
            "[controller.parameters]\npreset = \"paper\"\n",
            "preset",
            "[controller] preset",
        ),
        (
            "[plant.parameters]\nnoise_seed = 3\n",
            "noise_seed",
            "[plant] seed",
        ),
        (
            "[plant.parameters]\n\"initial_q[2]\" = 0.1\n",
            "initial_q[2]",
            "[plant.initial]",
        ),
    ] {
        let e = parse(&format!("{MINIMAL}{extra}")).expect_err(extra);
        assert!(e.contains(key) && e.contains(instead), "{extra}: {e}");
    }
    // Gains and other parameters are fine there.
    parse(&format!(
        "{MINIMAL}[controller.parameters]\nk_thetaP = 100.0\n\"K_v[4]\" = 5.5\n"
    ))
    .expect("parameters by name");
}

#[test]
fn an_fmu_parameter_in_the_wrong_table_says_where_it_goes() {
    let e = parse(&format!("{MINIMAL}[controller]\nk_thetaP = 100.0\n")).expect_err("refused");
    assert!(e.contains("line 7"), "{e}");
    assert!(
        e.contains("[controller.parameters]") && e.contains("k_thetaP = ..."),
        "{e}"
    );
    let e = parse(&format!("{MINIMAL}[plant]\nvehicle_mass = 2.0\n")).expect_err("refused");
    assert!(e.contains("[plant.parameters]"), "{e}");
    // A typo in a section without parameters gets no such hint.
    let e = parse(&format!("{MINIMAL}[experiment]\nstop = 3.0\n")).expect_err("refused");
    assert!(!e.contains(".parameters]"), "{e}");
}

#[test]
fn invalid_limits_and_runs_are_refused() {
    for (extra, what) in [
        ("[checks]\ne_p_max = nan\n", "checks.e_p_max"),
        ("[checks]\njoint_max = 0.0\n", "checks.joint_max"),
        ("[campaign]\nruns = 0\n", "campaign.runs = 0"),
        ("[experiment]\ntransient = -1.0\n", "experiment.transient"),
        ("[experiment]\nstop_time = 0.0\n", "experiment.stop_time"),
    ] {
        let e = parse(&format!("{MINIMAL}{extra}")).expect_err(extra);
        assert!(e.contains(what), "{extra}: {e}");
    }
}
