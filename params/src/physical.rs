//! The physical parameters of SPEC §1 ([`Params`]) as a table: the plant's, and the controller's
//! internal model (prefixed `model.`).

use aerial_arm_model::{ARM_DOF, DhParams, LinkParams, Params};

use crate::table::Table;

/// The six independent elements of a symmetric inertia tensor, in parameter order.
const INERTIA_ELEMENTS: [(&str, usize, usize); 6] = [
    ("Ixx", 0, 0),
    ("Iyy", 1, 1),
    ("Izz", 2, 2),
    ("Ixy", 0, 1),
    ("Ixz", 0, 2),
    ("Iyz", 1, 2),
];

/// An inertia tensor (kg m^2) as the parameters `prefix.Ixx`, ..., `prefix.Iyz`; the diagonal
/// elements are at least 0, and setting an off-diagonal element sets both of its places.
fn inertia(prefix: &str, what: &str) -> Table<[[f64; 3]; 3]> {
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
type DhField = (
    &'static str,
    &'static str,
    &'static str,
    fn(&mut DhParams) -> &mut f64,
);

const DH: [DhField; 4] = [
    ("a", "m", "DH a of joint", |d| &mut d.a),
    ("alpha", "rad", "DH alpha of joint", |d| &mut d.alpha),
    ("d", "m", "DH d of joint", |d| &mut d.d),
    ("theta_offset", "rad", "DH theta offset of joint", |d| {
        &mut d.theta_offset
    }),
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
        f.scalar(
            format!("{prefix}.{name}"),
            unit,
            format!("{what} {n}{suffix}"),
            move |l: &LinkParams| {
                let mut dh = l.dh;
                *field(&mut dh)
            },
            move |l, v| *field(&mut l.dh) = v,
        );
    }
    f.scalar(
        format!("{prefix}.mass"),
        "kg",
        format!("Mass of link {n}"),
        |l: &LinkParams| l.mass,
        |l, v| l.mass = v,
    )
    .min(0.0)
    .array(
        &format!("{prefix}.com"),
        "m",
        format!("Centre of mass of link {n} in DH frame {n}"),
        |l: &LinkParams| l.com,
        |l, v| l.com = v,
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

/// The physical parameters of SPEC §1, names prefixed with `prefix`.
pub fn physical(prefix: &str) -> Table<Params> {
    let p = |n: &str| format!("{prefix}{n}");
    let mut f: Table<Params> = Table::default();
    f.scalar(
        p("gravity"),
        "m/s2",
        "Gravitational acceleration g0, along world -z",
        |x| x.gravity,
        |x, v| x.gravity = v,
    )
    .min(0.0)
    .scalar(
        p("vehicle_mass"),
        "kg",
        "Vehicle mass m_b",
        |x| x.vehicle_mass,
        |x, v| x.vehicle_mass = v,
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
    .scalar(
        p("rotor_arm"),
        "m",
        "Rotor arm l of eq. (12)",
        |x| x.rotor_arm,
        |x, v| x.rotor_arm = v,
    )
    .min(0.0)
    .scalar(
        p("drag_thrust_ratio"),
        "m",
        "Drag/thrust ratio c = gamma_d/gamma_t of eq. (12)",
        |x| x.drag_thrust_ratio,
        |x, v| x.drag_thrust_ratio = v,
    )
    .min(0.0)
    .array(
        &p("arm_base_position"),
        "m",
        "Arm base p_b0 in the body frame",
        |x: &Params| x.arm_base_position,
        |x, v| x.arm_base_position = v,
    )
    .array(
        &p("arm_base_rpy"),
        "rad",
        "Arm base orientation R_b0 = Rz(yaw) Ry(pitch) Rx(roll) as (roll, pitch, yaw)",
        |x: &Params| x.arm_base_rpy,
        |x, v| x.arm_base_rpy = v,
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
