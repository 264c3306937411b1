//! The generic FMI checks every FMU crate runs (through [`generic_tests!`](crate::generic_tests!)
//! or one by one). Each panics with a message naming the FMU, the function and what was
//! expected.

use std::ffi::c_char;
use std::sync::Mutex;

use aerial_arm_fmi2::ffi::*;
use aerial_arm_fmi2::{Function, State, Status};
use aerial_arm_modeldescription::{BaseType, Causality, Start, Variability, Variable};

use crate::kit::{Instance, Kit, cstr, from_c};
use crate::{blob, fmi2Error, fmi2OK, status};

/// Whether a logged error says "illegal call sequence".
fn illegal(inst: &Instance<'_>) -> bool {
    inst.errors()
        .iter()
        .any(|m| m.contains("illegal call sequence"))
}

/// A variable's start value as `f64` (0 when there is none).
pub fn start_f64(v: &Variable) -> f64 {
    match &v.start {
        Start::Real(s) => s.unwrap_or(0.0),
        Start::Integer(s) => f64::from(s.unwrap_or(0)),
        Start::Boolean(s) => f64::from(u8::from(s.unwrap_or(false))),
        Start::Enumeration { start, .. } => f64::from(start.unwrap_or(1)),
    }
}

// ---- states ------------------------------------------------------------------------------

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

/// What a call with valid arguments must return when it is legal, and the state after it
/// (`None`: the instance was freed).
fn expected(f: Function, s: State) -> (Status, Option<State>) {
    use Function as F;
    match f {
        F::FreeInstance => (Status::Ok, None),
        F::EnterInitializationMode => (Status::Ok, Some(State::InitializationMode)),
        F::ExitInitializationMode => (Status::Ok, Some(State::StepComplete)),
        F::Terminate => (Status::Ok, Some(State::Terminated)),
        F::Reset => (Status::Ok, Some(State::Instantiated)),
        F::DoStep => (Status::Ok, Some(State::StepComplete)),
        // The fixture state was saved in Step Complete.
        F::SetFMUstate => (Status::Ok, Some(State::StepComplete)),
        // Declared unsupported: refused with fmi2Error.
        F::GetDirectionalDerivative | F::SetRealInputDerivatives | F::GetRealOutputDerivatives => {
            (Status::Error, Some(State::Error))
        }
        // No asynchronous steps: nothing to report.
        F::GetStatus | F::GetIntegerStatus | F::GetStringStatus => (Status::Discard, Some(s)),
        _ => (Status::Ok, Some(s)),
    }
}

/// A variable of type `t` that may be set in state `s` (its start value is a valid value),
/// preferring inputs; `None` when there is none.
fn settable(kit: &Kit, t: BaseType, s: State) -> Option<&'static Variable> {
    let input = kit.vars(Causality::Input, t).into_iter().next();
    let parameter = kit
        .vars(Causality::Parameter, t)
        .into_iter()
        .find(|v| v.variability != Variability::Constant);
    match s {
        State::Instantiated | State::InitializationMode => input.or(parameter),
        _ => input,
    }
}

/// A saved state, its serialization and a helper instance that owns them.
struct Fixture<'k> {
    helper: Instance<'k>,
    state: fmi2FMUstate,
    bytes: Vec<u8>,
}

impl<'k> Fixture<'k> {
    fn new(kit: &'k Kit) -> Self {
        let helper = kit.initialized();
        let state = helper.get_state();
        let bytes = helper.serialize(state);
        Fixture {
            helper,
            state,
            bytes,
        }
    }

    fn fresh_state(&self) -> fmi2FMUstate {
        self.helper.get_state()
    }

    fn free(&self, mut s: fmi2FMUstate) {
        if !s.is_null() {
            assert_eq!(self.helper.free_state(&mut s), Status::Ok);
        }
    }
}

impl Drop for Fixture<'_> {
    fn drop(&mut self) {
        let s = std::mem::replace(&mut self.state, std::ptr::null_mut());
        self.free(s);
    }
}

/// Calls `f` on `inst` (in state `s`) with valid arguments.
fn call(inst: &Instance<'_>, f: Function, s: State, fx: &Fixture<'_>) -> Status {
    use Function as F;
    let kit = inst.kit;
    let api = inst.api();
    let c = inst.c();
    let one = |t: BaseType| {
        kit.declaration()
            .variables
            .iter()
            .find(|v| v.base_type() == t)
            .map(|v| v.value_reference)
    };
    let set_args = |t: BaseType| settable(kit, t, s).map(|v| (v.value_reference, start_f64(v)));
    let raw = match f {
        F::SetDebugLogging => {
            // SAFETY: no categories.
            unsafe { (api.set_debug_logging)(c, fmi2False, 0, std::ptr::null()) }
        }
        F::FreeInstance => {
            // SAFETY: a live instance; the caller forgets it afterwards.
            unsafe { (api.free_instance)(c) };
            fmi2OK
        }
        F::SetupExperiment => {
            // SAFETY: a live instance.
            unsafe { (api.setup_experiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) }
        }
        // SAFETY (this arm and the next three): a live instance.
        F::EnterInitializationMode => unsafe { (api.enter_initialization_mode)(c) },
        F::ExitInitializationMode => unsafe { (api.exit_initialization_mode)(c) },
        F::Terminate => unsafe { (api.terminate)(c) },
        F::Reset => unsafe { (api.reset)(c) },
        F::GetReal => {
            let vr: Vec<u32> = one(BaseType::Real).into_iter().collect();
            let mut v = vec![0.0; vr.len()];
            // SAFETY: arrays of `len` elements.
            unsafe { (api.get_real)(c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) }
        }
        F::GetInteger => {
            let vr: Vec<u32> = one(BaseType::Integer).into_iter().collect();
            let mut v = vec![0; vr.len()];
            // SAFETY: arrays of `len` elements.
            unsafe { (api.get_integer)(c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) }
        }
        F::GetBoolean => {
            let vr: Vec<u32> = one(BaseType::Boolean).into_iter().collect();
            let mut v = vec![0; vr.len()];
            // SAFETY: arrays of `len` elements.
            unsafe { (api.get_boolean)(c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) }
        }
        F::GetString => {
            // SAFETY: nvr = 0 (no String variables).
            unsafe { (api.get_string)(c, std::ptr::null(), 0, std::ptr::null_mut()) }
        }
        F::SetReal => {
            let (vr, x): (Vec<u32>, Vec<f64>) = set_args(BaseType::Real).into_iter().unzip();
            // SAFETY: arrays of `len` elements.
            unsafe { (api.set_real)(c, vr.as_ptr(), vr.len(), x.as_ptr()) }
        }
        F::SetInteger => {
            let (vr, x): (Vec<u32>, Vec<i32>) = set_args(BaseType::Integer)
                .map(|(r, x)| (r, x as i32))
                .into_iter()
                .unzip();
            // SAFETY: arrays of `len` elements.
            unsafe { (api.set_integer)(c, vr.as_ptr(), vr.len(), x.as_ptr()) }
        }
        F::SetBoolean => {
            let (vr, x): (Vec<u32>, Vec<i32>) = set_args(BaseType::Boolean)
                .map(|(r, x)| (r, x as i32))
                .into_iter()
                .unzip();
            // SAFETY: arrays of `len` elements.
            unsafe { (api.set_boolean)(c, vr.as_ptr(), vr.len(), x.as_ptr()) }
        }
        F::SetString => {
            // SAFETY: nvr = 0.
            unsafe { (api.set_string)(c, std::ptr::null(), 0, std::ptr::null()) }
        }
        F::GetFMUstate => {
            let mut st = std::ptr::null_mut();
            // SAFETY: a valid pointer to a NULL state.
            let r = unsafe { (api.get_fmu_state)(c, &mut st) };
            fx.free(st);
            r
        }
        // SAFETY: a state of this FMU.
        F::SetFMUstate => unsafe { (api.set_fmu_state)(c, fx.state) },
        F::FreeFMUstate => {
            let mut st = fx.fresh_state();
            // SAFETY: a state of this FMU.
            let r = unsafe { (api.free_fmu_state)(c, &mut st) };
            if r == fmi2OK {
                assert!(st.is_null(), "fmi2FreeFMUstate must set the state to NULL");
            }
            fx.free(st);
            r
        }
        F::SerializedFMUstateSize => {
            let mut n = 0usize;
            // SAFETY: a state of this FMU and a valid out pointer.
            let r = unsafe { (api.serialized_fmu_state_size)(c, fx.state, &mut n) };
            if r == fmi2OK {
                assert_eq!(n, fx.bytes.len());
            }
            r
        }
        F::SerializeFMUstate => {
            let mut b = vec![0u8; fx.bytes.len()];
            // SAFETY: `b` holds `len` bytes.
            let r = unsafe {
                (api.serialize_fmu_state)(c, fx.state, b.as_mut_ptr().cast::<c_char>(), b.len())
            };
            if r == fmi2OK {
                assert_eq!(b, fx.bytes);
            }
            r
        }
        F::DeSerializeFMUstate => {
            let mut st = std::ptr::null_mut();
            // SAFETY: `bytes` holds `len` bytes; a valid pointer to a NULL state.
            let r = unsafe {
                (api.deserialize_fmu_state)(c, fx.bytes.as_ptr().cast(), fx.bytes.len(), &mut st)
            };
            fx.free(st);
            r
        }
        F::GetDirectionalDerivative => {
            let (u, k, dk) = ([0u32], [0u32], [1.0]);
            let mut du = [0.0];
            // SAFETY: arrays of one element (the FMU refuses the call anyway).
            unsafe {
                (api.get_directional_derivative)(
                    c,
                    u.as_ptr(),
                    1,
                    k.as_ptr(),
                    1,
                    dk.as_ptr(),
                    du.as_mut_ptr(),
                )
            }
        }
        F::SetRealInputDerivatives => {
            let (vr, o, v) = ([0u32], [1], [0.0]);
            // SAFETY: arrays of one element.
            unsafe { (api.set_real_input_derivatives)(c, vr.as_ptr(), 1, o.as_ptr(), v.as_ptr()) }
        }
        F::GetRealOutputDerivatives => {
            let (vr, o) = ([0u32], [1]);
            let mut v = [0.0];
            // SAFETY: arrays of one element.
            unsafe {
                (api.get_real_output_derivatives)(c, vr.as_ptr(), 1, o.as_ptr(), v.as_mut_ptr())
            }
        }
        F::DoStep => {
            // SAFETY: a live instance.
            unsafe { (api.do_step)(c, 0.0, kit.step_size(), fmi2True) }
        }
        // SAFETY: a live instance.
        F::CancelStep => unsafe { (api.cancel_step)(c) },
        F::GetStatus => {
            let mut v = fmi2OK;
            // SAFETY: a valid out pointer.
            unsafe { (api.get_status)(c, fmi2DoStepStatus, &mut v) }
        }
        F::GetRealStatus => {
            let mut v = 0.0;
            // SAFETY: a valid out pointer.
            unsafe { (api.get_real_status)(c, fmi2LastSuccessfulTime, &mut v) }
        }
        F::GetIntegerStatus => {
            let mut v = 0;
            // SAFETY: a valid out pointer.
            unsafe { (api.get_integer_status)(c, fmi2DoStepStatus, &mut v) }
        }
        F::GetBooleanStatus => {
            let mut v = -1;
            // SAFETY: a valid out pointer.
            let r = unsafe { (api.get_boolean_status)(c, fmi2Terminated, &mut v) };
            if r == fmi2OK {
                assert_eq!(v, fmi2False, "these FMUs never ask to terminate");
            }
            r
        }
        F::GetStringStatus => {
            let mut v: fmi2String = std::ptr::null();
            // SAFETY: a valid out pointer.
            unsafe { (api.get_string_status)(c, fmi2PendingStatus, &mut v) }
        }
    };
    status(raw)
}

