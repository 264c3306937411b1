//! What the fuzz targets share: an FMU instance driven through its C entry points (the
//! generic functions each FMU library exports, [`aerial_arm_fmi2::Api::of`]) with the testkit's
//! recording logger, and the property every call must keep: no call returns `fmi2Fatal` (in these
//! FMUs only a caught panic does, and no panic must be reachable), and the instance stays safe
//! to free.

use aerial_arm_fmi2::{Api, Described, Slave};
use aerial_arm_fmu_testkit::ffi::{fmi2Component, fmi2FMUstate, fmi2Status};
use aerial_arm_fmu_testkit::log::{Logbook, callbacks};
use aerial_arm_fmus::{ClosedLoop, Controller, Plant, Trajectory};
use aerial_arm_modeldescription::BaseType;
use std::ffi::CString;

pub mod calls;
pub mod state;

/// `fmi2Fatal`.
pub const FATAL: fmi2Status = 4;

/// The FMU of a selector byte: trajectory, controller, plant, closed loop.
pub fn fmu(which: u8) -> (Api, &'static Described) {
    match which % 4 {
        0 => (Api::of::<Trajectory>(), Trajectory::described()),
        1 => (Api::of::<Controller>(), Controller::described()),
        2 => (Api::of::<Plant>(), Plant::described()),
        _ => (Api::of::<ClosedLoop>(), ClosedLoop::described()),
    }
}

/// One instance under fuzzing.
pub struct Fuzzed {
    /// Its functions.
    pub api: Api,
    /// Its declaration.
    pub described: &'static Described,
    /// The component (never NULL).
    pub c: fmi2Component,
    /// What it logged.
    pub book: Box<Logbook>,
    /// FMU states it handed out and not yet freed.
    pub states: Vec<fmi2FMUstate>,
    /// The FMU (selector of [`fmu`]) and the logging switch it was made with.
    made: (u8, bool),
}

impl Fuzzed {
    /// A fresh instance of the FMU `which`, logging on or off.
    pub fn new(which: u8, logging: bool) -> Self {
        let (api, described) = fmu(which);
        let book = Box::<Logbook>::default();
        let cb = callbacks(true, book.environment());
        let guid = CString::new(described.guid.clone()).expect("no NUL in a GUID");
        // SAFETY: valid strings and callbacks for the call; the FMU copies what it keeps.
        let c = unsafe {
            (api.instantiate)(
                c"fuzzed".as_ptr(),
                1,
                guid.as_ptr(),
                std::ptr::null(),
                &cb,
                0,
                i32::from(logging),
            )
        };
        assert!(!c.is_null(), "fmi2Instantiate failed: {:?}", book.records());
        Fuzzed {
            api,
            described,
            c,
            book,
            states: Vec::new(),
            made: (which, logging),
        }
    }

    /// A new instance of the same FMU, made as this one was.
    pub fn twin(&self) -> Self {
        Fuzzed::new(self.made.0, self.made.1)
    }

    /// What the instance goes on with: the status of a 4 ms step from its own time, then the
    /// bits of every Real variable (`fmi2GetReal` over all value references) and its status.
    /// Two instances in the same FMU state give the same.
    pub fn continuation(&self) -> (fmi2Status, fmi2Status, Vec<u64>) {
        let stepped = self.step(0.004);
        let (read, out) = self.reals();
        (stepped, read, out.iter().map(|x| x.to_bits()).collect())
    }

    /// `fmi2GetReal` of every Real variable (all value references): the status and the values.
    fn reals(&self) -> (fmi2Status, Vec<f64>) {
        let n = self.count(BaseType::Real);
        let vrs: Vec<u32> = (0..n as u32).collect();
        let mut out = vec![0.0; n];
        // SAFETY: both arrays hold n elements.
        let s = unsafe { (self.api.get_real)(self.c, vrs.as_ptr(), n, out.as_mut_ptr()) };
        (self.check("fmi2GetReal", s), out)
    }

    /// Checks a status: anything but `fmi2Fatal`.
    pub fn check(&self, what: &str, s: fmi2Status) -> fmi2Status {
        assert!(
            s != FATAL,
            "{what} returned fmi2Fatal (a panic in the FMU): {:?}",
            self.book.records().last()
        );
        s
    }

    /// The number of value references of a base type.
    pub fn count(&self, t: BaseType) -> usize {
        self.described.declaration.count(t)
    }

