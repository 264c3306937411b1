//! The FMI 2.0 Co-Simulation entry points, generic over the model. `export_fmu!` forwards each
//! exported C function to one of these in a single line. Each goes through [`guard`]: null
//! instance check, the calling-sequence table, `catch_unwind`, the worst status kept, `fmi2Error`
//! moving the instance to its error state, logging through the importer's logger.

use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

use aerial_arm_modeldescription::{BaseType, standard_log_categories};

use crate::Status;
use crate::ffi::*;
use crate::instance::{Instance, Snapshot, snapshot_magic};
use crate::logger::Logger;
use crate::slave::{Slave, SlaveError};
use crate::state::{Function, State};

pub(crate) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_owned()
    }
}

/// Runs `body` on the instance behind `c` under the guard.
///
/// # Safety
/// `c` must be NULL or a pointer returned by `fmi2Instantiate` of the same FMU and not freed.
pub(crate) unsafe fn guard<M: Slave>(
    c: fmi2Component,
    f: Function,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), SlaveError>,
) -> fmi2Status {
    if c.is_null() {
        return Status::Error.raw();
    }
    let ptr = c.cast::<Instance<M>>();
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: per this function's contract `ptr` is a live instance; the importer does not
        // call one instance from two threads at once, nor from within its logger callback
        // (FMI 2.0 §2.1.4), so this is the only reference to it.
        let inst = unsafe { &mut *ptr };
        inst.worst = Status::Ok;
        if inst.logger.wants("logCalls") {
            inst.logger.log(Status::Ok, "logCalls", f.name());
        }
        inst.allowed(f)?;
        body(inst)
    }));
    // SAFETY: as above; the closure's borrow has ended.
    let inst = unsafe { &mut *ptr };
    match result {
        Ok(Ok(())) => inst.worst.raw(),
        Ok(Err(e)) => {
            inst.logger.log(
                e.status,
                e.status.category(),
                &format!("{}: {}", f.name(), e.message),
            );
            inst.failed(f, e.status);
            inst.worst.max(e.status).raw()
        }
        Err(p) => {
            inst.state = State::Fatal;
            inst.logger.log(
                Status::Fatal,
                "logStatusFatal",
                &format!(
                    "{}: internal error (panic): {}",
                    f.name(),
                    panic_message(&*p)
                ),
            );
            Status::Fatal.raw()
        }
    }
}

/// A NUL-terminated string, or `None` for NULL or invalid UTF-8.
///
/// # Safety
/// `s` must be NULL or point to a NUL-terminated string.
unsafe fn text(s: *const c_char) -> Option<String> {
    if s.is_null() {
        return None;
    }
    // SAFETY: non-NULL and NUL-terminated per the contract.
    unsafe { CStr::from_ptr(s) }
        .to_str()
        .ok()
        .map(str::to_owned)
}

/// Slices from C arrays, with the NULL checks of FMI (`nvr > 0` needs both arrays).
///
/// # Safety
/// When non-NULL, `p` must point to `n` readable elements.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], SlaveError> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(SlaveError::error(format!("{what} is NULL but nvr = {n}")));
    }
    // SAFETY: non-NULL with `n` elements per the contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// # Safety
/// When non-NULL, `p` must point to `n` writable elements.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], SlaveError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(SlaveError::error(format!("{what} is NULL but nvr = {n}")));
    }
    // SAFETY: non-NULL with `n` writable elements per the contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// `fmi2GetTypesPlatform`.
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// Whether `fmuResourceLocation` is acceptable: NULL (no resources), or a URI with a scheme;
/// a `file:` URI must name an absolute path (`file:/...`).
fn resource_location_ok(s: &str) -> Result<(), String> {
    let Some((scheme, rest)) = s.split_once(':') else {
        return Err(format!(
            "fmuResourceLocation `{s}` is not a URI (no scheme)"
        ));
    };
    let valid_scheme = scheme
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic())
        && scheme
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c));
    if !valid_scheme {
        return Err(format!(
            "fmuResourceLocation `{s}` has an invalid URI scheme `{scheme}`"
        ));
    }
    if scheme.eq_ignore_ascii_case("file") && !rest.starts_with('/') {
        return Err(format!(
            "fmuResourceLocation `{s}` is not an absolute file URI (file:///path/to/resources)"
        ));
    }
    Ok(())
}

