//! Cross-check of the rigid-body model against Pinocchio, an independent implementation.
//!
//! `tests/pinocchio/crosscheck.py` (repository root) builds the same 11-joint chain in
//! Pinocchio 4.1 (prismatic x, y, z; revolute z, y, x carrying the vehicle; the 5 DH arm joints)
//! from the same parameters and writes `tests/data/pinocchio_reference.json`: for 39 states
//! (3 hand-picked, 36 seeded random) the mass matrix (CRBA), `C xi'` and `g` (RNEA), forward
//! dynamics (ABA), the end-effector pose and, as extras, the end-effector Jacobian and its time
//! derivative, Pinocchio's Coriolis matrix and the energies. The internal property tests (M SPD,
//! RNEA = M a + C v + g, M' - 2C skew, Jacobians against finite differences) cannot catch a
//! convention error in the geometry (a DH frame, the arm base, the Euler order, where a CoM
//! sits); this comparison can.
//!
//! Pinocchio is not needed to run this test: the data file is committed. Regenerate it with the
//! commands in the docstring of `tests/pinocchio/crosscheck.py`.
//!
//! # Error measures and tolerances
//!
//! Every comparison is relative to the size of the quantity compared. The vehicle's entries
//! (kg, N) dwarf the wrist's (1e-6 kg m^2, 1e-3 N m), so a plain norm would hide an error in the
//! arm's small entries; each quantity is therefore compared twice:
//!
//! * plain: `||ours - pin|| / ||pin||` (Frobenius norm for matrices);
//! * scaled by the mass matrix's diagonal `D = diag(M)`: for M, element by element,
//!   `max_ij |dM_ij| / sqrt(M_ii M_jj)` (the natural scale, since `|M_ij| <= sqrt(M_ii M_jj)`
//!   for an SPD matrix); for generalised forces `f`, `||D^-1/2 df|| / ||D^-1/2 f||`, which
//!   weighs a wrist torque against a vehicle force as the inertia they act on does.
//!
//! The mass matrix has condition number ~5e5, so the forward dynamics are compared in the force
//! domain, `||D^-1/2 M (a - a_pin)|| / (||D^-1/2 u|| + ||D^-1/2 (C xi' + g)||)`: the residual of
//! the equation both sides solve, independent of the conditioning (and meaningful at the static
//! equilibrium state, where `a_pin` is rounding noise). The plain relative acceleration error is
//! also bounded, on states whose acceleration is not zero by construction.
//!
//! Each tolerance is about two orders of magnitude above the worst agreement measured over the 39
//! states when the file was generated (x86_64 Linux; the figure is in the comment of each
//! constant): any modelling difference (a wrong sign, a misplaced CoM, a swapped axis gives
//! O(1e-3) or more) fails by many orders, while a different but equally valid floating-point
//! evaluation order passes. Run with `--nocapture` to see the measured figures.

mod common;
use aerial_arm_model::{Kinematics, Model, Params, Vector11};
use common::{dynamic, matrix, vector};
use nalgebra::{DMatrix, DVector};
use serde::Deserialize;

const DATA: &str = include_str!("data/pinocchio_reference.json");

/// Mass matrix, plain relative Frobenius error. Measured 1.4e-17.
const TOL_M: f64 = 2e-15;
/// Mass matrix, `max_ij |dM_ij| / sqrt(M_ii M_jj)`. Measured 2.0e-13, always on the wrist-roll
/// entry `M[10][10]` = 4.5e-6 kg m^2 (error 9e-19): our spatial inertias are referred to the
/// vehicle CoM, ~0.2 m away, so that entry is what is left of terms ~1e-3 kg m^2 that cancel.
const TOL_M_SCALED: f64 = 2e-11;
/// `C(xi, xi') xi'`, plain and scaled. Measured 5.8e-14 plain, 4.0e-14 scaled.
const TOL_CORIOLIS: f64 = 1e-11;
/// `g(xi)`, plain and scaled. Measured 3.3e-16 plain, 6.5e-16 scaled.
const TOL_GRAVITY: f64 = 1e-13;
/// Forward dynamics, force domain (scaled). Measured 2.0e-13.
const TOL_FD_FORCE: f64 = 2e-11;
/// Forward dynamics, plain relative acceleration error (38 states: all but the equilibrium).
/// Measured 2.0e-13.
const TOL_FD_ACCEL: f64 = 2e-11;
/// End-effector position, `||dp|| / max(||p||, 1 m)`. Measured 2.3e-16.
const TOL_EE_POSITION: f64 = 5e-14;
/// End-effector rotation matrix, largest element difference. Measured 2.2e-16.
const TOL_EE_ROTATION: f64 = 5e-14;
/// End-effector Jacobian, relative Frobenius. Measured 7.0e-16.
const TOL_JACOBIAN: f64 = 1e-13;
/// Its time derivative, relative Frobenius. Measured 2.6e-15.
const TOL_JACOBIAN_DOT: f64 = 5e-13;
/// Coriolis matrix (Christoffel) against Pinocchio's `computeCoriolisMatrix`, relative Frobenius.
/// Measured 2.5e-13 (our matrix is built by polarising RNEA, which costs a few digits).
const TOL_CORIOLIS_MATRIX: f64 = 5e-11;
/// Kinetic plus potential energy, relative. Measured 4.1e-16.
const TOL_ENERGY: f64 = 5e-14;

