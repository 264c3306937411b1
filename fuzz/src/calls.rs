//! Random sequences of FMI calls on one instance of an FMU: setters and getters
//! with random value references (valid, just past the end, huge), counts and values (NaN, inf,
//! out of range), fmi2DoStep with random times and steps, the mode changes in any order, FMU
//! states saved, restored, freed, serialised and deserialised, debug logging. No call may
//! return fmi2Fatal (a panic), outputs returned with fmi2OK or fmi2Warning are finite, a state
//! the instance made (saved, or serialised) restores, a step from its own time is not refused
//! for its time, the last state it serialised, restored in place at the end, goes on as in a
//! new instance, and the instance is freed at the end in whatever state it reached.
use aerial_arm_modeldescription::BaseType;
use libfuzzer_sys::arbitrary::{self, Arbitrary};

use crate::{Fuzzed, short_step, step_size};

/// One FMI call.
#[derive(Arbitrary, Debug)]
pub enum Call {
    Setup {
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    },
    Enter,
    Exit,
    Terminate,
    Reset,
    SetReal(Vec<(u16, f64)>),
    SetInteger(Vec<(u16, i32)>),
    SetBoolean(Vec<(u16, bool)>),
    GetReal(Vec<u16>),
    GetInteger(Vec<u16>),
    GetBoolean(Vec<u16>),
    /// A step from the FMU's time (`on_time`) or from a random time.
    Step {
        on_time: bool,
        t: f64,
        h: f64,
    },
    /// `n % 8` steps from the FMU's time: of 4 ms (the controller's period) for `n < 128`, else
    /// of `1 + (n / 8) % 16` ns, below and around the closed loop's resolution (4 ns).
    Steps(u8),
    ReadAll,
    SaveState,
    RestoreState(u8),
    FreeState(u8),
    SerializeRoundTrip,
    Deserialize(Vec<u8>),
    DebugLogging {
        on: bool,
        categories: Vec<u8>,
    },
}

/// One execution: the FMU, the logging switch, the calls.
#[derive(Arbitrary, Debug)]
pub struct Input {
    fmu: u8,
    logging: bool,
    calls: Vec<Call>,
}

const CATEGORIES: [&std::ffi::CStr; 8] = [
    c"logStatusError",
    c"logStatusFatal",
    c"logStatusWarning",
    c"logStatusDiscard",
    c"logEvents",
    c"logCalls",
    c"logAll",
    c"noSuchCategory",
];

