//! Property tests of the rigid-body model: the structural identities of Lagrangian mechanics
//! (docs/SPEC.md §1) that must hold at every configuration, for any physical parameter set.

mod common;

use aerial_arm_model::{
    Jacobian, Matrix11, Model, Params, RotorAllocation, Vector11, Wrench, euler_rate_matrix,
    euler_rate_matrix_dot, generalised_input, rot_x, rot_y, rot_z, rotation_zyx, skew,
};
use approx::assert_relative_eq;
use nalgebra::{Rotation3, Vector3, Vector4};
use proptest::prelude::*;
use std::f64::consts::PI;

fn model(p: Params) -> Model {
    Model::new(p).expect("valid parameters")
}

/// Central finite difference of a matrix-valued function along a direction, step `h`.
fn central<F, M>(f: F, xi: &Vector11, dir: &Vector11, h: f64) -> M
where
    F: Fn(&Vector11) -> M,
    M: std::ops::Sub<Output = M> + std::ops::Div<f64, Output = M>,
{
    (f(&(xi + dir * h)) - f(&(xi - dir * h))) / (2.0 * h)
}

/// Richardson-extrapolated central difference (error O(h^4)): the finite-difference reference
/// must be much more accurate than the tolerance it is compared with.
fn richardson<F, M>(f: F, xi: &Vector11, dir: &Vector11, h: f64) -> M
where
    F: Fn(&Vector11) -> M + Copy,
    M: std::ops::Sub<Output = M> + std::ops::Div<f64, Output = M> + std::ops::Mul<f64, Output = M>,
{
    let d1 = central(f, xi, dir, h);
    let d2 = central(f, xi, dir, h / 2.0);
    (d2 * 4.0 - d1) / 3.0
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// M is symmetric positive definite (nalgebra's Cholesky is the test) at every configuration.
    #[test]
    fn mass_matrix_is_symmetric_positive_definite(p in common::params(), xi in common::xi()) {
        let m = model(p).mass_matrix(&xi).unwrap();
        assert_relative_eq!(m, m.transpose(), max_relative = 1e-14);
        prop_assert!(m.cholesky().is_some(), "M not positive definite at {xi}");
        let eig = m.symmetric_eigenvalues();
        prop_assert!(eig.min() > 0.0);
    }

    /// The mass matrix equals the Hessian of the kinetic energy: 1/2 v^T M v computed body by
    /// body (sum of 1/2 V^T I V) matches the CRBA matrix.
    #[test]
    fn kinetic_energy_matches_mass_matrix(xi in common::xi(), v in common::vec11(3.0)) {
        let k = model(Params::default()).kinematics(&xi).unwrap();
        let t = k.kinetic_energy(&v).unwrap();
        let t_m = 0.5 * v.dot(&(k.mass_matrix() * v));
        assert_relative_eq!(t, t_m, max_relative = 1e-12);
    }

    /// RNEA(xi'') = M xi'' + C xi' + g, with C xi' + g from RNEA at zero acceleration and M from
    /// CRBA: two different algorithms agree.
    #[test]
    fn rnea_equals_crba_plus_bias(
        p in common::params(),
        xi in common::xi(),
        v in common::vec11(3.0),
        a in common::vec11(10.0),
    ) {
        let k = model(p).kinematics(&xi).unwrap();
        let tau = k.inverse_dynamics(&v, &a).unwrap();
        let expected = k.mass_matrix() * a + k.bias_forces(&v).unwrap();
        let scale = tau.norm().max(expected.norm());
        prop_assert!((tau - expected).norm() <= 1e-12 * scale, "{tau} vs {expected}");
    }

    /// The composite-inertia gravity vector equals RNEA with zero velocity and acceleration,
    /// and it is the gradient of the potential energy: g = dU/dxi.
    #[test]
    fn gravity_is_gradient_of_potential(p in common::params(), xi in common::xi(), dir in common::vec11(1.0)) {
        let m = model(p);
        let k = m.kinematics(&xi).unwrap();
        let g = k.gravity_forces();
        let rnea = k.bias_forces(&Vector11::zeros()).unwrap();
        assert_relative_eq!(g, rnea, epsilon = 1e-12 * g.norm());
        prop_assert_eq!(m.gravity_forces(&xi).unwrap(), g);
        let u = |x: &Vector11| m.kinematics(x).unwrap().potential_energy();
        let du = (u(&(xi + dir * 1e-4)) - u(&(xi - dir * 1e-4))) / 2e-4;
        let du = {
            let du2 = (u(&(xi + dir * 5e-5)) - u(&(xi - dir * 5e-5))) / 1e-4;
            (4.0 * du2 - du) / 3.0
        };
        prop_assert!((g.dot(&dir) - du).abs() <= 1e-7 * g.norm() * dir.norm());
    }

    /// The Christoffel C matrix reproduces C(xi, xi') xi' of RNEA, and M' - 2C is skew-symmetric
    /// (M' by Richardson-extrapolated finite differences along xi').
    #[test]
    fn mdot_minus_2c_is_skew(p in common::params(), xi in common::xi(), v in common::vec11(3.0)) {
        let m = model(p);
        let k = m.kinematics(&xi).unwrap();
        let c = k.coriolis_matrix(&v).unwrap();
        let cv = k.coriolis_forces(&v).unwrap();
        prop_assert!((c * v - cv).norm() <= 1e-11 * cv.norm().max(1e-12));
        let mdot: Matrix11 = richardson(|x| m.mass_matrix(x).unwrap(), &xi, &v, 1e-3);
        let n = mdot - c * 2.0;
        let scale = mdot.norm() + c.norm();
        prop_assert!((n + n.transpose()).norm() <= 1e-7 * scale,
            "|N + N^T| = {:e}, scale {:e}", (n + n.transpose()).norm(), scale);
        // And M' = C + C^T, the same identity seen from the other side.
        prop_assert!((mdot - c - c.transpose()).norm() <= 1e-7 * scale);
    }

    /// The end-effector Jacobian against finite differences of the pose of eqs. (2)-(3): the
    /// linear rows against p_e, the angular rows against the rotation log of R_e(+) R_e(-)^T.
    #[test]
    fn jacobian_matches_pose_differences(p in common::params(), xi in common::xi(), v in common::vec11(1.0)) {
        let m = model(p);
        let j = m.kinematics(&xi).unwrap().jacobian();
        let twist = j * v;
        let h = 1e-4;
        let pose = |x: &Vector11| m.end_effector_pose(x).unwrap();
        let (plus, minus) = (pose(&(xi + v * h)), pose(&(xi - v * h)));
        let (plus2, minus2) = (pose(&(xi + v * h / 2.0)), pose(&(xi - v * h / 2.0)));
        let lin1 = (plus.translation - minus.translation) / (2.0 * h);
        let lin2 = (plus2.translation - minus2.translation) / h;
        let lin = (lin2 * 4.0 - lin1) / 3.0;
        let w = |a: &aerial_arm_model::Pose, b: &aerial_arm_model::Pose, step: f64| {
            // vee of the skew part, sin(angle) * axis: odd in the step, so Richardson applies,
            // and free of the acos round-off of a small-angle log.
            let r = a.rotation * b.rotation.transpose();
            Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) / (2.0 * step)
        };
        let ang = (w(&plus2, &minus2, h) * 4.0 - w(&plus, &minus, 2.0 * h)) / 3.0;
        let scale = twist.norm().max(1e-6);
        prop_assert!((twist.fixed_rows::<3>(0) - lin).norm() <= 1e-7 * scale);
        prop_assert!((twist.fixed_rows::<3>(3) - ang).norm() <= 1e-7 * scale, "{} vs {}", twist.fixed_rows::<3>(3), ang);
    }

    /// The exact J' against a finite difference of J along xi'.
    #[test]
    fn jacobian_dot_matches_differences(p in common::params(), xi in common::xi(), v in common::vec11(2.0)) {
        let m = model(p);
        let jd = m.kinematics(&xi).unwrap().jacobian_dot(&v).unwrap();
        let fd: Jacobian = richardson(|x| m.kinematics(x).unwrap().jacobian(), &xi, &v, 1e-3);
        prop_assert!((jd - fd).norm() <= 1e-7 * jd.norm().max(1e-6), "{jd} vs {fd}");
    }

    /// Eq. (8): omega_b = T(phi) phi' is the angular velocity of R_b (S(omega) = R' R^T), and T'
    /// matches a finite difference.
    #[test]
    fn euler_rate_matrix_and_derivative(
        psi in -3.1..3.1f64, th in -1.2..1.2f64, ph in -3.1..3.1f64,
        rates in prop::array::uniform3(-2.0..2.0f64),
    ) {
        let phi = Vector3::new(psi, th, ph);
        let dphi = Vector3::from(rates);
        let h = 1e-5;
        let rdot = (rotation_zyx(&(phi + dphi * h)) - rotation_zyx(&(phi - dphi * h))) / (2.0 * h);
        let s = rdot * rotation_zyx(&phi).transpose();
        let w = euler_rate_matrix(&phi) * dphi;
        assert_relative_eq!(s, skew(&w), epsilon = 1e-8);
        let tdot = (euler_rate_matrix(&(phi + dphi * h)) - euler_rate_matrix(&(phi - dphi * h))) / (2.0 * h);
        assert_relative_eq!(euler_rate_matrix_dot(&phi, &dphi), tdot, epsilon = 1e-8);
    }

    /// Eq. (12) and its closed-form inverse round-trip, and agree with nalgebra's inverse of Gamma.
    #[test]
    fn allocation_round_trip(
        f in prop::array::uniform4(-20.0..20.0f64),
        l in 0.1..0.5f64, c in 0.005..0.1f64,
    ) {
        let a = RotorAllocation { rotor_arm: l, drag_thrust_ratio: c };
        let f = Vector4::from(f);
        let w = a.wrench(&f);
        let gamma_f = a.matrix() * f;
        assert_relative_eq!(gamma_f, Vector4::new(w.thrust, w.torque.x, w.torque.y, w.torque.z), epsilon = 1e-12);
        assert_relative_eq!(a.rotor_forces(&w), f, epsilon = 1e-11);
        let inv = a.matrix().try_inverse().unwrap();
        assert_relative_eq!(inv * gamma_f, a.rotor_forces(&w), epsilon = 1e-10);
    }

    /// The allocation within limits keeps what it promises, by priority: the exact wrench when
    /// it fits; else the roll/pitch torques and the thrust exactly, with the largest yaw torque
    /// of the requested sign that fits (a rotor at a limit); else the roll/pitch torques
    /// exactly, no yaw, and the thrust nearest the requested one that fits; else no yaw and the
    /// roll/pitch torques scaled by a common factor below 1 that spans the whole range. Always
    /// inside the limits. (Plain clipping of the exact forces fails this: it changes the
    /// thrust and the torques together.)
    #[test]
    fn allocation_within_limits_keeps_its_priorities(
        fz in -10.0..80.0f64, mu in prop::array::uniform3(-4.0..4.0f64),
        lo in 0.0..3.0f64, span in 2.0..20.0f64,
        l in 0.1..0.5f64, c in 0.005..0.1f64,
    ) {
        let a = RotorAllocation { rotor_arm: l, drag_thrust_ratio: c };
        let hi = lo + span;
        let w = Wrench { thrust: fz, torque: Vector3::from(mu) };
        let out = a.rotor_forces_within(&w, lo, hi);
        let f = out.forces;
        prop_assert!(f.iter().all(|x| (lo..=hi).contains(x)), "{f:?} outside [{lo}, {hi}]");
        let inside = |f: &Vector4<f64>| f.iter().all(|x| (lo - 1e-12..=hi + 1e-12).contains(x));
        let near = |x: f64, y: f64| (x - y).abs() < 1e-9;
        let got = a.wrench(&f);
        let exact = a.rotor_forces(&w);
        let no_yaw = a.rotor_forces(&Wrench { thrust: fz, torque: Vector3::new(mu[0], mu[1], 0.0) });
        let tilt = a.rotor_forces(&Wrench { thrust: 0.0, torque: Vector3::new(mu[0], mu[1], 0.0) });
        if inside(&exact) {
            prop_assert!(!out.saturated);
            prop_assert_eq!(out.cut, [false; 3]);
            assert_relative_eq!(f, exact, epsilon = 1e-12);
            return Ok(());
        }
        prop_assert!(out.saturated);
        if inside(&no_yaw) {
            prop_assert_eq!(out.cut, [false, false, true]);
            prop_assert!(f.iter().any(|x| near(*x, lo) || near(*x, hi)), "no rotor at a limit: {f:?}");
            assert_relative_eq!(got.thrust, fz, epsilon = 1e-9);
            assert_relative_eq!(got.torque.x, mu[0], epsilon = 1e-9);
            assert_relative_eq!(got.torque.y, mu[1], epsilon = 1e-9);
            let ratio = got.torque.z / mu[2];
            prop_assert!((-1e-9..1.0).contains(&ratio), "yaw ratio {ratio}");
            return Ok(());
        }
        prop_assert!(got.torque.z.abs() < 1e-9, "yaw {}", got.torque.z);
        // What was cut: the roll/pitch torques exactly when they span more than the range, the
        // yaw torque whenever one was asked for (the thrust: `allocation_reports_what_it_cut`).
        prop_assert_eq!(out.cut[1], tilt.max() - tilt.min() > span, "{:?}", out.cut);
        prop_assert_eq!(out.cut[2], mu[2] != 0.0, "{:?}", out.cut);
        if tilt.max() - tilt.min() <= span {
            assert_relative_eq!(got.torque.x, mu[0], epsilon = 1e-9);
            assert_relative_eq!(got.torque.y, mu[1], epsilon = 1e-9);
            // The nearest collective: clamped into the interval that keeps every rotor inside.
            let collective = (fz / 4.0).clamp(lo - tilt.min(), hi - tilt.max());
            assert_relative_eq!(got.thrust, 4.0 * collective, epsilon = 1e-9);
        } else {
            let t = if mu[0].abs() > mu[1].abs() { got.torque.x / mu[0] } else { got.torque.y / mu[1] };
            prop_assert!((0.0..1.0).contains(&t), "tilt ratio {t}");
            assert_relative_eq!(got.torque.x, t * mu[0], epsilon = 1e-9);
            assert_relative_eq!(got.torque.y, t * mu[1], epsilon = 1e-9);
            prop_assert!(near(f.max() - f.min(), span), "spread {} of {span}", f.max() - f.min());
        }
    }

    /// A non-finite wrench comes back non-finite (for the caller to reject), never a panic.
    #[test]
    fn allocation_within_limits_passes_non_finite_through(k in 0usize..4, bad in prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY])) {
        let a = RotorAllocation { rotor_arm: 0.3, drag_thrust_ratio: 0.02 };
        let mut v = [20.0, 0.5, -0.5, 0.1];
        v[k] = bad;
        let w = Wrench { thrust: v[0], torque: Vector3::new(v[1], v[2], v[3]) };
        let out = a.rotor_forces_within(&w, 0.0, 8.0);
        prop_assert!(out.forces.iter().any(|x| !x.is_finite()));
    }

    /// Eq. (11) is the power-consistent input map: u . xi' = f_w . p_b' + mu_w . omega_b + tau . q'
    /// for every thrust, torque, joint torque and velocity.
    #[test]
    fn input_map_preserves_power(
        xi in common::xi(), v in common::vec11(3.0),
        fz in 0.0..60.0f64, mu in prop::array::uniform3(-2.0..2.0f64),
        tau in prop::array::uniform5(-1.0..1.0f64),
    ) {
        let phi = xi.fixed_rows::<3>(3).into_owned();
        let w = Wrench { thrust: fz, torque: Vector3::from(mu) };
        let tau = nalgebra::SVector::<f64, 5>::from(tau);
        let u = generalised_input(&phi, &w, &tau).unwrap();
        let r = rotation_zyx(&phi);
        let omega = euler_rate_matrix(&phi) * v.fixed_rows::<3>(3);
        let power = (r * Vector3::new(0.0, 0.0, fz)).dot(&v.fixed_rows::<3>(0))
            + (r * w.torque).dot(&omega)
            + tau.dot(&v.fixed_rows::<5>(6));
        prop_assert!((u.dot(&v) - power).abs() <= 1e-11 * (1.0 + power.abs()));
    }

    /// Forward dynamics inverts inverse dynamics: RNEA(FD(u)) = u - d.
    #[test]
    fn forward_dynamics_inverts_rnea(
        p in common::params(), xi in common::xi(), v in common::vec11(3.0),
        u in common::vec11(20.0), d in common::vec11(1.0),
    ) {
        let m = model(p);
        let acc = m.forward_dynamics(&xi, &v, &u, &d).unwrap();
        let tau = m.inverse_dynamics(&xi, &v, &acc).unwrap();
        // M is badly conditioned (~5e5): the residual is relative to the force scale.
        prop_assert!((tau - (u - d)).norm() <= 1e-9 * (u.norm() + d.norm() + m.bias_forces(&xi, &v).unwrap().norm()));
    }

    /// The end-effector pose of the chain equals eqs. (2)-(3) assembled from the body-frame arm
    /// kinematics: p_e = p_b + R_b p_eb^b, R_e = R_b R_e^b.
    #[test]
    fn end_effector_pose_composes(xi in common::xi()) {
        let m = model(Params::default());
        let pose = m.end_effector_pose(&xi).unwrap();
        let q = xi.fixed_rows::<5>(6).into_owned();
        let arm = m.arm_frames(&q).unwrap()[5];
        let r_b = rotation_zyx(&xi.fixed_rows::<3>(3).into_owned());
        let p_b = xi.fixed_rows::<3>(0).into_owned();
        assert_relative_eq!(pose.translation, p_b + r_b * arm.translation, epsilon = 1e-12);
        assert_relative_eq!(pose.rotation, r_b * arm.rotation, epsilon = 1e-12);
        // Every DH frame in the world likewise, frame 5 the end effector; there is no frame 6.
        let k = m.kinematics(&xi).unwrap();
        let body = m.arm_frames(&q).unwrap();
        for (i, b) in body.iter().enumerate() {
            let f = k.arm_frame(i).unwrap();
            assert_relative_eq!(f.translation, p_b + r_b * b.translation, epsilon = 1e-12);
            assert_relative_eq!(f.rotation, r_b * b.rotation, epsilon = 1e-12);
        }
        prop_assert!(k.arm_frame(6).is_none());
    }

    /// The arm base is mounted at `arm_base_rpy = [roll, pitch, yaw]` (rad), rotated by
    /// `Rz(yaw) Ry(pitch) Rx(roll)`; the reference is nalgebra's `Rotation3::from_euler_angles`,
    /// which applies roll, then pitch, then yaw about the fixed axes. Frame 0 is that rotation at
    /// `arm_base_position`, and every later frame is the unrotated chain turned by it about the
    /// base. (The default mount has pitch 0 and yaw 0, where a wrong sign in `Ry` or `Rz` cannot
    /// show.)
    #[test]
    fn the_arm_base_is_mounted_at_its_roll_pitch_yaw(
        rpy in prop::array::uniform3(-PI..PI),
        q in prop::array::uniform5(-2.0..2.0f64),
    ) {
        let q = nalgebra::SVector::<f64, 5>::from(q);
        let base = Params::default().arm_base_position();
        let level = model(Params { arm_base_rpy: [0.0; 3], ..Params::default() });
        let mounted = model(Params { arm_base_rpy: rpy, ..Params::default() });
        let r_ab = *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix();
        let level = level.arm_frames(&q).unwrap();
        let mounted = mounted.arm_frames(&q).unwrap();
        assert_relative_eq!(mounted[0].rotation, r_ab, epsilon = 1e-14);
        assert_relative_eq!(mounted[0].translation, base, epsilon = 1e-14);
        for k in 0..6 {
            assert_relative_eq!(mounted[k].rotation, r_ab * level[k].rotation, epsilon = 1e-12);
            assert_relative_eq!(
                mounted[k].translation - base,
                r_ab * (level[k].translation - base),
                epsilon = 1e-12
            );
        }
    }

    /// `theta_i = q_i + theta_offset_i` (params.rs, the DH convention): a model whose joints
    /// carry offsets is the model without them at the joint angles shifted by the offsets, in
    /// its arm frames, end-effector pose and mass matrix. (The default offsets are all 0, where
    /// `q - offset` cannot show.)
    #[test]
    fn a_joint_offset_adds_to_the_joint_angle(
        offsets in prop::array::uniform5(-PI..PI),
        xi in common::xi(),
    ) {
        let mut p = Params::default();
        for (l, o) in p.links.iter_mut().zip(offsets) {
            l.dh.theta_offset = o;
        }
        let with = model(p);
        let without = model(Params::default());
        let mut shifted = xi;
        for k in 0..5 {
            shifted[6 + k] += offsets[k];
        }
        let q = xi.fixed_rows::<5>(6).into_owned();
        let q_shifted = shifted.fixed_rows::<5>(6).into_owned();
        let (a, b) = (with.arm_frames(&q).unwrap(), without.arm_frames(&q_shifted).unwrap());
        for k in 0..6 {
            assert_relative_eq!(a[k].rotation, b[k].rotation, epsilon = 1e-12);
            assert_relative_eq!(a[k].translation, b[k].translation, epsilon = 1e-12);
        }
        let (a, b) = (with.end_effector_pose(&xi).unwrap(), without.end_effector_pose(&shifted).unwrap());
        assert_relative_eq!(a.rotation, b.rotation, epsilon = 1e-12);
        assert_relative_eq!(a.translation, b.translation, epsilon = 1e-11);
        let (a, b) = (with.mass_matrix(&xi).unwrap(), without.mass_matrix(&shifted).unwrap());
        assert_relative_eq!(a, b, epsilon = 1e-12 * b.norm());
    }

    /// The elementary rotations equal nalgebra's rotations about the coordinate axes.
    #[test]
    fn elementary_rotations_turn_about_their_axes(a in -PI..PI) {
        assert_relative_eq!(rot_x(a), *Rotation3::from_axis_angle(&Vector3::x_axis(), a).matrix(), epsilon = 1e-15);
        assert_relative_eq!(rot_y(a), *Rotation3::from_axis_angle(&Vector3::y_axis(), a).matrix(), epsilon = 1e-15);
        assert_relative_eq!(rot_z(a), *Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix(), epsilon = 1e-15);
    }
}

