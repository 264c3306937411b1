//! The parameters of `AerialArmTrajectory` (SPEC §3): the case study's reference, over
//! [`CaseStudyParams`].

use aerial_arm_control::CaseStudyParams;

use crate::field;
use crate::table::{Parameters, Table};

/// The parameters of the Trajectory FMU, in declaration order, with the case study's start
/// values.
pub fn parameters() -> Parameters<CaseStudyParams> {
    let mut f: Table<CaseStudyParams> = Table::default();
    f.array_field(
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
    .scalar_field("turns", "1", "Helix turns over the motion", field!(turns))
    .scalar_field(
        "amplitude_x",
        "m",
        "Helix amplitude A_x in A_x (cos(2 pi turns s) - 1)",
        field!(amplitude_x),
    )
    .scalar_field(
        "amplitude_y",
        "m",
        "Helix amplitude along y",
        field!(amplitude_y),
    )
    .scalar_field("climb", "m", "Total climb along z", field!(climb))
    .scalar_field(
        "rotation",
        "rad",
        "Total rotation about each world axis (pi/5)",
        field!(rotation),
    );
    Parameters {
        model: "AerialArmTrajectory",
        table: f,
        defaults: CaseStudyParams::default(),
    }
}
