//! The FMUs' messages. The `fmi` crate passes what an FMU logs to the `log` crate, with the
//! instance name as target; this logger keeps the last error or warning of each instance so
//! that a failed call is reported with the FMU's own reason. It is installed once per process
//! (the `log` crate has one global logger); a logger installed by the embedding program wins.

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

struct FmuLog {
    last: Mutex<HashMap<String, String>>,
}

impl log::Log for FmuLog {
    fn enabled(&self, m: &log::Metadata<'_>) -> bool {
        m.level() <= log::Level::Warn
    }

    fn log(&self, r: &log::Record<'_>) {
        if self.enabled(r.metadata())
            && let Ok(mut last) = self.last.lock()
        {
            last.insert(r.target().to_owned(), r.args().to_string());
        }
    }

    fn flush(&self) {}
}

fn logger() -> &'static FmuLog {
    static LOG: OnceLock<&'static FmuLog> = OnceLock::new();
    LOG.get_or_init(|| {
        let l: &'static FmuLog = Box::leak(Box::new(FmuLog {
            last: Mutex::new(HashMap::new()),
        }));
        if log::set_logger(l).is_ok() {
            log::set_max_level(log::LevelFilter::Warn);
        }
        l
    })
}

/// Installs the logger (idempotent).
pub fn install() {
    logger();
}

/// The last error or warning that instance `name` logged, taken.
pub fn take(name: &str) -> Option<String> {
    logger().last.lock().ok()?.remove(name)
}
