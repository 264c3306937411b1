//! Validation of inputs and steps, status queries, the Error state.

#[allow(unused_imports)]
use super::*;

/// Brings `i` back to Instantiated and clears the log.
pub(super) fn back(i: &Instance<'_>) {
    assert_eq!(i.reset(), Status::Ok, "fmi2Reset: {:?}", i.errors());
    i.clear_log();
}

pub(super) fn set_one(i: &Instance<'_>, v: &Variable, x: f64) -> Status {
    match v.base_type() {
        BaseType::Real => i.set_real(&v.name, x),
        BaseType::Integer => i.set_integer(&v.name, x as i32),
        BaseType::Boolean => i.set_boolean(&v.name, x != 0.0),
    }
}

/// Input validation: unknown value references; setting an output, a fixed parameter after
/// initialisation (a tunable one is accepted then), or a constant (none is declared); non-finite and out-of-range values;
/// every rejection is fmi2Error with a message naming the variable or value, and a rejected
/// call changes nothing.
pub fn input_validation(kit: &Kit) {
    let d = kit.declaration();
    let i = kit.instantiate();
    let api = &kit.api;
    // Unknown value references, per base type, in Initialization Mode.
    for t in [BaseType::Real, BaseType::Integer, BaseType::Boolean] {
        let n = d.count(t) as u32;
        for bad in [n, n + 1000, u32::MAX] {
            let vr = [bad];
            let (mut r, mut k) = ([0.0], [0]);
            for set in [false, true] {
                assert_eq!(i.setup(0.0, None), Status::Ok);
                assert_eq!(i.enter(), Status::Ok);
                // SAFETY: one-element arrays.
                let s = status(unsafe {
                    match (t, set) {
                        (BaseType::Real, false) => {
                            (api.get_real)(i.c(), vr.as_ptr(), 1, r.as_mut_ptr())
                        }
                        (BaseType::Real, true) => (api.set_real)(i.c(), vr.as_ptr(), 1, r.as_ptr()),
                        (BaseType::Integer, false) => {
                            (api.get_integer)(i.c(), vr.as_ptr(), 1, k.as_mut_ptr())
                        }
                        (BaseType::Integer, true) => {
                            (api.set_integer)(i.c(), vr.as_ptr(), 1, k.as_ptr())
                        }
                        (BaseType::Boolean, false) => {
                            (api.get_boolean)(i.c(), vr.as_ptr(), 1, k.as_mut_ptr())
                        }
                        (BaseType::Boolean, true) => {
                            (api.set_boolean)(i.c(), vr.as_ptr(), 1, k.as_ptr())
                        }
                    }
                });
                i.assert_error(
                    s,
                    &[&format!("unknown value reference {bad} for type {t:?}")],
                );
                back(&i);
            }
        }
    }
    // String: no variables at all.
    assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
    let mut sv: [fmi2String; 1] = [std::ptr::null()];
    // SAFETY: one-element arrays.
    let s = status(unsafe { (api.get_string)(i.c(), [0].as_ptr(), 1, sv.as_mut_ptr()) });
    i.assert_error(s, &["unknown value reference 0 for type String"]);
    back(&i);
    let strs = [c"x".as_ptr()];
    // SAFETY: one-element arrays.
    let s = status(unsafe { (api.set_string)(i.c(), [0].as_ptr(), 1, strs.as_ptr()) });
    i.assert_error(s, &["unknown value reference 0 for type String"]);
    back(&i);
    // Outputs cannot be set, in any state where setting is legal.
    for v in d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Output)
    {
        for init in [false, true] {
            if init {
                i.init();
            }
            let s = set_one(&i, v, 0.0);
            i.assert_error(
                s,
                &[&format!("`{}` is an output and cannot be set", v.name)],
            );
            back(&i);
        }
    }
    // Constants: none is declared (the check exists in the FMI layer but cannot be reached).
    assert!(
        d.variables
            .iter()
            .all(|v| v.variability != Variability::Constant),
        "{}: a constant is declared: add a test that setting it is rejected",
        kit.id()
    );
    // Parameters: settable before fmi2ExitInitializationMode (Instantiated and Initialization
    // Mode); after it, fixed ones are rejected and tunable ones (Real only) accepted.
    for v in d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let tunable = match v.variability {
            Variability::Fixed => false,
            Variability::Tunable if v.base_type() == BaseType::Real => true,
            other => panic!(
                "{}: `{}` is a parameter of variability {other:?}",
                kit.id(),
                v.name
            ),
        };
        let x = start_f64(v);
        assert_eq!(
            set_one(&i, v, x),
            Status::Ok,
            "{}: `{}` in Instantiated: {:?}",
            kit.id(),
            v.name,
            i.errors()
        );
        assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
        assert_eq!(
            set_one(&i, v, x),
            Status::Ok,
            "{}: `{}` in Initialization Mode: {:?}",
            kit.id(),
            v.name,
            i.errors()
        );
        assert_eq!(i.exit(), Status::Ok);
        let s = set_one(&i, v, x);
        if tunable {
            assert_eq!(
                s,
                Status::Ok,
                "{}: tunable `{}` in Step Complete: {:?}",
                kit.id(),
                v.name,
                i.errors()
            );
            assert_eq!(
                i.get_real(&v.name),
                x,
                "{}: `{}` read back",
                kit.id(),
                v.name
            );
        } else {
            i.assert_error(
                s,
                &[
                    &format!("`{}` is a fixed parameter", v.name),
                    "fmi2ExitInitializationMode",
                ],
            );
        }
        back(&i);
    }
    // Non-finite values: every Real parameter (Instantiated) and input (Step Complete).
    for v in d.variables.iter().filter(|v| {
        v.base_type() == BaseType::Real
            && matches!(v.causality, Causality::Parameter | Causality::Input)
    }) {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            if v.causality == Causality::Input {
                i.init();
            }
            let s = i.set_real(&v.name, x);
            i.assert_error(
                s,
                &[&format!("`{}` = {x:?}: the value is not finite", v.name)],
            );
            back(&i);
        }
    }
    // Out of range: every variable with min or max, just outside (rejected) and on the bound
    // (accepted).
    let mut bounded = 0;
    for v in d
        .variables
        .iter()
        .filter(|v| v.min.is_some() || v.max.is_some())
    {
        bounded += 1;
        let step = |m: f64| match v.base_type() {
            BaseType::Real => (m.abs() * 1e-9).max(1e-12),
            _ => 1.0,
        };
        for (bound, outside) in [
            (v.min, v.min.map(|m| m - step(m))),
            (v.max, v.max.map(|m| m + step(m))),
        ] {
            let (Some(bound), Some(outside)) = (bound, outside) else {
                continue;
            };
            if v.base_type() == BaseType::Integer
                && (outside < f64::from(i32::MIN) || outside > f64::from(i32::MAX))
            {
                continue;
            }
            assert_eq!(
                set_one(&i, v, bound),
                Status::Ok,
                "{}: `{}` = {bound}: {:?}",
                kit.id(),
                v.name,
                i.errors()
            );
            let s = set_one(&i, v, outside);
            i.assert_error(s, &[&format!("`{}` = ", v.name), "is outside ["]);
            back(&i);
        }
    }
    assert!(
        bounded > 0
            || d.variables
                .iter()
                .all(|v| v.min.is_none() && v.max.is_none())
    );
    // A rejected call changes nothing: [valid new value, NaN] in one fmi2SetReal leaves the
    // first at its start value (read in the Error state, where values are inspectable).
    let params = kit.vars(Causality::Parameter, BaseType::Real);
    if params.len() >= 2 {
        let (a, b) = (params[0], params[1]);
        assert_eq!((i.setup(0.0, None), i.enter()), (Status::Ok, Status::Ok));
        let before = i.get_real(&a.name);
        let s = i.set_reals(&[&a.name, &b.name], &[before + 1.0, f64::NAN]);
        i.assert_error(s, &[&b.name, "not finite"]);
        assert_eq!(
            i.get_real(&a.name).to_bits(),
            before.to_bits(),
            "{}: a rejected fmi2SetReal wrote `{}`",
            kit.id(),
            a.name
        );
        back(&i);
    }
}