/// THE calling-sequence check: for every function of [`Function::ALL`] and every state of
/// [`State::ALL`] that the FMU can reach ([`drive_to`]), drives a fresh instance into the
/// state, calls the function with valid arguments and checks:
/// - allowed by [`Function::allowed_in`]: no "illegal call sequence", the status a valid call
///   returns (OK; fmi2Error for the functions declared unsupported; fmi2Discard for status
///   queries with nothing to report) and the state after it (e.g. `fmi2Reset` ->
///   Instantiated), found with [`state_of`];
/// - not allowed: fmi2Error, a logged message with "illegal call sequence" and the function's
///   name, and the instance in its Error state (Fatal stays Fatal);
/// - afterwards the instance is freed (`fmi2FreeInstance` is legal in every state).
///
/// Returns the states that could not be reached (reported by the caller).
pub fn calling_sequence_table(kit: &Kit) -> Vec<State> {
    let fx = Fixture::new(kit);
    let mut unreachable = Vec::new();
    for state in State::ALL {
        if drive_to(kit, state).is_none() {
            unreachable.push(state);
            continue;
        }
        let reached = drive_to(kit, state).expect("reachable");
        assert_eq!(
            state_of(&reached),
            state,
            "{}: drive_to({state:?})",
            kit.id()
        );
        drop(reached);
        for f in Function::ALL {
            let inst = drive_to(kit, state).expect("reachable");
            let got = call(&inst, f, state, &fx);
            let ctx = format!("{}: {} in {state:?}", kit.id(), f.name());
            if f == Function::FreeInstance {
                assert!(f.allowed_in(state), "{ctx}: freeing must always be legal");
                inst.forget();
                continue;
            }
            let errors = inst.errors();
            if f.allowed_in(state) {
                assert!(!illegal(&inst), "{ctx}: allowed but rejected: {errors:?}");
                let (want, after) = expected(f, state);
                assert_eq!(got, want, "{ctx}: status; log {errors:?}");
                if want == Status::Error {
                    assert!(!errors.is_empty(), "{ctx}: fmi2Error without a message");
                }
                let after = after.expect("not freed");
                assert_eq!(state_of(&inst), after, "{ctx}: state after the call");
            } else {
                assert_eq!(got, Status::Error, "{ctx}: not allowed must be fmi2Error");
                assert!(
                    errors
                        .iter()
                        .any(|m| m.contains("illegal call sequence") && m.contains(f.name())),
                    "{ctx}: no \"illegal call sequence\" message naming the function: {errors:?}"
                );
                let after = if state == State::Fatal {
                    State::Fatal
                } else {
                    State::Error
                };
                assert_eq!(state_of(&inst), after, "{ctx}: state after an illegal call");
            }
            inst.free();
        }
    }
    unreachable
}

// ---- arguments ---------------------------------------------------------------------------

/// `fmi2GetTypesPlatform` is "default", `fmi2GetVersion` "2.0".
pub fn types_platform_and_version(kit: &Kit) {
    // SAFETY: both return static strings.
    let (p, v) = unsafe { ((kit.api.get_types_platform)(), (kit.api.get_version)()) };
    // SAFETY: static NUL-terminated strings.
    unsafe {
        assert_eq!(from_c(p).as_deref(), Some("default"));
        assert_eq!(from_c(v).as_deref(), Some("2.0"));
    }
}

