//! In-process tests of the AerialArmTrajectory FMU through its exported C functions: the
//! generic FMI checks of the testkit, reset, threads, and the outputs against the in-process
//! reference.

use aerial_arm_control::{CaseStudy, CaseStudyParams};
use aerial_arm_fmi2::Slave;
use aerial_arm_fmu_testkit::{self as testkit, Kit, Status, checks};
use aerial_arm_fmus::{Plant, Trajectory};

fn kit() -> Kit {
    Kit::new(
        testkit::api!(aerial_arm_trajectory),
        Trajectory::described(),
    )
}

fn plant() -> Kit {
    Kit::generic::<Plant>()
}

testkit::generic_tests!(kit(), plant());

#[test]
fn reset_equals_fresh() {
    checks::reset_equals_fresh(
        &kit(),
        &[("turns", 3.0), ("climb", 2.0), ("q_e0[1]", 0.5)],
        40,
    );
}

/// The outputs at every communication point are the case study's reference at that time, bit
/// for bit (time advancing by repeated addition of the step, as in a master).
#[test]
fn outputs_are_the_case_study_reference() {
    let k = kit();
    let i = k.initialized();
    let reference = CaseStudy::default();
    let h = k.step_size();
    let names: Vec<String> = ["p_ed", "v_ed", "a_ed", "q_ed", "w_ed", "dw_ed"]
        .iter()
        .flat_map(|n| {
            let len = if *n == "q_ed" { 4 } else { 3 };
            (1..=len).map(move |j| format!("{n}[{j}]"))
        })
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut t = 0.0;
    // Sample the whole motion coarsely: 0 .. 60 s with a 0.5 s step (variable steps allowed).
    assert!(k.declaration().capabilities.variable_step);
    for k_step in 0..=240 {
        let got = i.get_reals(&names);
        let r = reference.at(t);
        let q = r.orientation;
        let want: Vec<f64> = r
            .position
            .iter()
            .chain(r.velocity.iter())
            .chain(r.acceleration.iter())
            .copied()
            .chain([q.w, q.i, q.j, q.k])
            .chain(r.angular_velocity.iter().copied())
            .chain(r.angular_acceleration.iter().copied())
            .collect();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&got), bits(&want), "at t = {t} s");
        if k_step < 240 {
            let hh = if k_step < 10 { h } else { 0.25 };
            assert_eq!(i.step(t, hh), Status::Ok);
            t += hh;
        }
    }
}

/// Parameters reach the model: a changed climb and initial position move the reference.
#[test]
fn parameters_reach_the_model() {
    let k = kit();
    let i = k.instantiate();
    assert_eq!(i.set_real("climb", 2.0), Status::Ok);
    assert_eq!(i.set_real("p_e0[1]", 1.5), Status::Ok);
    i.init();
    let reference = CaseStudy::new(CaseStudyParams {
        climb: 2.0,
        initial_position: {
            let mut p = CaseStudyParams::default().initial_position;
            p[0] = 1.5;
            p
        },
        ..CaseStudyParams::default()
    })
    .expect("valid");
    assert_eq!(i.step(0.0, 30.0), Status::Ok);
    let got = i.get_reals(&["p_ed[1]", "p_ed[2]", "p_ed[3]"]);
    let want = reference.at(30.0).position;
    assert_eq!(got, want.as_slice());
    // Invalid parameters (a zero quaternion) fail at fmi2ExitInitializationMode, by name.
    let i = k.instantiate();
    for j in 1..=4 {
        assert_eq!(i.set_real(&format!("q_e0[{j}]"), 0.0), Status::Ok);
    }
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    i.clear_log();
    let s = i.exit();
    i.assert_error(s, &["q_e0", "non-zero quaternion"]);
}

/// No global mutable state: trajectories with different parameters in parallel threads give
/// the same outputs as one after the other.
#[test]
fn parallel_equals_sequential() {
    let k = kit();
    let run = |climb: f64| {
        let k = &k;
        move || {
            let i = k.instantiate();
            assert_eq!(i.set_real("climb", climb), Status::Ok);
            i.init();
            i.run(200)
        }
    };
    checks::parallel_equals_sequential(&[run(6.0), run(3.0), run(6.0), run(-1.0)], 2);
}

