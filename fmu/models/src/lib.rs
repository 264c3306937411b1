//! The three FMUs of the project as safe [`aerial_arm_fmi2::Slave`] implementations (docs/SPEC.md §5):
//! [`Trajectory`] (`AerialArmTrajectory`), [`Controller`] (`AerialArmController`) and
//! [`Plant`] (`AerialArmPlant`). Each declares its variables once, as tables of entries that
//! are declaration, read and write in one (`bound.rs`): the parameters from `aerial-arm-params`,
//! the signals here. The FMI layer, the `modelDescription.xml` and the documentation come from
//! that declaration. The cdylib crates `fmu/trajectory`, `fmu/controller`, `fmu/plant` export
//! them with `export_fmu!`.

mod bound;
mod closed_loop;
mod controller;
mod plant;
mod signals;
mod trajectory;

use aerial_arm_fmi2::Described;

pub use closed_loop::{COMPONENTS, ClosedLoop, connections};
pub use controller::Controller;
pub use plant::Plant;
pub use trajectory::Trajectory;

/// An FMU's declaration and its variables, built once.
struct Model<V> {
    described: Described,
    vars: V,
}

/// Defines `static FMU`, `fn fmu() -> &'static Model<$vars>` and `fn built_model()`: the model that `$declare`
/// builds, built at the first call, freed when the library unloads ([`built`]).
macro_rules! once {
    ($vars:ty, $declare:path) => {
        static FMU: aerial_arm_fmi2::Built<$crate::Model<$vars>> = aerial_arm_fmi2::Built::new();

        fn fmu() -> &'static $crate::Model<$vars> {
            FMU.get($declare)
        }

        /// The built model, for the unload hook.
        pub(crate) fn built_model() -> &'static dyn aerial_arm_fmi2::Release {
            &FMU
        }
    };
}
use once;

/// Every model this crate builds on first use, for the unload hook of each FMU library
/// (`Slave::built`): a library releases all of them (those never built are skipped).
pub(crate) fn built() -> Vec<&'static dyn aerial_arm_fmi2::Release> {
    vec![
        trajectory::built_model(),
        controller::built_model(),
        plant::built_model(),
        closed_loop::built_model(),
    ]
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

/// The three FMUs of the SSP, in the order trajectory, controller, plant.
pub fn packages() -> Vec<Package> {
    use aerial_arm_fmi2::Slave;
    use aerial_arm_modeldescription::documentation;
    let make = |d: &'static aerial_arm_fmi2::Described, overview: String| Package {
        described: d,
        documentation: documentation(&d.declaration, &overview),
    };
    vec![
        make(Trajectory::described(), overview(trajectory::OVERVIEW)),
        make(Controller::described(), overview(controller::OVERVIEW)),
        make(Plant::described(), overview(plant::OVERVIEW)),
    ]
}

/// The closed-loop FMU `AerialArmClosedLoop` (the three in one, for one-FMU masters).
pub fn closed_loop_package() -> Package {
    use aerial_arm_fmi2::Slave;
    let d = ClosedLoop::described();
    Package {
        described: d,
        documentation: aerial_arm_modeldescription::documentation(
            &d.declaration,
            &overview(closed_loop::OVERVIEW),
        ),
    }
}

#[cfg(test)]
mod tests {
    use aerial_arm_fmi2::{Release, Slave};

    fn address(r: &'static dyn Release) -> usize {
        std::ptr::from_ref(r).cast::<()>() as usize
    }

    /// Every model this crate builds on first use is released when any of its libraries
    /// unloads: each FMU's `Slave::built` lists the statics of all four (a missing one would
    /// leak its declaration at every load, which only valgrind sees: scripts/valgrind).
    #[test]
    fn every_library_releases_every_built_model() {
        let models = [
            super::trajectory::built_model(),
            super::controller::built_model(),
            super::plant::built_model(),
            super::closed_loop::built_model(),
        ];
        let distinct: std::collections::BTreeSet<usize> =
            models.iter().map(|m| address(*m)).collect();
        assert_eq!(distinct.len(), 4, "the four models share a static");
        let lists = [
            ("trajectory", super::Trajectory::built()),
            ("controller", super::Controller::built()),
            ("plant", super::Plant::built()),
            ("closed loop", super::ClosedLoop::built()),
        ];
        for (fmu, list) in lists {
            let listed: std::collections::BTreeSet<usize> = list.into_iter().map(address).collect();
            assert_eq!(
                listed, distinct,
                "the {fmu} library does not release every model"
            );
        }
    }

    /// Each FMU's documentation/index.html opens with its own overview and cites the paper.
    #[test]
    fn each_package_documents_its_fmu_and_the_paper() {
        let mut packages = super::packages();
        packages.push(super::closed_loop_package());
        let overviews = [
            super::trajectory::OVERVIEW,
            super::controller::OVERVIEW,
            super::plant::OVERVIEW,
            super::closed_loop::OVERVIEW,
        ];
        for (p, text) in packages.iter().zip(overviews) {
            let name = &p.described.declaration.model_name;
            assert!(p.documentation.contains(text), "{name}: no overview");
            assert!(
                p.documentation
                    .contains("Caccavale, Giglio, Muscio and Pierri"),
                "{name}: no citation"
            );
        }
    }
}
