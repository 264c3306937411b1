//! The checks catch broken FMUs: each mutant replaces one function of a correct FMU (the
//! Trajectory through the generic entry points) by a subtly wrong one, and the check that
//! covers it must fail.
#![allow(unsafe_code)]

use std::panic::{AssertUnwindSafe, catch_unwind};

use aerial_arm_fmi2::api;
use aerial_arm_fmi2::ffi::*;
use aerial_arm_fmu_testkit::{Kit, checks};
use aerial_arm_fmus::{Plant, Trajectory};

type T = Trajectory;

fn base() -> Kit {
    Kit::generic::<T>()
}

#[track_caller]
fn must_fail(what: &str, f: impl FnOnce()) {
    let r = catch_unwind(AssertUnwindSafe(f));
    assert!(r.is_err(), "the check did not catch the mutant: {what}");
}

unsafe extern "C" fn reset_does_nothing(_c: fmi2Component) -> fmi2Status {
    0
}

unsafe extern "C" fn get_state_always_new(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: forwarded with a valid pointer.
    unsafe {
        *s = std::ptr::null_mut();
        api::get_fmu_state::<T>(c, s)
    }
}

unsafe extern "C" fn set_state_does_nothing(_c: fmi2Component, _s: fmi2FMUstate) -> fmi2Status {
    0
}

unsafe extern "C" fn do_step_always_ok(
    c: fmi2Component,
    t: fmi2Real,
    h: fmi2Real,
    _np: fmi2Boolean,
) -> fmi2Status {
    // SAFETY: forwarded.
    let _ = unsafe { api::do_step::<T>(c, t, h) };
    0
}

unsafe extern "C" fn set_real_always_ok(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: forwarded.
    let _ = unsafe { api::set_real::<T>(c, vr, n, v) };
    0
}

unsafe extern "C" fn free_state_keeps_pointer(
    c: fmi2Component,
    s: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: forwarded; the stale pointer is written back (and never used again by the check).
    unsafe {
        let old = if s.is_null() {
            std::ptr::null_mut()
        } else {
            *s
        };
        let r = api::free_fmu_state::<T>(c, s);
        if !s.is_null() {
            *s = old;
        }
        r
    }
}

unsafe extern "C" fn instantiate_ignores_guid(
    name: fmi2String,
    ty: fmi2Type,
    _guid: fmi2String,
    res: fmi2String,
    f: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    on: fmi2Boolean,
) -> fmi2Component {
    use aerial_arm_fmi2::Slave;
    let guid = std::ffi::CString::new(T::described().guid.as_str()).expect("no NUL");
    // SAFETY: forwarded with a valid GUID.
    unsafe { api::instantiate::<T>(name, ty, guid.as_ptr(), res, f, visible, on) }
}

unsafe extern "C" fn enter_hides_errors(c: fmi2Component) -> fmi2Status {
    // SAFETY: forwarded.
    let r = unsafe { api::enter_initialization_mode::<T>(c) };
    if r == 3 { 0 } else { r }
}

unsafe extern "C" fn deserialize_trusts(
    c: fmi2Component,
    b: *const fmi2Byte,
    n: usize,
    s: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: forwarded; a corrupt blob is "accepted" by returning OK.
    let r = unsafe { api::deserialize_fmu_state::<T>(c, b, n, s) };
    if r == 3 { 0 } else { r }
}

#[test]
fn reset_that_does_nothing() {
    let mut k = base();
    k.api.reset = reset_does_nothing;
    must_fail("fmi2Reset does nothing", || {
        checks::reset_equals_fresh(&k, &[("turns", 3.0)], 20)
    });
}

#[test]
fn get_state_that_does_not_overwrite() {
    let mut k = base();
    k.api.get_fmu_state = get_state_always_new;
    must_fail("fmi2GetFMUstate ignores *state", || {
        checks::state_overwrite_and_free(&k)
    });
}

#[test]
fn set_state_that_does_nothing() {
    let mut k = base();
    k.api.set_fmu_state = set_state_does_nothing;
    must_fail("fmi2SetFMUstate does nothing", || {
        checks::state_round_trip(&k, 10, 10)
    });
}

#[test]
fn do_step_that_hides_errors() {
    let mut k = base();
    k.api.do_step = do_step_always_ok;
    must_fail("fmi2DoStep always OK (steps)", || {
        checks::step_validation(&k)
    });
    must_fail("fmi2DoStep always OK (table)", || {
        checks::calling_sequence_table(&k);
    });
}

#[test]
fn set_real_that_hides_errors() {
    let mut k = base();
    k.api.set_real = set_real_always_ok;
    must_fail("fmi2SetReal always OK", || checks::input_validation(&k));
}

#[test]
fn free_state_that_keeps_the_pointer() {
    let mut k = base();
    k.api.free_fmu_state = free_state_keeps_pointer;
    must_fail("fmi2FreeFMUstate keeps the pointer", || {
        checks::state_overwrite_and_free(&k)
    });
}

#[test]
fn instantiate_that_ignores_the_guid() {
    let mut k = base();
    k.api.instantiate = instantiate_ignores_guid;
    must_fail("fmi2Instantiate ignores the GUID", || {
        checks::instantiate_arguments(&k)
    });
}

#[test]
fn enter_that_hides_illegal_calls() {
    let mut k = base();
    k.api.enter_initialization_mode = enter_hides_errors;
    must_fail("fmi2EnterInitializationMode hides errors", || {
        checks::calling_sequence_table(&k);
    });
}

#[test]
fn deserialize_that_trusts_any_blob() {
    let mut k = base();
    k.api.deserialize_fmu_state = deserialize_trusts;
    must_fail("fmi2DeSerializeFMUstate accepts corrupt blobs", || {
        checks::corrupt_states(&k, &Kit::generic::<Plant>())
    });
}

/// The unmodified FMU passes the same checks (the mutants fail for their mutation only).
#[test]
fn the_original_passes() {
    let k = base();
    checks::reset_equals_fresh(&k, &[("turns", 3.0)], 20);
    checks::state_overwrite_and_free(&k);
    checks::state_round_trip(&k, 10, 10);
    checks::step_validation(&k);
    checks::input_validation(&k);
    checks::instantiate_arguments(&k);
    checks::corrupt_states(&k, &Kit::generic::<Plant>());
    assert_eq!(
        checks::calling_sequence_table(&k),
        [aerial_arm_fmi2::State::Fatal]
    );
}