/// `fmi2Instantiate`: checks every argument and returns NULL, with the reason logged through
/// the importer's logger (when there is one), if they do not fit.
///
/// # Safety
/// Pointer arguments must be NULL or valid per the FMI 2.0 standard.
pub unsafe fn instantiate<M: Slave>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let result = catch_unwind(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL and, per the standard, a valid fmi2CallbackFunctions; copied.
        let cb = unsafe { *functions };
        // The logger first, with the categories every FMU of this project declares (checked by
        // `Described::new`), so that even a declaration that cannot be built is reported
        // through the importer's logger.
        let categories: Vec<String> = standard_log_categories()
            .into_iter()
            .map(|c| c.name)
            .collect();
        // SAFETY: NULL or NUL-terminated per the standard.
        let name = unsafe { text(instance_name) };
        let logger = Logger::new(
            cb.logger,
            cb.componentEnvironment,
            name.as_deref().unwrap_or("?"),
            &categories,
            logging_on != 0,
        );
        let fail = |why: String| {
            logger.log(
                Status::Error,
                "logStatusError",
                &format!("fmi2Instantiate: {why}"),
            );
            std::ptr::null_mut()
        };
        let described = match catch_unwind(|| M::described()) {
            Ok(d) => d,
            Err(p) => {
                let why = panic_message(&*p);
                std::mem::forget(p);
                return fail(format!(
                    "the FMU's declaration cannot be built (internal error): {why}"
                ));
            }
        };
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            return fail("instanceName is NULL, empty or not UTF-8".into());
        };
        if fmu_type != fmi2CoSimulation {
            return fail(format!(
                "fmuType = {fmu_type}: {} is a Co-Simulation FMU only (fmi2CoSimulation = 1)",
                described.declaration.model_identifier
            ));
        }
        // SAFETY: NULL or NUL-terminated per the standard.
        match unsafe { text(guid) } {
            Some(g) if g == described.guid => {}
            Some(g) => {
                return fail(format!(
                    "GUID `{g}` does not match this binary's `{}`: the modelDescription.xml and the binary come from different builds",
                    described.guid
                ));
            }
            None => return fail("fmuGUID is NULL or not UTF-8".into()),
        }
        if !resource_location.is_null() {
            // SAFETY: non-NULL and NUL-terminated per the standard.
            match unsafe { text(resource_location) } {
                Some(loc) => {
                    if let Err(why) = resource_location_ok(&loc) {
                        return fail(why);
                    }
                }
                None => return fail("fmuResourceLocation is not UTF-8".into()),
            }
        }
        let inst = Instance::<M>::new(logger);
        inst.event(|| format!("instantiated `{name}`"));
        Box::into_raw(Box::new(inst)).cast()
    });
    result.unwrap_or_else(|p| {
        std::mem::forget(p);
        std::ptr::null_mut()
    })
}

/// `fmi2FreeInstance`: always safe on a live instance, in every state.
///
/// # Safety
/// `c` must be NULL or a live instance of this FMU; it is dangling afterwards.
pub unsafe fn free_instance<M: Slave>(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    if let Err(p) = catch_unwind(|| {
        // SAFETY: created by Box::into_raw in `instantiate`, freed once per the contract.
        drop(unsafe { Box::from_raw(c.cast::<Instance<M>>()) });
    }) {
        std::mem::forget(p);
    }
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// As [`guard`]; `categories` must hold `n` strings when `n > 0`.
pub unsafe fn set_debug_logging<M: Slave>(
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SetDebugLogging, |inst| {
            let cats = slice(categories, n, "categories[]")?;
            let mut names = Vec::with_capacity(n);
            for &p in cats {
                names
                    .push(text(p).ok_or_else(|| {
                        SlaveError::error("a category name is NULL or not UTF-8")
                    })?);
            }
            inst.logger
                .set_debug_logging(on != 0, &names)
                .map_err(|bad| SlaveError::error(format!("unknown log category `{bad}`")))
        })
    }
}

