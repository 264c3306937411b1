//! The parameters of the three FMUs of aerial-arm (docs/SPEC.md §5) and what they mean: for each model a
//! [`Table`] over the configuration it sets ([`CaseStudyParams`], [`ControllerConfig`],
//! [`PlantConfig`]), whose entries name each parameter, its unit, range and description, where
//! its start value comes from, and which field of the configuration it sets.
//!
//! The FMUs declare their parameters from these tables and build their configurations with them;
//! the harness turns the parameter values it reads back from FMU instances into configurations
//! with the same tables ([`trajectory_params`], [`controller_config`], [`plant_config`]). This
//! crate knows nothing of FMI: no value references, no declarations.

mod controller;
mod physical;
mod plant;
mod table;
mod trajectory;

use aerial_arm_control::{CaseStudyParams, ControllerConfig};
use aerial_arm_sim::PlantConfig;

pub use controller::{PRESET, preset_config};
pub use physical::{INERTIA_ELEMENTS, physical};
pub use table::{
    Entry, Enumeration, Field, Kind, NamedValue, Parameters, Table, Variable, element,
};

/// The parameters of `AerialArmTrajectory`.
pub fn trajectory() -> Parameters<CaseStudyParams> {
    trajectory::parameters()
}

/// The parameters of `AerialArmController`; the first is the preset ([`PRESET`]).
pub fn controller() -> Parameters<ControllerConfig> {
    controller::parameters()
}

/// The parameters of `AerialArmPlant`.
pub fn plant() -> Parameters<PlantConfig> {
    plant::parameters()
}

/// The trajectory parameters the Trajectory FMU runs with these parameter values.
pub fn trajectory_params(named: &[(String, NamedValue)]) -> Result<CaseStudyParams, String> {
    trajectory().from_named(named)
}

/// The controller configuration the Controller FMU runs with these parameter values.
pub fn controller_config(named: &[(String, NamedValue)]) -> Result<ControllerConfig, String> {
    controller().from_named(named)
}

