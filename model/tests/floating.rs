//! Physics that must hold for the floating-base system whatever the integrator does, each to a
//! bound that scales with the integrator's tolerance (two tolerances, and their ratio):
//! - free fall (gravity, no forces): the system's centre of mass follows the ballistic parabola
//!   and the angular momentum about it is constant, through tumbles past pitch +-90 deg;
//! - no gravity, no forces: kinetic energy and linear momentum are constant;
//! - a payload adds exactly its mass, its weight's potential energy and its own inertia.
//!
//! And the flat state vector holds the state's coordinates and nothing else.

use aerial_arm_model::{
    Dopri5, FloatingState, Model, NX, Params, Payload, Q0, Vector11, floating_tolerance,
};
use nalgebra::{SVector, UnitQuaternion, Vector3};

fn tumbling(seed: f64) -> FloatingState {
    let mut nu = Vector11::zeros();
    nu.fixed_rows_mut::<3>(0)
        .copy_from(&Vector3::new(0.5, -1.0 + seed, 2.0));
    // Pitching at 6 rad/s: past +-90 deg within 0.3 s, as the falling vehicle.
    nu.fixed_rows_mut::<3>(3)
        .copy_from(&Vector3::new(1.0 * seed, 6.0, -2.0));
    for k in 0..5 {
        nu[6 + k] = 3.0 * ((k as f64 + seed) * 1.7).sin();
    }
    FloatingState {
        position: Vector3::new(1.0, 2.0, 3.0),
        attitude: UnitQuaternion::from_euler_angles(0.3 * seed, -0.2, 0.5),
        q: SVector::from(Q0),
        nu,
    }
}

/// Integrates the unforced system for `horizon` s in 4 ms communication steps (as the plant
/// is driven), calling `observe` after each; returns the final state and the evaluations.
fn integrate_observed(
    model: &Model,
    x0: &FloatingState,
    horizon: f64,
    rtol: f64,
    mut observe: impl FnMut(&FloatingState),
) -> (FloatingState, usize) {
    let mut x = *x0;
    let mut integrator = Dopri5::<NX>::new(0.1, 1_000_000);
    let n = (horizon / 0.004).round() as usize;
    for k in 0..n {
        let (t0, t1) = (k as f64 * 0.004, (k + 1) as f64 * 0.004);
        model
            .free_flyer_integrate(
                &mut integrator,
                t0,
                t1,
                &mut x,
                &floating_tolerance(rtol),
                |_, _| Vector11::zeros(),
            )
            .unwrap();
        observe(&x);
    }
    (x, integrator.stats.evaluations)
}

fn integrate(model: &Model, x0: &FloatingState, horizon: f64, rtol: f64) -> (FloatingState, usize) {
    integrate_observed(model, x0, horizon, rtol, |_| {})
}

/// Centre of mass and angular momentum about it (world axes).
fn com_and_momentum(
    model: &Model,
    x: &FloatingState,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let k = model.free_flyer_kinematics(x).unwrap();
    let (linear, angular) = k.momentum(&x.nu).unwrap();
    (k.centre_of_mass(), linear, angular)
}

/// Deviations after `horizon` s of free fall: |c - parabola| (m), |L_G - L_G(0)| (kg m^2/s).
fn free_fall_errors(model: &Model, x0: &FloatingState, horizon: f64, rtol: f64) -> (f64, f64) {
    let mass = model.params().total_mass();
    let (c0, p0, l0) = com_and_momentum(model, x0);
    let (x, _) = integrate(model, x0, horizon, rtol);
    let (c, _, l) = com_and_momentum(model, &x);
    let g = Vector3::new(0.0, 0.0, -model.params().gravity);
    let parabola = c0 + p0 / mass * horizon + g * (0.5 * horizon * horizon);
    ((c - parabola).norm(), (l - l0).norm())
}

#[test]
fn free_fall_is_ballistic_and_conserves_angular_momentum() {
    let model = Model::new(Params::default()).unwrap();
    for seed in [0.0, 1.0] {
        let x0 = tumbling(seed);
        let (_, _, l0) = com_and_momentum(&model, &x0);
        let (c6, l6) = free_fall_errors(&model, &x0, 2.0, 1e-6);
        let (c9, l9) = free_fall_errors(&model, &x0, 2.0, 1e-9);
        eprintln!(
            "seed {seed}: CoM off the parabola {c6:.2e} / {c9:.2e} m, angular momentum drift \
             {l6:.2e} / {l9:.2e} kg m^2/s (|L| = {:.3}) at tolerance 1e-6 / 1e-9",
            l0.norm()
        );
        // The bounds scale with the tolerance (2 s, ~20 m/s: global error of a few hundred
        // local tolerances), and tightening the tolerance 1000-fold must shrink both errors
        // at least 100-fold (a wrong model, e.g. a missing velocity-product term, does not).
        assert!(
            c6 < 1e-6 * 200.0 && c9 < 1e-9 * 200.0,
            "CoM: {c6:e}, {c9:e}"
        );
        assert!(
            l6 < 1e-6 * 20.0 && l9 < 1e-9 * 20.0,
            "momentum: {l6:e}, {l9:e}"
        );
        assert!(c9 < c6 / 100.0 || c9 < 1e-12, "CoM ratio {c6:e} -> {c9:e}");
        assert!(
            l9 < l6 / 100.0 || l9 < 1e-13,
            "momentum ratio {l6:e} -> {l9:e}"
        );
    }
}

