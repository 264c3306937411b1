//! The FMU-state deserialiser of the closed loop (`src/state.rs`): its state holds its three
//! components' whole states, so an execution costs about 100 times one of `fmu_state`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: aerial_arm_fuzz::state::Input| aerial_arm_fuzz::state::run(&[3], input));
