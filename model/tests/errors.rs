//! Bad inputs give typed errors, never NaN or a panic; plus exact values the model must produce.

use aerial_arm_model::{
    MIN_COS_PITCH, Model, ModelError, Params, Q0, RotorAllocation, Vector11, Wrench, index,
};
use approx::assert_relative_eq;
use nalgebra::{Matrix3, Vector3, Vector4};

fn default_model() -> Model {
    Model::new(Params::default()).unwrap()
}

fn hover_xi() -> Vector11 {
    let mut xi = Vector11::zeros();
    xi.fixed_rows_mut::<5>(6).copy_from_slice(&Q0);
    xi
}

fn invalid_name(p: Params) -> String {
    match Model::new(p) {
        Err(ModelError::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn non_finite_inputs_are_named() {
    let m = default_model();
    let mut xi = hover_xi();
    xi[7] = f64::NAN;
    assert!(matches!(
        m.mass_matrix(&xi),
        Err(ModelError::NonFinite {
            quantity: "xi",
            index: 7,
            ..
        })
    ));
    let xi = hover_xi();
    let mut v = Vector11::zeros();
    v[2] = f64::INFINITY;
    assert!(matches!(
        m.bias_forces(&xi, &v),
        Err(ModelError::NonFinite {
            quantity: "xi_dot",
            index: 2,
            ..
        })
    ));
    let mut u = Vector11::zeros();
    u[10] = f64::NEG_INFINITY;
    let zero = Vector11::zeros();
    assert!(matches!(
        m.forward_dynamics(&xi, &zero, &u, &zero),
        Err(ModelError::NonFinite {
            quantity: "u",
            index: 10,
            ..
        })
    ));
    assert!(matches!(
        m.forward_dynamics(&xi, &zero, &zero, &u),
        Err(ModelError::NonFinite {
            quantity: "d",
            index: 10,
            ..
        })
    ));
}

#[test]
fn euler_singularity_is_rejected_not_nan() {
    let m = default_model();
    for theta in [
        std::f64::consts::FRAC_PI_2,
        -std::f64::consts::FRAC_PI_2,
        3.0 * std::f64::consts::FRAC_PI_2,
    ] {
        let mut xi = hover_xi();
        xi[index::THETA] = theta;
        let zero = Vector11::zeros();
        assert!(
            matches!(
                m.forward_dynamics(&xi, &zero, &zero, &zero),
                Err(ModelError::EulerSingularity { .. })
            ),
            "theta = {theta}"
        );
        assert!(matches!(
            m.kinematics(&xi),
            Err(ModelError::EulerSingularity { .. })
        ));
    }
    // Just outside the rejected band the model still answers with finite numbers.
    let mut xi = hover_xi();
    xi[index::THETA] = std::f64::consts::FRAC_PI_2 - 2.0 * MIN_COS_PITCH;
    let zero = Vector11::zeros();
    let a = m.forward_dynamics(&xi, &zero, &zero, &zero).unwrap();
    assert!(a.iter().all(|x| x.is_finite()));
}

#[test]
fn unphysical_parameters_are_rejected_by_name() {
    let p = Params {
        vehicle_mass: 0.0,
        ..Params::default()
    };
    assert_eq!(invalid_name(p), "vehicle_mass");

    let mut p = Params::default();
    p.links[2].mass = -0.1;
    assert_eq!(invalid_name(p), "links[3].mass");

    let mut p = Params::default();
    p.vehicle_inertia[1][1] = -0.029;
    assert_eq!(invalid_name(p), "vehicle_inertia");

    let mut p = Params::default();
    p.links[0].inertia[0][1] = 1e-5; // not symmetric
    assert_eq!(invalid_name(p), "links[1].inertia");

    let mut p = Params::default();
    p.links[4].inertia[2][2] = 1e-4; // 10e-5 > 1.2e-5 + 1.2e-5: no rigid body has it
    assert_eq!(invalid_name(p), "links[5].inertia");

    let p = Params {
        gravity: f64::NAN,
        ..Params::default()
    };
    assert_eq!(invalid_name(p), "gravity");

    let mut p = Params::default();
    p.links[1].dh.a = f64::INFINITY;
    assert_eq!(invalid_name(p), "links[2].dh");

    let p = Params {
        rotor_arm: 0.0,
        ..Params::default()
    };
    assert_eq!(invalid_name(p), "rotor_arm");
}

/// The inertia checks at their tolerances: a tensor asymmetric by more than 1e-12 of its
/// largest element is refused, one within rounding of that is not; the zero tensor is not
/// positive definite (it is symmetric); each principal moment may equal the sum of the other
/// two (a lamina, also rotated) but not exceed it, whichever axis it is about.
#[test]
fn inertia_tensors_are_checked_to_their_tolerances() {
    let check = |inertia: [[f64; 3]; 3]| -> Result<(), String> {
        let p = Params {
            vehicle_inertia: inertia,
            ..Params::default()
        };
        match Model::new(p) {
            Ok(_) => Ok(()),
            Err(ModelError::InvalidParameter { name, reason }) => {
                assert_eq!(name, "vehicle_inertia");
                Err(reason)
            }
            Err(e) => panic!("{e:?}"),
        }
    };
    let diag = |a: f64, b: f64, c: f64| [[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]];
    let refused = |inertia, what: &str| match check(inertia) {
        Err(reason) => assert!(reason.contains(what), "{reason} (expected: {what})"),
        Ok(()) => panic!("{inertia:?} accepted (expected: {what})"),
    };
    // Asymmetry: the largest element is 0.0275, the tolerance 2.75e-14.
    let mut i = diag(0.0145, 0.0145, 0.0275);
    i[0][1] = 1e-12;
    refused(i, "not symmetric");
    i[0][1] = 1e-15;
    assert_eq!(check(i), Ok(()));
    refused(diag(0.0, 0.0, 0.0), "not positive definite");
    // The triangle inequality of the principal moments.
    for big in [
        diag(3e-3, 1e-3, 1e-3),
        diag(1e-3, 3e-3, 1e-3),
        diag(1e-3, 1e-3, 3e-3),
    ] {
        refused(big, "triangle inequality");
    }
    for lamina in [
        diag(2e-3, 1e-3, 1e-3),
        diag(1e-3, 2e-3, 1e-3),
        diag(1e-3, 1e-3, 2e-3),
    ] {
        assert_eq!(check(lamina), Ok(()), "{lamina:?}");
    }
    let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1);
    let rotated = r.matrix()
        * Matrix3::from_diagonal(&Vector3::new(1e-3, 2e-3, 1e-3))
        * r.matrix().transpose();
    // Symmetrised (the product is symmetric only up to rounding).
    let mut a = [[0.0; 3]; 3];
    for (r, row) in a.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = 0.5 * (rotated[(r, c)] + rotated[(c, r)]);
        }
    }
    assert_eq!(check(a), Ok(()), "{a:?}");
}

