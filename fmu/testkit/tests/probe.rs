//! The generic guard with the [`Probe`] slave, which reaches the states the real FMUs cannot:
//! a panic becomes fmi2Fatal (never crosses the C ABI) and leaves only fmi2FreeInstance legal;
//! a discarded step leads to Step Failed. The full calling-sequence table over all seven states.

use aerial_arm_fmu_testkit::{Instance, Kit, Probe, State, Status, checks};

fn to_fatal(i: &Instance<'_>) {
    assert_eq!(i.set_integer("mode", 1), Status::Ok);
    i.init();
    assert_eq!(i.step(0.0, 0.004), Status::Fatal);
}

fn drive(i: &Instance<'_>, k: usize) {
    assert_eq!(i.set_real("u[1]", k as f64), Status::Ok);
}

fn probe() -> Kit {
    let mut k = Kit::generic::<Probe>().with_drive(drive);
    k.to_fatal = Some(to_fatal);
    k
}

#[test]
fn calling_sequence_table_all_states() {
    let unreachable = checks::calling_sequence_table(&probe());
    assert!(unreachable.is_empty(), "{unreachable:?}");
}

fn fatal_record(i: &Instance<'_>, needle: &str) {
    let rs = i.records();
    assert!(
        rs.iter().any(|r| r.status() == Status::Fatal
            && r.category.as_deref() == Some("logStatusFatal")
            && r.text().contains("internal error (panic)")
            && r.text().contains(needle)),
        "no fatal record with `{needle}`: {rs:?}"
    );
}

#[test]
fn panic_in_do_step_is_fatal() {
    let k = probe();
    let i = k.instantiate();
    to_fatal(&i);
    fatal_record(
        &i,
        "fmi2DoStep: internal error (panic): probe: panic in do_step",
    );
    assert_eq!(checks::state_of(&i), State::Fatal);
    // Only fmi2FreeInstance is legal now; everything else is fmi2Error and stays Fatal.
    i.clear_log();
    assert_eq!(i.reset(), Status::Error);
    assert!(i.errors()[0].contains("illegal call sequence: not allowed in state Fatal"));
    assert_eq!(i.get_reals_vr(&[0]).0, Status::Error);
    assert_eq!(checks::state_of(&i), State::Fatal);
    i.free();
}

#[test]
fn panic_while_calculating_is_fatal() {
    let k = probe();
    let i = k.instantiate();
    assert_eq!(i.set_integer("mode", 3), Status::Ok);
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    // Outputs are calculated in Initialization Mode when read.
    assert_eq!(i.get_reals_vr(&[i.vr("y")]).0, Status::Fatal);
    fatal_record(
        &i,
        "fmi2GetReal: internal error (panic): probe: panic in calculate",
    );
    assert_eq!(checks::state_of(&i), State::Fatal);
}

#[test]
fn panic_while_building_is_fatal() {
    let k = probe();
    let i = k.instantiate();
    assert_eq!(i.set_integer("mode", 4), Status::Ok);
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    assert_eq!(i.exit(), Status::Fatal);
    fatal_record(
        &i,
        "fmi2ExitInitializationMode: internal error (panic): probe: panic while building",
    );
    // A NULL logger: the panic is still caught.
    let mut a = k.args();
    a.logger = false;
    let j = k.instantiate_with(&a);
    assert_eq!(j.set_integer("mode", 4), Status::Ok);
    assert_eq!((j.setup(0.0, None), j.enter()), (Status::Ok, Status::Ok));
    assert_eq!(j.exit(), Status::Fatal);
}

#[test]
fn discarded_step_is_step_failed() {
    let k = probe();
    let i = k.instantiate_logging(true);
    assert_eq!(i.set_integer("mode", 2), Status::Ok);
    i.init();
    i.clear_log();
    assert_eq!(i.step(0.0, 0.004), Status::Discard);
    let rs = i.records();
    assert!(
        rs.iter().any(|r| r.status() == Status::Discard
            && r.category.as_deref() == Some("logStatusDiscard")
            && r.text().contains("probe: step discarded")),
        "{rs:?}"
    );
    assert_eq!(checks::state_of(&i), State::StepFailed);
    // The time did not advance; the values are readable; terminate is legal.
    assert_eq!(i.time(), 0.0);
    assert_eq!(i.get_real("y"), 0.0);
    assert_eq!(i.terminate(), Status::Ok);
    assert_eq!(checks::state_of(&i), State::Terminated);
}

#[test]
fn discard_is_not_logged_with_logging_off() {
    let k = probe();
    let i = k.instantiate_logging(false);
    assert_eq!(i.set_integer("mode", 2), Status::Ok);
    i.init();
    assert_eq!(i.step(0.0, 0.004), Status::Discard);
    assert!(i.records().is_empty(), "{:?}", i.records());
}

