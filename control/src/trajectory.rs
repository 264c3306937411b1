//! The case-study reference of the end effector (paper §5, Fig. 3; docs/SPEC.md §3).
//!
//! The paper gives the path only as a picture. This is docs/SPEC.md §3's analytic proposal:
//! a quintic timing law `s = 10 tau^3 - 15 tau^4 + 6 tau^5`, `tau = t / T_move` on
//! `[0, T_move] = [0, 55] s`, then a hover with `s = 1`;
//! position `p_d = p_e0 + [cos(4 pi s) - 1, 0.4 sin(4 pi s), 6 s]` (two turns of a helix,
//! 2 m wide in x, 0.8 m in y, 6 m up);
//! orientation `R_d = R_zyx((pi/5) s [1, 1, 1]) R_e0` (increments in the world frame).
//! Every derivative is exact (no finite differences).
//!
//! A second family the tuning never saw ([`Shape::Lemniscate`], issue 13): a figure eight
//! (lemniscate of Gerono) `p_d = p_e0 + [A_x sin(w s), A_y sin(2 w s), climb s]`,
//! `w = 2 pi turns`, with the orientation swept back and forth,
//! `R_d = R_zyx(rotation sin(w s) [1, 1, 1]) R_e0`, on the same timing law.

use aerial_arm_model::{euler_rate_matrix, euler_rate_matrix_dot, rotation_zyx};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The desired end-effector motion at one instant: the signals of the Trajectory FMU (docs/SPEC.md §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Desired position `p_e,d` (m).
    pub position: Vector3<f64>,
    /// Desired linear velocity `p_e,d'` (m/s).
    pub velocity: Vector3<f64>,
    /// Desired linear acceleration `p_e,d''` (m/s^2).
    pub acceleration: Vector3<f64>,
    /// Desired orientation `R_e,d` as a unit quaternion (w, x, y, z).
    pub orientation: UnitQuaternion<f64>,
    /// Desired angular velocity `omega_e,d`, world frame (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// Desired angular acceleration `omega_e,d'`, world frame (rad/s^2).
    pub angular_acceleration: Vector3<f64>,
}

impl Reference {
    /// A reference that holds a pose still.
    pub fn hold(position: Vector3<f64>, orientation: UnitQuaternion<f64>) -> Self {
        Reference {
            position,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            orientation,
            angular_velocity: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
        }
    }
}

/// The path of the reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// docs/SPEC.md §3's helix, `[A_x (cos(w s) - 1), A_y sin(w s), climb s]`, orientation
    /// `R_zyx(rotation s [1, 1, 1]) R_e0`: the case study.
    #[default]
    Helix,
    /// A figure eight (lemniscate of Gerono), `[A_x sin(w s), A_y sin(2 w s), climb s]`, `2 A_x`
    /// wide in x and `2 A_y` in y, one eight per turn; orientation swept back and forth,
    /// `R_zyx(rotation sin(w s) [1, 1, 1]) R_e0`.
    Lemniscate,
}

/// Parameters of the case-study reference (docs/SPEC.md §3). Defaults are the case study; the initial
/// orientation `R_e0` defaults to the end effector's at `q0` on a level vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaseStudyParams {
    /// The path: the case study's helix or the figure eight.
    pub shape: Shape,
    /// Initial end-effector position `p_e0` (m).
    pub initial_position: [f64; 3],
    /// Initial end-effector orientation `R_e0` as a unit quaternion (w, x, y, z).
    pub initial_orientation: [f64; 4],
    /// Duration of the motion `T_move` (s); a hover with `s = 1` follows.
    pub move_duration: f64,
    /// Number of helix turns over the motion (the case study: 2).
    pub turns: f64,
    /// Helix amplitude along x, `A_x` in `A_x (cos(2 pi turns s) - 1)` (m).
    pub amplitude_x: f64,
    /// Helix amplitude along y (m).
    pub amplitude_y: f64,
    /// Total climb along z (m).
    pub climb: f64,
    /// Total rotation about each world axis, the `pi/5` of `R_zyx((pi/5) s [1,1,1])` (rad).
    pub rotation: f64,
}

impl Default for CaseStudyParams {
    fn default() -> Self {
        let q = default_initial_orientation();
        CaseStudyParams {
            shape: Shape::Helix,
            initial_position: [1.0, 0.0, 0.0],
            initial_orientation: [q.w, q.i, q.j, q.k],
            move_duration: 55.0,
            turns: 2.0,
            amplitude_x: 1.0,
            amplitude_y: 0.4,
            climb: 6.0,
            rotation: std::f64::consts::PI / 5.0,
        }
    }
}

