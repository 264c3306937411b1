//! A recording `fmi2CallbackLogger`.
//!
//! The FMI logger is variadic (`void logger(env, name, status, category, const char* message,
//! ...)`), and Rust cannot define a variadic function on stable. The FMUs of this project always
//! call it with the format `"%s"` and the message as the one variadic argument, so the callback
//! here is a non-variadic function with one extra `const char*` parameter, transmuted into the
//! variadic slot. That is sound on the C ABIs where variadic arguments of pointer type are
//! passed exactly like named ones: x86_64 System V (Linux, the machines this runs on: the caller
//! only additionally sets `%al` to the number of vector registers used, which a non-variadic
//! callee ignores), Windows x64 and AAPCS64 on Linux. It is NOT sound on Apple arm64, where
//! variadic arguments go on the stack; the crate refuses to build there.
//!
//! The format is recorded and checked by the tests ([`Record::format`] must be `"%s"`); the
//! extra argument is read only when the format is exactly `"%s"`.

use std::ffi::{CStr, c_char, c_void};
use std::sync::Mutex;

use aerial_arm_fmi2::Status;
use aerial_arm_fmi2::ffi::*;

#[cfg(all(target_vendor = "apple", target_arch = "aarch64"))]
compile_error!(
    "the testkit's logger calls a non-variadic function through a variadic pointer, which is \
     not sound on Apple arm64 (variadic arguments are passed on the stack there)"
);

/// One call of the logger.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The `componentEnvironment` the FMU passed back (as an address).
    pub environment: usize,
    /// The instance name (`None` for NULL).
    pub instance: Option<String>,
    /// The status argument, raw.
    pub status: fmi2Status,
    /// The category (`None` for NULL).
    pub category: Option<String>,
    /// The format string (`None` for NULL); must be `"%s"`.
    pub format: Option<String>,
    /// The message: the variadic argument when the format is `"%s"`.
    pub message: Option<String>,
}

impl Record {
    /// The status as the enum (panics on a value that is no `fmi2Status`).
    pub fn status(&self) -> Status {
        crate::status(self.status)
    }

    /// The message, or "" if there was none.
    pub fn text(&self) -> &str {
        self.message.as_deref().unwrap_or("")
    }
}

/// The records of one instance's logger; a pointer to it is the `componentEnvironment`.
#[derive(Debug, Default)]
pub struct Logbook {
    records: Mutex<Vec<Record>>,
}

impl Logbook {
    /// The `componentEnvironment` pointer of this logbook.
    pub fn environment(&self) -> fmi2ComponentEnvironment {
        std::ptr::from_ref(self).cast_mut().cast()
    }

    /// A copy of every record so far.
    pub fn records(&self) -> Vec<Record> {
        self.records
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Removes every record.
    pub fn clear(&self) {
        self.records
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clear();
    }

    fn push(&self, r: Record) {
        self.records
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(r);
    }
}

/// # Safety
/// Each pointer is NULL or a NUL-terminated string living across the call.
unsafe fn text(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-NULL and NUL-terminated per the contract.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

/// The logger's real signature: the five named parameters and the one variadic `const char*`
/// that a `"%s"` format consumes.
type Recorder = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    fmi2String,
);

unsafe extern "C" fn record(
    environment: fmi2ComponentEnvironment,
    instance: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    argument: fmi2String,
) {
    if environment.is_null() {
        return;
    }
    // SAFETY: the FMU passes strings that are NULL or NUL-terminated (FMI 2.0 §2.1.5).
    let format = unsafe { text(format) };
    let message = if format.as_deref() == Some("%s") {
        // SAFETY: with the format "%s" the one variadic argument is a C string (see the
        // module documentation for why it can be read as a named parameter).
        unsafe { text(argument) }
    } else {
        None
    };
    let r = Record {
        environment: environment as usize,
        // SAFETY: as above.
        instance: unsafe { text(instance) },
        status,
        // SAFETY: as above.
        category: unsafe { text(category) },
        format,
        message,
    };
    // SAFETY: the environment is the address of a Logbook that outlives the instance
    // (`Instance` frees the FMU instance before its logbook).
    let book = unsafe { &*environment.cast::<Logbook>().cast_const() };
    book.push(r);
}

/// The recording logger, typed as the FMI callback slot.
pub fn logger() -> fmi2CallbackLogger {
    let f: Recorder = record;
    // SAFETY: same size (function pointers); calling it through the variadic type is sound on
    // the supported ABIs as documented in the module header.
    Some(unsafe { std::mem::transmute::<Recorder, fmi2CallbackLoggerFn>(f) })
}

/// `fmi2CallbackFunctions` with the recording logger (or none) and the environment.
pub fn callbacks(logger_on: bool, environment: *mut c_void) -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: if logger_on { logger() } else { None },
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: environment,
    }
}
