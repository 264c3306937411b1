//! A [`Table`] declared in an FMU ([`Bound`]): each entry of the table is one signal or
//! parameter, its declaration, and how it is read from or written to the FMU's [`Values`].
//! An output can only be declared with the function that computes it, and [`Bound::write`]
//! writes every output of the table, so no output is left unwritten; [`Declaring::finish`]
//! makes the declaration fail loudly when an output does not come from an output table or a
//! variable is named differently by the builder.

use aerial_arm_fmi2::{Described, Values};
use aerial_arm_modeldescription::{BaseType, Builder, Causality};
use aerial_arm_params::{Kind, NamedValue, Parameters, Table, Variable};

use crate::Model;

/// A table whose variables an FMU declares: the value reference of each variable, in table
/// order, and for parameters and inputs the value that reading starts from.
pub struct Bound<T> {
    table: Table<T>,
    vrs: Vec<(BaseType, u32)>,
    start: Option<T>,
}

fn base_type(k: &Kind) -> BaseType {
    match k {
        Kind::Real { .. } => BaseType::Real,
        Kind::Integer { .. } | Kind::Enumeration(_) => BaseType::Integer,
        Kind::Boolean => BaseType::Boolean,
    }
}

/// The unit of the real variables of an entry.
fn unit(vars: &[Variable]) -> Option<&'static str> {
    match vars.first()?.kind {
        Kind::Real { unit, .. } => Some(unit),
        _ => None,
    }
}

fn settable<T: 'static>(table: &Table<T>, what: &str) {
    for e in table.entries() {
        assert!(
            e.settable(),
            "{what} `{}` is read-only: it cannot be read from the FMU's values",
            e.variables()[0].name
        );
    }
}

/// An FMU's declaration under way: the builder, and the variables that tables declared in it,
/// checked against the declaration when it is finished.
pub struct Declaring {
    /// The builder, for what is not a table (experiment, capabilities).
    pub b: Builder,
    /// Name, base type and value reference of every variable declared from a table.
    declared: Vec<(String, BaseType, u32)>,
    /// Base type and value reference of every variable of an output table.
    outputs: Vec<(BaseType, u32)>,
}

impl Declaring {
    /// The declaration of the FMU `name` (its model name and identifier), with the case study's
    /// default experiment (docs/SPEC.md §3): 0 to 60 s, step 4 ms.
    pub fn new(name: &str, description: &str) -> Self {
        let mut b = Builder::new(name, name, description);
        b.default_experiment(0.0, 60.0, 0.004);
        Declaring {
            b,
            declared: Vec::new(),
            outputs: Vec::new(),
        }
    }