/// Step validation: a step <= 0 or non-finite, a communication point not matching the FMU's
/// time, a step past the stop time, a step whose end overflows: each fmi2Error with a message
/// naming the value; a step ending exactly at the stop time is fine; a huge step (1e300 s) is
/// taken or refused at once.
pub fn step_validation(kit: &Kit) {
    let h = kit.step_size();
    for bad in [0.0, -h, -0.0, f64::NAN, f64::INFINITY] {
        let i = kit.initialized();
        let s = i.step(0.0, bad);
        i.assert_error(s, &[&format!("communicationStepSize = {bad}"), "> 0"]);
    }
    for t in [1.0, -h, h, f64::NAN] {
        let i = kit.initialized();
        let s = i.step(t, h);
        i.assert_error(
            s,
            &[
                &format!("currentCommunicationPoint = {t} s"),
                "does not match the FMU's time 0 s",
            ],
        );
    }
    // After steps, the FMU's time is the sum of the steps.
    let i = kit.initialized();
    i.run(3);
    let t = i.time();
    assert_eq!(t.to_bits(), (h + h + h).to_bits());
    let s = i.step(0.0, h);
    i.assert_error(
        s,
        &[
            "currentCommunicationPoint = 0 s",
            &format!("FMU's time {t} s"),
        ],
    );
    // Stop time: steps up to it are fine, past it are rejected.
    let i = kit.instantiate();
    i.init_with(0.0, Some(2.0 * h));
    assert_eq!(i.step(0.0, h), Status::Ok);
    assert_eq!(
        i.step(h, h),
        Status::Ok,
        "{}: the step ending at the stop time: {:?}",
        kit.id(),
        i.errors()
    );
    let s = i.step(2.0 * h, h);
    i.assert_error(s, &["passes the stop time", &format!("{}", 2.0 * h)]);
    let i = kit.instantiate();
    i.init_with(0.0, Some(1.5 * h));
    assert_eq!(i.step(0.0, h), Status::Ok);
    let s = i.step(h, h);
    i.assert_error(s, &["passes the stop time"]);
    // A start time other than 0, and the stop time relative to it.
    let i = kit.instantiate();
    i.init_with(10.0, Some(10.0 + h));
    assert_eq!(i.time(), 10.0);
    assert_eq!(i.step(10.0, h), Status::Ok);
    // Without a stop time, a step whose end overflows (1e308 s + 1e308 s) is refused (it was
    // accepted, and the FMU's time became infinite: its state then serialised with
    // `"time":null`, and no step could follow).
    let i = kit.instantiate();
    i.init_with(1e308, None);
    let s = i.step(1e308, 1e308);
    i.assert_error(
        s,
        &["a step from 1e308 s by 1e308 s ends at inf s", "finite"],
    );
    // A step from 1e200 s by 1e200 s ends at 2e200 s, which is finite: it is not refused as an
    // overflow (the trajectory takes it; an FMU that samples refuses it for its samples).
    let i = kit.instantiate();
    i.init_with(1e200, None);
    let s = i.step(1e200, 1e200);
    assert!(
        s == Status::Ok || !i.errors().iter().any(|e| e.contains("must stay finite")),
        "{}: a step to a finite time refused as an overflow: {:?}",
        kit.id(),
        i.errors()
    );
    // A step of 1e300 s from 0 s is taken at once (the stateless trajectory) or refused with a
    // message (the plant looped over its sensor instants without end).
    let i = kit.instantiate();
    i.init_with(0.0, None);
    let s = i.step(0.0, 1e300);
    if s != Status::Ok {
        i.assert_error(s, &["take shorter communication steps"]);
    }
    // fmi2SetupExperiment rejects a stop time before the start time and non-finite times.
    for (start, stop) in [(1.0, 0.5), (f64::NAN, 1.0), (0.0, f64::INFINITY)] {
        let i = kit.instantiate();
        let s = i.setup(start, Some(stop));
        i.assert_error(s, &["Time = "]);
    }
}

