//! The three FMUs of the project as safe [`aerial_arm_fmi2::Slave`] implementations (SPEC §5):
//! [`Trajectory`] (`AerialArmTrajectory`), [`Controller`] (`AerialArmController`) and
//! [`Plant`] (`AerialArmPlant`). Each declares its variables once; the FMI layer, the
//! `modelDescription.xml` and the documentation come from that declaration. The cdylib crates
//! `fmu/trajectory`, `fmu/controller`, `fmu/plant` export them with `export_fmu!`.

mod controller;
mod fields;
mod plant;
mod trajectory;

use aerial_arm_modeldescription::Builder;

pub use controller::Controller;
pub use plant::Plant;
pub use trajectory::Trajectory;

/// The case study's default experiment (SPEC §3): 0 to 60 s, step 4 ms.
fn case_study_experiment(b: &mut Builder) {
    b.default_experiment(0.0, 60.0, 0.004);
}

fn overview(text: &str) -> String {
    format!(
        "<p>{text}</p><p>Part of aerial-arm, the reference implementation of Caccavale, Giglio, Muscio and Pierri, \"Adaptive control for UAVs equipped with a robotic arm\", IFAC World Congress 2014.</p>\n"
    )
}

/// An FMU's declaration and documentation, for the packager.
pub struct Package {
    /// The declaration with its GUID.
    pub described: &'static aerial_arm_fmi2::Described,
    /// `documentation/index.html`.
    pub documentation: String,
}

/// The three FMUs: `(modelIdentifier, package)`, in the order trajectory, controller, plant.
pub fn packages() -> Vec<Package> {
    use aerial_arm_fmi2::Slave;
    use aerial_arm_modeldescription::documentation;
    let make = |d: &'static aerial_arm_fmi2::Described, overview: String| Package {
        described: d,
        documentation: documentation(&d.declaration, &overview),
    };
    vec![
        make(Trajectory::described(), trajectory::overview_html()),
        make(Controller::described(), controller::overview_html()),
        make(Plant::described(), plant::overview_html()),
    ]
}

/// The value store of an FMU's declaration filled from named values (e.g. what an importer read
/// back from an instance with `fmi2GetReal`): variables not named keep their start values.
/// Fails naming a variable that is not in the declaration or has the wrong type.
pub fn values_from_named<M: aerial_arm_fmi2::Slave>(
    named: &[(String, NamedValue)],
) -> Result<aerial_arm_fmi2::Values, String> {
    use aerial_arm_modeldescription::BaseType;
    let d = &M::described().declaration;
    let mut values = aerial_arm_fmi2::Values::start(d);
    for (name, value) in named {
        let v = d
            .variable(name)
            .ok_or_else(|| format!("`{name}` is not a variable of {}", d.model_name))?;
        let vr = v.value_reference as usize;
        match (v.base_type(), value) {
            (BaseType::Real, NamedValue::Real(x)) => values.real[vr] = *x,
            (BaseType::Integer, NamedValue::Integer(x)) => values.integer[vr] = *x,
            (BaseType::Boolean, NamedValue::Boolean(x)) => values.boolean[vr] = *x,
            (t, _) => return Err(format!("`{name}` is of type {t:?}, got {value:?}")),
        }
    }
    Ok(values)
}

/// A value of a named variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NamedValue {
    /// Real.
    Real(f64),
    /// Integer or enumeration.
    Integer(i32),
    /// Boolean.
    Boolean(bool),
}

/// The controller configuration the Controller FMU runs with these parameter values.
pub fn controller_config(
    named: &[(String, NamedValue)],
) -> Result<aerial_arm_control::ControllerConfig, String> {
    Ok(controller::config_from(&values_from_named::<Controller>(
        named,
    )?))
}

/// The plant configuration the Plant FMU runs with these parameter values.
pub fn plant_config(named: &[(String, NamedValue)]) -> Result<aerial_arm_sim::PlantConfig, String> {
    Ok(plant::config_from(&values_from_named::<Plant>(named)?))
}

/// The trajectory parameters the Trajectory FMU runs with these parameter values.
pub fn trajectory_params(
    named: &[(String, NamedValue)],
) -> Result<aerial_arm_control::CaseStudyParams, String> {
    Ok(trajectory::params_from(&values_from_named::<Trajectory>(
        named,
    )?))
}