#[test]
fn direct_feedthrough_and_ranges() {
    let k = probe();
    let i = k.initialized();
    assert_eq!(i.set_real("u[1]", 2.5), Status::Ok);
    assert_eq!(i.get_real("y"), 2.5);
    assert_eq!(i.step(0.0, 0.5), Status::Ok);
    assert_eq!(i.get_real("y"), 3.0);
    // Integer and Real bounds.
    let j = k.instantiate();
    i.clear_log();
    let s = j.set_integer("mode", 7);
    j.assert_error(s, &["`mode` = 7 is outside [0, 6]"]);
    let j = k.instantiate();
    let s = j.set_real("gain", 10.5);
    j.assert_error(s, &["`gain` = 10.5 is outside [0, 10]"]);
}

/// fmi2Fatal returned by the model (not a panic) is as final as a panic's (FMI 2.0 §2.1.3:
/// "the model computations are irreparably corrupted"): the instance is in `Fatal`, from which
/// only fmi2FreeInstance is legal, and the message is logged as the model gave it.
#[test]
fn a_fatal_error_of_the_model_is_final() {
    let k = probe();
    let i = k.instantiate();
    assert_eq!(i.set_integer("mode", 5), Status::Ok);
    i.init();
    assert_eq!(i.step(0.0, 0.004), Status::Fatal);
    assert!(
        i.records()
            .iter()
            .any(|r| r.status() == Status::Fatal
                && r.text().contains("probe: the model cannot go on")),
        "{:?}",
        i.records()
    );
    assert_eq!(checks::state_of(&i), State::Fatal);
    assert_ne!(i.reset(), Status::Ok);
}

/// The model's events (Slave::events) are logged with fmi2OK under `logEvents`, those of a
/// calculation of the outputs as well as those of a step, and only when `logEvents` is on.
#[test]
fn the_model_s_events_are_logged_under_log_events() {
    let k = probe();
    let events = |i: &Instance<'_>| -> Vec<String> {
        i.records()
            .iter()
            .filter(|r| r.text().contains("probe: "))
            .map(|r| {
                assert_eq!(r.status(), Status::Ok, "{r:?}");
                assert_eq!(r.category.as_deref(), Some("logEvents"), "{r:?}");
                r.text().to_owned()
            })
            .collect()
    };
    let i = k.instantiate_logging(false);
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::Ok);
    assert_eq!(i.set_integer("mode", 6), Status::Ok);
    i.init();
    assert_eq!(i.get_real("y"), 0.0);
    assert_eq!(i.step(0.0, 0.5), Status::Ok);
    assert_eq!(i.get_real("y"), 0.5);
    let got = events(&i);
    for want in [
        "probe: outputs calculated at t = 0 s",
        "probe: stepped from 0 s by 0.5 s",
        "probe: outputs calculated at t = 0.5 s",
    ] {
        assert!(
            got.iter().any(|m| m.contains(want)),
            "no `{want}` in {got:?}"
        );
    }
    // logEvents off: the events are drained, not logged.
    let j = k.instantiate_logging(false);
    assert_eq!(j.set_integer("mode", 6), Status::Ok);
    j.init();
    assert_eq!(j.step(0.0, 0.5), Status::Ok);
    assert_eq!(j.get_real("y"), 0.5);
    assert!(events(&j).is_empty(), "{:?}", j.records());
}

/// fmi2DoStep's currentCommunicationPoint must be the FMU's time to within 1e-9 (1 + |t|) s
/// (the rounding of a master that adds its steps up): absolute near t = 0, relative far from it.
#[test]
fn the_communication_point_matches_the_time_to_a_relative_tolerance() {
    let k = probe();
    let i = k.instantiate();
    i.init();
    // At t = 0 the tolerance is 1e-9 s.
    assert_eq!(i.step(0.5e-9, 100.0), Status::Ok, "{:?}", i.errors());
    // At t = 100 s it is 1.01e-7 s.
    let t = 0.5e-9 + 100.0;
    assert_eq!(i.step(t + 5e-8, 1.0), Status::Ok, "{:?}", i.errors());
    let t = t + 5e-8 + 1.0;
    let s = i.step(t + 3e-7, 1.0);
    i.assert_error(s, &["does not match the FMU's time"]);
    let j = k.instantiate();
    j.init();
    let s = j.step(2e-9, 1.0);
    j.assert_error(s, &["does not match the FMU's time"]);
}

#[test]
fn generic_checks_on_the_probe() {
    let k = probe();
    checks::null_instance(&k);
    checks::null_arrays(&k);
    checks::instantiate_arguments(&k);
    checks::logger_contract(&k);
    checks::debug_logging(&k);
    checks::input_validation(&k);
    checks::step_validation(&k);
    checks::status_queries(&k);
    checks::state_overwrite_and_free(&k);
    checks::reset_equals_fresh(&k, &[("gain", 3.0)], 5);
    checks::corrupt_states(&k, &Kit::generic::<aerial_arm_fmus::Trajectory>());
}
