//! Shared proptest strategies and helpers of the controller's tests: random channel gains, RBF
//! sets with matching weight vectors, vectors, unit axes, well-conditioned CLIK configurations,
//! and the case study's default model, gains and initial state.
#![allow(dead_code)]

use std::f64::consts::PI;

use aerial_arm_control::{
    ChannelGains, ClikGains, ConfigurationRbf, ControllerConfig, Gains, Preset, RbfConfig, RbfInput,
};
use aerial_arm_model::{Model, NDOF, NZETA, Params, Q0, Vector11};
use nalgebra::{SVector, Vector3};
use proptest::prelude::*;

/// A vector with every element in `[-bound, bound)`.
pub fn vec3(bound: f64) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-bound..bound).prop_map(Vector3::from)
}

/// An 11-vector (one element per channel of `xi`) with every element in `[-bound, bound)`.
pub fn vec11(bound: f64) -> impl Strategy<Value = Vector11> {
    prop::array::uniform11(-bound..bound).prop_map(|a| Vector11::from_column_slice(&a))
}

/// A unit vector, uniformly distributed on the sphere (Archimedes: z uniform, azimuth uniform).
pub fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    (-1.0..1.0f64, -PI..PI).prop_map(|(z, a)| {
        let r = (1.0 - z * z).sqrt();
        Vector3::new(r * a.cos(), r * a.sin(), z)
    })
}

/// One inner-loop channel: `k_P` in (0.1, 200) 1/s^2, `k_V` in (0.1, 50) 1/s and the Lyapunov
/// cross weight `b` in (0, k_V) (as `b = ratio k_V`, ratio in (0.01, 0.99)).
pub fn channel_gains() -> impl Strategy<Value = ChannelGains> {
    (0.1..200.0f64, 0.1..50.0f64, 0.01..0.99f64).prop_map(|(kp, kv, ratio)| ChannelGains {
        kp,
        kv,
        b: ratio * kv,
    })
}

/// The 11 channels of the inner loop, independent.
pub fn channels() -> impl Strategy<Value = [ChannelGains; NDOF]> {
    prop::array::uniform11(channel_gains())
}

/// An RBF set: either input. Vehicle position: 1 to 7 centres in a 10 m box, width in
/// (0.2, 3) m. Configuration: 1 to 7 centres in `[-1.5, 1.5]^7`, width in (0.2, 3), a region
/// centred within 1 rad of `q0` and level, half-ranges in (0.1, 1) rad. With or without the
/// bias term.
pub fn rbf_config() -> impl Strategy<Value = RbfConfig> {
    (
        prop::collection::vec(prop::array::uniform3(-5.0..5.0f64), 1..8),
        0.2..3.0f64,
        any::<bool>(),
        any::<bool>(),
        prop::collection::vec(prop::array::uniform7(-1.5..1.5f64), 1..8),
        0.2..3.0f64,
        prop::array::uniform7(-1.0..1.0f64),
        prop::array::uniform7(0.1..1.0f64),
    )
        .prop_map(
            |(centres, width, bias_term, configuration, q_centres, q_width, shift, half_range)| {
                let mut region_centre = shift;
                for (c, q) in region_centre.iter_mut().zip(Q0) {
                    *c += q;
                }
                RbfConfig {
                    centres,
                    width,
                    bias_term,
                    radial: true,
                    normalised: false,
                    input: if configuration {
                        RbfInput::Configuration
                    } else {
                        RbfInput::VehiclePosition
                    },
                    configuration: ConfigurationRbf {
                        region_centre,
                        half_range,
                        centres: q_centres,
                        width: q_width,
                    },
                }
            },
        )
}

/// A configuration `xi` (p_b in m, psi, theta, phi, q in rad) near the operating region:
/// vehicle position within 6 m, angles within 1 rad, joints within 1 rad of `q0`.
pub fn configuration() -> impl Strategy<Value = Vector11> {
    (vec3(6.0), prop::array::uniform8(-1.0..1.0f64)).prop_map(|(p, a)| {
        let mut xi = Vector11::zeros();
        xi.fixed_rows_mut::<3>(0).copy_from(&p);
        for k in 0..8 {
            xi[3 + k] = a[k] + if k >= 3 { Q0[k - 3] } else { 0.0 };
        }
        xi
    })
}

/// An RBF set with the bias term on (so the regressor never vanishes).
pub fn rbf_config_with_bias() -> impl Strategy<Value = RbfConfig> {
    rbf_config().prop_map(|mut r| {
        r.bias_term = true;
        r
    })
}

/// An RBF set and a channel-major weight vector of the matching length `11 * basis_len`, every
/// element in `[-bound, bound)`.
pub fn rbf_with_weights(bound: f64) -> impl Strategy<Value = (RbfConfig, Vec<f64>)> {
    rbf_config().prop_flat_map(move |rbf| {
        let n = NDOF * rbf.basis_len();
        (Just(rbf), prop::collection::vec(-bound..bound, n))
    })
}

/// A CLIK configuration `zeta = [p_b, psi, q]` away from the wrist singularity: vehicle anywhere
/// in a 10 m box, any yaw, joints within 0.3 rad of `q0` (where `J_zeta` is well conditioned).
pub fn zeta_regular() -> impl Strategy<Value = SVector<f64, NZETA>> {
    (vec3(5.0), -PI..PI, prop::array::uniform5(-0.3..0.3f64)).prop_map(|(p, psi, dq)| {
        let mut z = SVector::<f64, NZETA>::zeros();
        z.fixed_rows_mut::<3>(0).copy_from(&p);
        z[3] = psi;
        for k in 0..5 {
            z[4 + k] = Q0[k] + dq[k];
        }
        z
    })
}

/// The default model (docs/SPEC.md §1 parameters).
pub fn default_model() -> Model {
    Model::new(Params::default()).expect("default parameters are valid")
}

/// The CLIK gains of the `default` preset, wired as the controller wires them.
pub fn default_clik_gains() -> ClikGains {
    let g = Gains::default_preset();
    ClikGains {
        kp: g.clik_p,
        kv: g.clik_v,
        k_n: g.null_space_damping,
        k_np: g.null_space_posture,
        dls_threshold: ControllerConfig::preset(Preset::Default).dls_threshold,
    }
}

/// The case study's initial configuration (docs/SPEC.md §3): level, zero yaw, `q = q0`, the vehicle placed
/// so that the end effector is at `p_e0 = (1, 0, 0)` m: `p_b = p_e0 + vehicle_offset`.
pub fn initial_xi(model: &Model) -> Vector11 {
    let p_b = Vector3::new(1.0, 0.0, 0.0) + aerial_arm_control::vehicle_offset(model);
    let mut xi = Vector11::zeros();
    xi.fixed_rows_mut::<3>(0).copy_from(&p_b);
    xi.fixed_rows_mut::<5>(6).copy_from_slice(&Q0);
    xi
}

/// `zeta` of [`initial_xi`].
pub fn initial_zeta(model: &Model) -> SVector<f64, NZETA> {
    aerial_arm_model::zeta_sigma_from_xi(&initial_xi(model)).0
}

/// `||a - b|| <= rel * max(||a||, ||b||) + floor`: a relative comparison of vectors with an
/// absolute floor for values that are legitimately zero.
pub fn close<const N: usize>(
    a: &SVector<f64, N>,
    b: &SVector<f64, N>,
    rel: f64,
    floor: f64,
) -> bool {
    (a - b).norm() <= rel * a.norm().max(b.norm()) + floor
}
