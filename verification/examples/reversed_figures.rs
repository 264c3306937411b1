//! Prints the Lyapunov decision's per-channel figures for the README's negative control: the
//! update law reversed in a slowly adapting controller (uniform beta, no mass regressor), noise
//! off. `cargo run --release -p aerial-arm-verification --example reversed_figures`
use aerial_arm_control::Controller;
use aerial_arm_sim::{Scenario, simulate};
use aerial_arm_verification::checks::inner_decision;

fn main() {
    let mut s = Scenario::default();
    s.plant.noise.enabled = false;
    s.controller.reversed_update_law = true;
    s.controller.beta_factors = [1.0; 11];
    s.controller.mass_adaptation = None;
    let r = simulate(&s).expect("a valid scenario");
    let c = Controller::new(s.controller.clone()).expect("valid controller");
    let samples: Vec<_> = r.samples.iter().map(|x| x.inner.clone()).collect();
    let d = inner_decision(
        &samples,
        c.channels(),
        c.adaptive().beta(),
        true,
        s.controller.projection_radius,
        s.transient,
    )
    .expect("enough samples");
    println!("verdict {:?}", d.verdict);
    for ch in &d.channels {
        println!(
            "{}: {} of {} tested periods violate",
            ch.name, ch.violations, ch.tested
        );
    }
    let a = &r.after_transient;
    println!(
        "tracking: e_p {:.4} e_o {:.4} joints {:.4}",
        a.e_p.max, a.e_o.max, a.joints.max
    );
}