/// The plant configuration the Plant FMU runs with these parameter values.
pub fn plant_config(named: &[(String, NamedValue)]) -> Result<PlantConfig, String> {
    plant().from_named(named)
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use aerial_arm_control::{ClikTilt, Preset};

    use super::*;

    /// Every parameter of `p` with its value in `t`, by name.
    fn named<T: Clone + 'static>(p: &Parameters<T>, t: &T) -> Vec<(String, NamedValue)> {
        let names = p.table.variables().map(|v| v.name.clone());
        names.zip(p.table.get(t)).collect()
    }

    #[test]
    fn nothing_named_gives_the_defaults() {
        assert_eq!(trajectory_params(&[]), Ok(CaseStudyParams::default()));
        assert_eq!(controller_config(&[]), Ok(ControllerConfig::default()));
        assert_eq!(plant_config(&[]), Ok(PlantConfig::default()));
    }

    #[test]
    fn names_are_unique() {
        fn unique<T: 'static>(t: &Table<T>) {
            let names: Vec<_> = t.variables().map(|v| v.name.as_str()).collect();
            let set: BTreeSet<_> = names.iter().collect();
            assert_eq!(set.len(), names.len());
        }
        unique(&trajectory().table);
        unique(&controller().table);
        unique(&plant().table);
    }

    #[test]
    fn a_controller_configuration_survives_its_parameters() {
        let p = controller();
        let mut c = ControllerConfig {
            period: 0.005,
            projection_radius: None,
            clik_tilt: ClikTilt::Filtered { time_constant: 0.7 },
            adaptive_enabled: false,
            ..Default::default()
        };
        c.rbf.centres[3][1] = -2.5;
        c.params.links[2].inertia[0][1] = 0.01;
        c.params.links[2].inertia[1][0] = 0.01;
        assert_eq!(p.from_named(&named(&p, &c)), Ok(c.clone()));
        c.projection_radius = Some(2.0);
        assert_eq!(p.from_named(&named(&p, &c)), Ok(c));
    }

    /// The actuator limits' and the mass regressor's settings: while the section is off, a getter
    /// gives the fallback (the limits' defaults, the preset's regressor) and a setter changes
    /// nothing; once on, they read and write the configured section.
    #[test]
    fn optional_sections_read_their_fallback_when_off_and_write_only_when_on() {
        use aerial_arm_control::{ActuatorLimits, MassAdaptation};
        let p = controller();
        let value = |c: &ControllerConfig, name: &str| {
            let v = named(&p, c).into_iter().find(|(n, _)| n == name);
            v.unwrap_or_else(|| panic!("no parameter {name}")).1.real()
        };
        let off = ControllerConfig {
            actuator_limits: None,
            mass_adaptation: None,
            ..Default::default()
        };
        let preset = MassAdaptation::preset(&off.params);
        let defaults = ActuatorLimits::default();
        assert_eq!(value(&off, "thrust_max"), defaults.thrust_max);
        assert_eq!(value(&off, "mass_adaptation_rate"), preset.rate);
        assert_eq!(
            value(&off, "mass_adaptation_payload_rate"),
            preset.payload_rate
        );
        let set = |c: &ControllerConfig, name: &str, x: f64| {
            let mut c = c.clone();
            let values: Vec<(String, NamedValue)> = named(&p, &c)
                .into_iter()
                .map(|(n, v)| {
                    if n == name {
                        (n, NamedValue::Real(x))
                    } else {
                        (n, v)
                    }
                })
                .collect();
            let only = |v: &crate::Variable| v.name == name;
            let values: Vec<NamedValue> = values.into_iter().map(|(_, v)| v).collect();
            p.table.set_only(&mut c, &values, only);
            c
        };
        assert_eq!(set(&off, "thrust_max", 99.0), off);
        assert_eq!(set(&off, "mass_adaptation_rate", 99.0), off);
        let on = ControllerConfig {
            actuator_limits: Some(ActuatorLimits {
                thrust_max: 12.5,
                ..defaults
            }),
            mass_adaptation: Some(MassAdaptation {
                rate: 3.0,
                ..preset
            }),
            ..Default::default()
        };
        assert_eq!(value(&on, "thrust_max"), 12.5);
        assert_eq!(value(&on, "mass_adaptation_rate"), 3.0);
        let limits = set(&on, "thrust_max", 99.0).actuator_limits;
        assert_eq!(limits.map(|l| l.thrust_max), Some(99.0));
        let mass = set(&on, "mass_adaptation_rate", 99.0).mass_adaptation;
        assert_eq!(mass.map(|m| m.rate), Some(99.0));
    }

    #[test]
    fn the_preset_parameter_selects_the_preset() {
        let p = controller();
        let paper = preset_config(2);
        assert_eq!(paper, ControllerConfig::preset(Preset::Paper));
        let mut values = named(&p, &paper);
        assert_eq!(values[0].0, PRESET);
        values[0].1 = NamedValue::Integer(2);
        assert_eq!(controller_config(&values), Ok(paper));
    }

    /// Exactly the gains docs/SPEC.md §5 names are tunable: the PD gains of every channel, the CLIK
    /// gains, k_N, k_NP, beta; nothing of the plant or the trajectory.
    #[test]
    fn the_tunable_parameters_are_the_gains() {
        let tunable = |t: &Table<_>| -> Vec<String> {
            t.variables()
                .filter(|v| v.tunable)
                .map(|v| v.name.clone())
                .collect()
        };
        let arrays = [("K_pP", 3), ("K_pV", 3), ("K_qP", 5), ("K_qV", 5)];
        let mut want: Vec<String> = arrays
            .iter()
            .flat_map(|&(n, k)| (1..=k).map(move |i| element(n, i)))
            .collect();
        want.extend(
            [
                "k_psiP", "k_psiV", "k_thetaP", "k_thetaV", "k_phiP", "k_phiV",
            ]
            .map(String::from),
        );
        want.extend((1..=6).map(|i| element("K_p", i)));
        want.extend((1..=6).map(|i| element("K_v", i)));
        want.extend(["k_N", "k_NP", "beta"].map(String::from));
        let mut got = tunable(&controller().table);
        got.sort();
        want.sort();
        assert_eq!(got, want);
        assert!(plant().table.variables().all(|v| !v.tunable));
        assert!(trajectory().table.variables().all(|v| !v.tunable));
    }

    #[test]
    fn plant_and_trajectory_configurations_survive_their_parameters() {
        let p = plant();
        let mut c = PlantConfig::default();
        c.noise.seed = 17;
        c.noise.enabled = false;
        c.initial_xi[7] = 0.3;
        c.params.vehicle_inertia[2][2] = 0.2;
        assert_eq!(p.from_named(&named(&p, &c)), Ok(c));
        let p = trajectory();
        let t = CaseStudyParams {
            turns: 3.0,
            ..Default::default()
        };
        assert_eq!(p.from_named(&named(&p, &t)), Ok(t));
    }

    #[test]
    fn bad_names_and_types_are_named() {
        let e = controller_config(&[("gain".into(), NamedValue::Real(1.0))]);
        assert_eq!(
            e,
            Err("`gain` is not a variable of AerialArmController".into())
        );
        let e = plant_config(&[("noise_seed".into(), NamedValue::Real(1.0))]);
        assert_eq!(
            e,
            Err("`noise_seed` is of type Integer, got Real(1.0)".into())
        );
    }
}
