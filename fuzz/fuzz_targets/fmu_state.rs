//! The FMU-state deserialiser of the trajectory, the controller and the plant (`src/state.rs`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: aerial_arm_fuzz::state::Input| aerial_arm_fuzz::state::run(&[0, 1, 2], input));
