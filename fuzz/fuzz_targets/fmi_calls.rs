//! Random sequences of FMI calls on the trajectory, the controller and the plant
//! (`src/calls.rs`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: aerial_arm_fuzz::calls::Input| aerial_arm_fuzz::calls::run(&[0, 1, 2], input));
