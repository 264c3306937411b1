//! The physical parameters of docs/SPEC.md §1 ([`Params`]) as a table: the plant's, and the controller's
//! internal model (prefixed `model.`).

use aerial_arm_model::{ARM_DOF, LinkParams, Params};

use crate::field;
use crate::table::{Field, Table};

/// The six independent elements of a symmetric inertia tensor, in parameter order: the suffix
/// of each parameter name (`prefix.Ixx`, ...) and its row and column.
pub const INERTIA_ELEMENTS: [(&str, usize, usize); 6] = [
    ("Ixx", 0, 0),
    ("Iyy", 1, 1),
    ("Izz", 2, 2),
    ("Ixy", 0, 1),
    ("Ixz", 0, 2),
    ("Iyz", 1, 2),
];

/// An inertia tensor (kg m^2) as the parameters `prefix.Ixx`, ..., `prefix.Iyz`; the diagonal
/// elements are at least 0, and setting an off-diagonal element sets both of its places.
pub(crate) fn inertia(prefix: &str, what: &str) -> Table<[[f64; 3]; 3]> {
    let mut f = Table::default();
    for (n, i, j) in INERTIA_ELEMENTS {
        f.scalar(
            format!("{prefix}.{n}"),
            "kg.m2",
            format!("{what}, element {n}"),
            move |m: &[[f64; 3]; 3]| m[i][j],
            move |m, x| {
                m[i][j] = x;
                m[j][i] = x;
            },
        );
        if i == j {
            f.min(0.0);
        }
    }
    f
}

/// The Denavit-Hartenberg row of a joint: name, unit, description, the field.
const DH: [(&str, &str, &str, Field<LinkParams, f64>); 4] = [
    ("a", "m", "DH a of joint", field!(dh.a)),
    ("alpha", "rad", "DH alpha of joint", field!(dh.alpha)),
    ("d", "m", "DH d of joint", field!(dh.d)),
    (
        "theta_offset",
        "rad",
        "DH theta offset of joint",
        field!(dh.theta_offset),
    ),
];

/// Link `n` (1-based) as the parameters `prefix.a`, ..., `prefix.inertia.Iyz`.
fn link(prefix: &str, n: usize) -> Table<LinkParams> {
    let mut f = Table::default();
    for (name, unit, what, field) in DH {
        let suffix = if name == "theta_offset" {
            " (theta = q + offset)"
        } else {
            ""
        };
        f.scalar_field(
            format!("{prefix}.{name}"),
            unit,
            format!("{what} {n}{suffix}"),
            field,
        );
    }
    f.scalar_field(
        format!("{prefix}.mass"),
        "kg",
        format!("Mass of link {n}"),
        field!(mass),
    )
    .min(0.0)
    .array_field(
        &format!("{prefix}.com"),
        "m",
        format!("Centre of mass of link {n} in DH frame {n}"),
        field!(com),
    )
    .embed(
        inertia(
            &format!("{prefix}.inertia"),
            &format!("Inertia of link {n} about its centre of mass, frame {n} axes"),
        ),
        |l: &LinkParams| &l.inertia,
        |l| &mut l.inertia,
    );
    f
}

/// The physical parameters of docs/SPEC.md §1, names prefixed with `prefix`.
pub fn physical(prefix: &str) -> Table<Params> {
    let p = |n: &str| format!("{prefix}{n}");
    let mut f: Table<Params> = Table::default();
    f.scalar_field(
        p("gravity"),
        "m/s2",
        "Gravitational acceleration g0, along world -z",
        field!(gravity),
    )
    .min(0.0)
    .scalar_field(
        p("vehicle_mass"),
        "kg",
        "Vehicle mass m_b",
        field!(vehicle_mass),
    )
    .min(0.0)
    .embed(
        inertia(
            &p("vehicle_inertia"),
            "Vehicle inertia about its centre of mass, body axes",
        ),
        |x: &Params| &x.vehicle_inertia,
        |x| &mut x.vehicle_inertia,
    )
    .scalar_field(
        p("rotor_arm"),
        "m",
        "Rotor arm l of eq. (12)",
        field!(rotor_arm),
    )
    .min(0.0)
    .scalar_field(
        p("drag_thrust_ratio"),
        "m",
        "Drag/thrust ratio c = gamma_d/gamma_t of eq. (12)",
        field!(drag_thrust_ratio),
    )
    .min(0.0)
    .array_field(
        &p("arm_base_position"),
        "m",
        "Arm base p_b0 in the body frame",
        field!(arm_base_position),
    )
    .array_field(
        &p("arm_base_rpy"),
        "rad",
        "Arm base orientation R_b0 = Rz(yaw) Ry(pitch) Rx(roll) as (roll, pitch, yaw)",
        field!(arm_base_rpy),
    );
    for k in 0..ARM_DOF {
        f.embed(
            link(&p(&format!("link[{}]", k + 1)), k + 1),
            move |x: &Params| &x.links[k],
            move |x| &mut x.links[k],
        );
    }
    f
}