#[test]
fn the_tumble_passes_pitch_ninety_degrees() {
    let model = Model::new(Params::default()).unwrap();
    // Level, pitching at 6 rad/s: the Euler chain refuses this at 0.28 s (the case).
    let x = FloatingState {
        attitude: UnitQuaternion::identity(),
        nu: Vector11::from_fn(|i, _| if i == 4 { 6.0 } else { 0.0 }),
        ..tumbling(0.0)
    };
    let mut max_pitch: f64 = 0.0;
    integrate_observed(&model, &x, 1.0, 1e-8, |x| {
        let body_x = x.rotation().column(0).into_owned();
        max_pitch = max_pitch.max((-body_x.z).clamp(-1.0, 1.0).asin().abs());
        assert!((x.attitude.quaternion().norm() - 1.0).abs() < 1e-12);
    });
    eprintln!("largest |pitch| {max_pitch} rad");
    assert!(
        max_pitch > 1.55,
        "the vehicle went through pitch {max_pitch} rad only"
    );
}

#[test]
fn without_gravity_and_forces_energy_and_momentum_are_constant() {
    let params = Params {
        gravity: 0.0,
        ..Params::default()
    };
    let model = Model::new(params).unwrap();
    let x0 = tumbling(0.5);
    let energy = |x: &FloatingState| {
        model
            .free_flyer_kinematics(x)
            .unwrap()
            .kinetic_energy(&x.nu)
            .unwrap()
    };
    let e0 = energy(&x0);
    let (_, p0, _) = com_and_momentum(&model, &x0);
    let mut errors = Vec::new();
    for rtol in [1e-6, 1e-9] {
        let (x, n) = integrate(&model, &x0, 2.0, rtol);
        let (_, p, _) = com_and_momentum(&model, &x);
        let de = (energy(&x) - e0).abs() / e0;
        let dp = (p - p0).norm();
        eprintln!(
            "tolerance {rtol:e}: relative energy drift {de:.2e}, momentum {dp:.2e} kg m/s, {n} evaluations"
        );
        assert!(de < rtol * 50.0, "energy drift {de:e} at {rtol:e}");
        assert!(dp < rtol * 50.0, "momentum drift {dp:e} at {rtol:e}");
        errors.push(de);
    }
    assert!(
        errors[1] < errors[0] / 100.0 || errors[1] < 1e-13,
        "{errors:?}"
    );
}

#[test]
fn a_payload_adds_its_mass_and_weight() {
    let model = Model::new(Params::default()).unwrap();
    let payload = Payload {
        mass: 0.2,
        com: [0.0, 0.0, 0.05],
        inertia: [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]],
    };
    let loaded = model.with_payload(&payload).unwrap();
    let x = tumbling(0.0);
    let k0 = model.free_flyer_kinematics(&x).unwrap();
    let k1 = loaded.free_flyer_kinematics(&x).unwrap();
    let ee = k0.end_effector_pose();
    let c_payload = ee.transform_point(&Vector3::from(payload.com));
    let g = model.params().gravity;
    // Potential energy: exactly the payload's weight at its centre of mass.
    let du = k1.potential_energy() - k0.potential_energy();
    approx::assert_relative_eq!(du, payload.mass * g * c_payload.z, max_relative = 1e-12);
    // Mass: the translational block of M is the total mass times identity.
    let m = k1.mass_matrix();
    let total = model.params().total_mass() + payload.mass;
    for i in 0..3 {
        approx::assert_relative_eq!(m[(i, i)], total, max_relative = 1e-12);
    }
    // A non-physical payload is refused.
    let bad = Payload {
        mass: -1.0,
        ..payload
    };
    assert!(model.with_payload(&bad).is_err());
}

/// The flat state vector has no unused element: changing any one of its NX elements changes
/// the state it reads back as, and the state's own coordinates write it back exactly (a vector
/// padded past the state's 23 coordinates, or with two blocks overlapping, fails one of them).
#[test]
fn every_element_of_the_flat_vector_is_a_coordinate_of_the_state() {
    let s = tumbling(0.4);
    let x = s.to_vector();
    let back = FloatingState::from_vector(&x).unwrap();
    assert!((back.to_vector() - x).amax() < 1e-15);
    for k in 0..NX {
        let mut y = x;
        y[k] += 0.25;
        let moved = FloatingState::from_vector(&y).unwrap();
        assert!(
            (moved.to_vector() - x).amax() > 1e-3,
            "element {k} of {NX} changes nothing"
        );
    }
}