/// `fmi2SetupExperiment`.
///
/// # Safety
/// As [`guard`].
pub unsafe fn setup_experiment<M: Slave>(
    c: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: fmi2Real,
    start: fmi2Real,
    stop_defined: fmi2Boolean,
    stop: fmi2Real,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SetupExperiment, |inst| {
            inst.setup_experiment(
                (tolerance_defined != 0).then_some(tolerance),
                start,
                (stop_defined != 0).then_some(stop),
            )
        })
    }
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// As [`guard`].
pub unsafe fn enter_initialization_mode<M: Slave>(c: fmi2Component) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::EnterInitializationMode, |i| {
            i.enter_initialization_mode()
        })
    }
}

/// `fmi2ExitInitializationMode`.
///
/// # Safety
/// As [`guard`].
pub unsafe fn exit_initialization_mode<M: Slave>(c: fmi2Component) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::ExitInitializationMode, |i| {
            i.exit_initialization_mode()
        })
    }
}

/// `fmi2Terminate`.
///
/// # Safety
/// As [`guard`].
pub unsafe fn terminate<M: Slave>(c: fmi2Component) -> fmi2Status {
    unsafe { guard::<M>(c, Function::Terminate, |i| i.terminate()) }
}

/// `fmi2Reset`.
///
/// # Safety
/// As [`guard`].
pub unsafe fn reset<M: Slave>(c: fmi2Component) -> fmi2Status {
    unsafe { guard::<M>(c, Function::Reset, |i| i.reset()) }
}

/// `fmi2GetReal`.
///
/// # Safety
/// As [`guard`]; `vr` and `value` must hold `n` elements when `n > 0`.
pub unsafe fn get_real<M: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::GetReal, |i| {
            let (vr, out) = (slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?);
            i.get(BaseType::Real, vr, out, |v, r| v.real[r as usize])
        })
    }
}

/// `fmi2GetInteger`.
///
/// # Safety
/// As [`get_real`].
pub unsafe fn get_integer<M: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::GetInteger, |i| {
            let (vr, out) = (slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?);
            i.get(BaseType::Integer, vr, out, |v, r| v.integer[r as usize])
        })
    }
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// As [`get_real`].
pub unsafe fn get_boolean<M: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::GetBoolean, |i| {
            let (vr, out) = (slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?);
            i.get(BaseType::Boolean, vr, out, |v, r| {
                if v.boolean[r as usize] {
                    fmi2True
                } else {
                    fmi2False
                }
            })
        })
    }
}

/// `fmi2GetString`: these FMUs have no String variables.
///
/// # Safety
/// As [`get_real`].
pub unsafe fn get_string<M: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::GetString, |_| {
            let (vr, _) = (slice(vr, n, "vr[]")?, slice_mut(value, n, "value[]")?);
            match vr.first() {
                Some(r) => Err(SlaveError::error(format!(
                    "unknown value reference {r} for type String (this FMU has no String variables)"
                ))),
                None => Ok(()),
            }
        })
    }
}

/// `fmi2SetReal`.
///
/// # Safety
/// As [`get_real`] (read-only arrays).
pub unsafe fn set_real<M: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SetReal, |i| {
            let (vr, vals) = (slice(vr, n, "vr[]")?, slice(value, n, "value[]")?);
            i.set(
                BaseType::Real,
                vr,
                vals,
                |x| x,
                |v, r, x| v.real[r as usize] = x,
            )
        })
    }
}

/// `fmi2SetInteger`.
///
/// # Safety
/// As [`set_real`].
pub unsafe fn set_integer<M: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SetInteger, |i| {
            let (vr, vals) = (slice(vr, n, "vr[]")?, slice(value, n, "value[]")?);
            i.set(BaseType::Integer, vr, vals, f64::from, |v, r, x| {
                v.integer[r as usize] = x
            })
        })
    }
}

