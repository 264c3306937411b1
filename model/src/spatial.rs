//! Minimal spatial (6D) vector algebra in Plücker coordinates (Featherstone, "Rigid Body Dynamics
//! Algorithms", 2008, ch. 2), with all vectors expressed in world-aligned axes about one fixed
//! reference point. Only what CRBA and RNEA need, on fixed-size 3-vectors for speed.

use nalgebra::{Matrix3, Vector3};

/// A spatial motion vector `[omega; v_O]`: angular velocity (rad/s) and the velocity (m/s) of the
/// body point that coincides with the reference point O (Featherstone 2008, §2.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Motion {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

/// A spatial force vector `[n_O; f]`: moment about O (N m) and force (N) (Featherstone 2008, §2.7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Force {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline]
    pub fn scale(&self, s: f64) -> Motion {
        Motion {
            ang: self.ang * s,
            lin: self.lin * s,
        }
    }

    #[inline]
    pub fn add(&self, o: &Motion) -> Motion {
        Motion {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }

    /// Spatial cross product for motions, `self x m` (Featherstone 2008, eq. 2.31).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }

    /// Spatial cross product for forces, `self x* f` (Featherstone 2008, eq. 2.32).
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            lin: self.ang.cross(&f.lin),
        }
    }

    /// The power pairing `m . f` (W per unit rate): `S^T F` gives a generalised force.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }
}

impl Force {
    pub const ZERO: Force = Force {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline]
    pub fn add(&self, o: &Force) -> Force {
        Force {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}

/// A spatial inertia about the reference point O: mass `m` (kg), first moment `h = m c` (kg m)
/// and rotational inertia about O, `I_O = I_c - m S(c)^2` (kg m^2) (Featherstone 2008, eq. 2.63).
/// Inertias about the same point add, so composite-body inertias are plain sums.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SpatialInertia {
    pub mass: f64,
    pub h: Vector3<f64>,
    pub i_o: Matrix3<f64>,
}

impl SpatialInertia {
    pub const ZERO: SpatialInertia = SpatialInertia {
        mass: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        i_o: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A body of mass `m` (kg) with centre of mass at `c` relative to O (m) and rotational
    /// inertia `i_c` about its centre of mass in world axes (kg m^2): parallel-axis theorem.
    #[inline]
    pub fn from_body(m: f64, c: &Vector3<f64>, i_c: &Matrix3<f64>) -> Self {
        let cc = c.dot(c);
        let mut i_o = *i_c - (c * c.transpose()) * m;
        i_o[(0, 0)] += m * cc;
        i_o[(1, 1)] += m * cc;
        i_o[(2, 2)] += m * cc;
        SpatialInertia {
            mass: m,
            h: c * m,
            i_o,
        }
    }

    #[inline]
    pub fn add(&self, o: &SpatialInertia) -> SpatialInertia {
        SpatialInertia {
            mass: self.mass + o.mass,
            h: self.h + o.h,
            i_o: self.i_o + o.i_o,
        }
    }

    /// Momentum `I v`: `n_O = I_O omega + h x v_O`, `f = m v_O - h x omega`.
    #[inline]
    pub fn mul(&self, v: &Motion) -> Force {
        Force {
            ang: self.i_o * v.ang + self.h.cross(&v.lin),
            lin: v.lin * self.mass - self.h.cross(&v.ang),
        }
    }
}
