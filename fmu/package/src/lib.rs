//! Packaging of the three FMUs and of their closed loop as an SSP (docs/SPEC.md §5).
//!
//! An `.fmu` is a zip with `modelDescription.xml` (generated from the FMU's declaration),
//! `binaries/<platform>/<modelIdentifier>.<ext>` and `documentation/index.html`. The SSP
//! (`AerialArm.ssp`, SSP 1.0) holds `SystemStructure.ssd` with the three components and their
//! connections (trajectory -> controller, plant -> controller, controller -> plant) and the
//! three FMUs under `resources/`. Archives are reproducible: fixed timestamps and order.

use std::io::Write;
use std::path::{Path, PathBuf};

use aerial_arm_fmus::Package;
use aerial_arm_modeldescription::{BaseUnit, Causality, Declaration, model_description};
use serde::Serialize;
use zip::write::SimpleFileOptions;

/// A platform of the FMI 2.0 `binaries/` folder and its shared-library conventions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Platform {
    /// `linux64`: `lib<crate>.so` -> `<id>.so`.
    Linux64,
    /// `win64`: `<crate>.dll` -> `<id>.dll`.
    Win64,
    /// `darwin64`: `lib<crate>.dylib` -> `<id>.dylib`.
    Darwin64,
}

impl Platform {
    /// Parses `linux64`, `win64`, `darwin64`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "linux64" => Some(Platform::Linux64),
            "win64" => Some(Platform::Win64),
            "darwin64" => Some(Platform::Darwin64),
            _ => None,
        }
    }

    /// The folder name under `binaries/`.
    pub fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::Darwin64 => "darwin64",
        }
    }

    /// The file cargo builds for library `crate_name` on this platform.
    pub fn built_name(self, crate_name: &str) -> String {
        match self {
            Platform::Linux64 => format!("lib{crate_name}.so"),
            Platform::Win64 => format!("{crate_name}.dll"),
            Platform::Darwin64 => format!("lib{crate_name}.dylib"),
        }
    }

    /// The name inside the FMU.
    pub fn fmu_name(self, model_identifier: &str) -> String {
        match self {
            Platform::Linux64 => format!("{model_identifier}.so"),
            Platform::Win64 => format!("{model_identifier}.dll"),
            Platform::Darwin64 => format!("{model_identifier}.dylib"),
        }
    }
}

/// The cdylib crate's library name of each FMU.
pub fn crate_library(model_identifier: &str) -> Option<&'static str> {
    match model_identifier {
        "AerialArmTrajectory" => Some("aerial_arm_trajectory"),
        "AerialArmController" => Some("aerial_arm_controller"),
        "AerialArmPlant" => Some("aerial_arm_plant"),
        "AerialArmClosedLoop" => Some("aerial_arm_closed_loop"),
        _ => None,
    }
}

fn options() -> SimpleFileOptions {
    SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644)
}

/// Why packaging failed.
#[derive(Debug)]
pub struct PackageError(pub String);

impl std::fmt::Display for PackageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PackageError {}

fn io(what: &str, path: &Path, e: impl std::fmt::Display) -> PackageError {
    PackageError(format!("{what} {}: {e}", path.display()))
}

/// A zip archive being written (an `.fmu` or the `.ssp`), with errors naming its path.
struct Archive {
    zip: zip::ZipWriter<std::fs::File>,
    path: PathBuf,
}

impl Archive {
    fn create(path: &Path) -> Result<Self, PackageError> {
        let file = std::fs::File::create(path).map_err(|e| io("cannot create", path, e))?;
        Ok(Archive {
            zip: zip::ZipWriter::new(file),
            path: path.to_owned(),
        })
    }

    fn add(&mut self, name: &str, bytes: &[u8]) -> Result<(), PackageError> {
        self.zip
            .start_file(name, options())
            .and_then(|_| self.zip.write_all(bytes).map_err(Into::into))
            .map_err(|e| io("cannot write", &self.path, e))
    }

    fn finish(self) -> Result<(), PackageError> {
        self.zip
            .finish()
            .map(drop)
            .map_err(|e| io("cannot finish", &self.path, e))
    }
}

/// Writes one `.fmu` to `out_dir/<modelIdentifier>.fmu` with the binaries found in
/// `libs` (platform, directory holding cargo's output). Returns the archive's path.
pub fn write_fmu(
    package: &Package,
    libs: &[(Platform, PathBuf)],
    out_dir: &Path,
) -> Result<PathBuf, PackageError> {
    let d = &package.described.declaration;
    let id = &d.model_identifier;
    let lib = crate_library(id).ok_or_else(|| PackageError(format!("no crate for {id}")))?;
    std::fs::create_dir_all(out_dir).map_err(|e| io("cannot create", out_dir, e))?;
    let path = out_dir.join(format!("{id}.fmu"));
    let mut archive = Archive::create(&path)?;
    archive.add("modelDescription.xml", model_description(d).as_bytes())?;
    for (platform, dir) in libs {
        let built = dir.join(platform.built_name(lib));
        let bytes = std::fs::read(&built).map_err(|e| {
            io(
                &format!(
                    "the {} binary of {id} is missing (build it first):",
                    platform.folder()
                ),
                &built,
                e,
            )
        })?;
        archive.add(
            &format!("binaries/{}/{}", platform.folder(), platform.fmu_name(id)),
            &bytes,
        )?;
    }
    archive.add("documentation/index.html", package.documentation.as_bytes())?;
    archive.finish()?;
    Ok(path)
}

const SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";

