//! Data an FMU builds once, on first use (its declaration), freed when its shared library
//! unloads: a master that loads and unloads the library for every run (`fmpy.simulate_fmu` in a
//! parameter sweep) must not lose memory per load. [`Built`] holds the data; the library's
//! unload hook, which [`export_fmu!`](crate::export_fmu) registers (`.fini_array`, run by
//! `dlclose` and at process exit), releases every [`Built`] that [`Slave::built`] lists.
//!
//! [`Slave::built`]: crate::Slave::built

use std::sync::Once;
use std::sync::atomic::{AtomicPtr, Ordering};

/// A value built at the first [`Built::get`], owned until [`Release::release`].
pub struct Built<T> {
    once: Once,
    value: AtomicPtr<T>,
    /// Why the value could not be built (the panic message of the build), if it could not.
    error: AtomicPtr<String>,
}

impl<T> Default for Built<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> Built<T> {
    /// Nothing built yet.
    pub const fn new() -> Self {
        Built {
            once: Once::new(),
            value: AtomicPtr::new(std::ptr::null_mut()),
            error: AtomicPtr::new(std::ptr::null_mut()),
        }
    }

    /// The value, built by `build` at the first call (one thread builds, the others wait).
    /// If `build` panicked, this call and every later one panic with its message (so that
    /// every importer gets the reason, not only the first); also after the value was released
    /// (the library is being unloaded).
    pub fn get(&'static self, build: impl FnOnce() -> T) -> &'static T {
        self.once.call_once(|| {
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(build)) {
                Ok(v) => self
                    .value
                    .store(Box::into_raw(Box::new(v)), Ordering::Release),
                Err(p) => {
                    let why = crate::api::panic_message(&*p);
                    self.error
                        .store(Box::into_raw(Box::new(why)), Ordering::Release);
                }
            }
        });
        let p = self.value.load(Ordering::Acquire);
        if p.is_null() {
            let e = self.error.load(Ordering::Acquire);
            if e.is_null() {
                panic!("used after the library released its data");
            }
            // SAFETY: as for the value below.
            panic!("{}", unsafe { &*e });
        }
        // SAFETY: `p` came from `Box::into_raw` and is freed only by `release`, which the
        // library's unload hook calls when no code of the library can run any more.
        unsafe { &*p }
    }
}

/// What the unload hook releases.
pub trait Release: Sync {
    /// Frees the value, if it was built.
    ///
    /// # Safety
    /// No reference returned by [`Built::get`] may be used afterwards: call it only from the
    /// library's unload hook.
    unsafe fn release(&self);
}

impl<T: Send + Sync> Release for Built<T> {
    unsafe fn release(&self) {
        let p = self.value.swap(std::ptr::null_mut(), Ordering::AcqRel);
        if !p.is_null() {
            // SAFETY: `p` came from `Box::into_raw` in `get` and is swapped out once.
            drop(unsafe { Box::from_raw(p) });
        }
        let e = self.error.swap(std::ptr::null_mut(), Ordering::AcqRel);
        if !e.is_null() {
            // SAFETY: as above.
            drop(unsafe { Box::from_raw(e) });
        }
    }
}

/// Releases what `M` lists in [`Slave::built`](crate::Slave::built); the body of the unload
/// hook of [`export_fmu!`](crate::export_fmu). A panic is caught (it must not unwind out of
/// the hook).
///
/// # Safety
/// As [`Release::release`]: only from the unload hook.
pub unsafe fn release_all<M: crate::Slave>() {
    let _ = std::panic::catch_unwind(|| {
        for b in M::built() {
            // SAFETY: per this function's contract.
            unsafe { b.release() };
        }
    });
}
