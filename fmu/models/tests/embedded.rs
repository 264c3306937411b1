//! `aerial_arm_fmi2::Embedded`, the in-process instance the closed-loop FMU drives its three
//! components with, held to the FMI 2.0 Co-Simulation state machine (standard §4.2.4: the
//! state after each call) and to its own contract (values round-trip per base type, slices of
//! different lengths are refused), on the real models. The closed loop itself exercises only
//! the calls it makes (it never reads a component's Integer, never terminates one), so these
//! are what catch a wrong `terminate`, `get_integer`, `get_boolean`, `set_boolean` or length
//! check (scripts/mutants).
use aerial_arm_fmi2::{Embedded, Slave, State, Status};
use aerial_arm_fmus::{Controller, Trajectory};

fn vr<M: Slave>(e: &Embedded<M>, name: &str) -> u32 {
    e.described()
        .declaration
        .variable(name)
        .unwrap_or_else(|| panic!("no variable `{name}`"))
        .value_reference
}

#[test]
fn an_embedded_instance_follows_the_co_simulation_state_machine() {
    let mut e = Embedded::<Trajectory>::new("trajectory");
    assert_eq!(e.state(), State::Instantiated);
    e.setup_experiment(None, 0.0, None).unwrap();
    assert_eq!(e.state(), State::Instantiated);
    e.enter_initialization_mode().unwrap();
    assert_eq!(e.state(), State::InitializationMode);
    e.exit_initialization_mode().unwrap();
    assert_eq!(e.state(), State::StepComplete);
    e.do_step(0.0, 0.01).unwrap();
    assert_eq!(e.state(), State::StepComplete);
    e.terminate().unwrap();
    assert_eq!(e.state(), State::Terminated);
    // Outputs may still be read after fmi2Terminate; a step may not, and the refusal names the
    // instance and the function, and leaves the instance in its error state.
    let mut x = [f64::NAN];
    e.get_real(&[vr(&e, "p_ed[1]")], &mut x).unwrap();
    assert!(x[0].is_finite());
    let err = e.do_step(0.01, 0.01).unwrap_err();
    assert_eq!(err.status, Status::Error);
    assert!(
        err.message.starts_with("trajectory: fmi2DoStep: "),
        "{}",
        err.message
    );
    assert_eq!(e.state(), State::Error);
}

#[test]
fn a_terminated_instance_refuses_the_calls_of_a_running_one() {
    let mut e = Embedded::<Trajectory>::new("trajectory");
    e.enter_initialization_mode().unwrap();
    e.exit_initialization_mode().unwrap();
    e.terminate().unwrap();
    // fmi2Terminate twice is not in the table of §4.2.4.
    assert!(e.terminate().is_err());
}

#[test]
fn integers_and_booleans_round_trip() {
    let mut e = Embedded::<Controller>::new("controller");
    let preset = vr(&e, "preset");
    let adaptive = vr(&e, "adaptive_enabled");
    // Values may be read from Initialization Mode on (§4.2.4); parameters set there too.
    e.enter_initialization_mode().unwrap();
    for p in [2, 1] {
        e.set_integer(&[preset], &[p]).unwrap();
        let mut x = [-1];
        e.get_integer(&[preset], &mut x).unwrap();
        assert_eq!(x, [p]);
    }
    for on in [false, true, false] {
        e.set_boolean(&[adaptive], &[on]).unwrap();
        let mut x = [!on];
        e.get_boolean(&[adaptive], &mut x).unwrap();
        assert_eq!(x, [on]);
    }
}

#[test]
fn value_references_and_values_of_different_lengths_are_refused() {
    let mut e = Embedded::<Controller>::new("controller");
    let (r, i, b) = (
        vr(&e, "mass_adaptation_rate"),
        vr(&e, "preset"),
        vr(&e, "adaptive_enabled"),
    );
    let expect = |res: Result<(), aerial_arm_fmi2::SlaveError>| {
        let err = res.expect_err("two value references, one value");
        assert_eq!(err.status, Status::Error);
        assert!(
            err.message.contains("2 value references but 1 values"),
            "{}",
            err.message
        );
    };
    expect(e.get_real(&[r, r], &mut [0.0]));
    expect(e.get_integer(&[i, i], &mut [0]));
    expect(e.get_boolean(&[b, b], &mut [false]));
    expect(e.set_real(&[r, r], &[1.0]));
    expect(e.set_integer(&[i, i], &[1]));
    expect(e.set_boolean(&[b, b], &[true]));
    // Refused before the call: nothing was set, and the instance did not fail.
    assert_eq!(e.state(), State::Instantiated);
    e.enter_initialization_mode().unwrap();
    let mut x = [0.0];
    e.get_real(&[r], &mut x).unwrap();
    assert_ne!(x[0], 1.0);
}