#[derive(Serialize)]
#[serde(rename = "ssd:SystemStructureDescription")]
struct Ssd {
    #[serde(rename = "@xmlns:ssc")]
    ssc: &'static str,
    #[serde(rename = "@xmlns:ssd")]
    ssd: &'static str,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "ssd:System")]
    system: System,
    #[serde(rename = "ssd:Units")]
    units: Units,
    #[serde(rename = "ssd:DefaultExperiment")]
    experiment: Experiment,
}

#[derive(Serialize)]
struct System {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "ssd:Elements")]
    elements: Elements,
    #[serde(rename = "ssd:Connections")]
    connections: Connections,
}

#[derive(Serialize)]
struct Elements {
    #[serde(rename = "ssd:Component")]
    components: Vec<Component>,
}

#[derive(Serialize)]
struct Component {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@type")]
    kind: &'static str,
    #[serde(rename = "@source")]
    source: String,
    #[serde(rename = "ssd:Connectors")]
    connectors: Connectors,
}

#[derive(Serialize)]
struct Connectors {
    #[serde(rename = "ssd:Connector")]
    connectors: Vec<Connector>,
}

#[derive(Serialize)]
struct Connector {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@kind")]
    kind: &'static str,
    #[serde(rename = "ssc:Real")]
    real: RealType,
}

#[derive(Serialize)]
struct RealType {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<String>,
}

#[derive(Serialize)]
struct Connections {
    #[serde(rename = "ssd:Connection")]
    connections: Vec<Connection>,
}

#[derive(Serialize)]
struct Connection {
    #[serde(rename = "@startElement")]
    start_element: String,
    #[serde(rename = "@startConnector")]
    start_connector: String,
    #[serde(rename = "@endElement")]
    end_element: String,
    #[serde(rename = "@endConnector")]
    end_connector: String,
}

#[derive(Serialize)]
struct Units {
    #[serde(rename = "ssc:Unit")]
    units: Vec<UnitXml>,
}

#[derive(Serialize)]
struct UnitXml {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "ssc:BaseUnit")]
    base: BaseUnit,
}

#[derive(Serialize)]
struct Experiment {
    #[serde(rename = "@startTime")]
    start: f64,
    #[serde(rename = "@stopTime")]
    stop: f64,
}

pub use aerial_arm_fmus::{COMPONENTS, connections};

/// The `SystemStructure.ssd` of the closed loop.
pub fn system_structure(decls: &[&Declaration]) -> String {
    let components = COMPONENTS
        .iter()
        .map(|(name, id)| {
            let d = decls
                .iter()
                .find(|d| &d.model_identifier == id)
                .expect("all three FMUs are given");
            Component {
                name: (*name).into(),
                kind: "application/x-fmu-sharedlibrary",
                source: format!("resources/{id}.fmu"),
                connectors: Connectors {
                    connectors: d
                        .variables
                        .iter()
                        .filter(|v| matches!(v.causality, Causality::Input | Causality::Output))
                        .filter(|v| matches!(v.start, aerial_arm_modeldescription::Start::Real(_)))
                        .map(|v| Connector {
                            name: v.name.clone(),
                            kind: if v.causality == Causality::Input {
                                "input"
                            } else {
                                "output"
                            },
                            real: RealType {
                                unit: v.unit.clone(),
                            },
                        })
                        .collect(),
                },
            }
        })
        .collect();
    let mut units: Vec<UnitXml> = Vec::new();
    for d in decls {
        for u in &d.units {
            if !units.iter().any(|x| x.name == u.name) {
                units.push(UnitXml {
                    name: u.name.clone(),
                    base: u.into(),
                });
            }
        }
    }
    let exp = decls[0]
        .default_experiment
        .expect("the FMUs declare the case study");
    let ssd = Ssd {
        ssc: SSC,
        ssd: SSD,
        version: "1.0",
        name: "AerialArm",
        system: System {
            name: "AerialArm",
            description: "Closed loop of the case study (Caccavale et al., IFAC 2014): trajectory -> controller, plant -> controller, controller -> plant. The controller's outputs have direct feedthrough: step trajectory and plant outputs first, then the controller.",
            elements: Elements { components },
            connections: Connections {
                connections: connections(decls)
                    .into_iter()
                    .map(|((a, b), (c, d))| Connection {
                        start_element: a,
                        start_connector: b,
                        end_element: c,
                        end_connector: d,
                    })
                    .collect(),
            },
        },
        units: Units { units },
        experiment: Experiment {
            start: exp.start_time,
            stop: exp.stop_time,
        },
    };
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let mut ser = quick_xml::se::Serializer::new(&mut out);
    ser.indent(' ', 2);
    ssd.serialize(ser).expect("the SSD serialises");
    out.push('\n');
    out
}

/// Writes `out_dir/AerialArm.ssp` from the three `.fmu` files in `out_dir`.
pub fn write_ssp(packages: &[Package], out_dir: &Path) -> Result<PathBuf, PackageError> {
    let decls: Vec<&Declaration> = packages.iter().map(|p| &p.described.declaration).collect();
    let path = out_dir.join("AerialArm.ssp");
    let mut archive = Archive::create(&path)?;
    archive.add("SystemStructure.ssd", system_structure(&decls).as_bytes())?;
    for (_, id) in COMPONENTS {
        let fmu = out_dir.join(format!("{id}.fmu"));
        let bytes = std::fs::read(&fmu).map_err(|e| io("cannot read", &fmu, e))?;
        archive.add(&format!("resources/{id}.fmu"), &bytes)?;
    }
    archive.finish()?;
    Ok(path)
}
