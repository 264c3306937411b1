//! The gain presets against Table 1 (docs/SPEC.md §2.6), condition (48), and configuration validation.

use aerial_arm_control::{AttitudeLaw, ClikTilt, Controller, ControllerConfig, Gains, Preset};
use nalgebra::Matrix2;

/// Every field of `Gains` by name, as a list of numbers. The exhaustive destructuring makes this
/// fail to compile if a field is added, so the comparisons below cover every gain.
fn fields(g: &Gains) -> Vec<(&'static str, Vec<f64>)> {
    let Gains {
        position_p,
        position_v,
        yaw_p,
        yaw_v,
        pitch_p,
        pitch_v,
        roll_p,
        roll_v,
        joint_p,
        joint_v,
        clik_p,
        clik_v,
        null_space_damping,
        null_space_posture,
        beta,
    } = g.clone();
    vec![
        ("position_p", position_p.to_vec()),
        ("position_v", position_v.to_vec()),
        ("yaw_p", vec![yaw_p]),
        ("yaw_v", vec![yaw_v]),
        ("pitch_p", vec![pitch_p]),
        ("pitch_v", vec![pitch_v]),
        ("roll_p", vec![roll_p]),
        ("roll_v", vec![roll_v]),
        ("joint_p", joint_p.to_vec()),
        ("joint_v", joint_v.to_vec()),
        ("clik_p", clik_p.to_vec()),
        ("clik_v", clik_v.to_vec()),
        ("null_space_damping", vec![null_space_damping]),
        ("null_space_posture", vec![null_space_posture]),
        ("beta", vec![beta]),
    ]
}

/// `Gains::paper()` is Table 1 verbatim (docs/SPEC.md §2): K_p,P = 12 I3, K_p,V = 5 I3; k_psi 8, 3;
/// k_theta and k_phi 2, 1; K_q 140 I5, 20 I5; CLIK Kp 7.5 I6, Kv 0.6 I6; beta 4. (The null-space
/// gains are not in Table 1.)
#[test]
fn paper_is_table_1() {
    let g = Gains::paper();
    assert_eq!(g.position_p, [12.0; 3]);
    assert_eq!(g.position_v, [5.0; 3]);
    assert_eq!((g.yaw_p, g.yaw_v), (8.0, 3.0));
    assert_eq!((g.pitch_p, g.pitch_v), (2.0, 1.0));
    assert_eq!((g.roll_p, g.roll_v), (2.0, 1.0));
    assert_eq!(g.joint_p, [140.0; 5]);
    assert_eq!(g.joint_v, [20.0; 5]);
    assert_eq!(g.clik_p, [7.5; 6]);
    assert_eq!(g.clik_v, [0.6; 6]);
    assert_eq!(g.beta, 4.0);
    assert_eq!(ControllerConfig::preset(Preset::Paper).gains, g);
}

/// `default_preset()` differs from `paper()` in exactly position_p, position_v (the vertical
/// channel), pitch_p, pitch_v, roll_p, roll_v, joint_p, joint_v, clik_v and null_space_posture; its CLIK K_v is 5.5 (condition (48)) and its
/// null-space damping 2.
#[test]
fn default_differs_from_paper_only_where_documented() {
    let (p, d) = (Gains::paper(), Gains::default_preset());
    let differ: Vec<&str> = fields(&p)
        .into_iter()
        .zip(fields(&d))
        .filter(|(a, b)| a.1 != b.1)
        .map(|(a, _)| a.0)
        .collect();
    assert_eq!(
        differ,
        [
            "position_p",
            "position_v",
            "pitch_p",
            "pitch_v",
            "roll_p",
            "roll_v",
            "joint_p",
            "joint_v",
            "clik_v",
            "null_space_posture"
        ]
    );
    assert_eq!(d.clik_v, [5.5; 6]);
    assert_eq!(d.null_space_damping, 2.0);
    // The joints: 24.5 rad/s, damping ratio 1.43 on the model and 0.71 with four times its
    // inertia (documented in `default_preset`).
    assert_eq!((d.joint_p, d.joint_v), ([600.0; 5], [70.0; 5]));
    let zeta = |kp: f64, kv: f64, inertia: f64| kv / (2.0 * (kp * inertia).sqrt());
    assert!((zeta(d.joint_p[0], d.joint_v[0], 4.0) - 0.71).abs() < 0.01);
    // Only the vertical position channel differs, damping 0.9 against Table 1's 0.72.
    assert_eq!(
        (d.position_p, d.position_v),
        ([12.0, 12.0, 15.0], [5.0, 5.0, 7.0])
    );
    assert!((zeta(d.position_p[2], d.position_v[2], 1.0) - 0.9).abs() < 0.01);
    assert!((zeta(d.pitch_p, d.pitch_v, 1.0) - 0.875).abs() < 1e-9);
    assert_eq!(ControllerConfig::preset(Preset::Default).gains, d);
    // The documented reason for the attitude change: the attitude loop (natural frequency
    // sqrt(k_P)) faster than the position loop it serves (sqrt(12) = 3.46 rad/s); Table 1's
    // sqrt(2) is slower.
    let w_pos = p.position_p[0].sqrt();
    assert!(d.pitch_p.sqrt() > 2.0 * w_pos && d.roll_p.sqrt() > 2.0 * w_pos);
    assert!(p.pitch_p.sqrt() < w_pos);
}

