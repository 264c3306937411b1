//! FMU state: save, restore, serialize, and corrupt or foreign states.

#[allow(unused_imports)]
use super::*;

/// Save/restore replays bit for bit: run `n` steps, save, run `m` recording the outputs,
/// restore, run `m` again: identical. Then serialize -> deserialize -> set into a *fresh*
/// instance (Instantiated): identical again, and its state serializes to the same bytes.
pub fn state_round_trip(kit: &Kit, n: usize, m: usize) {
    let h = kit.step_size();
    let a = kit.initialized();
    a.run(n);
    let mut s = a.get_state();
    let first = a.run_from(n, m, h);
    assert_eq!(a.set_state(s), Status::Ok, "{:?}", a.errors());
    assert_eq!(state_of(&a), State::StepComplete);
    let again = a.run_from(n, m, h);
    assert_eq!(first, again, "{}: replay after fmi2SetFMUstate", kit.id());
    // The outputs must actually change, or the comparison proves little.
    assert_ne!(
        first[0],
        first[m],
        "{}: outputs do not change over the run",
        kit.id()
    );
    let bytes = a.serialize(s);
    assert_eq!(a.free_state(&mut s), Status::Ok);
    assert!(s.is_null());
    // Into a fresh instance, never initialised.
    let b = kit.instantiate();
    b.restore_bytes(&bytes);
    assert_eq!(b.time().to_bits(), (0..n).fold(0.0, |t, _| t + h).to_bits());
    assert_eq!(
        b.state_bytes(),
        bytes,
        "{}: a restored state serializes differently",
        kit.id()
    );
    let replay = b.run_from(n, m, h);
    assert_eq!(
        first,
        replay,
        "{}: replay after serialize/deserialize",
        kit.id()
    );
    // Restored twice from the same bytes in one instance.
    b.restore_bytes(&bytes);
    assert_eq!(b.run_from(n, m, h), first);
}

/// `fmi2GetFMUstate` with a non-NULL `*state` overwrites it in place; so does
/// `fmi2DeSerializeFMUstate`; `fmi2FreeFMUstate` sets it to NULL; a state serialized with a
/// wrong size is refused.
pub fn state_overwrite_and_free(kit: &Kit) {
    let h = kit.step_size();
    let i = kit.initialized();
    let mut s = i.get_state();
    let at0 = s;
    // Serialised once (the FMU may keep the bytes with the state), then overwritten: the
    // bytes must then be the new state's, not the kept ones.
    let bytes0 = i.serialize(s);
    i.run(3);
    let t3 = i.time();
    assert_eq!(i.get_state_into(&mut s), Status::Ok);
    let bytes3 = i.serialize(s);
    assert_ne!(
        bytes3,
        bytes0,
        "{}: an overwritten state serializes as the old one",
        kit.id()
    );
    assert_eq!(
        bytes3,
        i.state_bytes(),
        "{}: an overwritten state serializes as a fresh one of the same instant",
        kit.id()
    );
    assert_eq!(
        s,
        at0,
        "{}: fmi2GetFMUstate must overwrite the given state",
        kit.id()
    );
    i.run_from(3, 2, h);
    assert_eq!(i.set_state(s), Status::Ok);
    assert_eq!(
        i.time(),
        t3,
        "{}: the overwritten state is the later one",
        kit.id()
    );
    // Deserialize into the existing state.
    let j = kit.initialized();
    let b0 = j.state_bytes();
    assert_eq!(i.deserialize_into(&b0, &mut s), Status::Ok);
    assert_eq!(
        s,
        at0,
        "{}: fmi2DeSerializeFMUstate must overwrite the given state",
        kit.id()
    );
    assert_eq!(i.set_state(s), Status::Ok);
    assert_eq!(i.time(), 0.0);
    // Serialize with a wrong size.
    let mut size = 0;
    // SAFETY: a state of this FMU and valid pointers.
    unsafe {
        assert_eq!(
            status((kit.api.serialized_fmu_state_size)(i.c(), s, &mut size)),
            Status::Ok
        );
        let mut buf = vec![0 as c_char; size + 1];
        let r = status((kit.api.serialize_fmu_state)(
            i.c(),
            s,
            buf.as_mut_ptr(),
            size + 1,
        ));
        i.assert_error(
            r,
            &[
                &format!("size = {}", size + 1),
                &format!("has {size} bytes"),
            ],
        );
    }
    back(&i);
    // Free: NULL afterwards; freeing NULL again is fine.
    assert_eq!(i.free_state(&mut s), Status::Ok);
    assert!(
        s.is_null(),
        "{}: fmi2FreeFMUstate must set the state to NULL",
        kit.id()
    );
    assert_eq!(i.free_state(&mut s), Status::Ok);
    // States outlive the instance that made them and can be freed by another one.
    let k = kit.initialized();
    let mut orphan = k.get_state();
    k.free();
    assert_eq!(i.set_state(orphan), Status::Ok);
    assert_eq!(i.free_state(&mut orphan), Status::Ok);
}