/// The Euler rates are "not defined" where `|cos theta| <= min_cos_pitch`, the boundary
/// included (to_euler's contract), and defined just inside it.
#[test]
fn euler_rates_are_undefined_up_to_and_at_the_pitch_limit() {
    let s = FloatingState {
        attitude: UnitQuaternion::from_euler_angles(0.1, 1.4, 0.2),
        ..tumbling(0.4)
    };
    let theta = s.euler_coordinates()[aerial_arm_model::index::THETA];
    let at = theta.cos().abs();
    assert!(!s.to_euler(at).2, "at the limit |cos theta| = {at}");
    assert!(!s.to_euler(at * 1.01).2);
    assert!(s.to_euler(at * 0.99).2);
}

/// A flat vector whose quaternion is shorter than 1e-6 is not an attitude and is refused (a
/// zero quaternion would normalise to NaN); one of norm 1e-6 exactly (sqrt(x^2) = |x| in IEEE
/// arithmetic) is normalised.
#[test]
fn a_quaternion_shorter_than_1e_6_is_refused() {
    let mut x = tumbling(0.4).to_vector();
    for (w, refused) in [(0.0, true), (1e-9, true), (0.999e-6, true), (1e-6, false)] {
        x.fixed_rows_mut::<4>(3)
            .copy_from(&nalgebra::Vector4::new(w, 0.0, 0.0, 0.0));
        match FloatingState::from_vector(&x) {
            Err(e) => {
                assert!(refused, "norm {w} refused: {e}");
                assert!(e.to_string().contains("attitude quaternion norm"), "{e}");
            }
            Ok(s) => {
                assert!(!refused, "norm {w} accepted: {s:?}");
                assert_eq!(s.attitude, UnitQuaternion::identity());
            }
        }
    }
}

/// The generalised force of the floating base: the rotor thrust along body z, the body torques,
/// the joint torques, and a world-axes force at p_b in body axes. Its power on any body
/// velocity v_b is the thrust's and the world force's power on the world velocity R_b v_b.
#[test]
fn an_external_world_force_enters_in_body_axes() {
    let r_b = *UnitQuaternion::from_euler_angles(0.3, -0.5, 1.2)
        .to_rotation_matrix()
        .matrix();
    let w = aerial_arm_model::Wrench {
        thrust: 20.0,
        torque: Vector3::new(0.1, -0.2, 0.3),
    };
    let tau = SVector::<f64, 5>::new(0.5, -0.4, 0.3, -0.2, 0.1);
    let force = Vector3::new(3.0, -1.0, 2.0);
    let u = aerial_arm_model::free_flyer_input(&r_b, &w, &tau, &force);
    let v_b = Vector3::new(0.7, -1.1, 0.4);
    let power = u.fixed_rows::<3>(0).dot(&v_b);
    let expected = (r_b * Vector3::z() * w.thrust + force).dot(&(r_b * v_b));
    assert!(
        (power - expected).abs() < 1e-12,
        "{power} against {expected}"
    );
    assert_eq!(u.fixed_rows::<3>(3).into_owned(), w.torque);
    assert_eq!(u.fixed_rows::<5>(6).into_owned(), tau);
}

/// A payload adds its own inertia about its centre of mass: with the vehicle still and only the
/// last joint turning at rate r, an isotropic payload inertia c I (and a negligible mass) adds
/// exactly c r^2 / 2 of kinetic energy, whatever the joint's axis.
#[test]
fn a_payload_adds_its_rotational_inertia() {
    let model = Model::new(Params::default()).unwrap();
    let c = 0.01;
    let payload = Payload {
        mass: 1e-12,
        com: [0.0, 0.0, 0.0],
        inertia: [[c, 0.0, 0.0], [0.0, c, 0.0], [0.0, 0.0, c]],
    };
    let loaded = model.with_payload(&payload).unwrap();
    let r = 2.0;
    let mut x = tumbling(0.3);
    x.nu = Vector11::zeros();
    x.nu[10] = r;
    let e0 = model
        .free_flyer_kinematics(&x)
        .unwrap()
        .kinetic_energy(&x.nu)
        .unwrap();
    let e1 = loaded
        .free_flyer_kinematics(&x)
        .unwrap()
        .kinetic_energy(&x.nu)
        .unwrap();
    approx::assert_relative_eq!(e1 - e0, 0.5 * c * r * r, max_relative = 1e-6);
}