/// Every function that takes an instance returns fmi2Error for a NULL instance (and
/// `fmi2FreeInstance(NULL)` does nothing), without crashing.
pub fn null_instance(kit: &Kit) {
    let a = &kit.api;
    let n = std::ptr::null_mut();
    let vr = [0u32];
    let mut r = [0.0];
    let mut i = [0];
    let mut s: [fmi2String; 1] = [std::ptr::null()];
    let mut st: fmi2FMUstate = std::ptr::null_mut();
    let mut size = 0usize;
    let mut bytes = [0 as c_char; 8];
    let mut fs = fmi2OK;
    // SAFETY: every call gets a NULL instance and otherwise valid arguments.
    let results = unsafe {
        (a.free_instance)(n);
        [
            (
                "fmi2SetDebugLogging",
                (a.set_debug_logging)(n, 1, 0, std::ptr::null()),
            ),
            (
                "fmi2SetupExperiment",
                (a.setup_experiment)(n, 0, 0.0, 0.0, 0, 0.0),
            ),
            (
                "fmi2EnterInitializationMode",
                (a.enter_initialization_mode)(n),
            ),
            (
                "fmi2ExitInitializationMode",
                (a.exit_initialization_mode)(n),
            ),
            ("fmi2Terminate", (a.terminate)(n)),
            ("fmi2Reset", (a.reset)(n)),
            (
                "fmi2GetReal",
                (a.get_real)(n, vr.as_ptr(), 1, r.as_mut_ptr()),
            ),
            (
                "fmi2GetInteger",
                (a.get_integer)(n, vr.as_ptr(), 1, i.as_mut_ptr()),
            ),
            (
                "fmi2GetBoolean",
                (a.get_boolean)(n, vr.as_ptr(), 1, i.as_mut_ptr()),
            ),
            (
                "fmi2GetString",
                (a.get_string)(n, vr.as_ptr(), 1, s.as_mut_ptr()),
            ),
            ("fmi2SetReal", (a.set_real)(n, vr.as_ptr(), 1, r.as_ptr())),
            (
                "fmi2SetInteger",
                (a.set_integer)(n, vr.as_ptr(), 1, i.as_ptr()),
            ),
            (
                "fmi2SetBoolean",
                (a.set_boolean)(n, vr.as_ptr(), 1, i.as_ptr()),
            ),
            (
                "fmi2SetString",
                (a.set_string)(n, vr.as_ptr(), 1, s.as_ptr()),
            ),
            ("fmi2GetFMUstate", (a.get_fmu_state)(n, &mut st)),
            ("fmi2SetFMUstate", (a.set_fmu_state)(n, st)),
            ("fmi2FreeFMUstate", (a.free_fmu_state)(n, &mut st)),
            (
                "fmi2SerializedFMUstateSize",
                (a.serialized_fmu_state_size)(n, st, &mut size),
            ),
            (
                "fmi2SerializeFMUstate",
                (a.serialize_fmu_state)(n, st, bytes.as_mut_ptr(), 8),
            ),
            (
                "fmi2DeSerializeFMUstate",
                (a.deserialize_fmu_state)(n, bytes.as_ptr(), 8, &mut st),
            ),
            (
                "fmi2GetDirectionalDerivative",
                (a.get_directional_derivative)(
                    n,
                    vr.as_ptr(),
                    1,
                    vr.as_ptr(),
                    1,
                    r.as_ptr(),
                    r.as_mut_ptr(),
                ),
            ),
            (
                "fmi2SetRealInputDerivatives",
                (a.set_real_input_derivatives)(n, vr.as_ptr(), 1, i.as_ptr(), r.as_ptr()),
            ),
            (
                "fmi2GetRealOutputDerivatives",
                (a.get_real_output_derivatives)(n, vr.as_ptr(), 1, i.as_ptr(), r.as_mut_ptr()),
            ),
            ("fmi2DoStep", (a.do_step)(n, 0.0, 0.004, 1)),
            ("fmi2CancelStep", (a.cancel_step)(n)),
            (
                "fmi2GetStatus",
                (a.get_status)(n, fmi2DoStepStatus, &mut fs),
            ),
            (
                "fmi2GetRealStatus",
                (a.get_real_status)(n, fmi2LastSuccessfulTime, r.as_mut_ptr()),
            ),
            (
                "fmi2GetIntegerStatus",
                (a.get_integer_status)(n, fmi2DoStepStatus, i.as_mut_ptr()),
            ),
            (
                "fmi2GetBooleanStatus",
                (a.get_boolean_status)(n, fmi2Terminated, i.as_mut_ptr()),
            ),
            (
                "fmi2GetStringStatus",
                (a.get_string_status)(n, fmi2PendingStatus, s.as_mut_ptr()),
            ),
        ]
    };
    assert_eq!(
        results.len(),
        Function::ALL.len() - 1,
        "every function but fmi2FreeInstance"
    );
    for (name, r) in results {
        assert_eq!(status(r), Status::Error, "{}: {name}(NULL, ...)", kit.id());
    }
    assert!(st.is_null(), "no state was created for a NULL instance");
}