/// Runs one execution on one of `fmus` (selector bytes of [`crate::fmu`]).
pub fn run(fmus: &[u8], input: Input) {
    let mut f = Fuzzed::new(fmus[usize::from(input.fmu) % fmus.len()], input.logging);
    // The state of the last serialised round trip, compared at the end with a new instance
    // (once an execution: the new instance, built afresh, costs about as much as the calls).
    let mut last_round_trip = None;
    for call in input.calls.iter().take(64) {
        let (api, c) = (f.api, f.c);
        // SAFETY (every call below): a live instance; every array holds the count passed.
        unsafe {
            match call {
                Call::Setup {
                    tolerance,
                    start,
                    stop,
                } => {
                    f.check(
                        "fmi2SetupExperiment",
                        (api.setup_experiment)(
                            c,
                            i32::from(tolerance.is_some()),
                            tolerance.unwrap_or(0.0),
                            *start,
                            i32::from(stop.is_some()),
                            stop.unwrap_or(0.0),
                        ),
                    );
                }
                Call::Enter => {
                    f.check(
                        "fmi2EnterInitializationMode",
                        (api.enter_initialization_mode)(c),
                    );
                }
                Call::Exit => {
                    f.check(
                        "fmi2ExitInitializationMode",
                        (api.exit_initialization_mode)(c),
                    );
                }
                Call::Terminate => {
                    f.check("fmi2Terminate", (api.terminate)(c));
                }
                Call::Reset => {
                    f.check("fmi2Reset", (api.reset)(c));
                }
                Call::SetReal(v) => {
                    let vrs: Vec<u32> = v.iter().map(|(r, _)| f.vr(BaseType::Real, *r)).collect();
                    let x: Vec<f64> = v.iter().map(|(_, x)| *x).collect();
                    f.check(
                        "fmi2SetReal",
                        (api.set_real)(c, vrs.as_ptr(), vrs.len(), x.as_ptr()),
                    );
                }
                Call::SetInteger(v) => {
                    let vrs: Vec<u32> =
                        v.iter().map(|(r, _)| f.vr(BaseType::Integer, *r)).collect();
                    let x: Vec<i32> = v.iter().map(|(_, x)| *x).collect();
                    f.check(
                        "fmi2SetInteger",
                        (api.set_integer)(c, vrs.as_ptr(), vrs.len(), x.as_ptr()),
                    );
                }
                Call::SetBoolean(v) => {
                    let vrs: Vec<u32> =
                        v.iter().map(|(r, _)| f.vr(BaseType::Boolean, *r)).collect();
                    let x: Vec<i32> = v.iter().map(|(_, x)| i32::from(*x)).collect();
                    f.check(
                        "fmi2SetBoolean",
                        (api.set_boolean)(c, vrs.as_ptr(), vrs.len(), x.as_ptr()),
                    );
                }
                Call::GetReal(v) => {
                    let vrs: Vec<u32> = v.iter().map(|r| f.vr(BaseType::Real, *r)).collect();
                    let mut out = vec![0.0; vrs.len()];
                    let s = f.check(
                        "fmi2GetReal",
                        (api.get_real)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
                    );
                    if s <= 1 {
                        assert!(
                            out.iter().all(|x| x.is_finite()),
                            "non-finite value with {s}"
                        );
                    }
                }
                Call::GetInteger(v) => {
                    let vrs: Vec<u32> = v.iter().map(|r| f.vr(BaseType::Integer, *r)).collect();
                    let mut out = vec![0; vrs.len()];
                    f.check(
                        "fmi2GetInteger",
                        (api.get_integer)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
                    );
                }
                Call::GetBoolean(v) => {
                    let vrs: Vec<u32> = v.iter().map(|r| f.vr(BaseType::Boolean, *r)).collect();
                    let mut out = vec![0; vrs.len()];
                    f.check(
                        "fmi2GetBoolean",
                        (api.get_boolean)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
                    );
                }
                Call::Step { on_time, t, h } => {
                    let t = if *on_time { f.time() } else { *t };
                    f.do_step(t, step_size(*h), *on_time);
                }
                Call::Steps(n) => {
                    let h = if *n < 128 { 0.004 } else { short_step(*n) };
                    for _ in 0..n % 8 {
                        if f.step(h) > 1 {
                            break;
                        }
                    }
                }
                Call::ReadAll => f.read_all(),
                Call::SaveState => {
                    if f.states.len() < 4 {
                        let mut st = std::ptr::null_mut();
                        if f.check("fmi2GetFMUstate", (api.get_fmu_state)(c, &mut st)) <= 1 {
                            f.states.push(st);
                        }
                    }
                }
                Call::RestoreState(k) => {
                    if !f.states.is_empty() {
                        // A state this instance made restores, whatever happened since.
                        let st = f.states[usize::from(*k) % f.states.len()];
                        f.book.clear();
                        let s = f.check("fmi2SetFMUstate", (api.set_fmu_state)(c, st));
                        assert!(s <= 1, "its own FMU state refused: {:?}", f.book.records());
                    }
                }
                Call::FreeState(k) => {
                    if !f.states.is_empty() {
                        let mut st = f.states.remove(usize::from(*k) % f.states.len());
                        f.check("fmi2FreeFMUstate", (api.free_fmu_state)(c, &mut st));
                    }
                }
                Call::SerializeRoundTrip => {
                    // A state it serialised deserialises and restores.
                    if let Some(bytes) = f.serialize() {
                        f.book.clear();
                        let set = f.deserialize_and_set(&bytes);
                        assert!(
                            set,
                            "its own serialised state refused: {:?}",
                            f.book.records()
                        );
                        last_round_trip = Some(bytes);
                    }
                }
                Call::Deserialize(bytes) => {
                    f.deserialize_and_set(bytes);
                }
                Call::DebugLogging { on, categories } => {
                    let cats: Vec<*const std::ffi::c_char> = categories
                        .iter()
                        .take(8)
                        .map(|k| CATEGORIES[usize::from(*k) % CATEGORIES.len()].as_ptr())
                        .collect();
                    f.check(
                        "fmi2SetDebugLogging",
                        (api.set_debug_logging)(c, i32::from(*on), cats.len(), cats.as_ptr()),
                    );
                }
            }
        }
    }
    // The last state it serialised, restored in place (the model built like the instance's
    // own, whatever it ran since), goes on as in a new instance (built afresh).
    if let Some(bytes) = last_round_trip {
        f.book.clear();
        assert!(
            f.deserialize_and_set(&bytes),
            "its own serialised state refused: {:?}",
            f.book.records()
        );
        let mut fresh = f.twin();
        assert!(
            fresh.deserialize_and_set(&bytes),
            "a new instance refused the state: {:?}",
            fresh.book.records()
        );
        let (here, there) = (f.continuation(), fresh.continuation());
        assert!(
            here == there,
            "a state restored in place goes on other than in a new instance: statuses {:?} and \
             {:?} ({:?} / {:?})",
            (here.0, here.1),
            (there.0, there.1),
            f.book.records().last(),
            fresh.book.records().last()
        );
    }
}
