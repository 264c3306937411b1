//! Experiment tool for the adaptive term (issue 13): N in-process runs of the case study with a
//! perturbed plant (the controller keeps its nominal model), for several controller variants on
//! the same seeds. Prints pass rates of every tracking limit and percentiles.
//! Usage: cargo run --release -p aerial-arm-sim --example robust_study -- RUNS MASS INERTIA LINK
//! PAYLOAD VARIANT...
use aerial_arm_sim::{Scenario, simulate};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

fn perturbed(k: usize, mass: f64, inertia: f64, link: f64, payload: f64) -> Scenario {
    let mut s = Scenario::default();
    s.plant.noise.seed = 1 + k as u64;
    let mut rng = Pcg64::seed_from_u64((1 + k as u64) ^ 0x005e_ed0f_ca4a_a1e5);
    let mut u = |r: f64| 1.0 + r * (2.0 * rng.random::<f64>() - 1.0);
    let p = &mut s.plant.params;
    p.vehicle_mass *= u(mass);
    let i = p.vehicle_inertia;
    let (a0, b0, c0) = (
        0.5 * (i[1][1] + i[2][2] - i[0][0]),
        0.5 * (i[0][0] + i[2][2] - i[1][1]),
        0.5 * (i[0][0] + i[1][1] - i[2][2]),
    );
    let (a, b, c) = (a0 * u(inertia), b0 * u(inertia), c0 * u(inertia));
    p.vehicle_inertia[0][0] = b + c;
    p.vehicle_inertia[1][1] = a + c;
    p.vehicle_inertia[2][2] = a + b;
    for l in p.links.iter_mut() {
        l.mass *= u(link);
        let f = u(link);
        for row in l.inertia.iter_mut() {
            for x in row.iter_mut() {
                *x *= f;
            }
        }
    }
    if payload > 0.0 {
        s.plant.payload.mass = payload * 0.5 * (u(1.0));
        s.plant.payload.pick_time = 20.0;
    }
    s
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a[1] == "trace" {
        let k: usize = a[2].parse().unwrap();
        let mut s = perturbed(k, 0.1, 0.2, 0.2, a[3].parse().unwrap());
        variant(&mut s, &a[4]);
        let r = simulate(&s).unwrap();
        println!("outcome {:?}", r.outcome);
        let worst = r
            .samples
            .iter()
            .filter(|x| x.time >= 2.0 && !(20.0..22.0).contains(&x.time))
            .max_by(|a, b| a.errors.joints.total_cmp(&b.errors.joints))
            .unwrap_or(&r.samples[0]);
        let we = r
            .samples
            .iter()
            .filter(|x| x.time >= 2.0 && !(20.0..22.0).contains(&x.time))
            .max_by(|a, b| a.errors.e_p.total_cmp(&b.errors.e_p))
            .unwrap_or(&r.samples[0]);
        let wo = r
            .samples
            .iter()
            .filter(|x| x.time >= 2.0 && !(20.0..22.0).contains(&x.time))
            .max_by(|a, b| a.errors.e_o.total_cmp(&b.errors.e_o))
            .unwrap_or(&r.samples[0]);
        println!(
            "worst e_p {:.4} at {:.2} s, e_o {:.4} at {:.2}",
            we.errors.e_p, we.time, wo.errors.e_o, wo.time
        );
        println!(
            "payload {} worst joints {:.4} at {:.2} s",
            s.plant.payload.mass, worst.errors.joints, worst.time
        );
        // How far the run goes from the configuration region's centre: max |q_j - q0_j| per
        // joint and max |theta|, |phi| (rad).
        let mut reach = [0.0f64; 7];
        for smp in &r.samples {
            for (j, r) in reach.iter_mut().take(5).enumerate() {
                *r = r.max((smp.xi[6 + j] - aerial_arm_model::Q0[j]).abs());
            }
            reach[5] = reach[5].max(smp.xi[4].abs());
            reach[6] = reach[6].max(smp.xi[5].abs());
        }
        println!("max |q - q0|, |theta|, |phi|: {reach:.3?}");
        let every: usize = std::env::var("EVERY").map_or(250, |v| v.parse().unwrap());
        for smp in r.samples.iter().step_by(every) {
            let e = smp.errors;
            println!(
                "t {:5.1} e_p {:.4} e_o {:.4} veh_p {:.4} joints {:.4} dz {:.3} xy {:.3} {:.3}",
                smp.time,
                e.e_p,
                e.e_o,
                e.vehicle_position,
                e.joints,
                smp.inner.xi_err[2],
                smp.inner.xi_err[0],
                smp.inner.xi_err[1]
            );
            if std::env::var("DH").is_ok() {
                println!(
                    "   dhat {:?}",
                    smp.inner
                        .delta_hat
                        .iter()
                        .map(|x| format!("{x:.2}"))
                        .collect::<Vec<_>>()
                );
                let n = smp.inner.basis.len() / 11;
                println!(
                    "   basis9 {:?}",
                    smp.inner.basis[9 * n..10 * n]
                        .iter()
                        .map(|x| format!("{x:.2}"))
                        .collect::<Vec<_>>()
                );
            }
        }
        return;
    }
    if a[1] == "diag" {
        diag(5, 0.1, 0.2, 0.2);
        return;
    }
    let runs: usize = a[1].parse().unwrap();
    let f = |i: usize| a[i].parse::<f64>().unwrap();
    let (mass, inertia, link, payload) = (f(2), f(3), f(4), f(5));
    let variants: Vec<String> = a[6..].to_vec();
    let limits = [0.015, 0.025, 0.016, 0.15, 0.08];
    let names = ["e_p", "e_o", "veh_p", "veh_o", "joints"];
    for v in &variants {
        let t0 = std::time::Instant::now();
        let results: Vec<Option<[f64; 5]>> = {
            use std::sync::Mutex;
            let out = Mutex::new(vec![None; runs]);
            let next = std::sync::atomic::AtomicUsize::new(0);
            std::thread::scope(|sc| {
                for _ in 0..2 {
                    sc.spawn(|| {
                        loop {
                            let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                            if k >= runs {
                                break;
                            }
                            let mut s = perturbed(k, mass, inertia, link, payload);
                            variant(&mut s, v);
                            let r = simulate(&s).unwrap();
                            let ok = matches!(r.outcome, aerial_arm_sim::Outcome::Completed);
                            let pick = s.plant.payload.pick_time;
                            let mut m = [0.0f64; 5];
                            // WINDOW="A,B": the errors over [A, B) s only (e.g. after a
                            // release), instead of the tracking windows.
                            let window: Option<(f64, f64)> =
                                std::env::var("WINDOW").ok().map(|w| {
                                    let (a, b) = w.split_once(',').unwrap();
                                    (a.parse().unwrap(), b.parse().unwrap())
                                });
                            for x in r.samples.iter().filter(|x| match window {
                                Some((a, b)) => (a..b).contains(&x.time),
                                None => {
                                    x.time >= 2.0
                                        && !(pick >= 0.0 && x.time >= pick && x.time < pick + 2.0)
                                }
                            }) {
                                let e = x.errors;
                                for (mm, v) in m.iter_mut().zip([
                                    e.e_p,
                                    e.e_o,
                                    e.vehicle_position,
                                    e.vehicle_orientation,
                                    e.joints,
                                ]) {
                                    *mm = mm.max(v);
                                }
                            }
                            if std::env::var("PER").is_ok() {
                                println!(
                                    "  run {k} payload {:.4} ok {ok} {:?}",
                                    s.plant.payload.mass,
                                    m.map(|x| (x * 1e4).round() / 1e4)
                                );
                            }
                            out.lock().unwrap()[k] = ok.then_some(m);
                        }
                    });
                }
            });
            out.into_inner().unwrap()
        };
        let pass = results
            .iter()
            .filter(|r| r.is_some_and(|m| m.iter().zip(limits).all(|(x, l)| *x <= l)))
            .count();
        print!(
            "{v:<24} pass {pass:>3}/{runs} ({:.0}s)",
            t0.elapsed().as_secs_f64()
        );
        for (j, n) in names.iter().enumerate() {
            let mut col: Vec<f64> = results
                .iter()
                .map(|r| r.map_or(f64::INFINITY, |m| m[j]))
                .collect();
            col.sort_by(f64::total_cmp);
            let q =
                |p: f64| col[((p * (col.len() - 1) as f64).round() as usize).min(col.len() - 1)];
            let over = col.iter().filter(|x| **x > limits[j]).count();
            print!(" | {n} {:.4}/{:.4}/{:.4} x{over}", q(0.5), q(0.99), q(1.0));
        }
        println!();
    }
}

