//! Cross-check of the floating-base model (`FloatingState`, `Model::free_flyer_kinematics`,
//! `Model::free_flyer_derivative`) against Pinocchio's `JointModelFreeFlyer`.
//!
//! `tests/pinocchio/freeflyer.py` (repository root) builds the same bodies in Pinocchio 4.1 on a
//! free-flyer root joint (the arm transplanted from `crosscheck.py`'s chain, so both reference
//! files describe one system) and writes `tests/data/pinocchio_freeflyer.json`:
//!
//! * 30 states (6 hand-picked: level at rest; pitch exactly +90 and -90 deg; 1e-7 rad from +90
//!   deg; upside down; upside down with a negative quaternion scalar part; then 24 with
//!   attitudes uniform on SO(3)) with CRBA, `nle = C nu + g`, the gravity term, ABA, the
//!   energies, the vehicle rotation, the end-effector placement and the centroidal momentum;
//! * the 1 s "free arm swing" (constant rotor forces [6.0, 5.5, 6.1, 5.7] N through eq. (12),
//!   zero joint torques, from rest at the case-study configuration), integrated by RKMK4 on the
//!   Lie group with a step of 1/64000 s (Richardson error estimate 3.7e-11, recorded in the
//!   file), sampled every 10 ms.
//!
//! Pinocchio is not needed to run this test: the data file is committed. Regenerate it with the
//! command in the docstring of `tests/pinocchio/freeflyer.py`.
//!
//! # Error measures and tolerances
//!
//! The measures are those of `tests/pinocchio.rs` (read its header): plain relative norms, and,
//! because the vehicle's entries dwarf the wrist's, errors scaled by `D = diag(M)`
//! (`max_ij |dM_ij| / sqrt(M_ii M_jj)` for M, `||D^-1/2 df|| / ||D^-1/2 f||` for generalised
//! forces), with the forward dynamics compared in the force domain (independent of M's
//! condition number ~5e5). Each tolerance is about two orders of magnitude above the worst
//! agreement measured over the 30 states (x86_64 Linux; the figure is in each constant's
//! comment), as in the Euler-chain test: the free-flyer columns are the body axes, so the
//! arithmetic is the same CRBA/RNEA with a different base and the figures are alike. The
//! negative controls show that parameter errors of 1e-6 (relative mass, metres of CoM) miss them
//! by many orders. Run with `--nocapture` to see the figures.

mod common;
use aerial_arm_model::{
    Dopri5, FloatingState, FloatingVector, Kinematics, Matrix11, Model, NX, Params, Q0,
    RotorAllocation, Tolerance, Vector11, euler_rate_matrix, free_flyer_input, rotation_zyx,
};
use common::{dynamic, matrix, vector};
use nalgebra::{DMatrix, DVector, Matrix3, Quaternion, SVector, UnitQuaternion, Vector3, Vector4};
use serde::Deserialize;

const DATA: &str = include_str!("data/pinocchio_freeflyer.json");

