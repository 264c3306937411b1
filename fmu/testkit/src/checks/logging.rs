//! The logger contract and `fmi2SetDebugLogging`.

#[allow(unused_imports)]
use super::*;

/// The logger gets the importer's environment, the instance name, the status and category, and
/// a "%s" format with the message as its argument (a `%` in the message is never
/// interpreted); errors are logged with logging off, other messages only when on; a NULL
/// logger never crashes.
pub fn logger_contract(kit: &Kit) {
    // Logging off: mode changes log nothing, errors are logged.
    let i = kit.instantiate_logging(false);
    i.init();
    assert!(
        i.records().is_empty(),
        "{}: logged with logging off: {:?}",
        kit.id(),
        i.records()
    );
    let s = i.set_debug_logging(true, &["%s%d%n%%"]);
    let rs = i.records();
    assert_eq!(s, Status::Error);
    let r = rs.last().expect("an error record");
    assert_eq!(r.instance.as_deref(), Some("instance"));
    assert_eq!(r.status(), Status::Error);
    assert_eq!(r.category.as_deref(), Some("logStatusError"));
    assert!(
        r.text().contains("unknown log category `%s%d%n%%`")
            && r.text().contains("fmi2SetDebugLogging"),
        "{}: the message must name the function and carry `%` verbatim: {r:?}",
        kit.id()
    );
    // Logging on: events (status OK, logEvents) and warnings (logStatusWarning).
    let i = kit.instantiate_logging(true);
    // SAFETY: a live instance; tolerance defined and negative: a warning.
    let w =
        status(unsafe { (kit.api.setup_experiment)(i.c(), fmi2True, -1.0, 0.0, fmi2False, 0.0) });
    assert_eq!(
        w,
        Status::Warning,
        "{}: an invalid tolerance is a warning",
        kit.id()
    );
    assert_eq!(i.enter(), Status::Ok);
    let rs = i.records();
    assert!(
        rs.iter().any(|r| r.status() == Status::Warning
            && r.category.as_deref() == Some("logStatusWarning")
            && r.text().contains("tolerance = -1")),
        "{}: no warning record: {rs:?}",
        kit.id()
    );
    assert!(
        rs.iter().any(|r| r.status() == Status::Ok
            && r.category.as_deref() == Some("logEvents")
            && r.text().contains("Initialization Mode")),
        "{}: no event record: {rs:?}",
        kit.id()
    );
    assert!(
        rs.iter()
            .any(|r| r.text().contains("instantiated `instance`"))
    );
    // The same warning with logging off: the status, no record.
    let i = kit.instantiate_logging(false);
    // SAFETY: as above.
    let w =
        status(unsafe { (kit.api.setup_experiment)(i.c(), fmi2True, -1.0, 0.0, fmi2False, 0.0) });
    assert_eq!(w, Status::Warning);
    assert!(i.records().is_empty());
    // The tolerance must be finite and positive: zero and NaN are ignored with a warning too.
    for tol in [0.0, f64::NAN, f64::INFINITY] {
        let i = kit.instantiate_logging(true);
        // SAFETY: as above.
        let w = status(unsafe {
            (kit.api.setup_experiment)(i.c(), fmi2True, tol, 0.0, fmi2False, 0.0)
        });
        assert_eq!(w, Status::Warning, "{}: tolerance = {tol}", kit.id());
        assert!(
            i.records()
                .iter()
                .any(|r| r.text().contains(&format!("tolerance = {tol} ignored"))),
            "{}: {:?}",
            kit.id(),
            i.records()
        );
    }
    // Two instances: each logs to its own environment (checked by `records`).
    let (a, b) = (kit.instantiate_logging(true), kit.instantiate_logging(true));
    a.init();
    b.init();
    assert!(!a.records().is_empty() && !b.records().is_empty());
    // A NULL logger: a whole run with errors, events, warnings and illegal calls.
    let mut args = kit.args();
    args.logger = false;
    args.logging_on = true;
    let i = kit.instantiate_with(&args);
    // SAFETY: as above.
    let w =
        status(unsafe { (kit.api.setup_experiment)(i.c(), fmi2True, -1.0, 0.0, fmi2False, 0.0) });
    assert_eq!(w, Status::Warning);
    assert_eq!((i.enter(), i.exit()), (Status::Ok, Status::Ok));
    assert_eq!(i.step(0.0, kit.step_size()), Status::Ok);
    assert_eq!(i.step(5.0, kit.step_size()), Status::Error);
    assert_eq!(i.enter(), Status::Error);
    assert_eq!(i.reset(), Status::Ok);
    assert!(i.log().records().is_empty());
}

