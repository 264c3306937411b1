//! Random sequences of FMI calls on the closed loop (`src/calls.rs`): a step costs three FMUs'
//! steps, so an execution costs about ten times one of `fmi_calls`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: aerial_arm_fuzz::calls::Input| aerial_arm_fuzz::calls::run(&[3], input));