/// NULL arrays with `nvr > 0` are fmi2Error with a message; with `nvr = 0` NULL is fine.
/// Also the other NULL pointer arguments (state pointer, size, status value).
pub fn null_arrays(kit: &Kit) {
    let fresh = || {
        let i = kit.instantiate();
        assert_eq!(i.setup(0.0, None), Status::Ok);
        assert_eq!(i.enter(), Status::Ok);
        i
    };
    let null_r: *const f64 = std::ptr::null();
    let null_i: *const i32 = std::ptr::null();
    let null_vr: *const u32 = std::ptr::null();
    let vr = [0u32];
    let vp = vr.as_ptr();
    type Case<'a> = (
        &'a str,
        &'a str,
        Box<dyn Fn(&Instance<'_>) -> fmi2Status + 'a>,
    );
    let a = &kit.api;
    let r1 = || [0.0f64];
    let i1 = || [0i32];
    // SAFETY (all cases): the NULL pointers are the point; the others are valid.
    let cases: Vec<Case<'_>> = vec![
        (
            "fmi2GetReal vr",
            "vr[] is NULL",
            Box::new(|i| unsafe { (a.get_real)(i.c(), null_vr, 1, r1().as_mut_ptr()) }),
        ),
        (
            "fmi2GetReal value",
            "value[] is NULL",
            Box::new(|i| unsafe { (a.get_real)(i.c(), vp, 1, std::ptr::null_mut()) }),
        ),
        (
            "fmi2GetInteger vr",
            "vr[] is NULL",
            Box::new(|i| unsafe { (a.get_integer)(i.c(), null_vr, 1, i1().as_mut_ptr()) }),
        ),
        (
            "fmi2GetInteger value",
            "value[] is NULL",
            Box::new(|i| unsafe { (a.get_integer)(i.c(), vp, 1, std::ptr::null_mut()) }),
        ),
        (
            "fmi2GetBoolean vr",
            "vr[] is NULL",
            Box::new(|i| unsafe { (a.get_boolean)(i.c(), null_vr, 1, i1().as_mut_ptr()) }),
        ),
        (
            "fmi2GetBoolean value",
            "value[] is NULL",
            Box::new(|i| unsafe { (a.get_boolean)(i.c(), vp, 1, std::ptr::null_mut()) }),
        ),
        (
            "fmi2GetString vr",
            "vr[] is NULL",
            Box::new(|i| unsafe {
                (a.get_string)(i.c(), null_vr, 1, [std::ptr::null()].as_mut_ptr())
            }),
        ),
        (
            "fmi2GetString value",
            "value[] is NULL",
            Box::new(|i| unsafe { (a.get_string)(i.c(), vp, 1, std::ptr::null_mut()) }),
        ),
        (
            "fmi2SetReal vr",
            "vr[] is NULL",
            Box::new(|i| unsafe { (a.set_real)(i.c(), null_vr, 1, r1().as_ptr()) }),
        ),
        (
            "fmi2SetReal value",
            "value[] is NULL",
            Box::new(|i| unsafe { (a.set_real)(i.c(), vp, 1, null_r) }),
        ),
        (
            "fmi2SetInteger vr",
            "vr[] is NULL",
            Box::new(|i| unsafe { (a.set_integer)(i.c(), null_vr, 1, i1().as_ptr()) }),
        ),
        (
            "fmi2SetInteger value",
            "value[] is NULL",
            Box::new(|i| unsafe { (a.set_integer)(i.c(), vp, 1, null_i) }),
        ),
        (
            "fmi2SetBoolean vr",
            "vr[] is NULL",
            Box::new(|i| unsafe { (a.set_boolean)(i.c(), null_vr, 1, i1().as_ptr()) }),
        ),
        (
            "fmi2SetBoolean value",
            "value[] is NULL",
            Box::new(|i| unsafe { (a.set_boolean)(i.c(), vp, 1, null_i) }),
        ),
        (
            "fmi2SetString value",
            "value[] is NULL",
            Box::new(|i| unsafe { (a.set_string)(i.c(), vp, 1, std::ptr::null()) }),
        ),
        (
            "fmi2SetDebugLogging",
            "categories[] is NULL",
            Box::new(|i| unsafe { (a.set_debug_logging)(i.c(), 1, 2, std::ptr::null()) }),
        ),
        (
            "fmi2SetDebugLogging NULL name",
            "NULL",
            Box::new(|i| unsafe {
                (a.set_debug_logging)(i.c(), 1, 1, [std::ptr::null()].as_ptr())
            }),
        ),
        (
            "fmi2GetFMUstate",
            "FMUstate pointer is NULL",
            Box::new(|i| unsafe { (a.get_fmu_state)(i.c(), std::ptr::null_mut()) }),
        ),
        (
            "fmi2SetFMUstate",
            "FMUstate is NULL",
            Box::new(|i| unsafe { (a.set_fmu_state)(i.c(), std::ptr::null_mut()) }),
        ),
        (
            "fmi2SerializedFMUstateSize",
            "size is NULL",
            Box::new(|i| unsafe {
                let mut s = i.get_state();
                let r = (a.serialized_fmu_state_size)(i.c(), s, std::ptr::null_mut());
                let _ = (a.free_fmu_state)(i.c(), &mut s);
                r
            }),
        ),
        (
            "fmi2SerializedFMUstateSize state",
            "FMUstate is NULL",
            Box::new(|i| unsafe {
                let mut size = 0;
                (a.serialized_fmu_state_size)(i.c(), std::ptr::null_mut(), &mut size)
            }),
        ),
        (
            "fmi2SerializeFMUstate",
            "FMUstate is NULL",
            Box::new(|i| unsafe {
                let mut b = [0 as c_char; 4];
                (a.serialize_fmu_state)(i.c(), std::ptr::null_mut(), b.as_mut_ptr(), 4)
            }),
        ),
        (
            "fmi2SerializeFMUstate bytes",
            "serializedState[] is NULL",
            Box::new(|i| unsafe {
                let mut s = i.get_state();
                let mut size = 0;
                assert_eq!((a.serialized_fmu_state_size)(i.c(), s, &mut size), fmi2OK);
                let r = (a.serialize_fmu_state)(i.c(), s, std::ptr::null_mut(), size);
                let _ = (a.free_fmu_state)(i.c(), &mut s);
                r
            }),
        ),
        (
            "fmi2DeSerializeFMUstate bytes",
            "serializedState[] is NULL",
            Box::new(|i| unsafe {
                let mut s = std::ptr::null_mut();
                (a.deserialize_fmu_state)(i.c(), std::ptr::null(), 100, &mut s)
            }),
        ),
        (
            "fmi2DeSerializeFMUstate state",
            "FMUstate pointer is NULL",
            Box::new(|i| unsafe {
                let b = i.state_bytes();
                (a.deserialize_fmu_state)(i.c(), b.as_ptr().cast(), b.len(), std::ptr::null_mut())
            }),
        ),
    ];
    for (what, needle, f) in &cases {
        let i = fresh();
        let s = status(f(&i));
        let errors = i.errors();
        assert_eq!(
            s,
            Status::Error,
            "{}: {what} with NULL: {errors:?}",
            kit.id()
        );
        assert!(
            errors.iter().any(|m| m.contains(needle)),
            "{}: {what}: no message with `{needle}`: {errors:?}",
            kit.id()
        );
    }
    // Status queries with a NULL value pointer (in Step Complete).
    for (what, f) in [
        // SAFETY: the NULL value pointer is the point.
        (
            "fmi2GetRealStatus",
            Box::new(|i: &Instance<'_>| unsafe {
                (a.get_real_status)(i.c(), fmi2LastSuccessfulTime, std::ptr::null_mut())
            }) as Box<dyn Fn(&Instance<'_>) -> fmi2Status>,
        ),
        // SAFETY: as above.
        (
            "fmi2GetBooleanStatus",
            Box::new(|i: &Instance<'_>| unsafe {
                (a.get_boolean_status)(i.c(), fmi2Terminated, std::ptr::null_mut())
            }),
        ),
    ] {
        let i = kit.initialized();
        let s = status(f(&i));
        assert_eq!(s, Status::Error, "{}: {what} with a NULL value", kit.id());
        assert!(
            i.errors().iter().any(|m| m.contains("value is NULL")),
            "{}: {what}: {:?}",
            kit.id(),
            i.errors()
        );
    }
    // nvr = 0: NULL arrays are fine, and nothing is logged.
    let i = fresh();
    // SAFETY: nvr = 0, nothing is read or written.
    let zero = unsafe {
        [
            (a.get_real)(i.c(), null_vr, 0, std::ptr::null_mut()),
            (a.get_integer)(i.c(), null_vr, 0, std::ptr::null_mut()),
            (a.get_boolean)(i.c(), null_vr, 0, std::ptr::null_mut()),
            (a.get_string)(i.c(), null_vr, 0, std::ptr::null_mut()),
            (a.set_real)(i.c(), null_vr, 0, null_r),
            (a.set_integer)(i.c(), null_vr, 0, null_i),
            (a.set_boolean)(i.c(), null_vr, 0, null_i),
            (a.set_string)(i.c(), null_vr, 0, std::ptr::null()),
            (a.set_debug_logging)(i.c(), 0, 0, std::ptr::null()),
        ]
    };
    assert_eq!(
        zero,
        [fmi2OK; 9],
        "{}: nvr = 0 with NULL arrays: {:?}",
        kit.id(),
        i.errors()
    );
    assert!(i.errors().is_empty());
    // fmi2FreeFMUstate with a NULL pointer or a pointer to NULL does nothing.
    let mut null_state: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(i.free_state(&mut null_state), Status::Ok);
    // SAFETY: a NULL pointer to a state.
    let r = unsafe { (a.free_fmu_state)(i.c(), std::ptr::null_mut()) };
    assert_eq!(status(r), Status::Ok);
}

/// `fmi2Instantiate` checks its arguments and returns NULL with the reason logged; it copies
/// the instance name; a NULL logger never crashes it.
pub fn instantiate_arguments(kit: &Kit) {
    // The right arguments, with the accepted resource locations.
    for res in [
        None,
        Some("file:///tmp/aerial-arm/resources"),
        Some("file:/tmp/resources/"),
        Some("file://localhost/tmp/resources"),
        Some("http://example.com/resources/"),
    ] {
        let mut a = kit.args();
        a.resources = res.map(cstr);
        let (c, log) = kit.try_instantiate(&a);
        assert!(
            !c.is_null(),
            "{}: resources {res:?} rejected: {:?}",
            kit.id(),
            log.records()
        );
        // SAFETY: a live instance, freed once.
        unsafe { (kit.api.free_instance)(c) };
    }
    type Change = fn(&mut crate::kit::Args);
    let bad: [(&str, Change, &[&str]); 12] = [
        (
            "wrong GUID",
            |a| a.guid = Some(cstr("{00000000-0000-0000-0000-000000000000}")),
            &[
                "GUID",
                "{00000000-0000-0000-0000-000000000000}",
                "does not match",
            ],
        ),
        ("empty GUID", |a| a.guid = Some(cstr("")), &["GUID"]),
        ("NULL GUID", |a| a.guid = None, &["fmuGUID"]),
        (
            "Model Exchange",
            |a| a.fmu_type = fmi2ModelExchange,
            &["fmuType = 0", "Co-Simulation"],
        ),
        ("fmuType 7", |a| a.fmu_type = 7, &["fmuType = 7"]),
        ("NULL name", |a| a.name = None, &["instanceName"]),
        ("empty name", |a| a.name = Some(cstr("")), &["instanceName"]),
        (
            "plain path",
            |a| a.resources = Some(cstr("/tmp/resources")),
            &["not a URI", "/tmp/resources"],
        ),
        (
            "relative path",
            |a| a.resources = Some(cstr("resources")),
            &["not a URI"],
        ),
        (
            "relative file URI",
            |a| a.resources = Some(cstr("file:resources")),
            &["not an absolute file URI"],
        ),
        (
            "bad scheme",
            |a| a.resources = Some(cstr("1x:/tmp")),
            &["invalid URI scheme"],
        ),
        (
            "empty scheme",
            |a| a.resources = Some(cstr(":/tmp")),
            &["invalid URI scheme"],
        ),
    ];
    for (what, change, needles) in bad {
        let mut a = kit.args();
        change(&mut a);
        let (c, log) = kit.try_instantiate(&a);
        assert!(c.is_null(), "{}: {what} accepted", kit.id());
        let rs = log.records();
        assert!(
            rs.iter().any(|r| r.status == fmi2Error
                && r.category.as_deref() == Some("logStatusError")
                && r.format.as_deref() == Some("%s")
                && r.environment == log.environment() as usize
                && needles.iter().all(|n| r.text().contains(n))),
            "{}: {what}: no logged reason with {needles:?}: {rs:?}",
            kit.id()
        );
        // Without a logger: still NULL, no crash.
        a.logger = false;
        let (c, _) = kit.try_instantiate(&a);
        assert!(
            c.is_null(),
            "{}: {what} accepted without a logger",
            kit.id()
        );
    }
    // NULL callback functions: NULL, no crash.
    let mut a = kit.args();
    a.null_functions = true;
    assert!(kit.try_instantiate(&a).0.is_null());
    // The instance name is copied: overwrite the caller's buffer after instantiation.
    let mut name = b"original-name\0".to_vec();
    let guid = cstr(kit.guid());
    let book = Box::<crate::Logbook>::default();
    let cb = crate::log::callbacks(true, book.environment());
    // SAFETY: valid NUL-terminated strings and callbacks.
    let c = unsafe {
        (kit.api.instantiate)(
            name.as_ptr().cast(),
            fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            fmi2False,
            fmi2False,
        )
    };
    assert!(!c.is_null());
    name.iter_mut().take(8).for_each(|b| *b = b'X');
    drop(guid);
    // SAFETY: a live instance; a step in Instantiated is illegal and logs an error.
    let s = unsafe { (kit.api.do_step)(c, 0.0, 0.004, 1) };
    assert_eq!(status(s), Status::Error);
    let rs = book.records();
    assert!(
        !rs.is_empty()
            && rs
                .iter()
                .all(|r| r.instance.as_deref() == Some("original-name")),
        "{}: instance name not copied: {rs:?}",
        kit.id()
    );
    // SAFETY: a live instance, freed once, before its logbook.
    unsafe { (kit.api.free_instance)(c) };
    drop(book);
}

