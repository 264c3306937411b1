//! The parameters of `AerialArmTrajectory` (SPEC §3): the case study's reference, over
//! [`CaseStudyParams`].

use aerial_arm_control::CaseStudyParams;

use crate::table::{Parameters, Table};

/// The parameters of the Trajectory FMU, in declaration order, with the case study's start
/// values.
pub fn parameters() -> Parameters<CaseStudyParams> {
    let mut f: Table<CaseStudyParams> = Table::default();
    f.array(
        "p_e0",
        "m",
        "Initial end-effector position p_e0",
        |p: &CaseStudyParams| p.initial_position,
        |p, v| p.initial_position = v,
    )
    .array(
        "q_e0",
        "1",
        "Initial end-effector orientation R_e0 as a unit quaternion (w, x, y, z)",
        |p: &CaseStudyParams| p.initial_orientation,
        |p, v| p.initial_orientation = v,
    )
    .scalar(
        "move_duration",
        "s",
        "Duration of the motion T_move; a 5 s hover follows",
        |p| p.move_duration,
        |p, v| p.move_duration = v,
    )
    .min(0.0)
    .scalar(
        "turns",
        "1",
        "Helix turns over the motion",
        |p| p.turns,
        |p, v| p.turns = v,
    )
    .scalar(
        "amplitude_x",
        "m",
        "Helix amplitude A_x in A_x (cos(2 pi turns s) - 1)",
        |p| p.amplitude_x,
        |p, v| p.amplitude_x = v,
    )
    .scalar(
        "amplitude_y",
        "m",
        "Helix amplitude along y",
        |p| p.amplitude_y,
        |p, v| p.amplitude_y = v,
    )
    .scalar(
        "climb",
        "m",
        "Total climb along z",
        |p| p.climb,
        |p, v| p.climb = v,
    )
    .scalar(
        "rotation",
        "rad",
        "Total rotation about each world axis (pi/5)",
        |p| p.rotation,
        |p, v| p.rotation = v,
    );
    Parameters {
        model: "AerialArmTrajectory",
        table: f,
        defaults: CaseStudyParams::default(),
    }
}