/// Parameters within their declared ranges (`turns` and `amplitude_x` have none) that make the
/// reference overflow must not give non-finite outputs with fmi2OK: the outputs are computed
/// at fmi2ExitInitializationMode and at each fmi2GetReal; either must be fmi2Error naming the
/// output (as the Controller FMU does: "non-finite output rotor_thrust: ...").
#[test]
// Regression: non-finite outputs used to be returned with fmi2OK.
fn non_finite_outputs_are_errors() {
    let k = kit();
    for (name, x, output) in [
        ("turns", 1e300, "a_ed[1]"),
        ("amplitude_x", 1e308, "v_ed[1]"),
    ] {
        let i = k.instantiate();
        assert_eq!(i.set_real(name, x), Status::Ok);
        assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
        i.clear_log();
        let s = i.exit();
        if s == Status::Ok {
            let (s, v) = i.get_reals_vr(&[i.vr(output)]);
            if s == Status::Ok {
                assert!(
                    v[0].is_finite(),
                    "{name} = {x}: fmi2GetReal returned {output} = {} with fmi2OK",
                    v[0]
                );
            } else {
                i.assert_error(s, &[output]);
            }
        } else {
            i.assert_error(s, &[output]);
        }
    }
}

/// A state that fmi2SerializeFMUstate accepts must be accepted by fmi2DeSerializeFMUstate.
/// With a non-finite value in the instance (reachable through the Trajectory bug above) the
/// JSON payload holds `null` for it (serde_json writes NaN/inf as null) and cannot be read
/// back: the serializer must refuse such a state with fmi2Error, or encode it losslessly.
#[test]
// Regression: a state holding NaN used to serialise into a blob that could not be read back.
fn serialized_states_always_deserialize() {
    let k = kit();
    let i = k.instantiate();
    assert_eq!(i.set_real("turns", 1e300), Status::Ok);
    // The overflowing reference is refused at initialisation ...
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    i.clear_log();
    let s = i.exit();
    i.assert_error(s, &["a_ed[1]"]);
    // ... and the Error state, where fmi2GetFMUstate is allowed, holds the NaN output.
    let mut s = i.get_state();
    let (st, _) = i.serialized_size(s);
    if st == Status::Ok {
        let bytes = i.serialize(s);
        let (d, mut t) = i.deserialize(&bytes);
        assert_eq!(
            d,
            Status::Ok,
            "a blob fmi2SerializeFMUstate made is rejected: {:?}",
            i.errors()
        );
        assert_eq!(i.free_state(&mut t), Status::Ok);
    } else {
        assert_eq!(
            st,
            Status::Error,
            "refusing is fine, with fmi2Error and a message"
        );
        assert!(!i.errors().is_empty());
        assert_eq!(i.reset(), Status::Ok);
    }
    assert_eq!(i.free_state(&mut s), Status::Ok);
}

/// Its model reports no events: steps log none.
#[test]
fn steps_log_no_events() {
    checks::quiet_steps(&kit());
}

/// The trajectory is stateless (a function of time): its FMU state holds an empty model state,
/// and a forged state whose model state is not empty (checksum valid) is refused.
#[test]
fn a_forged_model_state_is_refused() {
    let k = kit();
    let i = k.initialized();
    assert_eq!(i.step(0.0, 0.004), Status::Ok);
    let bytes = i.state_bytes();
    let text = std::str::from_utf8(testkit::blob::payload(&bytes)).expect("JSON");
    assert!(
        text.contains(r#""model":"""#),
        "an empty model state: {text}"
    );
    let forged = testkit::blob::forge(&bytes, r#""model":"""#, r#""model":"{}""#);
    let st = i.try_restore_bytes(&forged);
    i.assert_error(st, &["stateless", "unexpected model state"]);
}