#[derive(Deserialize)]
struct Reference {
    generator: String,
    pinocchio_version: String,
    params: Params,
    states: Vec<State>,
}

#[derive(Deserialize)]
struct State {
    xi: Vec<f64>,
    xi_dot: Vec<f64>,
    u: Vec<f64>,
    mass_matrix: Vec<Vec<f64>>,
    coriolis: Vec<f64>,
    gravity: Vec<f64>,
    forward_dynamics: Vec<f64>,
    ee_position: Vec<f64>,
    ee_rotation: Vec<Vec<f64>>,
    ee_jacobian: Vec<Vec<f64>>,
    ee_jacobian_dot: Vec<Vec<f64>>,
    coriolis_matrix: Vec<Vec<f64>>,
    kinetic_energy: f64,
    potential_energy: f64,
}

fn load() -> Reference {
    let reference: Reference = serde_json::from_str(DATA).expect("reference file parses");
    assert!(reference.generator.contains("crosscheck.py"));
    assert!(!reference.pinocchio_version.is_empty());
    // Guard against a truncated or emptied file passing vacuously.
    assert!(
        reference.states.len() >= 30,
        "the reference file holds only {} states",
        reference.states.len()
    );
    reference
}

/// `err / size`, and 0 when the error is exactly zero (so that 0 / 0 at rest is agreement).
fn rel(err: f64, size: f64) -> f64 {
    if err == 0.0 { 0.0 } else { err / size }
}

/// One reference state with our model's kinematics at its configuration.
struct Case<'a> {
    s: &'a State,
    model: &'a Model,
    k: Kinematics,
    xi: Vector11,
    xi_dot: Vector11,
    /// Pinocchio's mass matrix.
    m_pin: DMatrix<f64>,
    /// `D^-1/2` with `D = diag(M)`, as a vector.
    inv_sqrt_diag: DVector<f64>,
}

impl Case<'_> {
    /// `D^-1/2 f`.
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
}