/// The logger gets the importer's environment, the instance name, the status and category, and
/// a "%s" format with the message as its argument (a `%` in the message is never
/// interpreted); errors are logged with logging off, other messages only when on; a NULL
/// logger never crashes.
pub fn logger_contract(kit: &Kit) {
    // Logging off: mode changes log nothing, errors are logged.
    let i = kit.instantiate_logging(false);
    i.init();
    assert!(
        i.records().is_empty(),
        "{}: logged with logging off: {:?}",
        kit.id(),
        i.records()
    );
    let s = i.set_debug_logging(true, &["%s%d%n%%"]);
    let rs = i.records();
    assert_eq!(s, Status::Error);
    let r = rs.last().expect("an error record");
    assert_eq!(r.instance.as_deref(), Some("instance"));
    assert_eq!(r.status(), Status::Error);
    assert_eq!(r.category.as_deref(), Some("logStatusError"));
    assert!(
        r.text().contains("unknown log category `%s%d%n%%`")
            && r.text().contains("fmi2SetDebugLogging"),
        "{}: the message must name the function and carry `%` verbatim: {r:?}",
        kit.id()
    );
    // Logging on: events (status OK, logEvents) and warnings (logStatusWarning).
    let i = kit.instantiate_logging(true);
    // SAFETY: a live instance; tolerance defined and negative: a warning.
    let w =
        status(unsafe { (kit.api.setup_experiment)(i.c(), fmi2True, -1.0, 0.0, fmi2False, 0.0) });
    assert_eq!(
        w,
        Status::Warning,
        "{}: an invalid tolerance is a warning",
        kit.id()
    );
    assert_eq!(i.enter(), Status::Ok);
    let rs = i.records();
    assert!(
        rs.iter().any(|r| r.status() == Status::Warning
            && r.category.as_deref() == Some("logStatusWarning")
            && r.text().contains("tolerance = -1")),
        "{}: no warning record: {rs:?}",
        kit.id()
    );
    assert!(
        rs.iter().any(|r| r.status() == Status::Ok
            && r.category.as_deref() == Some("logEvents")
            && r.text().contains("Initialization Mode")),
        "{}: no event record: {rs:?}",
        kit.id()
    );
    assert!(
        rs.iter()
            .any(|r| r.text().contains("instantiated `instance`"))
    );
    // The same warning with logging off: the status, no record.
    let i = kit.instantiate_logging(false);
    // SAFETY: as above.
    let w =
        status(unsafe { (kit.api.setup_experiment)(i.c(), fmi2True, -1.0, 0.0, fmi2False, 0.0) });
    assert_eq!(w, Status::Warning);
    assert!(i.records().is_empty());
    // Two instances: each logs to its own environment (checked by `records`).
    let (a, b) = (kit.instantiate_logging(true), kit.instantiate_logging(true));
    a.init();
    b.init();
    assert!(!a.records().is_empty() && !b.records().is_empty());
    // A NULL logger: a whole run with errors, events, warnings and illegal calls.
    let mut args = kit.args();
    args.logger = false;
    args.logging_on = true;
    let i = kit.instantiate_with(&args);
    // SAFETY: as above.
    let w =
        status(unsafe { (kit.api.setup_experiment)(i.c(), fmi2True, -1.0, 0.0, fmi2False, 0.0) });
    assert_eq!(w, Status::Warning);
    assert_eq!((i.enter(), i.exit()), (Status::Ok, Status::Ok));
    assert_eq!(i.step(0.0, kit.step_size()), Status::Ok);
    assert_eq!(i.step(5.0, kit.step_size()), Status::Error);
    assert_eq!(i.enter(), Status::Error);
    assert_eq!(i.reset(), Status::Ok);
    assert!(i.log().records().is_empty());
}

/// `fmi2SetDebugLogging`: on/off for all categories, single categories (`logCalls`,
/// `logEvents`, `logAll`), an unknown category is fmi2Error naming it; the setting survives
/// across calls.
pub fn debug_logging(kit: &Kit) {
    let cats = |i: &Instance<'_>| -> Vec<String> {
        let c = i.records().into_iter().filter_map(|r| r.category).collect();
        i.clear_log();
        c
    };
    let i = kit.instantiate_logging(false);
    assert_eq!(i.setup(0.0, None), Status::Ok);
    assert!(cats(&i).is_empty());
    // All on.
    assert_eq!(i.set_debug_logging(true, &[]), Status::Ok);
    assert_eq!(i.enter(), Status::Ok);
    let c = cats(&i);
    assert!(c.iter().any(|c| c == "logEvents"), "{}: {c:?}", kit.id());
    assert!(c.iter().any(|c| c == "logCalls"), "{}: {c:?}", kit.id());
    // All off (the call itself is still logged under logCalls, before it takes effect).
    assert_eq!(i.set_debug_logging(false, &[]), Status::Ok);
    assert_eq!(cats(&i), ["logCalls"]);
    assert_eq!(i.exit(), Status::Ok);
    assert!(cats(&i).is_empty());
    // Only logCalls: the calls by name, no events.
    assert_eq!(i.set_debug_logging(true, &["logCalls"]), Status::Ok);
    cats(&i);
    assert_eq!(i.step(0.0, kit.step_size()), Status::Ok);
    let rs = i.records();
    assert!(
        rs.iter().all(|r| r.category.as_deref() == Some("logCalls"))
            && rs.iter().any(|r| r.text() == "fmi2DoStep"),
        "{}: {rs:?}",
        kit.id()
    );
    i.clear_log();
    // Only logEvents (logCalls switched off by name).
    assert_eq!(i.set_debug_logging(false, &["logCalls"]), Status::Ok);
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::Ok);
    cats(&i);
    assert_eq!(i.terminate(), Status::Ok);
    assert_eq!(cats(&i), ["logEvents"]);
    // logAll switches everything on.
    let i = kit.instantiate_logging(false);
    assert_eq!(i.set_debug_logging(true, &["logAll"]), Status::Ok);
    i.init();
    let c = cats(&i);
    assert!(c.iter().any(|c| c == "logEvents") && c.iter().any(|c| c == "logCalls"));
    // Unknown category: fmi2Error naming it, the instance in its Error state.
    let i = kit.initialized();
    let s = i.set_debug_logging(true, &["logEvents", "noSuchCategory"]);
    i.assert_error(s, &["unknown log category `noSuchCategory`"]);
    assert_eq!(i.step(0.0, kit.step_size()), Status::Error);
    assert!(
        illegal(&i),
        "{}: after fmi2Error the instance must be in its Error state",
        kit.id()
    );
    // Every declared category is accepted.
    let i = kit.instantiate();
    for c in &kit.declaration().log_categories {
        assert_eq!(
            i.set_debug_logging(true, &[&c.name]),
            Status::Ok,
            "{}: {}",
            kit.id(),
            c.name
        );
    }
}