/// Status queries: fmi2LastSuccessfulTime, fmi2Terminated (false); the unavailable ones are
/// fmi2Discard, which does not change the state.
pub fn status_queries(kit: &Kit) {
    let i = kit.initialized();
    i.run(2);
    let h = kit.step_size();
    assert_eq!(i.time(), h + h);
    let api = &kit.api;
    let mut b = -1;
    // SAFETY: valid out pointers.
    unsafe {
        assert_eq!(
            status((api.get_boolean_status)(i.c(), fmi2Terminated, &mut b)),
            Status::Ok
        );
        assert_eq!(b, fmi2False);
        let mut r = 0.0;
        assert_eq!(
            status((api.get_real_status)(i.c(), fmi2DoStepStatus, &mut r)),
            Status::Discard
        );
        assert_eq!(
            status((api.get_boolean_status)(i.c(), fmi2DoStepStatus, &mut b)),
            Status::Discard
        );
        let mut s = fmi2OK;
        assert_eq!(
            status((api.get_status)(i.c(), fmi2DoStepStatus, &mut s)),
            Status::Discard
        );
        let mut k = 0;
        assert_eq!(
            status((api.get_integer_status)(i.c(), fmi2DoStepStatus, &mut k)),
            Status::Discard
        );
        let mut p: fmi2String = std::ptr::null();
        assert_eq!(
            status((api.get_string_status)(i.c(), fmi2PendingStatus, &mut p)),
            Status::Discard
        );
    }
    // Discard leaves the instance in Step Complete.
    assert_eq!(state_of(&i), State::StepComplete);
    assert_eq!(i.step(h + h, h), Status::Ok);
}

