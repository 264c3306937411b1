//! fmi2DeSerializeFMUstate with random blobs and with mutated valid ones: a state of a real run
//! (0 to 7 steps of 4 ms, made once per process) serialised, then bytes flipped, the blob
//! truncated or overwritten, its length field and checksum recomputed or not (so that mutations
//! reach the JSON payload behind the header), deserialised into a fresh instance. A state that is
//! accepted must then simulate: set, stepped, read, without fmi2Fatal and with finite outputs.
//! (fmi_calls deserialises into instances in every state.)

use std::cell::RefCell;
use std::collections::HashMap;

use libfuzzer_sys::arbitrary::{self, Arbitrary};

use crate::Fuzzed;

/// The bytes given to fmi2DeSerializeFMUstate.
#[derive(Arbitrary, Debug)]
pub enum Blob {
    Raw(Vec<u8>),
    Mutated {
        /// `(offset, xor)`: the offset taken modulo the blob's length.
        flips: Vec<(u32, u8)>,
        /// Bytes written over the payload at an offset.
        splice: Option<(u32, Vec<u8>)>,
        truncate: Option<u16>,
        fix_length: bool,
        fix_checksum: bool,
    },
}

/// One execution.
#[derive(Arbitrary, Debug)]
pub struct Input {
    fmu: u8,
    steps: u8,
    blob: Blob,
}

/// Header: magic (8), version (4), payload length (8), CRC-32 of the payload (4).
const HEADER: usize = 24;

thread_local! {
    /// The valid blob of each (FMU, steps), made once: an execution then costs a mutation and
    /// a deserialisation, not a simulation.
    static BLOBS: RefCell<HashMap<(u8, u8), Vec<u8>>> = RefCell::new(HashMap::new());
}

/// The state of the FMU after `steps % 8` steps of 4 ms and, for `steps >= 128`, one of
/// `1 + (steps / 8) % 16` ns (below and around the closed loop's resolution, 4 ns), serialised.
/// A state the FMU made must serialise: a refusal fails the execution.
fn valid_blob(fmu: u8, steps: u8) -> Vec<u8> {
    BLOBS.with(|b| {
        b.borrow_mut()
            .entry((fmu, steps))
            .or_insert_with(|| {
                let mut f = Fuzzed::new(fmu, false);
                f.init();
                for _ in 0..steps % 8 {
                    f.step(0.004);
                }
                if steps >= 128 {
                    f.step(crate::short_step(steps));
                }
                f.serialize().unwrap_or_else(|| {
                    panic!(
                        "the FMU's own state (steps {steps}) does not serialise: {:?}",
                        f.book.records()
                    )
                })
            })
            .clone()
    })
}

/// Runs one execution on one of `fmus` (selector bytes of [`crate::fmu`]).
pub fn run(fmus: &[u8], input: Input) {
    let (fmu, steps) = (fmus[usize::from(input.fmu) % fmus.len()], input.steps);
    let bytes = match input.blob {
        Blob::Raw(b) => b,
        Blob::Mutated {
            flips,
            splice,
            truncate,
            fix_length,
            fix_checksum,
        } => {
            let mut b = valid_blob(fmu, steps);
            let n = b.len() as u32;
            for (at, x) in flips.iter().take(16) {
                b[(*at % n) as usize] ^= *x;
            }
            if let Some((at, data)) = splice {
                let at = (at as usize) % b.len();
                for (k, x) in data.iter().take(64).enumerate() {
                    if let Some(y) = b.get_mut(at + k) {
                        *y = *x;
                    }
                }
            }
            if let Some(t) = truncate {
                b.truncate(usize::from(t) % (b.len() + 1));
            }
            if b.len() >= HEADER {
                if fix_length {
                    let len = (b.len() - HEADER) as u64;
                    b[12..20].copy_from_slice(&len.to_le_bytes());
                }
                if fix_checksum {
                    let crc = crc32fast::hash(&b[HEADER..]);
                    b[20..24].copy_from_slice(&crc.to_le_bytes());
                }
            }
            b
        }
    };
    // For a failing input's post-mortem: the bytes given to the deserialiser, and the valid
    // blob they were mutated from.
    if let Some(path) = std::env::var_os("AERIAL_ARM_FUZZ_DUMP") {
        let _ = std::fs::write(&path, &bytes);
        let mut p = path;
        p.push(".valid");
        let _ = std::fs::write(p, valid_blob(fmu, steps));
    }
    // Into a fresh instance (fmi_calls deserialises into instances in every state).
    let mut target = Fuzzed::new(fmu, false);
    if target.deserialize_and_set(&bytes) {
        target.read_all();
        for _ in 0..2 {
            if target.step(0.004) > 1 {
                break;
            }
            target.read_all();
        }
    }
}