/// `params` with one kilogram more on body `b` (0: the vehicle, 1..5: the links), centre of mass
/// and rotational inertia unchanged.
fn heavier(p: &Params, b: usize, dm: f64) -> Params {
    let mut q = p.clone();
    if b == 0 {
        q.vehicle_mass += dm;
    } else {
        q.links[b - 1].mass += dm;
    }
    q
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// The mass regressor is the difference of two inverse dynamics: the dynamics with body b
    /// heavier by dm (its centre of mass and rotational inertia kept) minus the nominal ones is
    /// `dm` times column b, at any state and acceleration (the dynamics are linear in the mass).
    #[test]
    fn mass_regressor_is_the_change_of_the_inverse_dynamics(
        p in common::params(),
        xi in common::xi(),
        v in common::vec11(3.0),
        a in common::vec11(5.0),
        dm in 0.01..1.0f64,
    ) {
        let m = model(p.clone());
        let y = m.kinematics(&xi).unwrap().mass_regressor(&v, &a, &Vector3::zeros()).unwrap();
        let base = m.inverse_dynamics(&xi, &v, &a).unwrap();
        for b in 0..6 {
            let moved = model(heavier(&p, b, dm)).inverse_dynamics(&xi, &v, &a).unwrap() - base;
            let scale = moved.amax().max(1e-9);
            assert_relative_eq!(moved / scale, y.column(b) * dm / scale, epsilon = 1e-10);
        }
    }

    /// The payload column is what a point mass held by the end effector adds
    /// (`Model::with_payload`, parallel-axis theorem), at any point of the end-effector frame.
    #[test]
    fn mass_regressor_payload_column_is_a_held_point_mass(
        xi in common::xi(),
        v in common::vec11(3.0),
        a in common::vec11(5.0),
        point in proptest::array::uniform3(-0.1..0.1f64),
        dm in 0.01..0.5f64,
    ) {
        let m = model(Params::default());
        let point = Vector3::from(point);
        let y = m.kinematics(&xi).unwrap().mass_regressor(&v, &a, &point).unwrap();
        // A nearly point-like payload: its own rotational inertia (1e-12 kg m^2) is negligible.
        let held = aerial_arm_model::Payload {
            mass: dm,
            com: point.into(),
            inertia: [[1e-12, 0.0, 0.0], [0.0, 1e-12, 0.0], [0.0, 0.0, 1e-12]],
        };
        let with = m.with_payload(&held).unwrap();
        let moved = with.inverse_dynamics(&xi, &v, &a).unwrap()
            - m.inverse_dynamics(&xi, &v, &a).unwrap();
        let scale = moved.amax().max(1e-9);
        assert_relative_eq!(moved / scale, y.column(6) * dm / scale, epsilon = 1e-9);
    }
}

