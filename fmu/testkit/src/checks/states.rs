//! Driving an instance into a state of the calling-sequence table, and finding the state it is in.

#[allow(unused_imports)]
use super::*;

/// Drives a fresh instance into `state`, or `None` if the FMU cannot reach it through its
/// public API:
/// - `StepFailed`: no step of these FMUs returns `fmi2Discard`; the state is reached by
///   restoring a *forged* serialized state (a Step Complete state with `"state":"StepFailed"`,
///   re-framed with a valid checksum), which the FMU accepts as one it could have saved;
/// - `Fatal`: only through a panic, which only [`Kit::to_fatal`] can provoke (none of the three
///   FMUs has a reachable panic).
pub fn drive_to<'k>(kit: &'k Kit, state: State) -> Option<Instance<'k>> {
    let i = kit.instantiate();
    let ok = |s: Status, what: &str| {
        assert_eq!(
            s,
            Status::Ok,
            "{}: {what} while driving to {state:?}",
            kit.id()
        );
    };
    match state {
        State::Instantiated => {}
        State::InitializationMode => {
            ok(i.setup(0.0, None), "fmi2SetupExperiment");
            ok(i.enter(), "fmi2EnterInitializationMode");
        }
        State::StepComplete => i.init(),
        State::StepFailed => {
            i.init();
            let b = i.state_bytes();
            let forged = blob::forge(&b, "\"state\":\"StepComplete\"", "\"state\":\"StepFailed\"");
            i.restore_bytes(&forged);
        }
        State::Terminated => {
            i.init();
            ok(i.terminate(), "fmi2Terminate");
        }
        State::Error => {
            i.init();
            let s = i.step(0.0, -1.0);
            assert_eq!(s, Status::Error, "{}: a step of -1 s must fail", kit.id());
            i.clear_log();
        }
        State::Fatal => {
            let f = kit.to_fatal?;
            f(&i);
        }
    }
    i.clear_log();
    Some(i)
}

/// The state an instance is in, found from which functions are legal in it: a saved FMU state
/// (`fmi2GetFMUstate`, illegal only in `Fatal`) is restored before each probe, so that an
/// illegal probe (which moves the instance to `Error`) does not disturb the next one. The
/// instance is left in the state it was in. Clears the log.
pub fn state_of(inst: &Instance<'_>) -> State {
    inst.clear_log();
    let mut saved = std::ptr::null_mut();
    let st = inst.get_state_into(&mut saved);
    if st != Status::Ok {
        assert!(
            illegal(inst),
            "{}: fmi2GetFMUstate failed for another reason: {:?}",
            inst.kit.id(),
            inst.errors()
        );
        inst.clear_log();
        return State::Fatal;
    }
    let c = inst.c();
    let api = inst.api();
    let probes: [&dyn Fn() -> fmi2Status; 4] = [
        // SAFETY: nvr = 0 with valid (empty) arrays.
        &|| unsafe { (api.get_real)(c, std::ptr::null(), 0, std::ptr::null_mut()) },
        // SAFETY: nvr = 0.
        &|| unsafe { (api.set_real)(c, std::ptr::null(), 0, std::ptr::null()) },
        // SAFETY: a valid out pointer.
        &|| unsafe {
            let mut t = 0.0;
            (api.get_real_status)(c, fmi2LastSuccessfulTime, &mut t)
        },
        // SAFETY: a live instance.
        &|| unsafe { (api.terminate)(c) },
    ];
    let mut legal = [false; 4];
    for (k, p) in probes.iter().enumerate() {
        assert_eq!(
            inst.set_state(saved),
            Status::Ok,
            "{}: restore: {:?}",
            inst.kit.id(),
            inst.errors()
        );
        inst.clear_log();
        let _ = p();
        legal[k] = !illegal(inst);
    }
    assert_eq!(inst.set_state(saved), Status::Ok);
    assert_eq!(inst.free_state(&mut saved), Status::Ok);
    inst.clear_log();
    let signature = |s: State| {
        [
            Function::GetReal.allowed_in(s),
            Function::SetReal.allowed_in(s),
            Function::GetRealStatus.allowed_in(s),
            Function::Terminate.allowed_in(s),
        ]
    };
    let found: Vec<State> = State::ALL
        .into_iter()
        .filter(|&s| s != State::Fatal && signature(s) == legal)
        .collect();
    assert_eq!(
        found.len(),
        1,
        "{}: legal probes {legal:?} match states {found:?}",
        inst.kit.id()
    );
    found[0]
}