/// Condition (48), `lambda_min(Kv,O) > lambda_max(Kp,O)^2 / (2 lambda_min(Kp,O))`, on the
/// orientation rows of the CLIK gains: fails for Table 1 (0.6 < 3.75), holds for the default
/// (5.5 > 3.75).
#[test]
fn condition_48() {
    let holds = |g: &Gains| {
        let kp = &g.clik_p[3..6];
        let kv = &g.clik_v[3..6];
        let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
        let max = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let rhs = max(kp).powi(2) / (2.0 * min(kp));
        assert_eq!(rhs, 3.75);
        min(kv) > rhs
    };
    assert!(!holds(&Gains::paper()));
    assert!(holds(&Gains::default_preset()));
}

/// Both presets' inner-loop channels (in `xi` order) and CLIK rows are Hurwitz, and the
/// channels carry the right gains with `b = ratio * k_V`.
#[test]
fn preset_channels() {
    for g in [Gains::paper(), Gains::default_preset()] {
        let ch = g.channels(0.5);
        let kp = [
            g.position_p[0],
            g.position_p[1],
            g.position_p[2],
            g.yaw_p,
            g.pitch_p,
            g.roll_p,
            g.joint_p[0],
            g.joint_p[1],
            g.joint_p[2],
            g.joint_p[3],
            g.joint_p[4],
        ];
        let kv = [
            g.position_v[0],
            g.position_v[1],
            g.position_v[2],
            g.yaw_v,
            g.pitch_v,
            g.roll_v,
            g.joint_v[0],
            g.joint_v[1],
            g.joint_v[2],
            g.joint_v[3],
            g.joint_v[4],
        ];
        for (i, c) in ch.iter().enumerate() {
            assert_eq!(
                (c.kp, c.kv, c.b),
                (kp[i], kv[i], 0.5 * kv[i]),
                "channel {i}"
            );
            assert!(c.omega().complex_eigenvalues().iter().all(|l| l.re < 0.0));
            assert!(c.q().cholesky().is_some() && c.p_z().cholesky().is_some());
        }
        for k in 0..6 {
            let a = Matrix2::new(0.0, 1.0, -g.clik_p[k], -g.clik_v[k]);
            assert!(a.complex_eigenvalues().iter().all(|l| l.re < 0.0));
        }
    }
}

/// The presets' structural choices (docs/SPEC.md §2): `paper` keeps the paper's CLIK (measured tilt) and
/// (26)-(27); `default` does not feed the measured tilt to the CLIK. Both validate and build.
#[test]
fn preset_structure() {
    let p = ControllerConfig::preset(Preset::Paper);
    assert_eq!(p.clik_tilt, ClikTilt::Measured);
    assert_eq!(p.attitude_law, AttitudeLaw::FeedForward);
    assert_eq!(p.reference_lowpass_time_constant, 0.0);
    let d = ControllerConfig::preset(Preset::Default);
    assert_ne!(d.clik_tilt, ClikTilt::Measured);
    for c in [&p, &d] {
        assert_eq!(c.period, 0.004);
        assert_eq!(c.nominal_factor, 0.9);
        assert_eq!(c.filter_time_constant, 0.03);
        assert!(c.adaptive_enabled);
        assert!(c.validate().is_ok());
        assert!(Controller::new(c.clone()).is_ok());
    }
    assert_eq!(ControllerConfig::default(), d);
}

