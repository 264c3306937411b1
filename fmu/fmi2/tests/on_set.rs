//! When the glue calls [`Slave::on_set`] ("after the importer set a parameter before
//! initialisation", e.g. the FMUs' `preset`, which rewrites the defaults of the parameters that
//! follow it): for every parameter set in Instantiated or Initialization Mode (FMI 2.0.4
//! §2.2.7, fixed and tunable alike), never for an input, and never for a tunable parameter set
//! between steps (the model exists by then and has read its parameters: a preset's followers
//! must not be rewritten under it).
//!
//! The FMUs of this project cannot tell: their only `on_set` reacts to `preset`, a fixed
//! Integer parameter that cannot be set after initialisation. So the model here counts the
//! calls it gets, in two outputs of its own.

use std::sync::OnceLock;

use aerial_arm_fmi2::{Described, Embedded, Slave, SlaveError, Values};
use aerial_arm_modeldescription::{BaseType, Builder};

/// A model that does nothing but count the `on_set` calls.
struct Recorder;

/// Value references of the recorder's variables (in the order they are declared).
struct Vars {
    fixed: u32,
    tunable: u32,
    input: u32,
    calls: u32,
    last: u32,
}

fn vars() -> &'static (Described, Vars) {
    static D: OnceLock<(Described, Vars)> = OnceLock::new();
    D.get_or_init(|| {
        let mut b = Builder::new("OnSetRecorder", "OnSetRecorder", "counts on_set calls");
        let fixed = b.parameter("fixed", "1", 1.0, "a fixed parameter");
        let tunable = b.tunable_parameter_in("tunable", "1", 2.0, None, None, "a tunable one");
        let input = b.inputs("u", "1", &[0.0], "an input")[0];
        let calls = b.output("calls", "1", false, "on_set calls so far");
        let last = b.output(
            "last",
            "1",
            false,
            "value reference of the last on_set call",
        );
        let v = Vars {
            fixed,
            tunable,
            input,
            calls,
            last,
        };
        (Described::new(b.finish()), v)
    })
}

impl Slave for Recorder {
    fn described() -> &'static Described {
        &vars().0
    }
    /// Refuses a negative `fixed` (values that no model can be built from).
    fn build(values: &Values, _start_time: f64) -> Result<Self, SlaveError> {
        if values.real(vars().1.fixed) < 0.0 {
            return Err(SlaveError::error("fixed < 0"));
        }
        Ok(Recorder)
    }
    fn calculate(&mut self, _values: &mut Values, _time: f64) -> Result<(), SlaveError> {
        Ok(())
    }
    fn do_step(&mut self, _values: &mut Values, _time: f64, _h: f64) -> Result<(), SlaveError> {
        Ok(())
    }
    fn on_set(values: &mut Values, t: BaseType, vr: u32) {
        let v = &vars().1;
        assert_eq!(t, BaseType::Real, "the recorder has Real variables only");
        values.real[v.calls as usize] += 1.0;
        values.real[v.last as usize] = f64::from(vr);
    }
    fn save(&self) -> Vec<u8> {
        Vec::new()
    }
    fn restore(&mut self, _state: &[u8]) -> Result<(), SlaveError> {
        Ok(())
    }
}

/// The recorder's (calls, last) outputs.
fn calls(e: &mut Embedded<Recorder>) -> (f64, f64) {
    let v = &vars().1;
    let mut out = [0.0; 2];
    e.get_real(&[v.calls, v.last], &mut out).unwrap();
    (out[0], out[1])
}

