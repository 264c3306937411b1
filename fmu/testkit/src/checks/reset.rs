//! `fmi2Reset` against a fresh instance.

#[allow(unused_imports)]
use super::*;

/// fmi2Reset returns the instance to its just-instantiated state, every field: parameters set
/// before are back at their start values (all of them, read in Initialization Mode), debug
/// logging is back to its instantiation setting (off, and on), and a full run is bit-identical to a fresh
/// instance's. Checked from every state that fmi2Reset may be called in.
pub fn reset_equals_fresh(kit: &Kit, changes: &[(&str, f64)], n: usize) {
    let fresh = kit.initialized().run(n);
    let d = kit.declaration();
    let params: Vec<&Variable> = d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
        .collect();
    for from in [
        State::Instantiated,
        State::InitializationMode,
        State::StepComplete,
        State::Terminated,
        State::Error,
    ] {
        let i = kit.instantiate_logging(false);
        for (name, x) in changes {
            assert_eq!(
                set_one(&i, kit.var(name), *x),
                Status::Ok,
                "{}: {name} = {x}: {:?}",
                kit.id(),
                i.errors()
            );
        }
        assert_eq!(i.set_debug_logging(true, &[]), Status::Ok);
        match from {
            State::Instantiated => {}
            State::InitializationMode => {
                assert_eq!(
                    (i.setup(1.0, Some(2.0)), i.enter()),
                    (Status::Ok, Status::Ok)
                );
            }
            _ => {
                assert_eq!(i.setup(0.0, Some(100.0)), Status::Ok);
                assert_eq!(i.enter(), Status::Ok);
                assert_eq!(i.exit(), Status::Ok, "{}: {:?}", kit.id(), i.errors());
                assert_eq!(
                    i.step(0.0, kit.step_size()),
                    Status::Ok,
                    "{}: {:?}",
                    kit.id(),
                    i.errors()
                );
                if from == State::Terminated {
                    assert_eq!(i.terminate(), Status::Ok);
                }
                if from == State::Error {
                    assert_eq!(i.step(0.0, -1.0), Status::Error);
                }
            }
        }
        assert_eq!(state_of(&i), from);
        assert_eq!(i.reset(), Status::Ok, "{}: reset from {from:?}", kit.id());
        assert_eq!(state_of(&i), State::Instantiated);
        i.clear_log();
        // Debug logging back off: entering Initialization Mode logs nothing.
        assert_eq!(i.setup(0.0, None), Status::Ok);
        assert_eq!(i.enter(), Status::Ok);
        assert!(
            i.records().is_empty(),
            "{}: debug logging survived fmi2Reset: {:?}",
            kit.id(),
            i.records()
        );
        // Every parameter at its start value.
        for v in &params {
            let got = match v.base_type() {
                BaseType::Real => i.get_real(&v.name),
                BaseType::Integer => f64::from(i.get_integer(&v.name)),
                BaseType::Boolean => f64::from(u8::from(i.get_boolean(&v.name))),
            };
            assert_eq!(
                got.to_bits(),
                start_f64(v).to_bits(),
                "{}: `{}` after fmi2Reset from {from:?}",
                kit.id(),
                v.name
            );
        }
        // Start time back to 0 and no stop time: a full run as a fresh instance's.
        assert_eq!(i.exit(), Status::Ok);
        assert_eq!(i.time(), 0.0);
        assert_eq!(
            i.run(n),
            fresh,
            "{}: run after fmi2Reset from {from:?}",
            kit.id()
        );
    }
    // Debug logging on at instantiation, switched off, comes back on with fmi2Reset.
    let i = kit.instantiate_logging(true);
    assert_eq!(i.set_debug_logging(false, &[]), Status::Ok);
    assert_eq!(i.reset(), Status::Ok);
    i.clear_log();
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    assert!(
        !i.records().is_empty(),
        "{}: debug logging not back on after fmi2Reset",
        kit.id()
    );
    // The changes must make a difference, or the check proves little.
    if !changes.is_empty() {
        let i = kit.instantiate();
        for (name, x) in changes {
            assert_eq!(set_one(&i, kit.var(name), *x), Status::Ok);
        }
        i.init();
        assert_ne!(
            i.run(n),
            fresh,
            "{}: the changed parameters do not change the run",
            kit.id()
        );
    }
}