/// Mass matrix, plain relative Frobenius error. Measured 5.3e-16.
const TOL_M: f64 = 5e-14;
/// Mass matrix, `max_ij |dM_ij| / sqrt(M_ii M_jj)`. Measured 3.0e-13 (the wrist-roll entry, as
/// in the Euler-chain test: our inertias are referred to the vehicle CoM, ~0.2 m away, so the
/// 4.5e-6 kg m^2 entry is what is left of ~1e-3 kg m^2 terms that cancel).
const TOL_M_SCALED: f64 = 2e-11;
/// `C nu + g` (Pinocchio's `nonLinearEffects`), plain and scaled. Measured 4.0e-16 plain,
/// 8.1e-16 scaled.
const TOL_NLE: f64 = 1e-13;
/// `g` alone, plain and scaled. Measured 4.9e-16 plain, 5.3e-16 scaled.
const TOL_GRAVITY: f64 = 5e-14;
/// Forward dynamics, force domain (scaled). Measured 8.5e-14.
const TOL_FD_FORCE: f64 = 1e-11;
/// Forward dynamics, plain relative acceleration error (M's condition number ~5e5 costs the
/// digits). Measured 9.1e-14.
const TOL_FD_ACCEL: f64 = 1e-11;
/// Kinetic energy, `|dT| / max(T, 1e-3 J)` (state 0 is at rest). Measured 8.4e-16.
const TOL_KINETIC: f64 = 1e-13;
/// Potential energy, `|dU| / max(|U|, 1 J)`. Measured 4.9e-16.
const TOL_POTENTIAL: f64 = 5e-14;
/// Vehicle rotation matrix from the quaternion, largest element difference. Measured 3.9e-16.
const TOL_VEHICLE_ROTATION: f64 = 5e-14;
/// End-effector pose: `||dp|| / max(||p||, 1 m)` and the largest element difference of the
/// rotation. Measured 3.3e-16.
const TOL_EE_POSE: f64 = 5e-14;
/// Linear momentum and angular momentum about the system's CoM, each
/// `||dh|| / max(||h||, 1e-3)`. Measured 1.0e-13: Pinocchio takes the angular momentum about
/// the world origin and shifts it to the CoM (up to 8.7 m away here), which loses
/// `|c| |h_lin| eps / |h_ang|` ~ 1e-13; ours is about `p_b`, 0.03 m from the CoM.
const TOL_MOMENTUM: f64 = 1e-11;

/// The acceptance: the largest absolute deviation of any state component (m, 1, rad,
/// m/s, rad/s) from the reference trajectory at the 10 ms samples, with Dopri5 at relative
/// tolerance 1e-10. Measured 8.3e-8 (on a joint rate of up to 50 rad/s; 8.1e-10 at 1e-12).
const TOL_TRAJECTORY: f64 = 1e-6;
/// `B^T M_euler B` against the floating-base M, scaled element-wise. Measured 3.6e-13 (B holds
/// `T(phi)^-1`, up to 1 / 0.05 on the states used).
const TOL_EULER_M: f64 = 5e-11;
/// Kinetic energy in the two coordinate systems, relative. Measured 3.7e-15.
const TOL_EULER_KINETIC: f64 = 5e-13;

#[derive(Deserialize)]
struct Reference {
    generator: String,
    pinocchio_version: String,
    params: Params,
    states: Vec<State>,
    trajectory: Trajectory,
}

#[derive(Deserialize)]
struct State {
    /// Pinocchio's configuration `[x, y, z, qx, qy, qz, qw, q1..q5]`.
    q: Vec<f64>,
    v: Vec<f64>,
    u: Vec<f64>,
    mass_matrix: Vec<Vec<f64>>,
    nle: Vec<f64>,
    gravity: Vec<f64>,
    forward_dynamics: Vec<f64>,
    kinetic_energy: f64,
    potential_energy: f64,
    vehicle_rotation: Vec<Vec<f64>>,
    ee_position: Vec<f64>,
    ee_rotation: Vec<Vec<f64>>,
    momentum_linear: Vec<f64>,
    momentum_angular: Vec<f64>,
}

#[derive(Deserialize)]
struct Trajectory {
    step: f64,
    duration: f64,
    sample_interval: f64,
    rotor_forces: Vec<f64>,
    u: Vec<f64>,
    error_estimate: f64,
    max_joint_rate: f64,
    samples: Vec<Sample>,
}

#[derive(Deserialize)]
struct Sample {
    t: f64,
    q: Vec<f64>,
    v: Vec<f64>,
}

fn load() -> Reference {
    let reference: Reference = serde_json::from_str(DATA).expect("reference file parses");
    assert!(reference.generator.contains("freeflyer.py"));
    assert!(!reference.pinocchio_version.is_empty());
    // Guard against a truncated or emptied file passing vacuously.
    assert!(
        reference.states.len() >= 30,
        "the reference file holds only {} states",
        reference.states.len()
    );
    assert_eq!(
        reference.params,
        Params::default(),
        "the reference was generated for other parameters: regenerate it"
    );
    reference
}