/// `fmi2SetBoolean`.
///
/// # Safety
/// As [`set_real`].
pub unsafe fn set_boolean<M: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SetBoolean, |i| {
            let (vr, vals) = (slice(vr, n, "vr[]")?, slice(value, n, "value[]")?);
            i.set(
                BaseType::Boolean,
                vr,
                vals,
                |_| 0.0,
                |v, r, x| v.boolean[r as usize] = x != 0,
            )
        })
    }
}

/// `fmi2SetString`: these FMUs have no String variables.
///
/// # Safety
/// As [`set_real`].
pub unsafe fn set_string<M: Slave>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SetString, |_| {
            let (vr, _) = (slice(vr, n, "vr[]")?, slice(value, n, "value[]")?);
            match vr.first() {
                Some(r) => Err(SlaveError::error(format!(
                    "unknown value reference {r} for type String (this FMU has no String variables)"
                ))),
                None => Ok(()),
            }
        })
    }
}

/// Reads a snapshot pointer, checking that it is one of this FMU's before any reference to it
/// is made (the magic is read as a plain `u64` from the first field).
///
/// # Safety
/// `s` must be NULL or a pointer from `fmi2GetFMUstate`/`fmi2DeSerializeFMUstate` of one of
/// these FMUs, not freed.
unsafe fn check_snapshot(s: fmi2FMUstate, guid: &str) -> Result<*mut Snapshot, SlaveError> {
    if s.is_null() {
        return Err(SlaveError::error("FMUstate is NULL"));
    }
    // SAFETY: per the contract `s` points to a live Snapshot, whose first field (repr(C)) is
    // the u64 magic.
    let magic = unsafe { std::ptr::read(s.cast::<u64>()) };
    if magic != snapshot_magic(guid) {
        return Err(SlaveError::error("FMUstate was not created by this FMU"));
    }
    Ok(s.cast::<Snapshot>())
}

/// A shared reference to a checked snapshot (the read paths).
///
/// # Safety
/// As [`check_snapshot`].
unsafe fn snapshot_ref<'a>(s: fmi2FMUstate, guid: &str) -> Result<&'a Snapshot, SlaveError> {
    // SAFETY: checked above; only read through this reference.
    Ok(unsafe { &*check_snapshot(s, guid)? })
}

/// A unique reference to a checked snapshot (overwritten in place).
///
/// # Safety
/// As [`check_snapshot`]; the importer does not use the state elsewhere meanwhile.
unsafe fn snapshot_mut<'a>(s: fmi2FMUstate, guid: &str) -> Result<&'a mut Snapshot, SlaveError> {
    // SAFETY: checked above.
    Ok(unsafe { &mut *check_snapshot(s, guid)? })
}

/// `fmi2GetFMUstate`: a new state, or the one `*state` points to overwritten.
///
/// # Safety
/// As [`guard`]; `state` must be a valid pointer to an `fmi2FMUstate`.
pub unsafe fn get_fmu_state<M: Slave>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::GetFMUstate, |i| {
            if state.is_null() {
                return Err(SlaveError::error("FMUstate pointer is NULL"));
            }
            let snap = i.snapshot();
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(snap)).cast();
            } else {
                *snapshot_mut(*state, &i.described.guid)? = snap;
            }
            Ok(())
        })
    }
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// As [`guard`]; `state` as for [`snapshot`].
pub unsafe fn set_fmu_state<M: Slave>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SetFMUstate, |i| {
            let snap = snapshot_ref(state, &i.described.guid)?.clone();
            i.restore(&snap)
        })
    }
}

