//! Rotation, Euler-angle and Denavit-Hartenberg kinematics (paper §2.1).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The skew-symmetric cross-product matrix `S(v)`, with `S(v) w = v x w` (Siciliano et al. 2009, eq. 3.9).
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Rotation about x by `a` (rad).
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y by `a` (rad).
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z by `a` (rad).
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Eq. (1): vehicle orientation `R_b = Rz(psi) Ry(theta) Rx(phi)` from the ZYX yaw-pitch-roll
/// angles `phi_b = [psi, theta, phi]` (rad).
pub fn rotation_zyx(phi_b: &Vector3<f64>) -> Matrix3<f64> {
    rotation_zyx_sc(phi_b[0].sin_cos(), phi_b[1].sin_cos(), phi_b[2].sin_cos())
}

/// Eq. (1) from the `(sin, cos)` of yaw, pitch and roll.
#[inline]
pub(crate) fn rotation_zyx_sc(
    (sps, cps): (f64, f64),
    (sth, cth): (f64, f64),
    (sph, cph): (f64, f64),
) -> Matrix3<f64> {
    Matrix3::new(
        cps * cth,
        cps * sth * sph - sps * cph,
        cps * sth * cph + sps * sph,
        sps * cth,
        sps * sth * sph + cps * cph,
        sps * sth * cph - cps * sph,
        -sth,
        cth * sph,
        cth * cph,
    )
}

/// ZYX angles `[psi, theta, phi]` (rad) of a rotation matrix: the inverse of [`rotation_zyx`] for
/// `theta` in (-pi/2, pi/2).
pub fn zyx_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let psi = r[(1, 0)].atan2(r[(0, 0)]);
    let theta = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let phi = r[(2, 1)].atan2(r[(2, 2)]);
    Vector3::new(psi, theta, phi)
}

/// Eq. (8): the matrix `T(phi_b)` with `omega_b = T(phi_b) phi_b'`, the vehicle's angular
/// velocity in the world frame (rad/s) from the ZYX angle rates (rad/s).
pub fn euler_rate_matrix(phi_b: &Vector3<f64>) -> Matrix3<f64> {
    let (sps, cps) = phi_b[0].sin_cos();
    let (sth, cth) = phi_b[1].sin_cos();
    Matrix3::new(0.0, -sps, cps * cth, 0.0, cps, sps * cth, 1.0, 0.0, -sth)
}

/// Time derivative of eq. (8), `T'(phi_b, phi_b')` (1/s), needed by the second-order CLIK (13)-(14).
pub fn euler_rate_matrix_dot(phi_b: &Vector3<f64>, phi_b_dot: &Vector3<f64>) -> Matrix3<f64> {
    let (sps, cps) = phi_b[0].sin_cos();
    let (sth, cth) = phi_b[1].sin_cos();
    let (dps, dth) = (phi_b_dot[0], phi_b_dot[1]);
    Matrix3::new(
        0.0,
        -cps * dps,
        -sps * cth * dps - cps * sth * dth,
        0.0,
        -sps * dps,
        cps * cth * dps - sps * sth * dth,
        0.0,
        0.0,
        -cth * dth,
    )
}

/// A rigid transform: orientation `rotation` and origin `translation` (m) of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation matrix of the frame.
    pub rotation: Matrix3<f64>,
    /// Origin of the frame (m).
    pub translation: Vector3<f64>,
}

impl Pose {
    /// The identity transform.
    pub fn identity() -> Self {
        Pose {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// Composition `self * other` (the frame `other` expressed in the parent of `self`).
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }

    /// Maps a point given in this frame to the parent frame.
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.translation + self.rotation * p
    }

    /// Orientation as a unit quaternion `(w, x, y, z)`.
    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.rotation))
    }
}

/// The fixed part of a standard DH transform, `Tz(d) Tx(a) Rx(alpha)`: the pose of frame `i`
/// relative to frame `i-1` after the joint rotation `Rz(theta_i)` (Siciliano et al. 2009, eq. 2.52).
pub fn dh_fixed(a: f64, alpha: f64, d: f64) -> Pose {
    Pose {
        rotation: rot_x(alpha),
        translation: Vector3::new(a, 0.0, d),
    }
}

/// The standard DH transform `A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)` (Siciliano et al. 2009, eq. 2.52).
pub fn dh_transform(theta: f64, a: f64, alpha: f64, d: f64) -> Pose {
    Pose {
        rotation: rot_z(theta),
        translation: Vector3::zeros(),
    }
    .compose(&dh_fixed(a, alpha, d))
}