/// `fmi2SetDebugLogging`: on/off for all categories, single categories (`logCalls`,
/// `logEvents`, `logAll`), an unknown category is fmi2Error naming it; the setting survives
/// across calls.
pub fn debug_logging(kit: &Kit) {
    let cats = |i: &Instance<'_>| -> Vec<String> {
        let c = i.records().into_iter().filter_map(|r| r.category).collect();
        i.clear_log();
        c
    };
    let i = kit.instantiate_logging(false);
    assert_eq!(i.setup(0.0, None), Status::Ok);
    assert!(cats(&i).is_empty());
    // All on.
    assert_eq!(i.set_debug_logging(true, &[]), Status::Ok);
    assert_eq!(i.enter(), Status::Ok);
    let c = cats(&i);
    assert!(c.iter().any(|c| c == "logEvents"), "{}: {c:?}", kit.id());
    assert!(c.iter().any(|c| c == "logCalls"), "{}: {c:?}", kit.id());
    // All off (the call itself is still logged under logCalls, before it takes effect).
    assert_eq!(i.set_debug_logging(false, &[]), Status::Ok);
    assert_eq!(cats(&i), ["logCalls"]);
    assert_eq!(i.exit(), Status::Ok);
    assert!(cats(&i).is_empty());
    // Only logCalls: the calls by name, no events.
    assert_eq!(i.set_debug_logging(true, &["logCalls"]), Status::Ok);
    cats(&i);
    assert_eq!(i.step(0.0, kit.step_size()), Status::Ok);
    let rs = i.records();
    assert!(
        rs.iter().all(|r| r.category.as_deref() == Some("logCalls"))
            && rs.iter().any(|r| r.text() == "fmi2DoStep"),
        "{}: {rs:?}",
        kit.id()
    );
    i.clear_log();
    // Only logEvents (logCalls switched off by name).
    assert_eq!(i.set_debug_logging(false, &["logCalls"]), Status::Ok);
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::Ok);
    cats(&i);
    assert_eq!(i.terminate(), Status::Ok);
    assert_eq!(cats(&i), ["logEvents"]);
    // logAll switches everything on.
    let i = kit.instantiate_logging(false);
    assert_eq!(i.set_debug_logging(true, &["logAll"]), Status::Ok);
    i.init();
    let c = cats(&i);
    assert!(c.iter().any(|c| c == "logEvents") && c.iter().any(|c| c == "logCalls"));
    // Unknown category: fmi2Error naming it, the instance in its Error state.
    let i = kit.initialized();
    let s = i.set_debug_logging(true, &["logEvents", "noSuchCategory"]);
    i.assert_error(s, &["unknown log category `noSuchCategory`"]);
    assert_eq!(i.step(0.0, kit.step_size()), Status::Error);
    assert!(
        illegal(&i),
        "{}: after fmi2Error the instance must be in its Error state",
        kit.id()
    );
    // Every declared category is accepted.
    let i = kit.instantiate();
    for c in &kit.declaration().log_categories {
        assert_eq!(
            i.set_debug_logging(true, &[&c.name]),
            Status::Ok,
            "{}: {}",
            kit.id(),
            c.name
        );
    }
}

/// FMI 2.0.4 §2.1.5: "If loggingOn = fmi2False, debug logging is disabled for the log
/// categories specified in categories": switching one category off (here `logCalls`) must
/// leave the others (here `logEvents`) on.
pub fn debug_logging_category_off(kit: &Kit) {
    let i = kit.instantiate_logging(true);
    assert_eq!(i.set_debug_logging(false, &["logCalls"]), Status::Ok);
    i.clear_log();
    assert_eq!(i.setup(0.0, None), Status::Ok);
    assert_eq!(i.enter(), Status::Ok);
    let rs = i.records();
    assert!(
        rs.iter().all(|r| r.category.as_deref() != Some("logCalls")),
        "{}: logCalls still logged: {rs:?}",
        kit.id()
    );
    assert!(
        rs.iter()
            .any(|r| r.category.as_deref() == Some("logEvents")),
        "{}: fmi2SetDebugLogging(false, [\"logCalls\"]) also switched logEvents off: no event \
         logged by fmi2EnterInitializationMode ({rs:?})",
        kit.id()
    );
}

/// For a model that reports no events of its own (the trajectory, the plant): with logging on,
/// steps log no `logEvents` record, so an importer that shows events is not flooded.
pub fn quiet_steps(kit: &Kit) {
    let i = kit.instantiate_logging(true);
    i.init();
    i.clear_log();
    i.run(5);
    let events: Vec<_> = i
        .records()
        .into_iter()
        .filter(|r| r.category.as_deref() == Some("logEvents"))
        .collect();
    assert!(
        events.is_empty(),
        "{}: events while stepping: {events:?}",
        kit.id()
    );
}