#[test]
fn on_set_follows_each_parameter_set_before_initialisation_and_nothing_else() {
    let v = &vars().1;
    let mut e = Embedded::<Recorder>::new("recorder");
    // Instantiated: both parameters, each call once, in order; the input none.
    e.set_real(&[v.tunable, v.fixed], &[3.0, 4.0]).unwrap();
    e.set_real(&[v.input], &[5.0]).unwrap();
    e.setup_experiment(None, 0.0, None).unwrap();
    e.enter_initialization_mode().unwrap();
    assert_eq!(calls(&mut e), (2.0, f64::from(v.fixed)), "Instantiated");
    // Initialization Mode: the same.
    e.set_real(&[v.input], &[6.0]).unwrap();
    assert_eq!(
        calls(&mut e),
        (2.0, f64::from(v.fixed)),
        "input in Initialization Mode"
    );
    e.set_real(&[v.tunable], &[7.0]).unwrap();
    assert_eq!(
        calls(&mut e),
        (3.0, f64::from(v.tunable)),
        "Initialization Mode"
    );
    e.exit_initialization_mode().unwrap();
    // Step Complete: the tunable parameter and the input may be set; neither calls on_set.
    e.do_step(0.0, 0.1).unwrap();
    e.set_real(&[v.tunable], &[8.0]).unwrap();
    e.set_real(&[v.input], &[9.0]).unwrap();
    e.do_step(0.1, 0.1).unwrap();
    assert_eq!(calls(&mut e), (3.0, f64::from(v.tunable)), "Step Complete");
    // The values were written all the same.
    let mut out = [0.0; 3];
    e.get_real(&[v.fixed, v.tunable, v.input], &mut out)
        .unwrap();
    assert_eq!(out, [4.0, 8.0, 9.0]);
}

/// A step may start before the start time by less than the step's time tolerance (1e-9 (1 +
/// |t|) s), and so end before it: the state saved there restores. (The restore refused it,
/// "the FMU state's time -2.7e-11 s is outside [0 s, inf s]": found by fmi_calls once it
/// required an instance's own states to restore.)
#[test]
fn a_state_just_before_the_start_time_restores() {
    let mut e = Embedded::<Recorder>::new("recorder");
    e.setup_experiment(None, 0.0, None).unwrap();
    e.enter_initialization_mode().unwrap();
    e.exit_initialization_mode().unwrap();
    e.do_step(-5e-10, 1e-10).unwrap();
    assert!(e.time() < 0.0);
    let saved = e.save().unwrap();
    e.restore(&saved).unwrap();
    assert_eq!(e.time(), -5e-10 + 1e-10);
    // Beyond the tolerance, a forged one is refused.
    let at = saved.find("\"time\":").unwrap() + 7;
    let end = at + saved[at..].find(',').unwrap();
    let forged = format!("{}-1e-8{}", &saved[..at], &saved[end..]);
    let why = e.restore(&forged).unwrap_err().message;
    assert!(why.contains("is outside [0 s, inf s]"), "{why}");
}

/// A state saved in Initialization Mode after a parameter was set to a value that no model can
/// be built from restores, and fails where the saved instance would have: at its next
/// computation. (It was refused, and could not be serialised: found by fmi_calls with an
/// own-state-restores property, for the plant's `links[2].inertia`.)
#[test]
fn a_state_with_values_no_model_takes_restores_before_initialisation_ends() {
    let v = &vars().1;
    let mut e = Embedded::<Recorder>::new("recorder");
    e.setup_experiment(None, 0.0, None).unwrap();
    e.enter_initialization_mode().unwrap();
    calls(&mut e); // builds the model
    e.set_real(&[v.fixed], &[-1.0]).unwrap();
    let saved = e.save().unwrap();
    let mut r = Embedded::<Recorder>::new("restored");
    r.restore(&saved).unwrap();
    for i in [&mut e, &mut r] {
        let mut out = [0.0];
        let why = i.get_real(&[v.calls], &mut out).unwrap_err().message;
        assert!(why.contains("fixed < 0"), "{why}");
    }
    // In the error state that fmi2ExitInitializationMode leaves with such values, the same.
    let mut e = Embedded::<Recorder>::new("recorder");
    e.setup_experiment(None, 0.0, None).unwrap();
    e.enter_initialization_mode().unwrap();
    calls(&mut e);
    e.set_real(&[v.fixed], &[-1.0]).unwrap();
    assert!(e.exit_initialization_mode().is_err());
    let saved = e.save().unwrap();
    let mut r = Embedded::<Recorder>::new("restored");
    r.restore(&saved).unwrap();
    let mut out = [0.0];
    r.get_real(&[v.fixed], &mut out).unwrap();
    assert_eq!(out, [-1.0]);
}