    fn bind<T: 'static>(
        &mut self,
        table: Table<T>,
        vrs: Vec<(BaseType, u32)>,
        start: Option<T>,
        outputs: bool,
    ) -> Bound<T> {
        for (v, &(t, vr)) in table.variables().zip(&vrs) {
            self.declared.push((v.name.clone(), t, vr));
        }
        if outputs {
            self.outputs.extend(&vrs);
        }
        Bound { table, vrs, start }
    }

    /// Declares every variable of `p` as a parameter, with its value in `p.defaults` as start
    /// value, after the enumeration types it uses: tunable where the table says so
    /// ([`Variable::tunable`], `Real` parameters only), fixed otherwise.
    pub fn parameters<T: 'static>(&mut self, p: Parameters<T>) -> Bound<T> {
        let b = &mut self.b;
        let Parameters {
            table, defaults, ..
        } = p;
        settable(&table, "parameter");
        let mut declared: Vec<&str> = Vec::new();
        for v in table.variables() {
            if let Kind::Enumeration(e) = v.kind
                && !declared.contains(&e.name)
            {
                b.enumeration(e.name, e.description, e.items);
                declared.push(e.name);
            }
        }
        let starts = table.get(&defaults);
        let vrs = table
            .variables()
            .zip(starts)
            .map(|(v, s)| {
                let (n, d) = (v.name.as_str(), v.description.as_str());
                let vr = match (v.kind, s) {
                    (Kind::Real { unit, min }, NamedValue::Real(x)) if v.tunable => {
                        b.tunable_parameter_in(n, unit, x, min, None, d)
                    }
                    (Kind::Real { unit, min }, NamedValue::Real(x)) => {
                        b.parameter_in(n, unit, x, min, None, d)
                    }
                    (k, _) if v.tunable => {
                        panic!("parameter `{n}` of kind {k:?} cannot be tunable (Real only)")
                    }
                    (Kind::Integer { min, max }, NamedValue::Integer(x)) => {
                        b.int_parameter(n, x, min, max, d)
                    }
                    (Kind::Enumeration(e), NamedValue::Integer(x)) => {
                        b.enum_parameter(n, e.name, x, d)
                    }
                    (Kind::Boolean, NamedValue::Boolean(x)) => b.bool_parameter(n, x, d),
                    (k, s) => panic!("parameter `{n}` of kind {k:?} has the start {s:?}"),
                };
                (base_type(&v.kind), vr)
            })
            .collect();
        self.bind(table, vrs, Some(defaults), false)
    }

    /// Declares every entry of `table` as `Real` inputs `name[1..=N]`, with their values in
    /// `start` as start values. Panics on an entry that is not a real array.
    pub fn inputs<T: 'static>(&mut self, table: Table<T>, start: T) -> Bound<T> {
        let b = &mut self.b;
        settable(&table, "input");
        let starts = table.get(&start);
        let mut vrs = Vec::new();
        for e in table.entries() {
            let (Some((name, description)), Some(unit)) = (e.array(), unit(e.variables())) else {
                panic!("input `{}` is not a real array", e.variables()[0].name);
            };
            let s: Vec<f64> = starts[vrs.len()..vrs.len() + e.variables().len()]
                .iter()
                .map(|v| v.real())
                .collect();
            let declared = b.inputs(name, unit, &s, description);
            vrs.extend(declared.into_iter().map(|vr| (BaseType::Real, vr)));
        }
        self.bind(table, vrs, Some(start), false)
    }

    /// Declares every entry of `table` as outputs (`Real` scalars and arrays, `Boolean`
    /// scalars), with direct feedthrough or not.
    pub fn outputs<T: 'static>(&mut self, table: Table<T>, feedthrough: bool) -> Bound<T> {
        let b = &mut self.b;
        let mut vrs = Vec::new();
        for e in table.entries() {
            let v = &e.variables()[0];
            let (n, d) = (v.name.as_str(), v.description.as_str());
            match (e.array(), v.kind) {
                (Some((name, description)), Kind::Real { unit, .. }) => {
                    let k = e.variables().len();
                    let declared = b.outputs(name, k, unit, feedthrough, description);
                    vrs.extend(declared.into_iter().map(|vr| (BaseType::Real, vr)));
                }
                (None, Kind::Real { unit, .. }) => {
                    vrs.push((BaseType::Real, b.output(n, unit, feedthrough, d)));
                }
                (None, Kind::Boolean) => {
                    vrs.push((BaseType::Boolean, b.bool_output(n, feedthrough, d)));
                }
                (_, k) => panic!("output `{n}` of kind {k:?} cannot be declared"),
            }
        }
        self.bind(table, vrs, None, true)
    }

    /// The finished declaration with the FMU's variables. Panics (a programming error that the
    /// FMU crates' tests catch) if a variable of a table is not declared under its name with its
    /// value reference, or if an output is not in an output table (it would never be written).
    pub fn finish<V>(self, vars: V) -> Model<V> {
        let d = self.b.finish();
        for (name, t, vr) in &self.declared {
            let v = d
                .variable(name)
                .unwrap_or_else(|| panic!("`{name}` is not declared under its name"));
            assert!(
                v.base_type() == *t && v.value_reference == *vr,
                "`{name}` is declared as {t:?} {vr}, found {:?} {}",
                v.base_type(),
                v.value_reference
            );
        }
        for v in d
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
        {
            assert!(
                self.outputs.contains(&(v.base_type(), v.value_reference)),
                "output `{}` of {} is not computed by an output table",
                v.name,
                d.model_name
            );
        }
        Model {
            described: Described::new(d),
            vars,
        }
    }
}