/// Physics the regressor must obey, computed without the RNEA: at rest, column b is the
/// gradient of the potential energy that one kilogram more of body b adds, `g0 z_c(xi)`
/// (Richardson-extrapolated finite differences of `Model::energy`); the payload column is
/// `g0` times the gradient of the end effector's height. A wrong joint range or lever arm in
/// the regressor fails it.
/// The flags of what `rotor_forces_within` cut, on wrenches chosen so that the arithmetic is
/// exact (rotor arm 0.25 m, range [0, 8] N): [thrust, roll/pitch torques, yaw torque]. The
/// thrust is kept in the last case, where the roll/pitch torques are scaled to span the range
/// and the requested collective (4 N a rotor) is the one point that then fits.
#[test]
fn allocation_reports_what_it_cut() {
    let a = RotorAllocation {
        rotor_arm: 0.25,
        drag_thrust_ratio: 0.02,
    };
    let cases = [
        // Fits: nothing cut.
        ((16.0, [0.0, 1.0, 0.1]), [false, false, false]),
        // 4 N a rotor, yaw 1 N m (12.5 N a rotor): only the yaw torque cut.
        ((16.0, [0.0, 0.0, 1.0]), [false, false, true]),
        // 10 N a rotor, pitch differential of +-2 N: the thrust cut to 6 N a rotor.
        ((40.0, [0.0, 1.0, 0.0]), [true, false, false]),
        // Pitch differential of +-16 N (32 N of spread in 8 N): scaled by 1/4, thrust kept.
        ((16.0, [0.0, 8.0, 0.0]), [false, true, false]),
        // The same with yaw and a thrust of 10 N a rotor: all three cut.
        ((40.0, [0.0, 8.0, 0.5]), [true, true, true]),
    ];
    for ((thrust, mu), cut) in cases {
        let w = Wrench {
            thrust,
            torque: Vector3::from(mu),
        };
        let out = a.rotor_forces_within(&w, 0.0, 8.0);
        assert_eq!(
            out.cut, cut,
            "thrust {thrust} N, torques {mu:?} N m: {out:?}"
        );
        assert_eq!(out.saturated, cut.iter().any(|&c| c), "{out:?}");
        let got = a.wrench(&out.forces);
        if !cut[0] {
            assert_relative_eq!(got.thrust, thrust, epsilon = 1e-12);
        }
    }
}