/// FMI 2.0.4 §2.1.5: "If loggingOn = fmi2False, debug logging is disabled for the log
/// categories specified in categories": switching one category off (here `logCalls`) must
/// leave the others (here `logEvents`) on.
pub fn debug_logging_category_off(kit: &Kit) {
    let i = kit.instantiate_logging(true);
    assert_eq!(i.set_debug_logging(false, &["logCalls"]), Status::Ok);
    i.clear_log();
    assert_eq!(i.setup(0.0, None), Status::Ok);
    assert_eq!(i.enter(), Status::Ok);
    let rs = i.records();
    assert!(
        rs.iter().all(|r| r.category.as_deref() != Some("logCalls")),
        "{}: logCalls still logged: {rs:?}",
        kit.id()
    );
    assert!(
        rs.iter()
            .any(|r| r.category.as_deref() == Some("logEvents")),
        "{}: fmi2SetDebugLogging(false, [\"logCalls\"]) also switched logEvents off: no event \
         logged by fmi2EnterInitializationMode ({rs:?})",
        kit.id()
    );
}

/// Brings `i` back to Instantiated and clears the log.
fn back(i: &Instance<'_>) {
    assert_eq!(i.reset(), Status::Ok, "fmi2Reset: {:?}", i.errors());
    i.clear_log();
}

fn set_one(i: &Instance<'_>, v: &Variable, x: f64) -> Status {
    match v.base_type() {
        BaseType::Real => i.set_real(&v.name, x),
        BaseType::Integer => i.set_integer(&v.name, x as i32),
        BaseType::Boolean => i.set_boolean(&v.name, x != 0.0),
    }
}

/// Input validation: unknown value references; setting an output, a fixed parameter after
/// initialisation (or a constant: none is declared); non-finite and out-of-range values;
/// every rejection is fmi2Error with a message naming the variable or value, and a rejected
/// call changes nothing.
pub fn input_validation(kit: &Kit) {
    let d = kit.declaration();
    let i = kit.instantiate();
    let api = &kit.api;
    // Unknown value references, per base type, in Initialization Mode.
    for t in [BaseType::Real, BaseType::Integer, BaseType::Boolean] {
        let n = d.count(t) as u32;
        for bad in [n, n + 1000, u32::MAX] {
            let vr = [bad];
            let (mut r, mut k) = ([0.0], [0]);
            for set in [false, true] {
                assert_eq!(i.setup(0.0, None), Status::Ok);
                assert_eq!(i.enter(), Status::Ok);
                // SAFETY: one-element arrays.
                let s = status(unsafe {
                    match (t, set) {
                        (BaseType::Real, false) => {
                            (api.get_real)(i.c(), vr.as_ptr(), 1, r.as_mut_ptr())
                        }
                        (BaseType::Real, true) => (api.set_real)(i.c(), vr.as_ptr(), 1, r.as_ptr()),
                        (BaseType::Integer, false) => {
                            (api.get_integer)(i.c(), vr.as_ptr(), 1, k.as_mut_ptr())
                        }
                        (BaseType::Integer, true) => {
                            (api.set_integer)(i.c(), vr.as_ptr(), 1, k.as_ptr())
                        }
                        (BaseType::Boolean, false) => {
                            (api.get_boolean)(i.c(), vr.as_ptr(), 1, k.as_mut_ptr())
                        }
                        (BaseType::Boolean, true) => {
                            (api.set_boolean)(i.c(), vr.as_ptr(), 1, k.as_ptr())
                        }
                    }
                });
                i.assert_error(
                    s,
                    &[&format!("unknown value reference {bad} for type {t:?}")],
                );
                back(&i);
            }
        }
    }
    // String: no variables at all.
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    let mut sv: [fmi2String; 1] = [std::ptr::null()];
    // SAFETY: one-element arrays.
    let s = status(unsafe { (api.get_string)(i.c(), [0].as_ptr(), 1, sv.as_mut_ptr()) });
    i.assert_error(s, &["unknown value reference 0 for type String"]);
    back(&i);
    let strs = [c"x".as_ptr()];
    // SAFETY: one-element arrays.
    let s = status(unsafe { (api.set_string)(i.c(), [0].as_ptr(), 1, strs.as_ptr()) });
    i.assert_error(s, &["unknown value reference 0 for type String"]);
    back(&i);
    // Outputs cannot be set, in any state where setting is legal.
    for v in d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Output)
    {
        for init in [false, true] {
            if init {
                i.init();
            }
            let s = set_one(&i, v, 0.0);
            i.assert_error(
                s,
                &[&format!("`{}` is an output and cannot be set", v.name)],
            );
            back(&i);
        }
    }
    // Constants: none is declared (the check exists in the FMI layer but cannot be reached).
    assert!(
        d.variables
            .iter()
            .all(|v| v.variability != Variability::Constant),
        "{}: a constant is declared: add a test that setting it is rejected",
        kit.id()
    );
    // Fixed parameters: settable before fmi2ExitInitializationMode (Instantiated and
    // Initialization Mode), rejected after it.
    for v in d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        assert_eq!(
            v.variability,
            Variability::Fixed,
            "{}: `{}`",
            kit.id(),
            v.name
        );
        let x = start_f64(v);
        assert_eq!(
            set_one(&i, v, x),
            Status::Ok,
            "{}: `{}` in Instantiated: {:?}",
            kit.id(),
            v.name,
            i.errors()
        );
        assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
        assert_eq!(
            set_one(&i, v, x),
            Status::Ok,
            "{}: `{}` in Initialization Mode: {:?}",
            kit.id(),
            v.name,
            i.errors()
        );
        assert_eq!(i.exit(), Status::Ok);
        let s = set_one(&i, v, x);
        i.assert_error(
            s,
            &[
                &format!("`{}` is a fixed parameter", v.name),
                "fmi2ExitInitializationMode",
            ],
        );
        back(&i);
    }
    // Non-finite values: every Real parameter (Instantiated) and input (Step Complete).
    for v in d.variables.iter().filter(|v| {
        v.base_type() == BaseType::Real
            && matches!(v.causality, Causality::Parameter | Causality::Input)
    }) {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            if v.causality == Causality::Input {
                i.init();
            }
            let s = i.set_real(&v.name, x);
            i.assert_error(
                s,
                &[&format!("`{}` = {x:?}: the value is not finite", v.name)],
            );
            back(&i);
        }
    }
    // Out of range: every variable with min or max, just outside (rejected) and on the bound
    // (accepted).
    let mut bounded = 0;
    for v in d
        .variables
        .iter()
        .filter(|v| v.min.is_some() || v.max.is_some())
    {
        bounded += 1;
        let step = |m: f64| match v.base_type() {
            BaseType::Real => (m.abs() * 1e-9).max(1e-12),
            _ => 1.0,
        };
        for (bound, outside) in [
            (v.min, v.min.map(|m| m - step(m))),
            (v.max, v.max.map(|m| m + step(m))),
        ] {
            let (Some(bound), Some(outside)) = (bound, outside) else {
                continue;
            };
            if v.base_type() == BaseType::Integer
                && (outside < f64::from(i32::MIN) || outside > f64::from(i32::MAX))
            {
                continue;
            }
            assert_eq!(
                set_one(&i, v, bound),
                Status::Ok,
                "{}: `{}` = {bound}: {:?}",
                kit.id(),
                v.name,
                i.errors()
            );
            let s = set_one(&i, v, outside);
            i.assert_error(s, &[&format!("`{}` = ", v.name), "is outside ["]);
            back(&i);
        }
    }
    assert!(
        bounded > 0
            || d.variables
                .iter()
                .all(|v| v.min.is_none() && v.max.is_none())
    );
    // A rejected call changes nothing: [valid new value, NaN] in one fmi2SetReal leaves the
    // first at its start value (read in the Error state, where values are inspectable).
    let params = kit.vars(Causality::Parameter, BaseType::Real);
    if params.len() >= 2 {
        let (a, b) = (params[0], params[1]);
        assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
        let before = i.get_real(&a.name);
        let s = i.set_reals(&[&a.name, &b.name], &[before + 1.0, f64::NAN]);
        i.assert_error(s, &[&b.name, "not finite"]);
        assert_eq!(
            i.get_real(&a.name).to_bits(),
            before.to_bits(),
            "{}: a rejected fmi2SetReal wrote `{}`",
            kit.id(),
            a.name
        );
        back(&i);
    }
}