/// The end-effector orientation at `q0` on a level vehicle with zero yaw, from the default
/// model: `R_e0 = R_e^b(q0)` (docs/SPEC.md §3 initial state).
pub fn default_initial_orientation() -> UnitQuaternion<f64> {
    let model = aerial_arm_model::Model::new(aerial_arm_model::Params::default())
        .expect("the default parameters are valid");
    let q0 = nalgebra::SVector::<f64, 5>::from(aerial_arm_model::Q0);
    let frames = model.arm_frames(&q0).expect("q0 is finite");
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(frames[5].rotation))
}

/// The timing law `s(t)` and its first two derivatives (1, 1/s, 1/s^2).
fn timing(t: f64, duration: f64) -> (f64, f64, f64) {
    if t <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if t >= duration {
        return (1.0, 0.0, 0.0);
    }
    let tau = t / duration;
    let (t2, t3) = (tau * tau, tau * tau * tau);
    let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
    let ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / duration;
    let dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (duration * duration);
    (s, ds, dds)
}

/// The case-study reference generator.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseStudy {
    params: CaseStudyParams,
    p0: Vector3<f64>,
    r0: Matrix3<f64>,
}

impl CaseStudy {
    /// Builds the generator; the initial quaternion is normalised (it must not be zero).
    pub fn new(params: CaseStudyParams) -> Option<Self> {
        let [w, x, y, z] = params.initial_orientation;
        let q = nalgebra::Quaternion::new(w, x, y, z);
        let finite = params
            .initial_position
            .iter()
            .chain(&params.initial_orientation)
            .chain(&[
                params.move_duration,
                params.turns,
                params.amplitude_x,
                params.amplitude_y,
                params.climb,
                params.rotation,
            ])
            .all(|v| v.is_finite());
        if !finite || q.norm() <= 1e-9 || params.move_duration <= 0.0 {
            return None;
        }
        let r0 = UnitQuaternion::from_quaternion(q)
            .to_rotation_matrix()
            .into_inner();
        Some(CaseStudy {
            p0: Vector3::from(params.initial_position),
            r0,
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &CaseStudyParams {
        &self.params
    }

    /// The reference at time `t` (s).
    pub fn at(&self, t: f64) -> Reference {
        let p = &self.params;
        let (s, ds, dds) = timing(t, p.move_duration);
        let w = 2.0 * std::f64::consts::PI * p.turns;
        let (sn, cs) = (w * s).sin_cos();
        let (ax, ay) = (p.amplitude_x, p.amplitude_y);
        // The path f(s), f'(s), f''(s), and the sweep angle g(s), g'(s), g''(s).
        let (f0, f1, f2, g) = match p.shape {
            Shape::Helix => (
                Vector3::new(ax * (cs - 1.0), ay * sn, p.climb * s),
                Vector3::new(-ax * w * sn, ay * w * cs, p.climb),
                Vector3::new(-ax * w * w * cs, -ay * w * w * sn, 0.0),
                (p.rotation * s, p.rotation, 0.0),
            ),
            Shape::Lemniscate => {
                let (sn2, cs2) = (2.0 * w * s).sin_cos();
                (
                    Vector3::new(ax * sn, ay * sn2, p.climb * s),
                    Vector3::new(ax * w * cs, 2.0 * ay * w * cs2, p.climb),
                    Vector3::new(-ax * w * w * sn, -4.0 * ay * w * w * sn2, 0.0),
                    (
                        p.rotation * sn,
                        p.rotation * w * cs,
                        -p.rotation * w * w * sn,
                    ),
                )
            }
        };
        let position = self.p0 + f0;
        // d/dt f(s) = f'(s) s', d2/dt2 f(s) = f''(s) s'^2 + f'(s) s''.
        let velocity = f1 * ds;
        let acceleration = f2 * (ds * ds) + f1 * dds;
        let phi = Vector3::repeat(g.0);
        let dphi = Vector3::repeat(g.1 * ds);
        let ddphi = Vector3::repeat(g.2 * ds * ds + g.1 * dds);
        let r = rotation_zyx(&phi) * self.r0;
        let t_m = euler_rate_matrix(&phi);
        // Eq. (8) for the reference: omega_d = T(phi_d) phi_d', omega_d' = T phi_d'' + T' phi_d'.
        let angular_velocity = t_m * dphi;
        let angular_acceleration = t_m * ddphi + euler_rate_matrix_dot(&phi, &dphi) * dphi;
        Reference {
            position,
            velocity,
            acceleration,
            orientation: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
            angular_velocity,
            angular_acceleration,
        }
    }

    /// End of the case study: motion plus a 5 s hover (s).
    pub fn stop_time(&self) -> f64 {
        self.params.move_duration + 5.0
    }
}

impl Default for CaseStudy {
    fn default() -> Self {
        CaseStudy::new(CaseStudyParams::default()).expect("default parameters are valid")
    }
}
