//! Scenario files (TOML): which FMUs, the experiment, the parameters of each FMU, and what the
//! checks require. Relative paths are resolved against the scenario file's folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use aerial_arm_sim::DivergenceLimits;
use serde::{Deserialize, Serialize};

use crate::HarnessError;
use crate::baselines::BaselinesSection;
use crate::checks::Check;

/// The three FMU files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuPaths {
    /// `AerialArmTrajectory.fmu`.
    pub trajectory: PathBuf,
    /// `AerialArmController.fmu`.
    pub controller: PathBuf,
    /// `AerialArmPlant.fmu`.
    pub plant: PathBuf,
}

/// Start, stop, step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Experiment {
    /// Start time (s).
    pub start_time: f64,
    /// Stop time (s).
    pub stop_time: f64,
    /// Communication step = controller period (s).
    pub step: f64,
    /// Figures "after the transient" exclude `[start, start + transient)` (s).
    pub transient: f64,
}

impl Experiment {
    /// The end of the transient, where the window of the figures "after the transient" starts
    /// (s): `start_time + transient`.
    pub fn transient_end(&self) -> f64 {
        self.start_time + self.transient
    }
}

impl Default for Experiment {
    fn default() -> Self {
        Experiment {
            start_time: 0.0,
            stop_time: 60.0,
            step: 0.004,
            transient: 2.0,
        }
    }
}

/// The controller: convenience fields for the common switches, and any parameter by name.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// `default` or `paper` (the FMU's `preset`).
    pub preset: Option<String>,
    /// The FMU's `adaptive_enabled`.
    pub adaptive: Option<bool>,
    /// The FMU's `nominal_factor`.
    pub nominal_factor: Option<f64>,
    /// Explicit gains and any other parameter, by FMU variable name (`k_thetaP = 100.0`,
    /// `"K_v[4]" = 5.5`).
    pub parameters: BTreeMap<String, toml::Value>,
}

/// The plant's initial state (overrides `initial_*` parameters).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    /// Vehicle position (m).
    pub p_b: Option<[f64; 3]>,
    /// ZYX angles (rad).
    pub phi_b: Option<[f64; 3]>,
    /// Joints (rad).
    pub q: Option<[f64; 5]>,
}

/// The plant.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSection {
    /// The FMU's `noise_enabled`.
    pub noise: Option<bool>,
    /// The FMU's `noise_seed`.
    pub seed: Option<u64>,
    /// Initial state.
    pub initial: InitialState,
    /// The FMU's `payload_mass` (kg): a payload the end effector picks up.
    pub payload_mass: Option<f64>,
    /// The FMU's `payload_pick_time` (s; negative: never).
    pub payload_pick_time: Option<f64>,
    /// The FMU's `payload_release_time` (s; negative: never).
    pub payload_release_time: Option<f64>,
    /// Any parameter by FMU variable name (`vehicle_mass = 2.2`).
    pub parameters: BTreeMap<String, toml::Value>,
}

/// The trajectory: parameters by name.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectorySection {
    /// Any parameter by FMU variable name.
    pub parameters: BTreeMap<String, toml::Value>,
}

/// What the checks require.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChecksSection {
    /// Checks whose failure fails the run, by [`Check::id`] (by default every check).
    pub required: Vec<String>,
    /// Runs the scenario a second time with the adaptive term off, for the comparison of Fig. 5.
    pub compare_adaptive: bool,
    /// Tracking limits after the transient: max `||e_p||` (m).
    pub e_p_max: f64,
    /// Max `||e_o||`.
    pub e_o_max: f64,
    /// Max vehicle position error (m).
    pub vehicle_position_max: f64,
    /// Max vehicle orientation error (rad).
    pub vehicle_orientation_max: f64,
    /// Max joint error (rad).
    pub joint_max: f64,
    /// The run stops as diverged when `||e_p||` exceeds this (m).
    pub divergence_position: f64,
    /// ... or when `|theta|` or `|phi|` exceeds this (rad).
    pub divergence_tilt: f64,
    /// When set, the Lyapunov check also requires this fraction of decreasing steps of `V_i`
    /// (meaningful with noise off and the exact model).
    pub lyapunov_min_decrease_fraction: Option<f64>,
}

impl Default for ChecksSection {
    fn default() -> Self {
        let limits = DivergenceLimits::default();
        ChecksSection {
            required: Check::ids(Check::ALL),
            compare_adaptive: true,
            e_p_max: 0.015,
            e_o_max: 0.025,
            vehicle_position_max: 0.016,
            vehicle_orientation_max: 0.15,
            joint_max: 0.08,
            divergence_position: limits.position,
            divergence_tilt: limits.tilt,
            lyapunov_min_decrease_fraction: None,
        }
    }
}