/// `validate` checks every other field of the configuration, naming it: each edit below alone
/// is refused with that name (and by `Controller::new`), and the values at the edge of the
/// ranges that are allowed (a zero low-pass, no projection, a filtered CLIK tilt) pass.
#[test]
fn validate_names_each_field() {
    use aerial_arm_control::ActuatorLimits;
    type Edit = fn(&mut ControllerConfig);
    let cases: [(&str, Edit); 21] = [
        ("nominal_factor", |c| c.nominal_factor = 0.0),
        ("filter_time_constant", |c| {
            c.filter_time_constant = f64::NAN
        }),
        ("reference_filter_time_constant", |c| {
            c.reference_filter_time_constant = -0.03
        }),
        ("gains.beta", |c| c.gains.beta = 0.0),
        ("beta_factors[5]", |c| c.beta_factors[4] = -1.0),
        ("beta_factors[11]", |c| c.beta_factors[10] = f64::INFINITY),
        ("reference_lowpass_time_constant", |c| {
            c.reference_lowpass_time_constant = -0.01
        }),
        ("reference_lowpass_time_constant", |c| {
            c.reference_lowpass_time_constant = f64::INFINITY
        }),
        ("reference_lowpass_time_constant", |c| {
            c.reference_lowpass_time_constant = f64::NAN
        }),
        ("min_thrust", |c| c.min_thrust = 0.0),
        ("dls_threshold", |c| c.dls_threshold = f64::NAN),
        ("rbf.width", |c| c.rbf.width = -1.0),
        ("projection_radius", |c| c.projection_radius = Some(0.0)),
        ("clik_tilt.time_constant", |c| {
            c.clik_tilt = ClikTilt::Filtered { time_constant: 0.0 }
        }),
        ("actuator_limits", |c| {
            c.actuator_limits = Some(ActuatorLimits {
                thrust_min: -1.0,
                ..Default::default()
            })
        }),
        ("actuator_limits", |c| {
            c.actuator_limits = Some(ActuatorLimits {
                thrust_min: 15.0,
                ..Default::default()
            })
        }),
        ("actuator_limits", |c| {
            c.actuator_limits = Some(ActuatorLimits {
                joint_torque_max: 0.0,
                ..Default::default()
            })
        }),
        ("actuator_limits", |c| {
            c.actuator_limits = Some(ActuatorLimits {
                thrust_max: f64::INFINITY,
                ..Default::default()
            })
        }),
        ("mass_adaptation", |c| {
            c.mass_adaptation.as_mut().unwrap().payload_rate = f64::NAN
        }),
        ("params", |c| c.params.vehicle_mass = -1.0),
        ("params", |c| c.params.gravity = f64::NAN),
    ];
    let ok = ControllerConfig::preset(Preset::Default);
    for (name, edit) in cases {
        let mut c = ok.clone();
        edit(&mut c);
        let e = c.validate().expect_err(name);
        assert_eq!(e.name, name, "{e}");
        assert!(Controller::new(c).is_err(), "{name}");
    }
    type Allowed = fn(&mut ControllerConfig);
    let allowed: [Allowed; 4] = [
        |c| c.reference_lowpass_time_constant = 0.0,
        |c| c.projection_radius = None,
        |c| {
            c.clik_tilt = ClikTilt::Filtered {
                time_constant: 0.05,
            }
        },
        |c| c.actuator_limits = Some(ActuatorLimits::default()),
    ];
    for edit in allowed {
        let mut c = ok.clone();
        edit(&mut c);
        assert!(c.validate().is_ok(), "{c:?}");
    }
}