/// Corrupt and foreign serialized states are rejected with fmi2Error and a message, leaving a
/// given state untouched: a flipped payload byte, truncation (in the payload, inside the
/// header, empty), a wrong magic, an unsupported format version, a payload that does not
/// parse, a blob of another FMU (`foreign`), and another FMU's blob with its GUID forged to
/// this one's. A state pointer of another FMU is rejected by fmi2SetFMUstate.
pub fn corrupt_states(kit: &Kit, foreign: &Kit) {
    let i = kit.initialized();
    i.run(3);
    let good = i.state_bytes();
    let f = foreign.initialized();
    f.run(2);
    let alien = f.state_bytes();
    let mut flipped = good.clone();
    let k = blob::HEADER_LEN + (good.len() - blob::HEADER_LEN) / 2;
    flipped[k] ^= 0x20;
    let mut magic = good.clone();
    magic[0] = b'X';
    let mut padded = good.clone();
    padded.push(b' ');
    let forged_guid = blob::forge(&alien, foreign.guid(), kit.guid());
    let mut cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        ("flipped byte", flipped, vec!["checksum"]),
        (
            "truncated by one",
            good[..good.len() - 1].to_vec(),
            vec!["truncated"],
        ),
        (
            "truncated to half",
            good[..good.len() / 2].to_vec(),
            vec!["truncated"],
        ),
        ("truncated header", good[..10].to_vec(), vec!["bad header"]),
        ("empty", Vec::new(), vec!["bad header"]),
        ("padded", padded, vec!["truncated or padded"]),
        ("wrong magic", magic, vec!["bad header"]),
        (
            "version 2",
            blob::frame(blob::payload(&good), 2),
            vec!["format 2 is not supported"],
        ),
        (
            "not JSON",
            blob::frame(b"{\"guid\": 1", 1),
            vec!["does not parse"],
        ),
        (
            "empty object",
            blob::frame(b"{}", 1),
            vec!["does not parse"],
        ),
        (
            "foreign FMU",
            alien.clone(),
            vec!["belongs to another FMU", foreign.guid()],
        ),
        ("foreign, GUID forged", forged_guid, vec!["do not fit"]),
    ];
    // Forged payloads that parse: each value array and each array of set flags one element
    // too long, a tolerance that is not > 0, a time past the stop time or before the start
    // time.
    let longer = |key: &'static str, k: Option<usize>, x: serde_json::Value| {
        blob::edit(&good, move |v| {
            let a = &mut v["values"][key];
            let a = match k {
                Some(k) => &mut a[k],
                None => a,
            };
            a.as_array_mut().expect("an array").push(x);
        })
    };
    for (what, key, k, x) in [
        ("a Real too many", "real", None, serde_json::json!(0.0)),
        ("an Integer too many", "integer", None, serde_json::json!(0)),
        (
            "a Boolean too many",
            "boolean",
            None,
            serde_json::json!(false),
        ),
        (
            "a Real set flag too many",
            "set",
            Some(0),
            serde_json::json!(false),
        ),
        (
            "an Integer set flag too many",
            "set",
            Some(1),
            serde_json::json!(false),
        ),
        (
            "a Boolean set flag too many",
            "set",
            Some(2),
            serde_json::json!(false),
        ),
    ] {
        cases.push((what, longer(key, k, x), vec!["do not fit"]));
    }
    for tol in [-1.0, 0.0] {
        let forged = blob::edit(&good, |v| v["tolerance"] = serde_json::json!(tol));
        cases.push((
            "tolerance not > 0",
            forged,
            vec!["tolerance", "not finite and > 0"],
        ));
    }
    let past_stop = blob::edit(&good, |v| {
        let t = v["time"].as_f64().expect("a time");
        v["stop_time"] = serde_json::json!(t / 2.0);
    });
    cases.push(("time past the stop time", past_stop, vec!["is outside"]));
    // Before the start time, with a stop time and without one.
    for stop in [Some(1e3), None] {
        let before_start = blob::edit(&good, |v| {
            let t = v["time"].as_f64().expect("a time");
            v["start_time"] = serde_json::json!(t + 1.0);
            v["stop_time"] = serde_json::json!(stop);
        });
        cases.push((
            "time before the start time",
            before_start,
            vec!["is outside"],
        ));
    }
    let no_model = blob::edit(&good, |v| v["model"] = serde_json::Value::Null);
    cases.push((
        "a simulating state without its model",
        no_model,
        vec!["no model state for a simulating instance"],
    ));
    // A header and nothing after it: the header reads, the empty payload does not parse.
    cases.push((
        "an empty payload",
        blob::frame(b"", 1),
        vec!["does not parse"],
    ));
    let j = kit.initialized();
    for (what, bytes, needles) in cases {
        let mut keep = j.get_state();
        let before = keep;
        j.clear_log();
        let s = j.deserialize_into(&bytes, &mut keep);
        assert_eq!(s, Status::Error, "{}: {what} accepted", kit.id());
        let errors = j.errors();
        assert!(
            errors.iter().any(|m| needles.iter().all(|n| m.contains(n))),
            "{}: {what}: no message with {needles:?}: {errors:?}",
            kit.id()
        );
        assert_eq!(
            keep,
            before,
            "{}: {what}: the given state pointer changed",
            kit.id()
        );
        back(&j);
        j.init();
        // The kept state is intact.
        assert_eq!(
            j.set_state(keep),
            Status::Ok,
            "{}: {what}: {:?}",
            kit.id(),
            j.errors()
        );
        assert_eq!(j.free_state(&mut keep), Status::Ok);
        // A NULL state stays NULL.
        let (s, p) = j.deserialize(&bytes);
        assert_eq!(
            (s, p.is_null()),
            (Status::Error, true),
            "{}: {what}",
            kit.id()
        );
        back(&j);
        j.init();
    }
    // Forged payloads that hold a valid state and must be accepted: a tolerance > 0; the time
    // at the stop time, and past it by half the communication-point tolerance
    // 1e-9 (1 + |stop|), near t = 0 and near t = 100 s (where its relative part dominates).
    let late = kit.instantiate();
    late.init_with(100.0, None);
    late.run(3);
    let good_late = late.state_bytes();
    let stop_before = |b: &[u8], by: f64| {
        blob::edit(b, move |v| {
            let t = v["time"].as_f64().expect("a time");
            v["stop_time"] = serde_json::json!(t - by * 1e-9 * (1.0 + t.abs()));
        })
    };
    let accepted = [
        (
            "a tolerance of 1e-6",
            blob::edit(&good, |v| v["tolerance"] = serde_json::json!(1e-6)),
        ),
        ("the time at the stop time", stop_before(&good, 0.0)),
        ("the time just past the stop time", stop_before(&good, 0.5)),
        (
            "the time at the stop time, 100 s",
            stop_before(&good_late, 0.0),
        ),
        (
            "the time just past the stop time, 100 s",
            stop_before(&good_late, 0.5),
        ),
    ];
    for (what, bytes) in accepted {
        let (s, mut p) = j.deserialize(&bytes);
        assert_eq!(
            s,
            Status::Ok,
            "{}: {what} refused: {:?}",
            kit.id(),
            j.errors()
        );
        assert_eq!(j.free_state(&mut p), Status::Ok);
    }
    // A state pointer made by another FMU: its magic (derived from the GUID) tells it apart.
    let mut alien_state = f.get_state();
    let s = j.set_state(alien_state);
    j.assert_error(s, &["not created by this FMU"]);
    assert_eq!(f.free_state(&mut alien_state), Status::Ok);
}