fn variant(s: &mut Scenario, v: &str) {
    for part in v.split(',') {
        let (k, val) = part.split_once('=').unwrap_or((part, ""));
        let x = || val.parse::<f64>().unwrap();
        let c = &mut s.controller;
        match k {
            "base" => {}
            "off" => c.adaptive_enabled = false,
            "nobias" => c.rbf.bias_term = false,
            "norbf" => c.rbf.centres.clear(),
            "oracle" => c.params = s.plant.params.clone(),
            "beta" => c.gains.beta = x(),
            "nf" => c.nominal_factor = x(),
            "nonoise" => s.plant.noise.enabled = false,
            "radius" => c.projection_radius = Some(x()),
            "bz" => c.beta_factors[2] = x(),
            "bxy" => c.beta_factors[..2].fill(x()),
            "bp" => c.beta_factors[..3].fill(x()),
            "ba" => c.beta_factors[3..6].fill(x()),
            "bj" => c.beta_factors[6..].fill(x()),
            "mass" => {
                c.mass_adaptation = Some(aerial_arm_control::MassAdaptation::new(
                    &c.params,
                    x(),
                    0.5,
                    0.2,
                ))
            }
            "ponly" => {
                let m = c.mass_adaptation.as_mut().unwrap();
                m.lower[..6].fill(0.0);
                m.upper[..6].fill(0.0);
            }
            "nov" => {
                let m = c.mass_adaptation.as_mut().unwrap();
                m.lower[..2].fill(0.0);
                m.upper[..2].fill(0.0);
            }
            "jp" => c.gains.joint_p = [x(); 5],
            "jv" => c.gains.joint_v = [x(); 5],
            "tau" => c.filter_time_constant = x(),
            "plo" => c.mass_adaptation.as_mut().unwrap().lower[6] = -x(),
            "rel" => {
                let p = c.params.clone();
                let m = c.mass_adaptation.as_mut().unwrap();
                let r = x();
                m.lower[0] = -r * p.vehicle_mass;
                m.upper[0] = r * p.vehicle_mass;
                for (k, l) in p.links.iter().enumerate() {
                    m.lower[k + 1] = -r * l.mass;
                    m.upper[k + 1] = r * l.mass;
                }
            }
            "pp" => c.gains.position_p = [x(); 3],
            "pv" => c.gains.position_v = [x(); 3],
            "pzp" => c.gains.position_p[2] = x(),
            "att" => {
                c.gains.pitch_p = x();
                c.gains.roll_p = x();
            }
            "attv" => {
                c.gains.pitch_v = x();
                c.gains.roll_v = x();
            }
            "pxyv" => c.gains.position_v[..2].fill(x()),
            "pxyp" => c.gains.position_p[..2].fill(x()),
            "pzv" => c.gains.position_v[2] = x(),
            "pick0" => s.plant.payload.pick_time = 0.0,
            "noproj" => c.projection_radius = None,
            "nomass" => c.mass_adaptation = None,
            "mrate" => c.mass_adaptation.as_mut().unwrap().rate = x(),
            "prate" => c.mass_adaptation.as_mut().unwrap().payload_rate = x(),
            // Thrust limits [0, x] N per rotor on the plant, and the controller told of them.
            "limits" => {
                s.plant.thrust_limits_enabled = true;
                s.plant.thrust_max = x();
                c.actuator_limits = Some(aerial_arm_control::ActuatorLimits {
                    thrust_max: x(),
                    ..Default::default()
                });
            }
            // The plant limited, the controller not told.
            "plantlimits" => {
                s.plant.thrust_limits_enabled = true;
                s.plant.thrust_max = x();
            }
            // A payload of x kg picked up at 20 s, whatever the PAYLOAD argument.
            "paym" => {
                s.plant.payload.mass = x();
                s.plant.payload.pick_time = 20.0;
            }
            // Joint torque limits of x N m on the plant, and the controller told of them
            // (rotor limits wide: 15 N).
            "jlimits" => {
                s.plant.joint_torque_limits_enabled = true;
                s.plant.joint_torque_max = x();
                c.actuator_limits = Some(aerial_arm_control::ActuatorLimits {
                    joint_torque_max: x(),
                    ..Default::default()
                });
            }
            "release" => s.plant.payload.release_time = x(),
            "awwindow" => c.actuator_limits.as_mut().unwrap().anti_windup_window = x(),
            "nowindup" => c.actuator_limits.as_mut().unwrap().anti_windup = false,
            "lemniscate" => {
                let t = &mut s.trajectory;
                t.shape = aerial_arm_control::Shape::Lemniscate;
                t.amplitude_x = 1.2;
                t.amplitude_y = 0.3;
                t.climb = 2.0;
                t.rotation = 0.4;
            }
            // The RBF network on the configuration (joints, tilt), radial functions on.
            "rbfq" => {
                c.rbf.input = aerial_arm_control::RbfInput::Configuration;
                c.rbf.radial = true;
            }
            "rbfp" => c.rbf.radial = true,
            "qnorm" => c.rbf.normalised = true,
            "qw" => c.rbf.configuration.width = x(),
            "qn" => {
                let q = &c.rbf.configuration;
                c.rbf.configuration = aerial_arm_control::ConfigurationRbf::covering(
                    q.region_centre,
                    q.half_range,
                    x() as usize,
                    q.width,
                );
            }
            "qhr" => c.rbf.configuration.half_range[..5].fill(x()),
            "qht" => c.rbf.configuration.half_range[5..].fill(x()),
            "rot" => s.trajectory.rotation = x(),
            "ax" => s.trajectory.amplitude_x = x(),
            "ay" => s.trajectory.amplitude_y = x(),
            _ => panic!("unknown variant {k}"),
        }
    }
}

