//! Tables that tie a Rust configuration struct to declared `Real` parameters: each entry names
//! the variables, their unit and description, and how to read and write the struct. The same
//! table declares the variables, builds the struct from the values and writes a struct back, so
//! the three cannot drift apart.

use aerial_arm_fmi2::Values;
use aerial_arm_model::{ARM_DOF, LinkParams, Params};
use aerial_arm_modeldescription::{BaseType, Builder, element};

type Get<T> = Box<dyn Fn(&T) -> Vec<f64> + Send + Sync>;
type Set<T> = Box<dyn Fn(&mut T, &[f64]) + Send + Sync>;

/// One parameter (scalar or array) of a configuration `T`.
pub struct Field<T> {
    names: Vec<String>,
    unit: &'static str,
    description: String,
    get: Get<T>,
    set: Set<T>,
    min: Option<f64>,
    vrs: Vec<u32>,
}

/// A table of fields.
pub struct Fields<T> {
    fields: Vec<Field<T>>,
}

impl<T> Default for Fields<T> {
    fn default() -> Self {
        Fields { fields: Vec::new() }
    }
}

impl<T> Fields<T> {
    /// A scalar field.
    pub fn scalar(
        &mut self,
        name: impl Into<String>,
        unit: &'static str,
        description: impl Into<String>,
        get: impl Fn(&T) -> f64 + Send + Sync + 'static,
        set: impl Fn(&mut T, f64) + Send + Sync + 'static,
    ) -> &mut Self {
        self.fields.push(Field {
            names: vec![name.into()],
            unit,
            description: description.into(),
            get: Box::new(move |t| vec![get(t)]),
            set: Box::new(move |t, v| set(t, v[0])),
            min: None,
            vrs: Vec::new(),
        });
        self
    }

    /// An array field `name[1..=N]`.
    pub fn array<const N: usize>(
        &mut self,
        name: &str,
        unit: &'static str,
        description: impl Into<String>,
        get: impl Fn(&T) -> [f64; N] + Send + Sync + 'static,
        set: impl Fn(&mut T, [f64; N]) + Send + Sync + 'static,
    ) -> &mut Self {
        self.fields.push(Field {
            names: (1..=N).map(|k| element(name, k)).collect(),
            unit,
            description: description.into(),
            get: Box::new(move |t| get(t).to_vec()),
            set: Box::new(move |t, v| set(t, std::array::from_fn(|k| v[k]))),
            min: None,
            vrs: Vec::new(),
        });
        self
    }

    /// Gives the last field a lower bound (for physical quantities that must be positive).
    pub fn min(&mut self, m: f64) -> &mut Self {
        if let Some(f) = self.fields.last_mut() {
            f.min = Some(m);
        }
        self
    }

    /// Declares every field as fixed parameters with the start values of `defaults`.
    pub fn declare(&mut self, b: &mut Builder, defaults: &T) {
        for f in &mut self.fields {
            let starts = (f.get)(defaults);
            f.vrs = f
                .names
                .iter()
                .zip(&starts)
                .enumerate()
                .map(|(k, (n, s))| {
                    let d = if f.names.len() > 1 {
                        format!("{} [{}]", f.description, k + 1)
                    } else {
                        f.description.clone()
                    };
                    b.parameter_in(n, f.unit, *s, f.min, None, &d)
                })
                .collect();
        }
    }

    /// Writes every field's values into `t`.
    pub fn read(&self, values: &Values, t: &mut T) {
        for f in &self.fields {
            let v: Vec<f64> = f.vrs.iter().map(|&vr| values.real(vr)).collect();
            (f.set)(t, &v);
        }
    }

    /// Writes `t` into the values of every field the importer has not set itself.
    pub fn write_unset(&self, t: &T, values: &mut Values) {
        for f in &self.fields {
            let v = (f.get)(t);
            for (&vr, x) in f.vrs.iter().zip(v) {
                if !values.was_set(BaseType::Real, vr) {
                    values.real[vr as usize] = x;
                }
            }
        }
    }
}

fn inertia_get(m: &[[f64; 3]; 3]) -> [f64; 6] {
    [m[0][0], m[1][1], m[2][2], m[0][1], m[0][2], m[1][2]]
}

fn inertia_set(v: [f64; 6]) -> [[f64; 3]; 3] {
    [[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]]
}

