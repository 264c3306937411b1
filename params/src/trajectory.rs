//! The parameters of `AerialArmTrajectory` (docs/SPEC.md §3): the case study's reference, over
//! [`CaseStudyParams`].

use aerial_arm_control::{CaseStudyParams, Shape};

use crate::field;
use crate::table::{Enumeration, Parameters, Table};

static SHAPE: Enumeration = Enumeration {
    name: "Shape",
    description: "Path of the reference",
    items: &[
        ("helix", "The case study's helix (docs/SPEC.md §3)"),
        (
            "lemniscate",
            "A figure eight A_x sin(w s), A_y sin(2 w s), climb s, orientation swept back and forth",
        ),
    ],
};

/// The parameters of the Trajectory FMU, in declaration order, with the case study's start
/// values.
pub fn parameters() -> Parameters<CaseStudyParams> {
    let mut f: Table<CaseStudyParams> = Table::default();
    f.enumeration(
        "shape",
        &SHAPE,
        "Path of the reference: the helix of the case study, or a figure eight",
        |p| match p.shape {
            Shape::Helix => 1,
            Shape::Lemniscate => 2,
        },
        |p, v| {
            p.shape = if v == 2 {
                Shape::Lemniscate
            } else {
                Shape::Helix
            }
        },
    )
    .array_field(
        "p_e0",
        "m",
        "Initial end-effector position p_e0",
        field!(initial_position),
    )
    .array_field(
        "q_e0",
        "1",
        "Initial end-effector orientation R_e0 as a unit quaternion (w, x, y, z)",
        field!(initial_orientation),
    )
    .scalar_field(
        "move_duration",
        "s",
        "Duration of the motion T_move; a 5 s hover follows",
        field!(move_duration),
    )
    .min(0.0)
    .scalar_field(
        "turns",
        "1",
        "Helix turns (or figure eights) over the motion",
        field!(turns),
    )
    .scalar_field(
        "amplitude_x",
        "m",
        "Amplitude A_x along x: A_x (cos(2 pi turns s) - 1) (helix), A_x sin(2 pi turns s) (eight)",
        field!(amplitude_x),
    )
    .scalar_field(
        "amplitude_y",
        "m",
        "Amplitude A_y along y: A_y sin(w s) (helix), A_y sin(2 w s) (eight)",
        field!(amplitude_y),
    )
    .scalar_field("climb", "m", "Total climb along z", field!(climb))
    .scalar_field(
        "rotation",
        "rad",
        "Total rotation about each world axis (helix, pi/5), or the amplitude of the sweep rotation sin(w s) (eight)",
        field!(rotation),
    );
    Parameters {
        model: "AerialArmTrajectory",
        table: f,
        defaults: CaseStudyParams::default(),
    }
}
