//! Logging through the importer's logger only, with the importer's environment pointer, under
//! the declared categories, honouring `fmi2SetDebugLogging`. The message is passed as the
//! argument of a `"%s"` format, so a `%` in it is never interpreted.

use std::ffi::CString;
use std::sync::Mutex;

use crate::Status;
use crate::ffi::{fmi2CallbackLogger, fmi2ComponentEnvironment};

/// The logger of one instance.
#[derive(Debug)]
pub struct Logger {
    callback: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    /// Declared category names and whether each is enabled for debug messages.
    categories: Vec<(CString, bool)>,
    /// The enabled flags at instantiation, in the order of `categories`, for `fmi2Reset`.
    initial: Vec<bool>,
    /// For an instance driven in-process ([`crate::Embedded`]): the messages it would have
    /// logged, kept for the driver instead of a callback.
    collected: Option<Mutex<Vec<(Status, String)>>>,
}

/// A C string of a message; interior NULs (which C cannot carry) are replaced.
pub(crate) fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).expect("NULs were replaced")
}

impl Logger {
    /// A logger; all declared categories enabled iff `logging_on`.
    pub fn new(
        callback: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        categories: &[String],
        logging_on: bool,
    ) -> Self {
        Logger {
            callback,
            environment,
            instance_name: c_string(instance_name),
            categories: categories
                .iter()
                .map(|c| (c_string(c), logging_on))
                .collect(),
            initial: vec![logging_on; categories.len()],
            collected: None,
        }
    }

    /// A logger that keeps its messages for [`Logger::take`] instead of calling back: every
    /// category but `logCalls` enabled (warnings and events matter to the driver, each call
    /// does not).
    pub(crate) fn collecting(instance_name: &str, categories: &[String]) -> Self {
        let categories: Vec<(CString, bool)> = categories
            .iter()
            .map(|c| (c_string(c), c != "logCalls"))
            .collect();
        Logger {
            callback: None,
            environment: std::ptr::null_mut(),
            instance_name: c_string(instance_name),
            initial: categories.iter().map(|(_, on)| *on).collect(),
            categories,
            collected: Some(Mutex::new(Vec::new())),
        }
    }

    /// The messages collected since the last call (none for a logger with a callback).
    pub(crate) fn take(&self) -> Vec<(Status, String)> {
        self.collected
            .as_ref()
            .map(|m| std::mem::take(&mut *m.lock().unwrap_or_else(|e| e.into_inner())))
            .unwrap_or_default()
    }

    /// `fmi2SetDebugLogging` (FMI 2.0.4 §2.1.5): switches the named categories on or off, or
    /// all of them when none is named; `logAll` names every category. The others keep their
    /// setting. Returns the first unknown category name, if any (nothing is changed then).
    pub fn set_debug_logging(&mut self, on: bool, names: &[String]) -> Result<(), String> {
        if let Some(bad) = names.iter().find(|n| {
            !self
                .categories
                .iter()
                .any(|(c, _)| c.to_bytes() == n.as_bytes())
        }) {
            return Err(bad.clone());
        }
        let all = names.is_empty() || names.iter().any(|n| n == "logAll");
        for (c, enabled) in &mut self.categories {
            if all || names.iter().any(|n| c.to_bytes() == n.as_bytes()) {
                *enabled = on;
            }
        }
        Ok(())
    }

    fn enabled(&self, category: &str) -> bool {
        self.categories
            .iter()
            .any(|(c, e)| *e && c.to_bytes() == category.as_bytes())
    }

    /// Whether a debug message of this category would be logged (to skip formatting it).
    pub fn wants(&self, category: &str) -> bool {
        (self.callback.is_some() || self.collected.is_some()) && self.enabled(category)
    }

    /// Logs a message. Errors and fatal errors are always logged; other statuses only when
    /// their category is enabled.
    pub fn log(&self, status: Status, category: &str, message: &str) {
        if status < Status::Error && !self.enabled(category) {
            return;
        }
        if let Some(c) = &self.collected {
            let mut c = c.lock().unwrap_or_else(|e| e.into_inner());
            c.push((status, message.to_owned()));
            return;
        }
        let Some(cb) = self.callback else {
            return;
        };
        let cat = c_string(category);
        let msg = c_string(message);
        // SAFETY: the importer supplied this logger with the FMI 2.0 signature; every string
        // passed is a valid NUL-terminated C string living across the call, and the format
        // "%s" consumes exactly the one variadic argument given.
        unsafe {
            cb(
                self.environment,
                self.instance_name.as_ptr(),
                status.raw(),
                cat.as_ptr(),
                c"%s".as_ptr(),
                msg.as_ptr(),
            );
        }
    }

    /// `fmi2Reset`: every category back to its setting at instantiation.
    pub fn reset(&mut self) {
        for ((_, e), on) in self.categories.iter_mut().zip(&self.initial) {
            *e = *on;
        }
    }
}