#[test]
fn params_round_trip_through_json_and_reject_unknown_fields() {
    let p = Params::default();
    let json = serde_json::to_string_pretty(&p).unwrap();
    let back: Params = serde_json::from_str(&json).unwrap();
    assert_eq!(p, back);
    // Partial documents take the defaults for what they omit.
    let partial: Params = serde_json::from_str(r#"{"vehicle_mass": 2.5}"#).unwrap();
    assert_eq!(partial.vehicle_mass, 2.5);
    assert_eq!(partial.links, p.links);
    assert!(serde_json::from_str::<Params>(r#"{"vehicle_mas": 2.5}"#).is_err());
}

/// At hover, gravity on the translational coordinates is exactly the total weight, the
/// translational block of M is m_tot I3, and u = g holds the system still (xi'' = 0).
#[test]
fn hover_equilibrium_values() {
    let p = Params::default();
    let m = Model::new(p.clone()).unwrap();
    let xi = hover_xi();
    let k = m.kinematics(&xi).unwrap();
    let g = k.gravity_forces();
    let weight = p.total_mass() * p.gravity;
    assert_relative_eq!(
        g.fixed_rows::<3>(0).into_owned(),
        Vector3::new(0.0, 0.0, weight),
        epsilon = 1e-12
    );
    let mm = k.mass_matrix();
    assert_relative_eq!(
        mm.fixed_view::<3, 3>(0, 0).into_owned(),
        Matrix3::identity() * p.total_mass(),
        epsilon = 1e-13
    );
    let zero = Vector11::zeros();
    let acc = k.forward_dynamics(&zero, &g, &zero).unwrap();
    assert!(acc.norm() < 1e-9, "hover input does not hold still: {acc}");
    // Total mass 2.3 kg: 22.563 N of weight.
    assert_relative_eq!(weight, 2.3 * 9.81, epsilon = 1e-12);
}

/// The thrust and torques for hover are the weight split evenly over the four rotors.
#[test]
fn allocation_of_pure_thrust_is_even() {
    let a = RotorAllocation::from_params(&Params::default());
    let f = a.rotor_forces(&Wrench {
        thrust: 20.0,
        torque: Vector3::zeros(),
    });
    assert_relative_eq!(f, Vector4::repeat(5.0), epsilon = 1e-15);
    // One rotor pair differential gives a pure roll torque mu_x = l (f2 - f4).
    let w = a.wrench(&Vector4::new(5.0, 6.0, 5.0, 4.0));
    assert_relative_eq!(w.torque, Vector3::new(0.5, 0.0, 0.0), epsilon = 1e-15);
}

/// A non-finite state the plant integrates or restores is named as what it is, not as an
/// input (the Plant FMU passes this message to the importer).
#[test]
fn a_non_finite_state_is_not_called_an_input() {
    let mut x = aerial_arm_model::FloatingVector::zeros();
    x[3] = 1.0;
    x[9] = f64::NAN;
    let e = aerial_arm_model::FloatingState::from_vector(&x).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("floating state[9] = NaN"), "{msg}");
    assert!(!msg.contains("input"), "{msg}");
}
