//! Arguments: the version functions, NULL instances and arrays, `fmi2Instantiate`'s checks.

#[allow(unused_imports)]
use super::*;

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
/// `fmi2FreeInstance(NULL)` does nothing), without crashing and without creating a state; the
/// other arguments are valid ([`call_on`]).
pub fn null_instance(kit: &Kit) {
    let fx = Fixture::new(kit);
    for f in Function::ALL {
        let got = call_on(kit, std::ptr::null_mut(), f, State::StepComplete, &fx);
        if f != Function::FreeInstance {
            assert_eq!(got, Status::Error, "{}: {}(NULL, ...)", kit.id(), f.name());
        }
    }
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
