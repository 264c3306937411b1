//! `AerialArmTrajectory`: the case-study reference of the end effector (SPEC §3, §5).

use std::sync::OnceLock;

use aerial_arm_control::{CaseStudy, CaseStudyParams};
use aerial_arm_fmi2::{Described, Slave, SlaveError, Values};
use aerial_arm_modeldescription::Builder;

use crate::fields::Fields;
use crate::{case_study_experiment, overview};

/// The variables of the Trajectory FMU.
pub struct Vars {
    params: Fields<CaseStudyParams>,
    p_ed: Vec<u32>,
    v_ed: Vec<u32>,
    a_ed: Vec<u32>,
    q_ed: Vec<u32>,
    w_ed: Vec<u32>,
    dw_ed: Vec<u32>,
}

struct Fmu {
    described: Described,
    vars: Vars,
}

fn fmu() -> &'static Fmu {
    static FMU: OnceLock<Fmu> = OnceLock::new();
    FMU.get_or_init(|| {
        let mut b = Builder::new(
            "AerialArmTrajectory",
            "AerialArmTrajectory",
            "Case-study reference of the end effector (Caccavale et al., IFAC 2014, Fig. 3): quintic timing law over 55 s, two helix turns 6 m up, pi/5 about each world axis, then a 5 s hover; exact derivatives.",
        );
        case_study_experiment(&mut b);
        let mut params: Fields<CaseStudyParams> = Fields::default();
        params
            .array("p_e0", "m", "Initial end-effector position p_e0", |p: &CaseStudyParams| p.initial_position, |p, v| p.initial_position = v)
            .array("q_e0", "1", "Initial end-effector orientation R_e0 as a unit quaternion (w, x, y, z)", |p: &CaseStudyParams| p.initial_orientation, |p, v| p.initial_orientation = v)
            .scalar("move_duration", "s", "Duration of the motion T_move; a 5 s hover follows", |p| p.move_duration, |p, v| p.move_duration = v)
            .min(0.0)
            .scalar("turns", "1", "Helix turns over the motion", |p| p.turns, |p, v| p.turns = v)
            .scalar("amplitude_x", "m", "Helix amplitude A_x in A_x (cos(2 pi turns s) - 1)", |p| p.amplitude_x, |p, v| p.amplitude_x = v)
            .scalar("amplitude_y", "m", "Helix amplitude along y", |p| p.amplitude_y, |p, v| p.amplitude_y = v)
            .scalar("climb", "m", "Total climb along z", |p| p.climb, |p, v| p.climb = v)
            .scalar("rotation", "rad", "Total rotation about each world axis (pi/5)", |p| p.rotation, |p, v| p.rotation = v);
        params.declare(&mut b, &CaseStudyParams::default());
        let vars = Vars {
            params,
            p_ed: b.outputs("p_ed", 3, "m", false, "Desired end-effector position p_e,d"),
            v_ed: b.outputs("v_ed", 3, "m/s", false, "Desired end-effector velocity"),
            a_ed: b.outputs("a_ed", 3, "m/s2", false, "Desired end-effector acceleration"),
            q_ed: b.outputs("q_ed", 4, "1", false, "Desired end-effector orientation, unit quaternion (w, x, y, z)"),
            w_ed: b.outputs("w_ed", 3, "rad/s", false, "Desired angular velocity, world frame"),
            dw_ed: b.outputs("dw_ed", 3, "rad/s2", false, "Desired angular acceleration, world frame"),
        };
        Fmu {
            described: Described::new(b.finish()),
            vars,
        }
    })
}

/// The trajectory parameters that the parameter values describe.
pub(crate) fn params_from(values: &Values) -> CaseStudyParams {
    let mut p = CaseStudyParams::default();
    fmu().vars.params.read(values, &mut p);
    p
}

/// The Trajectory FMU.
pub struct Trajectory {
    traj: CaseStudy,
}

/// The documentation's overview paragraph.
pub fn overview_html() -> String {
    overview(
        "Outputs the desired end-effector pose and its first two derivatives at every communication point. No inputs; stateless.",
    )
}

impl Slave for Trajectory {
    fn described() -> &'static Described {
        &fmu().described
    }

    fn build(values: &Values, _start_time: f64) -> Result<Self, SlaveError> {
        let p = params_from(values);
        let traj = CaseStudy::new(p).ok_or_else(|| {
            SlaveError::error("invalid trajectory parameters: q_e0 must be a non-zero quaternion and move_duration > 0")
        })?;
        Ok(Trajectory { traj })
    }

    fn calculate(&mut self, values: &mut Values, time: f64) -> Result<(), SlaveError> {
        let v = &fmu().vars;
        let r = self.traj.at(time);
        let q = r.orientation;
        values.set_reals(&v.p_ed, r.position.as_slice());
        values.set_reals(&v.v_ed, r.velocity.as_slice());
        values.set_reals(&v.a_ed, r.acceleration.as_slice());
        values.set_reals(&v.q_ed, &[q.w, q.i, q.j, q.k]);
        values.set_reals(&v.w_ed, r.angular_velocity.as_slice());
        values.set_reals(&v.dw_ed, r.angular_acceleration.as_slice());
        Ok(())
    }

    fn do_step(&mut self, _: &mut Values, _: f64, _: f64) -> Result<(), SlaveError> {
        Ok(())
    }

    fn save(&self) -> Vec<u8> {
        Vec::new()
    }

    fn restore(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        if state.is_empty() {
            Ok(())
        } else {
            Err(SlaveError::error(
                "the Trajectory FMU is stateless: unexpected model state",
            ))
        }
    }
}