impl<T: 'static> Bound<T> {
    fn values(&self, values: &Values) -> Vec<NamedValue> {
        self.vrs
            .iter()
            .map(|&(t, vr)| match t {
                BaseType::Real => NamedValue::Real(values.real(vr)),
                BaseType::Integer => NamedValue::Integer(values.integer(vr)),
                BaseType::Boolean => NamedValue::Boolean(values.boolean(vr)),
            })
            .collect()
    }

    /// The start value with the variables' values written into it. Panics for outputs.
    pub fn read(&self, values: &Values) -> T
    where
        T: Clone,
    {
        let start = self.start.as_ref().expect("outputs are written, not read");
        self.table.with(start, &self.values(values))
    }

    /// Writes the variables of `t` into `values` where `only` holds and, if `unset`, the
    /// importer has not set them.
    fn store(&self, t: &T, values: &mut Values, only: impl Fn(&Variable) -> bool, unset: bool) {
        let vars = self.table.variables();
        for ((v, &(ty, vr)), x) in vars.zip(&self.vrs).zip(self.table.get(t)) {
            if !only(v) || (unset && values.was_set(ty, vr)) {
                continue;
            }
            let vr = vr as usize;
            match x {
                NamedValue::Real(x) => values.real[vr] = x,
                NamedValue::Integer(x) => values.integer[vr] = x,
                NamedValue::Boolean(x) => values.boolean[vr] = x,
            }
        }
    }

    /// Writes every variable of `t` into `values` (the outputs at a communication point).
    pub fn write(&self, t: &T, values: &mut Values) {
        self.store(t, values, |_| true, false);
    }

    /// Writes the variables of `t` for which `only` holds into `values`, where the importer has
    /// not set them itself.
    pub fn write_unset(&self, t: &T, values: &mut Values, only: impl Fn(&Variable) -> bool) {
        self.store(t, values, only, true);
    }

    /// The name and value reference of every tunable variable (all `Real`), in table order.
    pub fn tunable(&self) -> Vec<(String, u32)> {
        self.table
            .variables()
            .zip(&self.vrs)
            .filter(|(v, _)| v.tunable)
            .map(|(v, &(_, vr))| (v.name.clone(), vr))
            .collect()
    }

    /// The values in `t` of the tunable variables, in the order of [`Bound::tunable`].
    pub fn tunable_values(&self, t: &T) -> Vec<f64> {
        self.table
            .variables()
            .zip(self.table.get(t))
            .filter(|(v, _)| v.tunable)
            .map(|(_, x)| x.real())
            .collect()
    }

    /// `t` with its tunable variables set to `gains` (in the order of [`Bound::tunable`]); the
    /// rest of `t` as it is.
    pub fn with_tunable(&self, t: &T, gains: &[f64]) -> T
    where
        T: Clone,
    {
        let mut values = self.table.get(t);
        let tunable = self.table.variables().zip(values.iter_mut());
        for ((_, x), g) in tunable.filter(|(v, _)| v.tunable).zip(gains) {
            *x = NamedValue::Real(*g);
        }
        let mut out = t.clone();
        self.table.set_only(&mut out, &values, |v| v.tunable);
        out
    }

    /// The value reference of the variable `name`. Panics if there is none.
    pub fn vr(&self, name: &str) -> u32 {
        let k = self
            .table
            .variables()
            .position(|v| v.name == name)
            .unwrap_or_else(|| panic!("`{name}` is not in the table"));
        self.vrs[k].1
    }
}

#[cfg(test)]
mod tests {
    use aerial_arm_fmi2::Values;
    use aerial_arm_params::Table;

    use super::Declaring;

    fn outputs() -> Table<f64> {
        let mut t = Table::default();
        t.scalar_out("y", "m", "Y", |x: &f64| 2.0 * x)
            .array_out("z", "m/s", "Z", |x: &f64| [*x, -x])
            .boolean_out("big", "Big", |x: &f64| *x > 1.0);
        t
    }

    #[test]
    fn every_output_of_the_table_is_written() {
        let mut d = Declaring::new("M", "");
        let out = d.outputs(outputs(), false);
        let d = d.finish(()).described;
        let mut values = Values::start(&d.declaration);
        out.write(&3.0, &mut values);
        assert_eq!(values.real, [6.0, 3.0, -3.0]);
        assert_eq!(values.boolean, [true]);
    }

    #[test]
    #[should_panic(expected = "output `w` of M is not computed by an output table")]
    fn an_output_declared_outside_a_table_fails_loudly() {
        let mut d = Declaring::new("M", "");
        d.outputs(outputs(), false);
        d.b.output("w", "m", false, "Declared by hand, never written");
        d.finish(());
    }