impl ChecksSection {
    /// The limits past which a run stops as diverged.
    pub fn divergence(&self) -> DivergenceLimits {
        DivergenceLimits {
            position: self.divergence_position,
            tilt: self.divergence_tilt,
        }
    }
}

/// A campaign: runs over noise seeds and perturbations of the plant's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CampaignSection {
    /// Number of runs.
    pub runs: usize,
    /// Run `k` uses noise seed `base_seed + k` and perturbation seed `base_seed + k`.
    pub base_seed: u64,
    /// Relative half-range of the vehicle mass perturbation (0.1: +-10 %).
    pub vehicle_mass: f64,
    /// Relative half-range of the vehicle's principal moments of inertia.
    pub vehicle_inertia: f64,
    /// Relative half-range of each arm link's mass.
    pub link_mass: f64,
    /// Relative half-range of each arm link's rotational inertia (the whole tensor scaled).
    pub link_inertia: f64,
    /// Largest payload mass (kg): run `k` picks up a payload of mass uniform in
    /// `[0, payload_mass]` at `payload_time`; 0: none.
    pub payload_mass: f64,
    /// When the payload is picked up (s).
    pub payload_time: f64,
    /// Checks whose failure in any run fails the campaign, by [`Check::id`]. By default the
    /// stability checks (those not on the run's figures, [`Check::needs_run`]): the plant differs from the controller's model in every run, so tracking is reported (its
    /// pass rate and percentiles) but not required.
    pub required: Vec<String>,
}

impl Default for CampaignSection {
    fn default() -> Self {
        // The case study's campaign (level P1 of the README's baselines): tracking passes in
        // 100 of 100 runs with the `default` preset, 67 without adaptation (README, the baselines table).
        CampaignSection {
            runs: 100,
            base_seed: 1,
            vehicle_mass: 0.02,
            vehicle_inertia: 0.1,
            link_mass: 0.05,
            link_inertia: 0.0,
            payload_mass: 0.0,
            payload_time: 20.0,
            required: Check::ids(Check::ALL.into_iter().filter(|c| !c.needs_run())),
        }
    }
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The file it was read from (for messages).
    #[serde(skip)]
    pub path: PathBuf,
    /// Name, used for the results folder.
    pub name: String,
    /// What it is for.
    #[serde(default)]
    pub description: String,
    /// The FMUs.
    pub fmus: FmuPaths,
    /// The experiment.
    #[serde(default)]
    pub experiment: Experiment,
    /// The controller.
    #[serde(default)]
    pub controller: ControllerSection,
    /// The plant.
    #[serde(default)]
    pub plant: PlantSection,
    /// The trajectory.
    #[serde(default)]
    pub trajectory: TrajectorySection,
    /// The checks.
    #[serde(default)]
    pub checks: ChecksSection,
    /// The campaign.
    #[serde(default)]
    pub campaign: CampaignSection,
    /// Side-by-side baselines of the adaptive term, on the same seeds.
    #[serde(default)]
    pub baselines: BaselinesSection,
}

/// A TOML error on one line: where (line and column, 1-based) and what.
fn toml_error(text: &str, e: &toml::de::Error) -> String {
    let what = e.message().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |k| k + 1) + 1;
            // An unknown key in a section that takes FMU parameters: say where they go.
            let section = before
                .lines()
                .rev()
                .map(str::trim)
                .find(|l| l.starts_with('[') && !l.starts_with("[["))
                .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_owned());
            let hint = match section {
                Some(sec)
                    if what.starts_with("unknown field")
                        && what.contains("`parameters`")
                        && !sec.ends_with(".parameters") =>
                {
                    let key = what.split('`').nth(1).unwrap_or("name");
                    format!(
                        " (an FMU parameter by its variable name goes under \
                         [{sec}.parameters]: `[{sec}.parameters]` then `{key} = ...`; every key \
                         is in scenarios/TEMPLATE.toml)"
                    )
                }
                _ => String::new(),
            };
            format!("line {line}, column {column}: {what}{hint}")
        }
        None => what,
    }
}