/// Pinocchio's `(q (12), v (11))` as our state: the quaternion `[x, y, z, w]` becomes
/// nalgebra's `(w, i, j, k)`.
fn floating_state(q: &[f64], v: &[f64]) -> FloatingState {
    assert_eq!(q.len(), 12);
    let quaternion = Quaternion::new(q[6], q[3], q[4], q[5]);
    assert!((quaternion.norm() - 1.0).abs() < 1e-14, "unit quaternion");
    FloatingState {
        position: Vector3::new(q[0], q[1], q[2]),
        attitude: UnitQuaternion::new_unchecked(quaternion),
        q: SVector::from_column_slice(&q[7..12]),
        nu: Vector11::from_column_slice(vector(v, 11).as_slice()),
    }
}

/// `err / size`, and 0 when the error is exactly zero (so that 0 / 0 at rest is agreement).
fn rel(err: f64, size: f64) -> f64 {
    if err == 0.0 { 0.0 } else { err / size }
}

/// One reference state with our model's floating-base kinematics at its configuration.
struct Case<'a> {
    s: &'a State,
    model: &'a Model,
    x: FloatingState,
    k: Kinematics,
    m_pin: DMatrix<f64>,
    /// `D^-1/2` with `D = diag(M_pin)`, as a vector.
    inv_sqrt_diag: DVector<f64>,
}

impl Case<'_> {
    fn scale(&self, f: &DVector<f64>) -> DVector<f64> {
        f.component_mul(&self.inv_sqrt_diag)
    }

    /// Plain and diagonally scaled relative errors of a generalised force.
    fn force_errors(&self, ours: &Vector11, pin: &DVector<f64>) -> (f64, f64) {
        let d = dynamic(ours).column(0) - pin;
        (
            rel(d.norm(), pin.norm()),
            rel(self.scale(&d).norm(), self.scale(pin).norm()),
        )
    }

    fn forward_dynamics(&self) -> DVector<f64> {
        let u = Vector11::from_column_slice(&self.s.u);
        let a = self
            .k
            .forward_dynamics(&self.x.nu, &u, &Vector11::zeros())
            .expect("forward dynamics");
        dynamic(&a).column(0).into_owned()
    }
}

type Measure<'a> = dyn Fn(&Case) -> Option<f64> + 'a;

/// The worst `measure` over the reference states for `model` (states transformed by `state`),
/// with the state's index, and how many states were measured (`None` skips one).
fn worst_with(
    model: &Model,
    state: &dyn Fn(FloatingState) -> FloatingState,
    measure: &Measure<'_>,
) -> (f64, usize, usize) {
    let reference = load();
    let mut worst = (0.0_f64, usize::MAX, 0);
    for (n, s) in reference.states.iter().enumerate() {
        let x = state(floating_state(&s.q, &s.v));
        let m_pin = matrix(&s.mass_matrix, 11, 11);
        let inv_sqrt_diag = m_pin.diagonal().map(|d| 1.0 / d.sqrt());
        let case = Case {
            s,
            model,
            k: model.free_flyer_kinematics(&x).expect("kinematics"),
            x,
            m_pin,
            inv_sqrt_diag,
        };
        if let Some(e) = measure(&case) {
            assert!(e.is_finite(), "state {n}: error {e}");
            worst.2 += 1;
            if e > worst.0 || worst.1 == usize::MAX {
                (worst.0, worst.1) = (e, n);
            }
        }
    }
    worst
}

fn worst(model: &Model, measure: &Measure<'_>) -> (f64, usize, usize) {
    worst_with(model, &|x| x, measure)
}

/// Runs `measure` on every reference state with the default model, prints the worst figure and
/// asserts it is within `tol`; the failure message names the worst state.
fn check(name: &str, tol: f64, measure: impl Fn(&Case) -> Option<f64>) {
    let model = Model::new(load().params).expect("valid parameters");
    let (e, n, compared) = worst(&model, &measure);
    assert!(compared >= 29, "{name}: only {compared} states compared");
    println!("{name}: worst {e:.2e} (state {n}), tolerance {tol:.0e}");
    assert!(
        e <= tol,
        "{name}: state {n} differs from Pinocchio by {e:.3e} > {tol:.0e}"
    );
}

