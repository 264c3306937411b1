//! THE calling-sequence check, and the one place that says how each function is called with valid arguments.

#[allow(unused_imports)]
use super::*;

/// What a call with valid arguments must return when it is legal, and the state after it
/// (`None`: the instance was freed).
pub(super) fn expected(f: Function, s: State) -> (Status, Option<State>) {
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
pub(super) fn settable(kit: &Kit, t: BaseType, s: State) -> Option<&'static Variable> {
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
pub(super) struct Fixture<'k> {
    helper: Instance<'k>,
    state: fmi2FMUstate,
    bytes: Vec<u8>,
}

impl<'k> Fixture<'k> {
    pub(super) fn new(kit: &'k Kit) -> Self {
        let helper = kit.initialized();
        let state = helper.get_state();
        let bytes = helper.serialize(state);
        Fixture {
            helper,
            state,
            bytes,
        }
    }

    pub(super) fn fresh_state(&self) -> fmi2FMUstate {
        self.helper.get_state()
    }

    pub(super) fn free(&self, mut s: fmi2FMUstate) {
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
pub(super) fn call(inst: &Instance<'_>, f: Function, s: State, fx: &Fixture<'_>) -> Status {
    call_on(inst.kit, inst.c(), f, s, fx)
}

/// Calls `f` on the instance `c` of `kit`'s FMU (in state `s`; `c` may be NULL) with otherwise
/// valid arguments. THE list of how each [`Function`] is called: the calling-sequence check and
/// the NULL-instance check both go through it. A call that fails must not create an FMU state.
pub(super) fn call_on(
    kit: &Kit,
    c: fmi2Component,
    f: Function,
    s: State,
    fx: &Fixture<'_>,
) -> Status {
    use Function as F;
    let api = &kit.api;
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
            assert!(
                r == fmi2OK || st.is_null(),
                "a failed fmi2GetFMUstate created a state"
            );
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
            assert!(
                r == fmi2OK || st.is_null(),
                "a failed fmi2DeSerializeFMUstate created a state"
            );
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
