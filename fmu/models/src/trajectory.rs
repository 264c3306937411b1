//! `AerialArmTrajectory`: the case-study reference of the end effector (docs/SPEC.md §3, §5).

use aerial_arm_control::{CaseStudy, CaseStudyParams, Reference};
use aerial_arm_fmi2::{Described, Slave, SlaveError, Values};

use crate::bound::{Bound, Declaring};
use crate::{Model, once, signals};

/// The variables of the Trajectory FMU.
struct Vars {
    params: Bound<CaseStudyParams>,
    outputs: Bound<Reference>,
}

fn declare() -> Model<Vars> {
    let mut d = Declaring::new(
        "AerialArmTrajectory",
        "Case-study reference of the end effector (Caccavale et al., IFAC 2014, Fig. 3): quintic timing law over 55 s, two helix turns 6 m up, pi/5 about each world axis, then a 5 s hover; exact derivatives.",
    );
    let params = d.parameters(aerial_arm_params::trajectory());
    let reference = signals::reference("Desired end-effector position p_e,d");
    let outputs = d.outputs(reference, false);
    d.finish(Vars { params, outputs })
}

once!(Vars, declare);

/// The Trajectory FMU.
pub struct Trajectory {
    traj: CaseStudy,
}

/// The documentation's overview paragraph (HTML).
pub const OVERVIEW: &str = "Outputs the desired end-effector pose and its first two derivatives at every communication point. No inputs; stateless.";

impl Slave for Trajectory {
    fn described() -> &'static Described {
        &fmu().described
    }

    fn built() -> Vec<&'static dyn aerial_arm_fmi2::Release> {
        crate::built()
    }

    fn build(values: &Values, _start_time: f64) -> Result<Self, SlaveError> {
        let p = fmu().vars.params.read(values);
        let traj = CaseStudy::new(p).ok_or_else(|| {
            SlaveError::error("invalid trajectory parameters: q_e0 must be a non-zero quaternion and move_duration > 0")
        })?;
        Ok(Trajectory { traj })
    }

    fn calculate(&mut self, values: &mut Values, time: f64) -> Result<(), SlaveError> {
        fmu().vars.outputs.write(&self.traj.at(time), values);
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