fn m_scaled(c: &Case) -> Option<f64> {
    let d = dynamic(&c.k.mass_matrix()) - &c.m_pin;
    Some(
        DMatrix::from_fn(11, 11, |i, j| {
            d[(i, j)] * c.inv_sqrt_diag[i] * c.inv_sqrt_diag[j]
        })
        .amax(),
    )
}

fn nle_scaled(c: &Case) -> Option<f64> {
    let ours = c.k.bias_forces(&c.x.nu).unwrap();
    Some(c.force_errors(&ours, &vector(&c.s.nle, 11)).1)
}

fn fd_force(c: &Case) -> Option<f64> {
    let da = c.forward_dynamics() - vector(&c.s.forward_dynamics, 11);
    let size = c.scale(&vector(&c.s.u, 11)).norm() + c.scale(&vector(&c.s.nle, 11)).norm();
    Some(c.scale(&(&c.m_pin * da)).norm() / size)
}

fn potential(c: &Case) -> Option<f64> {
    let d = c.k.potential_energy() - c.s.potential_energy;
    Some(d.abs() / c.s.potential_energy.abs().max(1.0))
}

fn ee_pose(c: &Case) -> Option<f64> {
    let pose = c.k.end_effector_pose();
    let p_pin = vector(&c.s.ee_position, 3);
    let dp = (dynamic(&pose.translation).column(0) - &p_pin).norm() / p_pin.norm().max(1.0);
    let dr = (dynamic(&pose.rotation) - matrix(&c.s.ee_rotation, 3, 3)).amax();
    Some(dp.max(dr))
}

fn vehicle_rotation(c: &Case) -> Option<f64> {
    Some((dynamic(&c.x.rotation()) - matrix(&c.s.vehicle_rotation, 3, 3)).amax())
}