/// Prints the static uncertainty `M_hat^-1 (g - g_n)` per channel at the initial
/// configuration for the first runs.
pub fn diag(runs: usize, mass: f64, inertia: f64, link: f64) {
    use aerial_arm_model::{Model, Vector11};
    for k in 0..runs {
        let s = perturbed(k, mass, inertia, link, 0.0);
        let xi = Vector11::from(s.plant.initial_xi);
        let mt = Model::new(s.plant.params.clone()).unwrap();
        let mn = Model::new(s.controller.params.clone()).unwrap();
        let g = mt.gravity_forces(&xi).unwrap() - mn.gravity_forces(&xi).unwrap();
        let mh = mn.mass_matrix(&xi).unwrap() * s.controller.nominal_factor;
        let d = mh.lu().solve(&g).unwrap();
        println!(
            "{k}: {:?}",
            d.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>()
        );
        if k == 0 {
            let kin = mn.kinematics(&xi).unwrap();
            let z = Vector11::zeros();
            let y = kin
                .mass_regressor(&z, &z, &nalgebra::Vector3::zeros())
                .unwrap();
            let w = mh.cholesky().unwrap().solve(&y);
            for p in 0..7 {
                println!(
                    "col {p}: |W_p|^2 {:.3e} |Y_p| {:.3e} W {:?}",
                    w.column(p).norm_squared(),
                    y.column(p).norm(),
                    w.column(p)
                        .iter()
                        .map(|x| format!("{x:.1}"))
                        .collect::<Vec<_>>()
                );
            }
        }
    }
}
