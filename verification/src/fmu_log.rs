//! The FMUs' messages. The `fmi` crate passes what an FMU logs to the `log` crate, with the
//! instance name as target (its callbacks carry no environment pointer); this logger keeps the
//! last error or warning of each instance so that a failed call is reported with the FMU's own
//! reason. It is installed once per process (the `log` crate has one global logger); a logger
//! installed by the embedding program wins.
//!
//! Messages are per run: every loop names its instances with a tag unique in the process
//! ([`unique_tag`]), so two runs in one process (threads of a campaign, a library user's two
//! scenarios) never take each other's messages, and a loop forgets its instances' messages when
//! it is dropped ([`forget`]).

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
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

/// A tag unique in this process (`#1`, `#2`, ...), appended to a run's instance names.
pub fn unique_tag() -> String {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    format!("#{}", NEXT.fetch_add(1, Ordering::Relaxed))
}

/// Forgets what the instances `names` logged (their loop is gone).
pub fn forget<'a>(names: impl IntoIterator<Item = &'a str>) {
    if let Ok(mut last) = logger().last.lock() {
        for n in names {
            last.remove(n);
        }
    }
}

/// The number of instances whose message is kept, for tests.
pub fn kept() -> usize {
    logger().last.lock().map_or(0, |l| l.len())
}