/// `fmi2FreeFMUstate`.
///
/// # Safety
/// As [`guard`]; `state` must be a valid pointer to an `fmi2FMUstate`.
pub unsafe fn free_fmu_state<M: Slave>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::FreeFMUstate, |i| {
            if state.is_null() || (*state).is_null() {
                return Ok(());
            }
            let mut snap = Box::from_raw(check_snapshot(*state, &i.described.guid)?);
            // A dangling copy of the pointer is then told apart from a live state.
            snap.magic = 0;
            drop(snap);
            *state = std::ptr::null_mut();
            Ok(())
        })
    }
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// As [`guard`]; `size` must be valid for writing.
pub unsafe fn serialized_fmu_state_size<M: Slave>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SerializedFMUstateSize, |i| {
            if size.is_null() {
                return Err(SlaveError::error("size is NULL"));
            }
            *size = i.serialized(snapshot_ref(state, &i.described.guid)?)?.len();
            Ok(())
        })
    }
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// As [`guard`]; `bytes` must hold `size` writable bytes.
pub unsafe fn serialize_fmu_state<M: Slave>(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::SerializeFMUstate, |i| {
            let data = i.serialized(snapshot_ref(state, &i.described.guid)?)?;
            if data.len() != size {
                return Err(SlaveError::error(format!(
                    "size = {size} but the serialized state has {} bytes (fmi2SerializedFMUstateSize)",
                    data.len()
                )));
            }
            let out = slice_mut(bytes.cast::<u8>(), size, "serializedState[]")?;
            out.copy_from_slice(data);
            Ok(())
        })
    }
}

/// `fmi2DeSerializeFMUstate`: validates the bytes completely before creating a state.
///
/// # Safety
/// As [`guard`]; `bytes` must hold `size` bytes; `state` must be a valid pointer.
pub unsafe fn deserialize_fmu_state<M: Slave>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::DeSerializeFMUstate, |i| {
            if state.is_null() {
                return Err(SlaveError::error("FMUstate pointer is NULL"));
            }
            let data = slice(bytes.cast::<u8>(), size, "serializedState[]")?;
            let snap = i.deserialize(data)?;
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(snap)).cast();
            } else {
                *snapshot_mut(*state, &i.described.guid)? = snap;
            }
            Ok(())
        })
    }
}

/// A function the FMU declares it does not provide: refused with `fmi2Error`, logged.
///
/// # Safety
/// As [`guard`].
pub unsafe fn refuse<M: Slave>(c: fmi2Component, f: Function, why: &str) -> fmi2Status {
    unsafe {
        guard::<M>(c, f, |_| {
            Err(SlaveError::error(format!("not supported: {why}")))
        })
    }
}

/// `fmi2DoStep`.
///
/// # Safety
/// As [`guard`].
pub unsafe fn do_step<M: Slave>(c: fmi2Component, t: fmi2Real, h: fmi2Real) -> fmi2Status {
    unsafe { guard::<M>(c, Function::DoStep, |i| i.do_step(t, h)) }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` only.
///
/// # Safety
/// As [`guard`]; `value` must be valid for writing.
pub unsafe fn get_real_status<M: Slave>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::GetRealStatus, |i| {
            if value.is_null() {
                return Err(SlaveError::error("value is NULL"));
            }
            if kind == fmi2LastSuccessfulTime {
                *value = i.time();
                Ok(())
            } else {
                Err(discard(kind))
            }
        })
    }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` only (these FMUs never ask to terminate).
///
/// # Safety
/// As [`get_real_status`].
pub unsafe fn get_boolean_status<M: Slave>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        guard::<M>(c, Function::GetBooleanStatus, |_| {
            if value.is_null() {
                return Err(SlaveError::error("value is NULL"));
            }
            if kind == fmi2Terminated {
                *value = fmi2False;
                Ok(())
            } else {
                Err(discard(kind))
            }
        })
    }
}

fn discard(kind: fmi2StatusKind) -> SlaveError {
    SlaveError {
        status: Status::Discard,
        message: format!("status kind {kind} is not available (no asynchronous steps)"),
    }
}

/// `fmi2GetStatus`, `fmi2GetIntegerStatus`, `fmi2GetStringStatus`: nothing to report
/// (synchronous steps only): `fmi2Discard`, as the standard prescribes for unavailable status.
///
/// # Safety
/// As [`guard`].
pub unsafe fn get_other_status<M: Slave>(
    c: fmi2Component,
    f: Function,
    kind: fmi2StatusKind,
) -> fmi2Status {
    unsafe { guard::<M>(c, f, |_| Err(discard(kind))) }
}