/// The worst `measure` over the reference states for `model`, with the state's index, and how
/// many states were measured (`measure` returns `None` to skip one).
fn worst(model: &Model, measure: &dyn Fn(&Case) -> Option<f64>) -> (f64, usize, usize) {
    let reference = load();
    let mut worst = (0.0_f64, usize::MAX, 0);
    for (n, s) in reference.states.iter().enumerate() {
        let xi = Vector11::from_column_slice(vector(&s.xi, 11).as_slice());
        let xi_dot = Vector11::from_column_slice(vector(&s.xi_dot, 11).as_slice());
        let m_pin = matrix(&s.mass_matrix, 11, 11);
        let inv_sqrt_diag = m_pin.diagonal().map(|d| 1.0 / d.sqrt());
        let case = Case {
            s,
            model,
            k: model.kinematics(&xi).expect("regular configuration"),
            xi,
            xi_dot,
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

/// Runs `measure` on every reference state with the model built from the reference's
/// parameters, prints the worst figure and asserts it is within `tol`; the failure message names
/// the worst state.
fn check(name: &str, tol: f64, measure: impl Fn(&Case) -> Option<f64>) {
    let params = load().params;
    assert_eq!(
        params,
        Params::default(),
        "the reference was generated for other parameters: regenerate it"
    );
    let model = Model::new(params).expect("valid parameters");
    let (e, n, compared) = worst(&model, &measure);
    assert!(compared >= 30, "{name}: only {compared} states compared");
    println!("{name}: worst {e:.2e} (state {n}), tolerance {tol:.0e}");
    assert!(
        e <= tol,
        "{name}: state {n} differs from Pinocchio by {e:.3e} > {tol:.0e}"
    );
}

#[test]
fn reference_parameters_are_the_defaults() {
    // The script hard-codes the docs/SPEC.md §1 defaults; they must be those of `Params::default()`,
    // bit for bit, or the reference describes another system: regenerate it.
    assert_eq!(load().params, Params::default());
}

#[test]
fn reference_holds_the_hand_picked_states() {
    let states = load().states;
    assert!(
        states[0]
            .xi
            .iter()
            .chain(&states[0].xi_dot)
            .all(|&x| x == 0.0)
    );
    let mut q0 = [0.0; 11];
    q0[6..].copy_from_slice(&aerial_arm_model::Q0);
    assert_eq!(states[1].xi, q0);
    assert_eq!(states[2].xi, q0);
    // State 2 is the static equilibrium u = g: Pinocchio's ABA gives rounding noise only.
    assert!(vector(&states[2].forward_dynamics, 11).amax() < 1e-12);
}

#[test]
fn mass_matrix() {
    check("M (relative Frobenius)", TOL_M, |c| {
        let m = dynamic(&c.k.mass_matrix());
        Some((&m - &c.m_pin).norm() / c.m_pin.norm())
    });
}

#[test]
fn mass_matrix_elementwise() {
    check("M (max |dM_ij| / sqrt(M_ii M_jj))", TOL_M_SCALED, |c| {
        let d = dynamic(&c.k.mass_matrix()) - &c.m_pin;
        let scaled = DMatrix::from_fn(11, 11, |i, j| {
            d[(i, j)] * c.inv_sqrt_diag[i] * c.inv_sqrt_diag[j]
        });
        Some(scaled.amax())
    });
}

#[test]
fn coriolis_forces() {
    let pin = |c: &Case| vector(&c.s.coriolis, 11);
    let ours = |c: &Case| c.k.coriolis_forces(&c.xi_dot).unwrap();
    check("C xi' (plain)", TOL_CORIOLIS, |c| {
        Some(c.force_errors(&ours(c), &pin(c)).0)
    });
    check("C xi' (scaled)", TOL_CORIOLIS, |c| {
        Some(c.force_errors(&ours(c), &pin(c)).1)
    });
}

#[test]
fn gravity_forces() {
    let pin = |c: &Case| vector(&c.s.gravity, 11);
    let ours = |c: &Case| c.k.gravity_forces();
    check("g (plain)", TOL_GRAVITY, |c| {
        Some(c.force_errors(&ours(c), &pin(c)).0)
    });
    check("g (scaled)", TOL_GRAVITY, |c| {
        Some(c.force_errors(&ours(c), &pin(c)).1)
    });
}

fn our_forward_dynamics(c: &Case) -> DVector<f64> {
    let u = Vector11::from_column_slice(&c.s.u);
    let a = c
        .model
        .forward_dynamics(&c.xi, &c.xi_dot, &u, &Vector11::zeros())
        .expect("forward dynamics");
    dynamic(&a).column(0).into_owned()
}

#[test]
fn forward_dynamics_force_domain() {
    check("forward dynamics (force domain)", TOL_FD_FORCE, |c| {
        let da = our_forward_dynamics(c) - vector(&c.s.forward_dynamics, 11);
        let bias = vector(&c.s.coriolis, 11) + vector(&c.s.gravity, 11);
        let size = c.scale(&vector(&c.s.u, 11)).norm() + c.scale(&bias).norm();
        Some(c.scale(&(&c.m_pin * da)).norm() / size)
    });
}

#[test]
fn forward_dynamics_acceleration() {
    check(
        "forward dynamics (relative acceleration)",
        TOL_FD_ACCEL,
        |c| {
            let a_pin = vector(&c.s.forward_dynamics, 11);
            // Skip the static equilibrium, whose reference acceleration is rounding noise.
            (a_pin.norm() > 1e-9).then(|| (our_forward_dynamics(c) - &a_pin).norm() / a_pin.norm())
        },
    );
}

#[test]
fn end_effector_pose() {
    check("end-effector position", TOL_EE_POSITION, |c| {
        let p = dynamic(&c.k.end_effector_pose().translation);
        let p_pin = vector(&c.s.ee_position, 3);
        Some((p.column(0) - &p_pin).norm() / p_pin.norm().max(1.0))
    });
    check("end-effector rotation", TOL_EE_ROTATION, |c| {
        let r = dynamic(&c.k.end_effector_pose().rotation);
        Some((r - matrix(&c.s.ee_rotation, 3, 3)).amax())
    });
}

#[test]
fn end_effector_jacobian() {
    check("end-effector Jacobian", TOL_JACOBIAN, |c| {
        let j_pin = matrix(&c.s.ee_jacobian, 6, 11);
        Some((dynamic(&c.k.jacobian()) - &j_pin).norm() / j_pin.norm())
    });
    check("end-effector Jacobian derivative", TOL_JACOBIAN_DOT, |c| {
        let jd_pin = matrix(&c.s.ee_jacobian_dot, 6, 11);
        let jd = dynamic(&c.k.jacobian_dot(&c.xi_dot).unwrap());
        Some(rel((jd - &jd_pin).norm(), jd_pin.norm()))
    });
}

#[test]
fn coriolis_matrix() {
    // Pinocchio's C also satisfies M' - 2C skew; on this chain it coincides with the Christoffel
    // matrix that `coriolis_matrix` builds.
    check("Coriolis matrix", TOL_CORIOLIS_MATRIX, |c| {
        let c_pin = matrix(&c.s.coriolis_matrix, 11, 11);
        let ours = dynamic(&c.k.coriolis_matrix(&c.xi_dot).unwrap());
        Some(rel((ours - &c_pin).norm(), c_pin.norm()))
    });
}

#[test]
fn energy() {
    check("kinetic + potential energy", TOL_ENERGY, |c| {
        let kin = c.k.kinetic_energy(&c.xi_dot).unwrap() - c.s.kinetic_energy;
        let pot = c.k.potential_energy() - c.s.potential_energy;
        let size = c.s.kinetic_energy.abs() + c.s.potential_energy.abs();
        Some(rel(kin.abs() + pot.abs(), size))
    });
}

/// The comparison has teeth: small convention or parameter errors of the kind it exists to catch
/// miss the tolerances by orders of magnitude.
#[test]
fn perturbed_models_are_rejected() {
    use std::f64::consts::FRAC_PI_2;
    let m_scaled = |c: &Case| {
        let d = dynamic(&c.k.mass_matrix()) - &c.m_pin;
        Some(
            DMatrix::from_fn(11, 11, |i, j| {
                d[(i, j)] * c.inv_sqrt_diag[i] * c.inv_sqrt_diag[j]
            })
            .amax(),
        )
    };
    let ee = |c: &Case| {
        let p = dynamic(&c.k.end_effector_pose().translation);
        let r = dynamic(&c.k.end_effector_pose().rotation);
        let p_pin = vector(&c.s.ee_position, 3);
        Some(
            ((p.column(0) - &p_pin).norm() / p_pin.norm().max(1.0))
                .max((r - matrix(&c.s.ee_rotation, 3, 3)).amax()),
        )
    };
    type Perturbation = (&'static str, fn(&mut Params));
    let perturbations: [Perturbation; 5] = [
        ("wrist-roll inertia +1%", |p| {
            p.links[4].inertia[2][2] *= 1.01
        }),
        ("link-2 CoM sign", |p| {
            p.links[1].com[0] = -p.links[1].com[0]
        }),
        ("link-1 twist -pi/2", |p| p.links[0].dh.alpha = -FRAC_PI_2),
        ("arm base not flipped", |p| p.arm_base_rpy = [0.0; 3]),
        ("vehicle Ixx != Iyy", |p| p.vehicle_inertia[0][0] *= 1.001),
    ];
    for (what, perturb) in perturbations {
        let mut params = Params::default();
        perturb(&mut params);
        let model = Model::new(params).expect("valid parameters");
        let (e_m, _, _) = worst(&model, &m_scaled);
        let (e_ee, _, _) = worst(&model, &ee);
        println!("{what}: M (scaled) {e_m:.1e}, end-effector pose {e_ee:.1e}");
        assert!(
            e_m > 1e3 * TOL_M_SCALED || e_ee > 1e3 * TOL_EE_POSITION,
            "{what}: not detected (M {e_m:.1e}, pose {e_ee:.1e})"
        );
    }
}