/// After fmi2Error the instance is in its Error state: the values can be read (the last ones),
/// simulation functions are illegal, a saved state restores it (and the run continues exactly
/// as without the error), and fmi2Reset brings it back to Instantiated.
pub fn error_state(kit: &Kit) {
    let h = kit.step_size();
    let reference = kit.initialized().run(8);
    let i = kit.initialized();
    let first = i.run(4);
    let saved = i.get_state();
    let before = i.outputs();
    assert_eq!(before, first[4]);
    let s = i.step(i.time(), -1.0);
    i.assert_error(s, &["communicationStepSize"]);
    assert_eq!(state_of(&i), State::Error);
    // Inspection: the last values.
    assert_eq!(i.outputs(), before, "{}: values after fmi2Error", kit.id());
    // Simulation: illegal.
    assert_eq!(i.step(4.0 * h, h), Status::Error);
    assert!(illegal(&i));
    i.clear_log();
    assert_eq!(i.terminate(), Status::Error);
    assert!(illegal(&i));
    i.clear_log();
    // Restore: back to Step Complete, the run continues as the reference.
    assert_eq!(i.set_state(saved), Status::Ok, "{:?}", i.errors());
    let rest = i.run_from(4, 4, h);
    assert_eq!(
        &rest[..],
        &reference[4..],
        "{}: run after restoring from the Error state",
        kit.id()
    );
    let mut saved = saved;
    assert_eq!(i.free_state(&mut saved), Status::Ok);
    // Reset from Error.
    let s = i.step(0.0, h);
    assert_eq!(s, Status::Error);
    assert_eq!(i.reset(), Status::Ok);
    assert_eq!(state_of(&i), State::Instantiated);
    i.init();
    assert_eq!(
        i.run(8),
        reference,
        "{}: run after fmi2Reset from the Error state",
        kit.id()
    );
}

/// A failed output computation leaves nothing non-finite to read: with every Real input set to a
/// huge value in Initialization Mode (where the computation may overflow and must then fail),
/// no `fmi2GetReal`, the failing one or any after it, returns `fmi2OK` or `fmi2Warning` with a
/// non-finite value. Regression: the fmi_calls fuzzer (input in
/// fuzz/regressions/fmi_calls-controller-nan-after-error) found the Controller FMU returning the
/// NaN of its failed computation with `fmi2OK` on the next call, in the Error state.
pub fn failed_outputs_stay_finite(kit: &Kit) {
    let d = kit.declaration();
    let inputs: Vec<u32> = d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Input && v.base_type() == BaseType::Real)
        .map(|v| v.value_reference)
        .collect();
    let all: Vec<u32> = (0..d.count(BaseType::Real) as u32).collect();
    let name = |vr: u32| {
        d.variables
            .iter()
            .find(|v| v.base_type() == BaseType::Real && v.value_reference == vr)
            .map_or("?".to_owned(), |v| v.name.clone())
    };
    // Every input at once, and each input array (by its base name) alone.
    let mut groups: Vec<Vec<u32>> = vec![inputs.clone()];
    let base = |vr: u32| {
        let n = name(vr);
        n.split('[').next().unwrap_or("").to_owned()
    };
    for vr in &inputs {
        match groups[1..].iter_mut().find(|g| base(g[0]) == base(*vr)) {
            Some(g) => g.push(*vr),
            None => groups.push(vec![*vr]),
        }
    }
    for group in &groups {
        for x in [1e300, -1.5e173, 1e155] {
            let i = kit.instantiate();
            assert_eq!(i.setup(0.0, None), Status::Ok);
            assert_eq!(i.enter(), Status::Ok);
            for vr in group {
                // Out of a declared range, refused: the others are still set.
                i.set_reals_vr(&[*vr], &[x]);
            }
            for call in 0..3 {
                let (s, out) = i.get_reals_vr(&all);
                if matches!(s, Status::Ok | Status::Warning)
                    && let Some(k) = out.iter().position(|y| !y.is_finite())
                {
                    panic!(
                        "{} = {x:e}: fmi2GetReal #{call} returned {s:?} with {} = {}",
                        base(group[0]),
                        name(all[k]),
                        out[k]
                    );
                }
            }
            i.free();
        }
    }
}