/// Step validation: a step <= 0 or non-finite, a communication point not matching the FMU's
/// time, a step past the stop time: each fmi2Error with a message naming the value; a step
/// ending exactly at the stop time is fine.
pub fn step_validation(kit: &Kit) {
    let h = kit.step_size();
    for bad in [0.0, -h, -0.0, f64::NAN, f64::INFINITY] {
        let i = kit.initialized();
        let s = i.step(0.0, bad);
        i.assert_error(s, &[&format!("communicationStepSize = {bad}"), "> 0"]);
    }
    for t in [1.0, -h, h, f64::NAN] {
        let i = kit.initialized();
        let s = i.step(t, h);
        i.assert_error(
            s,
            &[
                &format!("currentCommunicationPoint = {t} s"),
                "does not match the FMU's time 0 s",
            ],
        );
    }
    // After steps, the FMU's time is the sum of the steps.
    let i = kit.initialized();
    i.run(3);
    let t = i.time();
    assert_eq!(t.to_bits(), (h + h + h).to_bits());
    let s = i.step(0.0, h);
    i.assert_error(
        s,
        &[
            "currentCommunicationPoint = 0 s",
            &format!("FMU's time {t} s"),
        ],
    );
    // Stop time: steps up to it are fine, past it are rejected.
    let i = kit.instantiate();
    i.init_with(0.0, Some(2.0 * h));
    assert_eq!(i.step(0.0, h), Status::Ok);
    assert_eq!(
        i.step(h, h),
        Status::Ok,
        "{}: the step ending at the stop time: {:?}",
        kit.id(),
        i.errors()
    );
    let s = i.step(2.0 * h, h);
    i.assert_error(s, &["passes the stop time", &format!("{}", 2.0 * h)]);
    let i = kit.instantiate();
    i.init_with(0.0, Some(1.5 * h));
    assert_eq!(i.step(0.0, h), Status::Ok);
    let s = i.step(h, h);
    i.assert_error(s, &["passes the stop time"]);
    // A start time other than 0, and the stop time relative to it.
    let i = kit.instantiate();
    i.init_with(10.0, Some(10.0 + h));
    assert_eq!(i.time(), 10.0);
    assert_eq!(i.step(10.0, h), Status::Ok);
    // fmi2SetupExperiment rejects a stop time before the start time and non-finite times.
    for (start, stop) in [(1.0, 0.5), (f64::NAN, 1.0), (0.0, f64::INFINITY)] {
        let i = kit.instantiate();
        let s = i.setup(start, Some(stop));
        i.assert_error(s, &["Time = "]);
    }
}

/// Status queries: fmi2LastSuccessfulTime, fmi2Terminated (false); the unavailable ones are
/// fmi2Discard, which does not change the state.
pub fn status_queries(kit: &Kit) {
    let i = kit.initialized();
    i.run(2);
    let h = kit.step_size();
    assert_eq!(i.time(), h + h);
    let api = &kit.api;
    let mut b = -1;
    // SAFETY: valid out pointers.
    unsafe {
        assert_eq!(
            status((api.get_boolean_status)(i.c(), fmi2Terminated, &mut b)),
            Status::Ok
        );
        assert_eq!(b, fmi2False);
        let mut r = 0.0;
        assert_eq!(
            status((api.get_real_status)(i.c(), fmi2DoStepStatus, &mut r)),
            Status::Discard
        );
        assert_eq!(
            status((api.get_boolean_status)(i.c(), fmi2DoStepStatus, &mut b)),
            Status::Discard
        );
        let mut s = fmi2OK;
        assert_eq!(
            status((api.get_status)(i.c(), fmi2DoStepStatus, &mut s)),
            Status::Discard
        );
        let mut k = 0;
        assert_eq!(
            status((api.get_integer_status)(i.c(), fmi2DoStepStatus, &mut k)),
            Status::Discard
        );
        let mut p: fmi2String = std::ptr::null();
        assert_eq!(
            status((api.get_string_status)(i.c(), fmi2PendingStatus, &mut p)),
            Status::Discard
        );
    }
    // Discard leaves the instance in Step Complete.
    assert_eq!(state_of(&i), State::StepComplete);
    assert_eq!(i.step(h + h, h), Status::Ok);
}

/// After fmi2Error the instance is in its Error state: the values can be read (the last ones),
/// simulation functions are illegal, a saved state restores it (and the run continues exactly
/// as without the error), and fmi2Reset brings it back to Instantiated.
pub fn error_state(kit: &Kit) {
    let h = kit.step_size();
    let reference = kit.initialized().run(8);
    let i = kit.initialized();
    let first = i.run(4);
    let saved = i.get_state();
    let before = i.outputs();
    assert_eq!(before, first[4]);
    let s = i.step(i.time(), -1.0);
    i.assert_error(s, &["communicationStepSize"]);
    assert_eq!(state_of(&i), State::Error);
    // Inspection: the last values.
    assert_eq!(i.outputs(), before, "{}: values after fmi2Error", kit.id());
    // Simulation: illegal.
    assert_eq!(i.step(4.0 * h, h), Status::Error);
    assert!(illegal(&i));
    i.clear_log();
    assert_eq!(i.terminate(), Status::Error);
    assert!(illegal(&i));
    i.clear_log();
    // Restore: back to Step Complete, the run continues as the reference.
    assert_eq!(i.set_state(saved), Status::Ok, "{:?}", i.errors());
    let rest = i.run_from(4, 4, h);
    assert_eq!(
        &rest[..],
        &reference[4..],
        "{}: run after restoring from the Error state",
        kit.id()
    );
    let mut saved = saved;
    assert_eq!(i.free_state(&mut saved), Status::Ok);
    // Reset from Error.
    let s = i.step(0.0, h);
    assert_eq!(s, Status::Error);
    assert_eq!(i.reset(), Status::Ok);
    assert_eq!(state_of(&i), State::Instantiated);
    i.init();
    assert_eq!(
        i.run(8),
        reference,
        "{}: run after fmi2Reset from the Error state",
        kit.id()
    );
}

// ---- FMU state ---------------------------------------------------------------------------

/// Save/restore replays bit for bit: run `n` steps, save, run `m` recording the outputs,
/// restore, run `m` again: identical. Then serialize -> deserialize -> set into a *fresh*
/// instance (Instantiated): identical again, and its state serializes to the same bytes.
pub fn state_round_trip(kit: &Kit, n: usize, m: usize) {
    let h = kit.step_size();
    let a = kit.initialized();
    a.run(n);
    let mut s = a.get_state();
    let first = a.run_from(n, m, h);
    assert_eq!(a.set_state(s), Status::Ok, "{:?}", a.errors());
    assert_eq!(state_of(&a), State::StepComplete);
    let again = a.run_from(n, m, h);
    assert_eq!(first, again, "{}: replay after fmi2SetFMUstate", kit.id());
    // The outputs must actually change, or the comparison proves little.
    assert_ne!(
        first[0],
        first[m],
        "{}: outputs do not change over the run",
        kit.id()
    );
    let bytes = a.serialize(s);
    assert_eq!(a.free_state(&mut s), Status::Ok);
    assert!(s.is_null());
    // Into a fresh instance, never initialised.
    let b = kit.instantiate();
    b.restore_bytes(&bytes);
    assert_eq!(b.time().to_bits(), (0..n).fold(0.0, |t, _| t + h).to_bits());
    assert_eq!(
        b.state_bytes(),
        bytes,
        "{}: a restored state serializes differently",
        kit.id()
    );
    let replay = b.run_from(n, m, h);
    assert_eq!(
        first,
        replay,
        "{}: replay after serialize/deserialize",
        kit.id()
    );
    // Restored twice from the same bytes in one instance.
    b.restore_bytes(&bytes);
    assert_eq!(b.run_from(n, m, h), first);
}