    #[test]
    fn tunable_parameters_are_declared_tunable() {
        use aerial_arm_modeldescription::Variability;
        use aerial_arm_params::Parameters;
        let mut table: Table<[f64; 2]> = Table::default();
        table
            .scalar("a", "m", "A", |x: &[f64; 2]| x[0], |x, v| x[0] = v)
            .scalar("b", "1/s", "B", |x: &[f64; 2]| x[1], |x, v| x[1] = v)
            .tunable();
        let mut d = Declaring::new("M", "");
        let p = d.parameters(Parameters {
            model: "M",
            table,
            defaults: [1.0, 2.0],
        });
        assert_eq!(p.tunable(), [("b".to_owned(), 1)]);
        assert_eq!(p.tunable_values(&[3.0, 4.0]), [4.0]);
        assert_eq!(p.with_tunable(&[3.0, 4.0], &[5.0]), [3.0, 5.0]);
        let d = d.finish(()).described.declaration;
        let variability = |n: &str| d.variable(n).expect("declared").variability;
        assert_eq!(variability("a"), Variability::Fixed);
        assert_eq!(variability("b"), Variability::Tunable);
    }

    #[test]
    #[should_panic(expected = "parameter `on` of kind Boolean cannot be tunable")]
    fn only_real_parameters_can_be_tunable() {
        use aerial_arm_params::Parameters;
        let mut table: Table<bool> = Table::default();
        table
            .boolean("on", "On", |x: &bool| *x, |x, v| *x = v)
            .tunable();
        let mut d = Declaring::new("M", "");
        d.parameters(Parameters {
            model: "M",
            table,
            defaults: false,
        });
    }

    #[test]
    fn inputs_are_read_into_their_start() {
        let mut t: Table<[f64; 3]> = Table::default();
        t.array("u", "N", "U", |u: &[f64; 3]| *u, |u, v| *u = v);
        let mut d = Declaring::new("M", "");
        let input = d.inputs(t, [1.0, 2.0, 3.0]);
        let d = d.finish(()).described;
        let mut values = Values::start(&d.declaration);
        assert_eq!(input.read(&values), [1.0, 2.0, 3.0]);
        values.real[1] = 5.0;
        assert_eq!(input.read(&values), [1.0, 5.0, 3.0]);
    }

    /// An input table must be writable from the FMU's values: an output entry (a real array,
    /// which would otherwise be declared as inputs without complaint) fails loudly.
    #[test]
    #[should_panic(expected = "input `z[1]` is read-only")]
    fn a_read_only_input_fails_loudly() {
        let mut t: Table<f64> = Table::default();
        t.array_out("z", "m/s", "Z", |x: &f64| [*x, -x]);
        Declaring::new("M", "").inputs(t, 1.0);
    }

    /// The same for a parameter table.
    #[test]
    #[should_panic(expected = "parameter `y` is read-only")]
    fn a_read_only_parameter_fails_loudly() {
        use aerial_arm_params::Parameters;
        let mut t: Table<f64> = Table::default();
        t.scalar_out("y", "m", "Y", |x: &f64| 2.0 * x);
        Declaring::new("M", "").parameters(Parameters {
            model: "M",
            table: t,
            defaults: 1.0,
        });
    }

    /// `Bound::vr` is the value reference the declaration gave the variable: inputs after
    /// outputs, so that none of them is 0.
    #[test]
    fn vr_is_the_declared_value_reference() {
        let mut d = Declaring::new("M", "");
        let out = d.outputs(outputs(), false);
        let mut t: Table<[f64; 2]> = Table::default();
        t.array("u", "N", "U", |u: &[f64; 2]| *u, |u, v| *u = v);
        let input = d.inputs(t, [0.0; 2]);
        let d = d.finish(()).described;
        for (bound, name) in [(out.vr("y"), "y"), (out.vr("big"), "big")] {
            assert_eq!(bound, d.declaration.variable(name).unwrap().value_reference);
        }
        for name in ["z[2]", "u[1]", "u[2]"] {
            let vr = if name.starts_with('u') {
                input.vr(name)
            } else {
                out.vr(name)
            };
            assert_eq!(vr, d.declaration.variable(name).unwrap().value_reference);
            assert_ne!(vr, 0, "{name}");
        }
    }
}