#[test]
fn reference_holds_the_hand_picked_states() {
    let reference = load();
    let s = &reference.states;
    // State 0: level, at rest, case-study configuration, u = 0.
    assert_eq!(s[0].q[..7], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(s[0].q[7..], Q0);
    assert!(s[0].v.iter().chain(&s[0].u).all(|&x| x == 0.0));
    // States 1-3: pitch +90, -90 deg, 1e-7 rad from +90 (R[2][0] = -sin(theta)).
    let sin_pitch = |n: usize| -s[n].vehicle_rotation[2][0];
    assert!((sin_pitch(1) - 1.0).abs() < 1e-15);
    assert!((sin_pitch(2) + 1.0).abs() < 1e-15);
    assert!(sin_pitch(3) < 1.0 && 1.0 - sin_pitch(3) < 1e-13);
    // States 4-5: upside down (body z along world -z); state 5 with qw < 0.
    for n in [4, 5] {
        assert!((s[n].vehicle_rotation[2][2] + 1.0).abs() < 1e-15);
    }
    assert!(s[5].q[6] < 0.0);
    // The random attitudes cover both quaternion hemispheres and every octant of body z.
    let random = &s[6..];
    assert!(random.iter().any(|x| x.q[6] < 0.0) && random.iter().any(|x| x.q[6] > 0.0));
    assert!(random.iter().any(|x| x.vehicle_rotation[2][2] < -0.5));
    assert!(random.iter().any(|x| x.vehicle_rotation[2][0].abs() > 0.9));
}

#[test]
fn mass_matrix() {
    check("M (relative Frobenius)", TOL_M, |c| {
        let m = dynamic(&c.k.mass_matrix());
        Some((&m - &c.m_pin).norm() / c.m_pin.norm())
    });
    check("M (max |dM_ij| / sqrt(M_ii M_jj))", TOL_M_SCALED, m_scaled);
}

#[test]
fn nonlinear_effects() {
    let ours = |c: &Case| c.k.bias_forces(&c.x.nu).unwrap();
    check("C nu + g (plain)", TOL_NLE, |c| {
        Some(c.force_errors(&ours(c), &vector(&c.s.nle, 11)).0)
    });
    check("C nu + g (scaled)", TOL_NLE, nle_scaled);
}

#[test]
fn gravity_forces() {
    let ours = |c: &Case| c.k.gravity_forces();
    check("g (plain)", TOL_GRAVITY, |c| {
        Some(c.force_errors(&ours(c), &vector(&c.s.gravity, 11)).0)
    });
    check("g (scaled)", TOL_GRAVITY, |c| {
        Some(c.force_errors(&ours(c), &vector(&c.s.gravity, 11)).1)
    });
}

#[test]
fn forward_dynamics() {
    check("forward dynamics (force domain)", TOL_FD_FORCE, fd_force);
    check(
        "forward dynamics (relative acceleration)",
        TOL_FD_ACCEL,
        |c| {
            let a_pin = vector(&c.s.forward_dynamics, 11);
            Some((c.forward_dynamics() - &a_pin).norm() / a_pin.norm())
        },
    );
}

#[test]
fn derivative_uses_the_forward_dynamics() {
    // `free_flyer_derivative`'s nu' block is ABA's; its configuration blocks are the kinematics
    // p' = R v_b, quat' = 1/2 quat (0, omega_b), q' = nu[6..11].
    check("free_flyer_derivative", TOL_FD_ACCEL, |c| {
        let u = Vector11::from_column_slice(&c.s.u);
        let d = c.model.free_flyer_derivative(&c.x, &u).unwrap();
        let a_pin = vector(&c.s.forward_dynamics, 11);
        let da = (dynamic(&d).rows(12, 11) - &a_pin).norm() / a_pin.norm();
        let omega = Quaternion::from_parts(0.0, c.x.omega_body());
        let quat_dot = c.x.attitude.quaternion() * omega * 0.5;
        let expected = [
            (c.x.rotation() * c.x.nu.fixed_rows::<3>(0))
                .as_slice()
                .to_vec(),
            vec![quat_dot.w, quat_dot.i, quat_dot.j, quat_dot.k],
            c.x.nu.as_slice()[6..].to_vec(),
        ]
        .concat();
        let dk = (dynamic(&d).rows(0, 12) - DVector::from_vec(expected)).amax();
        Some(da.max(dk / c.x.nu.amax().max(1.0)))
    });
}

#[test]
fn energies() {
    check("kinetic energy", TOL_KINETIC, |c| {
        let d = c.k.kinetic_energy(&c.x.nu).unwrap() - c.s.kinetic_energy;
        Some(rel(d.abs(), c.s.kinetic_energy.max(1e-3)))
    });
    check("potential energy", TOL_POTENTIAL, potential);
}

#[test]
fn poses() {
    check("vehicle rotation", TOL_VEHICLE_ROTATION, vehicle_rotation);
    check("end-effector pose", TOL_EE_POSE, ee_pose);
}

#[test]
fn momentum() {
    check("momentum", TOL_MOMENTUM, |c| {
        let (lin, ang) = c.k.momentum(&c.x.nu).unwrap();
        let d = |ours: Vector3<f64>, pin: &[f64]| {
            let pin = vector(pin, 3);
            rel(
                (dynamic(&ours).column(0) - &pin).norm(),
                pin.norm().max(1e-3),
            )
        };
        Some(d(lin, &c.s.momentum_linear).max(d(ang, &c.s.momentum_angular)))
    });
}

/// The comparison has teeth: parameter errors of 1e-6 and a convention error miss the
/// tolerances by orders of magnitude.
#[test]
fn perturbed_models_are_rejected() {
    type Perturbation = (&'static str, fn(&mut Params));
    let perturbations: [Perturbation; 3] = [
        ("vehicle mass * (1 + 1e-6)", |p| {
            p.vehicle_mass *= 1.0 + 1e-6
        }),
        ("link-3 CoM x + 1e-6 m", |p| p.links[2].com[0] += 1e-6),
        ("wrist CoM z + 1e-6 m", |p| p.links[4].com[2] += 1e-6),
    ];
    let measures: [(&str, f64, &Measure<'static>); 4] = [
        ("M (scaled)", TOL_M_SCALED, &m_scaled),
        ("C nu + g (scaled)", TOL_NLE, &nle_scaled),
        ("forward dynamics", TOL_FD_FORCE, &fd_force),
        ("potential energy", TOL_POTENTIAL, &potential),
    ];
    for (what, perturb) in perturbations {
        let mut params = Params::default();
        perturb(&mut params);
        let model = Model::new(params).expect("valid parameters");
        for (name, tol, measure) in measures {
            let (e, _, _) = worst(&model, measure);
            println!("{what}: {name} {e:.1e} = {:.0e} x tolerance", e / tol);
            assert!(
                e > 1e3 * tol,
                "{what}: {name} does not detect it by a margin of 1e3 ({e:.1e})"
            );
        }
    }
    // Convention error: the attitude taken as world to body (the conjugate quaternion).
    let model = Model::new(Params::default()).unwrap();
    let conjugate = |mut x: FloatingState| {
        x.attitude = x.attitude.inverse();
        x
    };
    let (e_r, _, _) = worst_with(&model, &conjugate, &vehicle_rotation);
    let (e_ee, _, _) = worst_with(&model, &conjugate, &ee_pose);
    println!("conjugate attitude: vehicle rotation {e_r:.1e}, end-effector pose {e_ee:.1e}");
    assert!(e_r > 1e3 * TOL_VEHICLE_ROTATION && e_ee > 1e3 * TOL_EE_POSE);
}

/// The result of integrating the swing with our model: the worst absolute deviation from the
/// reference per block (position m, quaternion up to sign, q rad, v_b m/s, omega_b rad/s,
/// q' rad/s), the sample time of the overall worst, and the integrator.
struct Swing {
    deviation: [f64; 6],
    worst_time: f64,
    dopri: Dopri5<NX>,
}

impl Swing {
    fn worst(&self) -> f64 {
        self.deviation.iter().copied().fold(0.0, f64::max)
    }
}

/// Integrates the 1 s free arm swing with `model` by our `Dopri5` at tolerance `relative`
/// (floor 1 for every component: absolute `relative` near zero) from sample to sample of the
/// reference, comparing at each.
fn swing(model: &Model, traj: &Trajectory, relative: f64) -> Swing {
    let forces = Vector4::from_column_slice(&traj.rotor_forces);
    let wrench = RotorAllocation::from_params(model.params()).wrench(&forces);
    let x0 = FloatingState {
        position: Vector3::zeros(),
        attitude: UnitQuaternion::identity(),
        q: SVector::from(Q0),
        nu: Vector11::zeros(),
    };
    // Thrust and torques are body-frame and there is no world force: u does not depend on the
    // attitude, so one constant input serves the whole run.
    let u = free_flyer_input(
        &Matrix3::identity(),
        &wrench,
        &SVector::zeros(),
        &Vector3::zeros(),
    );
    let du = (dynamic(&u).column(0) - vector(&traj.u, 11)).amax();
    assert!(
        du < 1e-14,
        "generalised force differs from the script's: {du:e}"
    );
    assert_eq!(
        floating_state(&traj.samples[0].q, &traj.samples[0].v),
        x0,
        "initial state"
    );
    let tol = Tolerance::<NX> {
        relative,
        floor: FloatingVector::repeat(1.0),
    };
    let mut out = Swing {
        deviation: [0.0; 6],
        worst_time: 0.0,
        dopri: Dopri5::<NX>::new(traj.sample_interval, 1_000_000),
    };
    // Through the plant's own path: one call per communication interval, renormalised at its end.
    let mut ours = x0;
    for pair in traj.samples.windows(2) {
        let (t0, t1) = (pair[0].t, pair[1].t);
        model
            .free_flyer_integrate(&mut out.dopri, t0, t1, &mut ours, &tol, |_, _| u)
            .expect("integration");
        let pin = floating_state(&pair[1].q, &pair[1].v);
        // q and -q are the same attitude.
        let dq = (ours.attitude.coords - pin.attitude.coords)
            .amax()
            .min((ours.attitude.coords + pin.attitude.coords).amax());
        let block = [
            (ours.position - pin.position).amax(),
            dq,
            (ours.q - pin.q).amax(),
            (ours.nu.fixed_rows::<3>(0) - pin.nu.fixed_rows::<3>(0)).amax(),
            (ours.nu.fixed_rows::<3>(3) - pin.nu.fixed_rows::<3>(3)).amax(),
            (ours.nu.fixed_rows::<5>(6) - pin.nu.fixed_rows::<5>(6)).amax(),
        ];
        if block.iter().copied().fold(0.0, f64::max) > out.worst() {
            out.worst_time = t1;
        }
        for (d, b) in out.deviation.iter_mut().zip(block) {
            *d = d.max(b);
        }
    }
    out
}

/// The 1 s free arm swing integrated by our `Dopri5` at relative tolerance 1e-10 against the
/// Pinocchio RKMK4 reference at every 10 ms sample: within the 1e-6.
#[test]
fn swing_trajectory_matches_pinocchio() {
    let reference = load();
    let traj = &reference.trajectory;
    // The reference is converged far below what is asserted here.
    println!(
        "reference: RKMK4 step {:.3e} s, error estimate {:.1e}, max joint rate {:.2} rad/s",
        traj.step, traj.error_estimate, traj.max_joint_rate
    );
    assert!(traj.error_estimate < 1e-3 * TOL_TRAJECTORY);
    assert_eq!(traj.samples.len(), 101);
    assert_eq!(traj.duration, 1.0);
    let max_rate = traj
        .samples
        .iter()
        .flat_map(|s| s.v[6..].iter().map(|x| x.abs()))
        .fold(0.0, f64::max);
    assert_eq!(max_rate, traj.max_joint_rate);
    // The swing is violent (the issue: ~44 rad/s): a demanding test of the integration.
    assert!(max_rate > 40.0);

    let model = Model::new(reference.params.clone()).unwrap();
    let s = swing(&model, traj, 1e-10);
    let d = &s.deviation;
    println!(
        "Dopri5 (rtol 1e-10): {} steps ({} rejected), {} evaluations",
        s.dopri.stats.accepted, s.dopri.stats.rejected, s.dopri.stats.evaluations
    );
    println!(
        "max deviation {:.2e} at t = {:.2} s; by block: position {:.1e} m, quaternion {:.1e}, \
         q {:.1e} rad, v_b {:.1e} m/s, omega_b {:.1e} rad/s, q' {:.1e} rad/s",
        s.worst(),
        s.worst_time,
        d[0],
        d[1],
        d[2],
        d[3],
        d[4],
        d[5]
    );
    assert!(
        s.worst() <= TOL_TRAJECTORY,
        "trajectory deviates from Pinocchio by {:.3e} > {TOL_TRAJECTORY:e}",
        s.worst()
    );
    // What is left is our integration error, not a model difference: it shrinks with the
    // tolerance (the swing amplifies a perturbation ~1e3-fold over the second, see
    // `swing_of_a_perturbed_model_is_rejected`, so a local error of 1e-10 ends near 1e-7).
    let tight = swing(&model, traj, 1e-12);
    println!(
        "at rtol 1e-12: max deviation {:.2e} ({} steps)",
        tight.worst(),
        tight.dopri.stats.accepted
    );
    assert!(tight.worst() < 0.1 * s.worst());
}

/// The trajectory comparison has teeth too: a link CoM 1e-6 m off or a vehicle mass 1e-6 off
/// leaves the 1e-6 band.
#[test]
fn swing_of_a_perturbed_model_is_rejected() {
    let reference = load();
    type Perturbation = (&'static str, fn(&mut Params));
    let perturbations: [Perturbation; 2] = [
        ("vehicle mass * (1 + 1e-6)", |p| {
            p.vehicle_mass *= 1.0 + 1e-6
        }),
        ("link-3 CoM x + 1e-6 m", |p| p.links[2].com[0] += 1e-6),
    ];
    for (what, perturb) in perturbations {
        let mut params = reference.params.clone();
        perturb(&mut params);
        let s = swing(&Model::new(params).unwrap(), &reference.trajectory, 1e-10);
        println!(
            "{what}: max deviation {:.2e} = {:.0} x tolerance",
            s.worst(),
            s.worst() / TOL_TRAJECTORY
        );
        assert!(s.worst() > 1e2 * TOL_TRAJECTORY, "{what}: not detected");
    }
}

/// `xi' = B nu` with `B = diag(R_b, T(phi_b)^-1 R_b, I5)` (eq. (8): `omega = T(phi) phi'`).
fn euler_map(x: &FloatingState) -> (Vector11, Matrix11) {
    let xi = x.euler_coordinates();
    let phi_b = xi.fixed_rows::<3>(3).into_owned();
    let r_b = rotation_zyx(&phi_b);
    let t_inv = euler_rate_matrix(&phi_b)
        .try_inverse()
        .expect("regular pitch");
    let mut b = Matrix11::identity();
    b.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_b);
    b.fixed_view_mut::<3, 3>(3, 3).copy_from(&(t_inv * r_b));
    (xi, b)
}

/// The same bodies in the two coordinate systems: `M_ff = B^T M_euler B` and equal kinetic
/// energies, on the reference states whose pitch is regular (|cos theta| >= 0.05) and on the
/// trajectory's samples.
#[test]
fn floating_mass_matrix_is_the_euler_one_transformed() {
    let reference = load();
    let model = Model::new(reference.params.clone()).unwrap();
    let states = reference
        .states
        .iter()
        .map(|s| floating_state(&s.q, &s.v))
        .chain(
            reference
                .trajectory
                .samples
                .iter()
                .map(|s| floating_state(&s.q, &s.v)),
        );
    let (mut worst_m, mut worst_t, mut compared) = (0.0_f64, 0.0_f64, 0);
    for x in states {
        let xi = x.euler_coordinates();
        if xi[4].cos().abs() < 0.05 {
            continue;
        }
        let (xi, b) = euler_map(&x);
        let xi_dot = b * x.nu;
        // The map agrees with `FloatingState::from_euler`.
        let back = FloatingState::from_euler(&xi, &xi_dot).unwrap();
        assert!((back.nu - x.nu).amax() <= 1e-12 * x.nu.amax().max(1.0));
        assert!(back.attitude.angle_to(&x.attitude) < 1e-14);

        let euler = model.kinematics(&xi).unwrap();
        let ff = model.free_flyer_kinematics(&x).unwrap();
        let m_ff = ff.mass_matrix();
        let d = b.transpose() * euler.mass_matrix() * b - m_ff;
        let e = Matrix11::from_fn(|i, j| d[(i, j)] / (m_ff[(i, i)] * m_ff[(j, j)]).sqrt()).amax();
        let t_ff = ff.kinetic_energy(&x.nu).unwrap();
        let t_euler = euler.kinetic_energy(&xi_dot).unwrap();
        worst_m = worst_m.max(e);
        worst_t = worst_t.max(rel((t_ff - t_euler).abs(), t_ff.max(1e-3)));
        compared += 1;
    }
    println!(
        "B^T M_euler B vs M_ff: worst {worst_m:.2e}; kinetic energy: worst {worst_t:.2e} \
         ({compared} states)"
    );
    assert!(compared >= 100, "only {compared} states compared");
    assert!(worst_m <= TOL_EULER_M, "M: {worst_m:e}");
    assert!(worst_t <= TOL_EULER_KINETIC, "kinetic energy: {worst_t:e}");
}