/// The six independent elements `Ixx, Iyy, Izz, Ixy, Ixz, Iyz` of an inertia tensor as
/// parameters `prefix.Ixx`, ...
fn inertia<T: 'static>(
    f: &mut Fields<T>,
    prefix: &str,
    what: &str,
    get: impl Fn(&T) -> [[f64; 3]; 3] + Send + Sync + Clone + 'static,
    set: impl Fn(&mut T, [[f64; 3]; 3]) + Send + Sync + Clone + 'static,
) {
    for (k, n) in ["Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"]
        .iter()
        .enumerate()
    {
        let (g, g2, s) = (get.clone(), get.clone(), set.clone());
        f.scalar(
            format!("{prefix}.{n}"),
            "kg.m2",
            format!("{what}, element {n}"),
            move |t| inertia_get(&g2(t))[k],
            move |t, x| {
                let mut e = inertia_get(&g(t));
                e[k] = x;
                s(t, inertia_set(e));
            },
        );
        if k < 3 {
            f.min(0.0);
        }
    }
}

/// The physical parameters of SPEC §1 (`Params`), names prefixed with `prefix`.
pub fn physical(prefix: &str) -> Fields<Params> {
    let p = |n: &str| format!("{prefix}{n}");
    let mut f: Fields<Params> = Fields::default();
    f.scalar(
        p("gravity"),
        "m/s2",
        "Gravitational acceleration g0, along world -z",
        |x| x.gravity,
        |x, v| x.gravity = v,
    )
    .min(0.0);
    f.scalar(
        p("vehicle_mass"),
        "kg",
        "Vehicle mass m_b",
        |x| x.vehicle_mass,
        |x, v| x.vehicle_mass = v,
    )
    .min(0.0);
    inertia(
        &mut f,
        &p("vehicle_inertia"),
        "Vehicle inertia about its centre of mass, body axes",
        |x: &Params| x.vehicle_inertia,
        |x: &mut Params, v| x.vehicle_inertia = v,
    );
    f.scalar(
        p("rotor_arm"),
        "m",
        "Rotor arm l of eq. (12)",
        |x| x.rotor_arm,
        |x, v| x.rotor_arm = v,
    )
    .min(0.0);
    f.scalar(
        p("drag_thrust_ratio"),
        "m",
        "Drag/thrust ratio c = gamma_d/gamma_t of eq. (12)",
        |x| x.drag_thrust_ratio,
        |x, v| x.drag_thrust_ratio = v,
    )
    .min(0.0);
    f.array(
        &p("arm_base_position"),
        "m",
        "Arm base p_b0 in the body frame",
        |x: &Params| x.arm_base_position,
        |x, v| x.arm_base_position = v,
    );
    f.array(
        &p("arm_base_rpy"),
        "rad",
        "Arm base orientation R_b0 = Rz(yaw) Ry(pitch) Rx(roll) as (roll, pitch, yaw)",
        |x: &Params| x.arm_base_rpy,
        |x, v| x.arm_base_rpy = v,
    );
    for k in 0..ARM_DOF {
        let n = k + 1;
        let l = move |x: &Params| -> LinkParams { x.links[k] };
        f.scalar(
            p(&format!("link[{n}].a")),
            "m",
            format!("DH a of joint {n}"),
            move |x| l(x).dh.a,
            move |x, v| x.links[k].dh.a = v,
        );
        f.scalar(
            p(&format!("link[{n}].alpha")),
            "rad",
            format!("DH alpha of joint {n}"),
            move |x| l(x).dh.alpha,
            move |x, v| x.links[k].dh.alpha = v,
        );
        f.scalar(
            p(&format!("link[{n}].d")),
            "m",
            format!("DH d of joint {n}"),
            move |x| l(x).dh.d,
            move |x, v| x.links[k].dh.d = v,
        );
        f.scalar(
            p(&format!("link[{n}].theta_offset")),
            "rad",
            format!("DH theta offset of joint {n} (theta = q + offset)"),
            move |x| l(x).dh.theta_offset,
            move |x, v| x.links[k].dh.theta_offset = v,
        );
        f.scalar(
            p(&format!("link[{n}].mass")),
            "kg",
            format!("Mass of link {n}"),
            move |x| l(x).mass,
            move |x, v| x.links[k].mass = v,
        )
        .min(0.0);
        f.array(
            &p(&format!("link[{n}].com")),
            "m",
            format!("Centre of mass of link {n} in DH frame {n}"),
            move |x: &Params| l(x).com,
            move |x, v| x.links[k].com = v,
        );
        inertia(
            &mut f,
            &p(&format!("link[{n}].inertia")),
            &format!("Inertia of link {n} about its centre of mass, frame {n} axes"),
            move |x: &Params| x.links[k].inertia,
            move |x: &mut Params, v| x.links[k].inertia = v,
        );
    }
    f
}