/// `fmi2GetFMUstate` with a non-NULL `*state` overwrites it in place; so does
/// `fmi2DeSerializeFMUstate`; `fmi2FreeFMUstate` sets it to NULL; a state serialized with a
/// wrong size is refused.
pub fn state_overwrite_and_free(kit: &Kit) {
    let h = kit.step_size();
    let i = kit.initialized();
    let mut s = i.get_state();
    let at0 = s;
    i.run(3);
    let t3 = i.time();
    assert_eq!(i.get_state_into(&mut s), Status::Ok);
    assert_eq!(
        s,
        at0,
        "{}: fmi2GetFMUstate must overwrite the given state",
        kit.id()
    );
    i.run_from(3, 2, h);
    assert_eq!(i.set_state(s), Status::Ok);
    assert_eq!(
        i.time(),
        t3,
        "{}: the overwritten state is the later one",
        kit.id()
    );
    // Deserialize into the existing state.
    let j = kit.initialized();
    let b0 = j.state_bytes();
    assert_eq!(i.deserialize_into(&b0, &mut s), Status::Ok);
    assert_eq!(
        s,
        at0,
        "{}: fmi2DeSerializeFMUstate must overwrite the given state",
        kit.id()
    );
    assert_eq!(i.set_state(s), Status::Ok);
    assert_eq!(i.time(), 0.0);
    // Serialize with a wrong size.
    let mut size = 0;
    // SAFETY: a state of this FMU and valid pointers.
    unsafe {
        assert_eq!(
            status((kit.api.serialized_fmu_state_size)(i.c(), s, &mut size)),
            Status::Ok
        );
        let mut buf = vec![0 as c_char; size + 1];
        let r = status((kit.api.serialize_fmu_state)(
            i.c(),
            s,
            buf.as_mut_ptr(),
            size + 1,
        ));
        i.assert_error(
            r,
            &[
                &format!("size = {}", size + 1),
                &format!("has {size} bytes"),
            ],
        );
    }
    back(&i);
    // Free: NULL afterwards; freeing NULL again is fine.
    assert_eq!(i.free_state(&mut s), Status::Ok);
    assert!(
        s.is_null(),
        "{}: fmi2FreeFMUstate must set the state to NULL",
        kit.id()
    );
    assert_eq!(i.free_state(&mut s), Status::Ok);
    // States outlive the instance that made them and can be freed by another one.
    let k = kit.initialized();
    let mut orphan = k.get_state();
    k.free();
    assert_eq!(i.set_state(orphan), Status::Ok);
    assert_eq!(i.free_state(&mut orphan), Status::Ok);
}

/// Corrupt and foreign serialized states are rejected with fmi2Error and a message, leaving a
/// given state untouched: a flipped payload byte, truncation (in the payload, inside the
/// header, empty), a wrong magic, an unsupported format version, a payload that does not
/// parse, a blob of another FMU (`foreign`), and another FMU's blob with its GUID forged to
/// this one's. A state pointer of another FMU is rejected by fmi2SetFMUstate.
pub fn corrupt_states(kit: &Kit, foreign: &Kit) {
    let i = kit.initialized();
    i.run(3);
    let good = i.state_bytes();
    let f = foreign.initialized();
    f.run(2);
    let alien = f.state_bytes();
    let mut flipped = good.clone();
    let k = blob::HEADER_LEN + (good.len() - blob::HEADER_LEN) / 2;
    flipped[k] ^= 0x20;
    let mut magic = good.clone();
    magic[0] = b'X';
    let mut padded = good.clone();
    padded.push(b' ');
    let forged_guid = blob::forge(&alien, foreign.guid(), kit.guid());
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        ("flipped byte", flipped, vec!["checksum"]),
        (
            "truncated by one",
            good[..good.len() - 1].to_vec(),
            vec!["truncated"],
        ),
        (
            "truncated to half",
            good[..good.len() / 2].to_vec(),
            vec!["truncated"],
        ),
        ("truncated header", good[..10].to_vec(), vec!["bad header"]),
        ("empty", Vec::new(), vec!["bad header"]),
        ("padded", padded, vec!["truncated or padded"]),
        ("wrong magic", magic, vec!["bad header"]),
        (
            "version 2",
            blob::frame(blob::payload(&good), 2),
            vec!["format 2 is not supported"],
        ),
        (
            "not JSON",
            blob::frame(b"{\"guid\": 1", 1),
            vec!["does not parse"],
        ),
        (
            "empty object",
            blob::frame(b"{}", 1),
            vec!["does not parse"],
        ),
        (
            "foreign FMU",
            alien.clone(),
            vec!["belongs to another FMU", foreign.guid()],
        ),
        ("foreign, GUID forged", forged_guid, vec!["do not fit"]),
    ];
    let j = kit.initialized();
    for (what, bytes, needles) in cases {
        let mut keep = j.get_state();
        let before = keep;
        j.clear_log();
        let s = j.deserialize_into(&bytes, &mut keep);
        assert_eq!(s, Status::Error, "{}: {what} accepted", kit.id());
        let errors = j.errors();
        assert!(
            errors.iter().any(|m| needles.iter().all(|n| m.contains(n))),
            "{}: {what}: no message with {needles:?}: {errors:?}",
            kit.id()
        );
        assert_eq!(
            keep,
            before,
            "{}: {what}: the given state pointer changed",
            kit.id()
        );
        back(&j);
        j.init();
        // The kept state is intact.
        assert_eq!(
            j.set_state(keep),
            Status::Ok,
            "{}: {what}: {:?}",
            kit.id(),
            j.errors()
        );
        assert_eq!(j.free_state(&mut keep), Status::Ok);
        // A NULL state stays NULL.
        let (s, p) = j.deserialize(&bytes);
        assert_eq!(
            (s, p.is_null()),
            (Status::Error, true),
            "{}: {what}",
            kit.id()
        );
        back(&j);
        j.init();
    }
    // A state pointer made by another FMU: its magic (derived from the GUID) tells it apart.
    let mut alien_state = f.get_state();
    let s = j.set_state(alien_state);
    j.assert_error(s, &["not created by this FMU"]);
    assert_eq!(f.free_state(&mut alien_state), Status::Ok);
}

/// fmi2Reset returns the instance to its just-instantiated state, every field: parameters set
/// before are back at their start values (all of them, read in Initialization Mode), debug
/// logging is back to its instantiation setting, and a full run is bit-identical to a fresh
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

/// Runs each scenario once sequentially and then all at once, each in its own thread
/// (repeated `rounds` times), and asserts bit-identical results: no global mutable state.
pub fn parallel_equals_sequential<T, F>(scenarios: &[F], rounds: usize)
where
    T: PartialEq + std::fmt::Debug + Send,
    F: Fn() -> T + Sync,
{
    let sequential: Vec<T> = scenarios.iter().map(|f| f()).collect();
    for round in 0..rounds {
        let results = Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for (k, f) in scenarios.iter().enumerate() {
                let results = &results;
                s.spawn(move || {
                    let r = f();
                    results.lock().expect("no poisoning").push((k, r));
                });
            }
        });
        let mut parallel = results.into_inner().expect("no poisoning");
        parallel.sort_by_key(|(k, _)| *k);
        let parallel: Vec<T> = parallel.into_iter().map(|(_, r)| r).collect();
        assert!(
            parallel == sequential,
            "round {round}: parallel runs differ from sequential ones"
        );
    }
}