/// `validate` (and so `Controller::new`) rejects a non-positive or non-finite period, a `b`
/// ratio outside (0, 1), and a NaN or infinite gain anywhere in `Gains`, naming the parameter.
#[test]
fn validate_rejects_bad_values() {
    let ok = ControllerConfig::preset(Preset::Default);
    let expect_err = |c: &ControllerConfig, name: &str| {
        let e = c.validate().expect_err("accepted an invalid configuration");
        assert_eq!(e.name, name, "{e}");
        assert!(Controller::new(c.clone()).is_err());
    };
    for v in [-0.004, 0.0, f64::NAN, f64::INFINITY] {
        let mut c = ok.clone();
        c.period = v;
        expect_err(&c, "period");
    }
    for v in [0.0, 1.0, -0.5, 1.5, f64::NAN] {
        let mut c = ok.clone();
        c.lyapunov_b_ratio = v;
        expect_err(&c, "lyapunov_b_ratio");
    }
    // A NaN (or infinity) in every gain element, one at a time.
    let n = fields(&ok.gains).iter().map(|f| f.1.len()).sum::<usize>();
    assert_eq!(n, 3 + 3 + 6 + 10 + 12 + 3);
    for bad in [f64::NAN, f64::INFINITY] {
        for k in 0..n {
            let mut c = ok.clone();
            let g = &mut c.gains;
            let mut slots: Vec<&mut f64> = Vec::new();
            slots.extend(g.position_p.iter_mut());
            slots.extend(g.position_v.iter_mut());
            slots.extend([
                &mut g.yaw_p,
                &mut g.yaw_v,
                &mut g.pitch_p,
                &mut g.pitch_v,
                &mut g.roll_p,
                &mut g.roll_v,
            ]);
            slots.extend(g.joint_p.iter_mut());
            slots.extend(g.joint_v.iter_mut());
            slots.extend(g.clik_p.iter_mut());
            slots.extend(g.clik_v.iter_mut());
            slots.extend([
                &mut g.null_space_damping,
                &mut g.null_space_posture,
                &mut g.beta,
            ]);
            assert_eq!(slots.len(), n);
            *slots[k] = bad;
            let e = c.validate().expect_err("accepted a non-finite gain");
            assert!(e.name.starts_with("gains"), "slot {k}: {e}");
            assert!(Controller::new(c.clone()).is_err());
        }
    }
    // Values that are merely unusual are accepted: zero or negative gains (the harness decides
    // stability), b ratio just inside (0, 1).
    let mut c = ok.clone();
    c.gains.pitch_p = -1.0;
    c.gains.null_space_posture = 0.0;
    c.lyapunov_b_ratio = 0.999;
    assert!(c.validate().is_ok());
}

/// The fields `preset` derives: the thrust floor is a tenth of the weight (0.1 x 2.3 kg x
/// 9.81 m/s^2), each channel's `beta_i = beta * beta_factors[i]`, for both presets.
#[test]
fn preset_derived_fields() {
    for preset in [Preset::Paper, Preset::Default] {
        let c = ControllerConfig::preset(preset);
        assert!((c.params.total_mass() - 2.3).abs() < 1e-12);
        assert!(
            (c.min_thrust - 0.1 * 2.3 * 9.81).abs() < 1e-12,
            "{}",
            c.min_thrust
        );
        let beta = c.channel_beta();
        for (i, (b, f)) in beta.iter().zip(&c.beta_factors).enumerate() {
            assert_eq!(*b, c.gains.beta * f, "channel {i}");
        }
        if preset == Preset::Default {
            assert_eq!(beta[2], c.gains.beta * 0.01);
            assert_eq!(beta[0], c.gains.beta);
        }
    }
}

/// The two test-only negative controls do not survive a configuration file: read back, a
/// configuration has the predicted tilt unscaled (1) and the update law's own sign.
#[test]
fn negative_controls_are_not_read_from_a_file() {
    let mut c = ControllerConfig::preset(Preset::Default);
    c.predicted_tilt_scale = 0.5;
    c.reversed_update_law = true;
    let back: ControllerConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back.predicted_tilt_scale, 1.0);
    assert!(!back.reversed_update_law);
    assert_eq!(back, ControllerConfig::preset(Preset::Default));
}