impl Scenario {
    /// Reads a scenario file; relative FMU paths are resolved against its folder.
    pub fn load(path: &Path) -> Result<Self, HarnessError> {
        let bad = |problem: String| HarnessError::Scenario {
            path: path.to_owned(),
            problem,
        };
        let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read: {e}")))?;
        let mut s: Scenario = toml::from_str(&text).map_err(|e| bad(toml_error(&text, &e)))?;
        s.path = path.to_owned();
        let base = path.parent().unwrap_or(Path::new("."));
        for p in [
            &mut s.fmus.trajectory,
            &mut s.fmus.controller,
            &mut s.fmus.plant,
        ] {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
        s.validate().map_err(bad)?;
        Ok(s)
    }

    /// Checks values a master needs before it starts.
    pub fn validate(&self) -> Result<(), String> {
        let e = &self.experiment;
        if !(e.step > 0.0 && e.step.is_finite()) {
            return Err(format!("experiment.step = {} must be > 0", e.step));
        }
        if !(e.stop_time > e.start_time && e.stop_time.is_finite() && e.start_time.is_finite()) {
            return Err(format!(
                "experiment.stop_time = {} must be after start_time = {}",
                e.stop_time, e.start_time
            ));
        }
        let steps = (e.stop_time - e.start_time) / e.step;
        if (steps - steps.round()).abs() > 1e-9 * steps.max(1.0) {
            return Err(format!(
                "experiment: (stop_time - start_time) / step = {steps} must be a whole number of steps"
            ));
        }
        if e.transient.is_nan() || e.transient < 0.0 {
            return Err("experiment.transient must be >= 0".into());
        }
        let k = &self.checks;
        for (name, v) in [
            ("checks.e_p_max", k.e_p_max),
            ("checks.e_o_max", k.e_o_max),
            ("checks.vehicle_position_max", k.vehicle_position_max),
            ("checks.vehicle_orientation_max", k.vehicle_orientation_max),
            ("checks.joint_max", k.joint_max),
            ("checks.divergence_position", k.divergence_position),
            ("checks.divergence_tilt", k.divergence_tilt),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v} must be > 0"));
            }
        }
        let c = &self.campaign;
        if c.runs == 0 {
            return Err("campaign.runs = 0: a campaign needs at least 1 run".into());
        }
        for (name, v) in [
            ("campaign.vehicle_mass", c.vehicle_mass),
            ("campaign.vehicle_inertia", c.vehicle_inertia),
            ("campaign.link_mass", c.link_mass),
            ("campaign.link_inertia", c.link_inertia),
        ] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(format!("{name} = {v} must be in [0, 1)"));
            }
        }
        if !(c.payload_mass.is_finite() && c.payload_mass >= 0.0) {
            return Err(format!(
                "campaign.payload_mass = {} must be >= 0 (kg)",
                c.payload_mass
            ));
        }
        if !c.payload_time.is_finite() {
            return Err("campaign.payload_time must be finite (s)".into());
        }
        if let Some(bad) = self
            .checks
            .required
            .iter()
            .find(|c| Check::from_id(c).is_none())
        {
            return Err(format!(
                "checks.required: unknown check `{bad}` (known: {})",
                Check::ids(Check::ALL).join(", ")
            ));
        }
        // One place for each setting: a parameter the harness sets from a section's own key
        // is refused in `parameters`, where it would silently win over that key (and, for
        // `adaptive_enabled`, over the comparison run without adaptation).
        // `key`: a variable name, or, ending in `[`, the prefix of an array's elements.
        let (controller, plant) = (&self.controller.parameters, &self.plant.parameters);
        let owned: [(&str, &BTreeMap<String, toml::Value>, &str, &str); 11] = [
            ("controller", controller, "preset", "[controller] preset"),
            (
                "controller",
                controller,
                "adaptive_enabled",
                "[controller] adaptive (and [checks] compare_adaptive)",
            ),
            (
                "controller",
                controller,
                "nominal_factor",
                "[controller] nominal_factor",
            ),
            ("plant", plant, "noise_enabled", "[plant] noise"),
            (
                "plant",
                plant,
                "noise_seed",
                "[plant] seed (a campaign sets it per run)",
            ),
            ("plant", plant, "payload_mass", "[plant] payload_mass"),
            (
                "plant",
                plant,
                "payload_pick_time",
                "[plant] payload_pick_time",
            ),
            (
                "plant",
                plant,
                "payload_release_time",
                "[plant] payload_release_time",
            ),
            ("plant", plant, "initial_p_b[", "[plant.initial] p_b"),
            ("plant", plant, "initial_phi_b[", "[plant.initial] phi_b"),
            ("plant", plant, "initial_q[", "[plant.initial] q"),
        ];
        for (section, table, key, instead) in owned {
            let clash = table
                .keys()
                .find(|k| *k == key || (key.ends_with('[') && k.starts_with(key)));
            if let Some(k) = clash {
                return Err(format!(
                    "{section}.parameters: `{k}` is set through {instead}; set it there, once"
                ));
            }
        }
        self.baselines.resolve()?;
        if let Some(p) = &self.controller.preset
            && p != "default"
            && p != "paper"
        {
            return Err(format!(
                "controller.preset = `{p}`: use `default` or `paper`"
            ));
        }
        Ok(())
    }

    /// Whether a check is required.
    pub fn requires(&self, id: &str) -> bool {
        self.checks.required.iter().any(|c| c == id)
    }
}
