//! The three FMUs of the project as safe [`aerial_arm_fmi2::Slave`] implementations (SPEC §5):
//! [`Trajectory`] (`AerialArmTrajectory`), [`Controller`] (`AerialArmController`) and
//! [`Plant`] (`AerialArmPlant`). Each declares its variables once, as tables of entries that
//! are declaration, read and write in one (`bound.rs`): the parameters from `aerial-arm-params`,
//! the signals here. The FMI layer, the `modelDescription.xml` and the documentation come from
//! that declaration. The cdylib crates
//! `fmu/trajectory`, `fmu/controller`, `fmu/plant` export them with `export_fmu!`.

mod bound;
mod controller;
mod plant;
mod signals;
mod trajectory;

use aerial_arm_fmi2::Described;
use aerial_arm_modeldescription::{Builder, Declaration};

pub use controller::Controller;
pub use plant::Plant;
pub use trajectory::Trajectory;

/// The builder of the FMU `name` (its model name and identifier), with the case study's default
/// experiment (SPEC §3): 0 to 60 s, step 4 ms.
fn builder(name: &str, description: &str) -> Builder {
    let mut b = Builder::new(name, name, description);
    b.default_experiment(0.0, 60.0, 0.004);
    b
}

/// An FMU's declaration and its variables, built once.
struct Model<V> {
    described: Described,
    vars: V,
}

impl<V> Model<V> {
    /// Finishes the declaration, then checks the variables against it (`check` panics on a
    /// mismatch: a programming error that the FMU crates' tests catch).
    fn new(b: Builder, vars: V, check: fn(&V, &Declaration)) -> Self {
        let described = Described::new(b.finish());
        check(&vars, &described.declaration);
        Model { described, vars }
    }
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
