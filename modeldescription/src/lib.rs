//! One declaration of an FMU's variables ([`Declaration`], built with [`Builder`]) and what is
//! generated from it: `modelDescription.xml` ([`model_description`], FMI 2.0 Co-Simulation),
//! the instantiation token ([`Declaration::guid`], a hash of the whole declaration) and the HTML
//! documentation ([`documentation`]). The FMI layer dispatches value references from the same
//! declaration, so the XML and the binary cannot drift apart.

mod builder;
mod declaration;
mod doc;
mod xml;

pub use builder::{Builder, element};
pub use declaration::{
    BaseType, Capabilities, Causality, Declaration, DefaultExperiment, Initial, LogCategory,
    SimpleType, Start, Unit, Variability, Variable, standard_log_categories,
};
pub use doc::documentation;
pub use xml::{BaseUnit, model_description};