    /// A value reference from a fuzzed number: mostly valid, some just past the end, one huge.
    pub fn vr(&self, t: BaseType, raw: u16) -> u32 {
        if raw == u16::MAX {
            u32::MAX
        } else {
            u32::from(raw) % (self.count(t) as u32 + 2)
        }
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`, or 0 when refused.
    pub fn time(&self) -> f64 {
        let mut t = 0.0;
        // SAFETY: a live instance and a valid pointer.
        let s = unsafe { (self.api.get_real_status)(self.c, 2, &mut t) };
        self.check("fmi2GetRealStatus", s);
        if s == 0 { t } else { 0.0 }
    }

    /// Setup, enter and exit Initialization Mode (statuses checked, not required OK).
    pub fn init(&self) {
        // SAFETY: a live instance.
        unsafe {
            self.check(
                "fmi2SetupExperiment",
                (self.api.setup_experiment)(self.c, 0, 0.0, 0.0, 0, 0.0),
            );
            self.check(
                "fmi2EnterInitializationMode",
                (self.api.enter_initialization_mode)(self.c),
            );
            self.check(
                "fmi2ExitInitializationMode",
                (self.api.exit_initialization_mode)(self.c),
            );
        }
    }

    /// `fmi2DoStep` from the FMU's time by `h`.
    pub fn step(&self, h: f64) -> fmi2Status {
        self.do_step(self.time(), h, true)
    }

    /// `fmi2DoStep` from `t` by `h`. From the FMU's own time (`own`: `t` is what
    /// `fmi2LastSuccessfulTime` returned), a refusal for the time is the FMU disagreeing with
    /// itself (a composite whose components fell out of step with it, as the closed loop's did
    /// after steps shorter than its resolution): it fails the execution.
    pub fn do_step(&self, t: f64, h: f64, own: bool) -> fmi2Status {
        if own {
            self.book.clear();
        }
        // SAFETY: a live instance.
        let s = self.check("fmi2DoStep", unsafe { (self.api.do_step)(self.c, t, h, 1) });
        if own && s > 1 {
            let records = self.book.records();
            assert!(
                !records
                    .iter()
                    .any(|r| r.text().contains("does not match the FMU's time")),
                "a step from the FMU's own time {t} s by {h} s was refused for its time: {records:?}"
            );
        }
        s
    }

    /// Reads every output (through `fmi2GetReal` and `fmi2GetBoolean`).
    pub fn read_all(&self) {
        let (s, out) = self.reals();
        if s <= 1
            && let Some(k) = out.iter().position(|x| !x.is_finite())
        {
            let name = self
                .described
                .declaration
                .variables
                .iter()
                .find(|v| v.base_type() == BaseType::Real && v.value_reference as usize == k)
                .map_or("?", |v| v.name.as_str());
            panic!(
                "fmi2GetReal returned {s} with a non-finite value: {name} = {} (last messages {:?})",
                out[k],
                self.book.records().iter().rev().take(3).collect::<Vec<_>>()
            );
        }
        let n = self.count(BaseType::Boolean);
        let vrs: Vec<u32> = (0..n as u32).collect();
        let mut out = vec![0; n];
        // SAFETY: both arrays hold n elements.
        let s = unsafe { (self.api.get_boolean)(self.c, vrs.as_ptr(), n, out.as_mut_ptr()) };
        self.check("fmi2GetBoolean", s);
    }

    /// `fmi2GetFMUstate` then `fmi2SerializeFMUstate`: the bytes, if both succeed.
    pub fn serialize(&mut self) -> Option<Vec<u8>> {
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a live instance and valid pointers.
        unsafe {
            if self.check("fmi2GetFMUstate", (self.api.get_fmu_state)(self.c, &mut st)) > 1 {
                return None;
            }
            let mut size = 0usize;
            let ok = self.check(
                "fmi2SerializedFMUstateSize",
                (self.api.serialized_fmu_state_size)(self.c, st, &mut size),
            ) <= 1;
            let mut bytes = vec![0u8; size];
            let ok = ok
                && self.check(
                    "fmi2SerializeFMUstate",
                    (self.api.serialize_fmu_state)(self.c, st, bytes.as_mut_ptr().cast(), size),
                ) <= 1;
            self.check(
                "fmi2FreeFMUstate",
                (self.api.free_fmu_state)(self.c, &mut st),
            );
            ok.then_some(bytes)
        }
    }

    /// `fmi2DeSerializeFMUstate` then, if it succeeded, `fmi2SetFMUstate`; returns whether the
    /// state was set.
    pub fn deserialize_and_set(&mut self, bytes: &[u8]) -> bool {
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a live instance; `bytes` holds `len` bytes.
        unsafe {
            let s = self.check(
                "fmi2DeSerializeFMUstate",
                (self.api.deserialize_fmu_state)(
                    self.c,
                    bytes.as_ptr().cast(),
                    bytes.len(),
                    &mut st,
                ),
            );
            if s > 1 {
                assert!(st.is_null(), "a failed deserialisation created a state");
                return false;
            }
            let set = self.check("fmi2SetFMUstate", (self.api.set_fmu_state)(self.c, st)) <= 1;
            self.check(
                "fmi2FreeFMUstate",
                (self.api.free_fmu_state)(self.c, &mut st),
            );
            set
        }
    }
}

impl Drop for Fuzzed {
    fn drop(&mut self) {
        // SAFETY: the instance is live; the states are its own, freed once; then the instance.
        unsafe {
            for mut st in std::mem::take(&mut self.states) {
                (self.api.free_fmu_state)(self.c, &mut st);
            }
            (self.api.free_instance)(self.c);
        }
    }
}

/// A step below and around the closed loop's resolution (4 ns), from a fuzzed byte `n`:
/// `1 + (n / 8) % 16` ns.
pub fn short_step(n: u8) -> f64 {
    1e-9 * f64::from(1 + (n / 8) % 16)
}

/// A communication step from a fuzzed number: at most 10 ms, so that an execution stays short,
/// or 1e6 s and more as it is: more samples or sensor instants than an FMU takes in one step
/// (refused at once; the plant looped over a step of 1e308 s without end), or a step whose end
/// overflows from a large start time (it put the FMU at an infinite time); zero, negative and
/// non-finite steps kept as they are (error paths).
pub fn step_size(h: f64) -> f64 {
    if h.is_finite() && h > 0.01 && h < 1e6 { 0.01 } else { h }
}