#[test]
fn mass_regressor_at_rest_is_the_gradient_of_the_potential_energy() {
    let p = Params::default();
    let m = model(p.clone());
    let zero = Vector11::zeros();
    let configurations = [
        Vector11::from_column_slice(&[0.1, -0.2, 1.0, 0.3, 0.1, -0.2, 0.0, 0.7, -1.4, -0.6, 0.3]),
        Vector11::from_column_slice(&[1.0, 0.5, 2.0, -1.2, -0.3, 0.25, 0.9, 0.2, -0.4, 0.8, -1.0]),
    ];
    for xi in configurations {
        let y = m
            .kinematics(&xi)
            .unwrap()
            .mass_regressor(&zero, &zero, &Vector3::zeros())
            .unwrap();
        for b in 0..6 {
            let heavy = model(heavier(&p, b, 1.0));
            let added =
                |x: &Vector11| heavy.energy(x, &zero).unwrap() - m.energy(x, &zero).unwrap();
            for j in 0..11 {
                let mut dir = Vector11::zeros();
                dir[j] = 1.0;
                let g = richardson(added, &xi, &dir, 1e-3);
                assert!(
                    (g - y[(j, b)]).abs() < 1e-8,
                    "body {b} joint {j}: {g} vs {}",
                    y[(j, b)]
                );
            }
        }
        let height = |x: &Vector11| p.gravity * m.end_effector_pose(x).unwrap().translation.z;
        for j in 0..11 {
            let mut dir = Vector11::zeros();
            dir[j] = 1.0;
            let g = richardson(height, &xi, &dir, 1e-3);
            assert!(
                (g - y[(j, 6)]).abs() < 1e-8,
                "payload joint {j}: {g} vs {}",
                y[(j, 6)]
            );
        }
    }
}

/// A model keeps the parameters it was built from.
#[test]
fn a_model_keeps_its_parameters() {
    let mut p = Params {
        gravity: 3.71,
        vehicle_mass: 2.5,
        ..Params::default()
    };
    p.links[2].mass = 0.04;
    assert_eq!(Model::new(p.clone()).unwrap().params(), &p);
}

/// At rest on a level vehicle, gravity holds the whole system down: the generalised gravity on
/// the vehicle position is `(0, 0, m g)` with `m` the total mass (z up), and `Model::gravity_forces`
/// refuses a non-finite configuration.
#[test]
fn gravity_on_the_vehicle_is_the_total_weight() {
    let p = Params {
        gravity: 3.71,
        ..Params::default()
    };
    let m = Model::new(p.clone()).unwrap();
    let mut xi = Vector11::zeros();
    xi[3] = 0.7;
    xi[6] = 0.4;
    let g = m.gravity_forces(&xi).unwrap();
    assert_eq!([g[0], g[1]], [0.0, 0.0]);
    assert_relative_eq!(g[2], p.total_mass() * 3.71, max_relative = 1e-12);
    xi[8] = f64::NAN;
    assert!(m.gravity_forces(&xi).is_err());
}
