//! A [`Table`] ties named variables to the fields of a Rust struct `T`: each entry names its
//! variables, their kind (unit and range of a real, an enumeration, ...) and description, and
//! says how to read them from `T` and how to write them into `T`. The same entry declares the
//! variables, reads them and writes them, so the three cannot drift apart.

use std::ops::Range;
use std::sync::Arc;

/// A value of a named variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NamedValue {
    /// Real.
    Real(f64),
    /// Integer or enumeration.
    Integer(i32),
    /// Boolean.
    Boolean(bool),
}

impl NamedValue {
    /// The value, which must be a Real (panics otherwise).
    pub fn real(self) -> f64 {
        match self {
            NamedValue::Real(x) => x,
            v => panic!("a Real value was expected, got {v:?}"),
        }
    }

    /// The value, which must be an Integer (panics otherwise).
    pub fn integer(self) -> i32 {
        match self {
            NamedValue::Integer(x) => x,
            v => panic!("an Integer value was expected, got {v:?}"),
        }
    }

    /// The value, which must be a Boolean (panics otherwise).
    pub fn boolean(self) -> bool {
        match self {
            NamedValue::Boolean(x) => x,
            v => panic!("a Boolean value was expected, got {v:?}"),
        }
    }
}

/// A named choice: values `1..=items.len()`, in the order of `items`.
#[derive(Debug, PartialEq)]
pub struct Enumeration {
    /// The type's name.
    pub name: &'static str,
    /// What it chooses.
    pub description: &'static str,
    /// `(name, description)` of each item.
    pub items: &'static [(&'static str, &'static str)],
}

/// What a variable holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A real quantity in `unit` (e.g. `"m/s2"`, `"1"` when dimensionless), at least `min`.
    Real {
        /// The unit.
        unit: &'static str,
        /// The lower bound, if any (in `unit`).
        min: Option<f64>,
    },
    /// An integer in `[min, max]`.
    Integer {
        /// Lower bound.
        min: i32,
        /// Upper bound.
        max: i32,
    },
    /// A boolean.
    Boolean,
    /// An item of an enumeration (its value, 1-based).
    Enumeration(&'static Enumeration),
}

impl Kind {
    /// The name of the value's type: `Real`, `Integer` (also enumerations) or `Boolean`.
    pub fn type_name(&self) -> &'static str {
        match self {
            Kind::Real { .. } => "Real",
            Kind::Integer { .. } | Kind::Enumeration(_) => "Integer",
            Kind::Boolean => "Boolean",
        }
    }

    fn accepts(&self, v: &NamedValue) -> bool {
        matches!(
            (self, v),
            (Kind::Real { .. }, NamedValue::Real(_))
                | (
                    Kind::Integer { .. } | Kind::Enumeration(_),
                    NamedValue::Integer(_)
                )
                | (Kind::Boolean, NamedValue::Boolean(_))
        )
    }
}

/// One scalar variable of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Its name; `name[k]` (1-based) for the elements of an array.
    pub name: String,
    /// What it is; `description [k]` for the elements of an array.
    pub description: String,
    /// What it holds.
    pub kind: Kind,
    /// Whether the table's preset parameter sets it when it was not set explicitly.
    pub follows_preset: bool,
    /// Whether it may be changed while the model runs, after initialisation (FMI 2.0
    /// variability `tunable`, FMI 2.0.4 §2.2.7); otherwise it is fixed at initialisation.
    pub tunable: bool,
}

impl Variable {
    /// A real variable in `unit`, no bound.
    pub fn real(name: &str, unit: &'static str, description: &str) -> Self {
        Variable::new(name, description, Kind::Real { unit, min: None })
    }

    /// An enumeration variable.
    pub fn enumeration(name: &str, e: &'static Enumeration, description: &str) -> Self {
        Variable::new(name, description, Kind::Enumeration(e))
    }

    fn new(name: &str, description: &str, kind: Kind) -> Self {
        Variable {
            name: name.into(),
            description: description.into(),
            kind,
            follows_preset: false,
            tunable: false,
        }
    }

    /// With the lower bound `m` (a real variable; in its unit).
    pub fn min(mut self, m: f64) -> Self {
        if let Kind::Real { min, .. } = &mut self.kind {
            *min = Some(m);
        }
        self
    }

    /// Set by the table's preset parameter when not set explicitly.
    pub fn following_preset(mut self) -> Self {
        self.follows_preset = true;
        self
    }
}

/// Name of the `k`-th element (1-based) of array `name`: `name[k]`.
pub fn element(name: &str, k: usize) -> String {
    format!("{name}[{k}]")
}

/// The field of a `T` that an entry reads and writes; [`field!`](crate::field) makes one from
/// the field's path, so that the path is written once.
pub struct Field<T, V> {
    /// The field of a `&T`.
    pub get: fn(&T) -> &V,
    /// The field of a `&mut T`.
    pub get_mut: fn(&mut T) -> &mut V,
}

/// The [`Field`] of the table's type at a path: `field!(gains.yaw_p)`.
#[macro_export]
macro_rules! field {
    ($($path:tt)+) => {
        $crate::Field {
            get: |t| &t.$($path)+,
            get_mut: |t| &mut t.$($path)+,
        }
    };
}

type Get<T> = Box<dyn Fn(&T, &mut [NamedValue]) + Send + Sync>;
type Set<T> = Box<dyn Fn(&mut T, &[NamedValue]) + Send + Sync>;

/// One entry of a table: a scalar, an array `name[1..=N]`, or a few variables that one field of
/// `T` maps to together.
pub struct Entry<T> {
    variables: Vec<Variable>,
    array: Option<(String, String)>,
    get: Get<T>,
    set: Option<Set<T>>,
}

impl<T> Entry<T> {
    /// Its variables, in order.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// `(name, description)` of the array when the entry is an array `name[1..=N]`.
    pub fn array(&self) -> Option<(&str, &str)> {
        self.array.as_ref().map(|(n, d)| (n.as_str(), d.as_str()))
    }

    /// Whether the entry can be written into a `T` (read-only entries are outputs).
    pub fn settable(&self) -> bool {
        self.set.is_some()
    }
}

/// A table of entries over `T`; its variables are those of its entries, in order.
pub struct Table<T> {
    entries: Vec<Entry<T>>,
}

impl<T> Default for Table<T> {
    fn default() -> Self {
        Table {
            entries: Vec::new(),
        }
    }
}

fn array_variables(name: &str, n: usize, unit: &'static str, description: &str) -> Vec<Variable> {
    (1..=n)
        .map(|k| Variable::real(&element(name, k), unit, &format!("{description} [{k}]")))
        .collect()
}

impl<T: 'static> Table<T> {
    /// The entries.
    pub fn entries(&self) -> &[Entry<T>] {
        &self.entries
    }

    /// Every variable, in order.
    pub fn variables(&self) -> impl Iterator<Item = &Variable> {
        self.entries.iter().flat_map(|e| e.variables.iter())
    }

    /// The variables of `t`, in order.
    pub fn get(&self, t: &T) -> Vec<NamedValue> {
        let mut out = Vec::with_capacity(self.variables().count());
        for e in &self.entries {
            let from = out.len();
            out.resize(from + e.variables.len(), NamedValue::Real(0.0));
            (e.get)(t, &mut out[from..]);
        }
        out
    }

    /// Writes `values` (one per variable, in order, of the variables' kinds) into `t`, entry
    /// after entry in table order. Panics on a read-only entry (an output).
    pub fn set(&self, t: &mut T, values: &[NamedValue]) {
        let mut from = 0;
        for e in &self.entries {
            let n = e.variables.len();
            let set = e.set.as_ref().unwrap_or_else(|| {
                panic!("`{}` is read-only: it cannot be set", e.variables[0].name)
            });
            set(t, &values[from..from + n]);
            from += n;
        }
    }

    /// Writes `values` (one per variable of the table, in order) into `t`, but only for the
    /// entries whose variables all satisfy `only`; the other entries leave `t` as it is. Panics
    /// on a read-only entry it would write.
    pub fn set_only(&self, t: &mut T, values: &[NamedValue], only: impl Fn(&Variable) -> bool) {
        let mut from = 0;
        for e in &self.entries {
            let n = e.variables.len();
            if e.variables.iter().all(&only) {
                let set = e.set.as_ref().unwrap_or_else(|| {
                    panic!("`{}` is read-only: it cannot be set", e.variables[0].name)
                });
                set(t, &values[from..from + n]);
            }
            from += n;
        }
    }

    /// `defaults` with the named values written into it; the variables not named keep their
    /// values in `defaults`. Fails naming a variable that is not in the table (of `model`) or
    /// has the wrong type.
    pub fn from_named(
        &self,
        model: &str,
        defaults: &T,
        named: &[(String, NamedValue)],
    ) -> Result<T, String>
    where
        T: Clone,
    {
        let vars: Vec<&Variable> = self.variables().collect();
        let mut values = self.get(defaults);
        for (name, value) in named {
            let k = vars
                .iter()
                .position(|v| v.name == *name)
                .ok_or_else(|| format!("`{name}` is not a variable of {model}"))?;
            if !vars[k].kind.accepts(value) {
                let t = vars[k].kind.type_name();
                return Err(format!("`{name}` is of type {t}, got {value:?}"));
            }
            values[k] = *value;
        }
        Ok(self.with(defaults, &values))
    }

    /// `base` with `values` (one per variable, in order) written into it.
    pub fn with(&self, base: &T, values: &[NamedValue]) -> T
    where
        T: Clone,
    {
        let mut t = base.clone();
        self.set(&mut t, values);
        t
    }

    /// An entry of several variables that `get` and `set` read and write together.
    pub fn entry(
        &mut self,
        variables: Vec<Variable>,
        get: impl Fn(&T, &mut [NamedValue]) + Send + Sync + 'static,
        set: impl Fn(&mut T, &[NamedValue]) + Send + Sync + 'static,
    ) -> &mut Self {
        self.entries.push(Entry {
            variables,
            array: None,
            get: Box::new(get),
            set: Some(Box::new(set)),
        });
        self
    }

    /// A real scalar in `unit`.
    pub fn scalar(
        &mut self,
        name: impl Into<String>,
        unit: &'static str,
        description: impl Into<String>,
        get: impl Fn(&T) -> f64 + Send + Sync + 'static,
        set: impl Fn(&mut T, f64) + Send + Sync + 'static,
    ) -> &mut Self {
        self.scalar_out(name, unit, description, get);
        self.settable(move |t, v| set(t, v[0].real()))
    }

    /// A real array `name[1..=N]` in `unit`.
    pub fn array<const N: usize>(
        &mut self,
        name: &str,
        unit: &'static str,
        description: impl Into<String>,
        get: impl Fn(&T) -> [f64; N] + Send + Sync + 'static,
        set: impl Fn(&mut T, [f64; N]) + Send + Sync + 'static,
    ) -> &mut Self {
        self.array_out(name, unit, description, get);
        self.settable(move |t, v| set(t, std::array::from_fn(|k| v[k].real())))
    }

    /// A real scalar in `unit`: the field `field` (see [`field!`](crate::field)).
    pub fn scalar_field(
        &mut self,
        name: impl Into<String>,
        unit: &'static str,
        description: impl Into<String>,
        field: Field<T, f64>,
    ) -> &mut Self {
        let (get, get_mut) = (field.get, field.get_mut);
        self.scalar(
            name,
            unit,
            description,
            move |t| *get(t),
            move |t, v| *get_mut(t) = v,
        )
    }

    /// A real array `name[1..=N]` in `unit`: the field `field` (see [`field!`](crate::field)),
    /// an array `[f64; N]` or a type that converts to and from one (a nalgebra vector).
    pub fn array_field<const N: usize, V>(
        &mut self,
        name: &str,
        unit: &'static str,
        description: impl Into<String>,
        field: Field<T, V>,
    ) -> &mut Self
    where
        V: Copy + Into<[f64; N]> + From<[f64; N]> + 'static,
    {
        let (get, get_mut) = (field.get, field.get_mut);
        self.array(
            name,
            unit,
            description,
            move |t| (*get(t)).into(),
            move |t, v| *get_mut(t) = V::from(v),
        )
    }

    /// A real array `name[1..=range.len()]` in `unit`: the elements `range` of the field
    /// `field` (see [`field!`](crate::field)).
    pub fn part_field<V>(
        &mut self,
        name: &str,
        unit: &'static str,
        description: &str,
        field: Field<T, V>,
        range: Range<usize>,
    ) -> &mut Self
    where
        V: AsRef<[f64]> + AsMut<[f64]> + 'static,
    {
        let variables = array_variables(name, range.len(), unit, description);
        let array = Some((name.into(), description.into()));
        let (get, get_mut, r) = (field.get, field.get_mut, range.clone());
        self.push(variables, array, move |t, out| {
            for (o, x) in out.iter_mut().zip(&get(t).as_ref()[r.clone()]) {
                *o = NamedValue::Real(*x);
            }
        });
        self.settable(move |t, v| {
            for (x, v) in get_mut(t).as_mut()[range.clone()].iter_mut().zip(v) {
                *x = v.real();
            }
        })
    }

    /// A read-only real scalar in `unit` (an output computed from `T`).
    pub fn scalar_out(
        &mut self,
        name: impl Into<String>,
        unit: &'static str,
        description: impl Into<String>,
        get: impl Fn(&T) -> f64 + Send + Sync + 'static,
    ) -> &mut Self {
        let v = Variable::real(&name.into(), unit, &description.into());
        self.push(vec![v], None, move |t, out| {
            out[0] = NamedValue::Real(get(t))
        })
    }

    /// A read-only real array `name[1..=N]` in `unit` (an output computed from `T`).
    pub fn array_out<const N: usize>(
        &mut self,
        name: &str,
        unit: &'static str,
        description: impl Into<String>,
        get: impl Fn(&T) -> [f64; N] + Send + Sync + 'static,
    ) -> &mut Self {
        let description = description.into();
        let variables = array_variables(name, N, unit, &description);
        self.push(
            variables,
            Some((name.into(), description)),
            move |t, out| {
                for (o, x) in out.iter_mut().zip(get(t)) {
                    *o = NamedValue::Real(x);
                }
            },
        )
    }

    /// A read-only boolean (an output computed from `T`).
    pub fn boolean_out(
        &mut self,
        name: &str,
        description: &str,
        get: impl Fn(&T) -> bool + Send + Sync + 'static,
    ) -> &mut Self {
        let v = Variable::new(name, description, Kind::Boolean);
        self.push(vec![v], None, move |t, out| {
            out[0] = NamedValue::Boolean(get(t))
        })
    }

    /// A boolean.
    pub fn boolean(
        &mut self,
        name: &str,
        description: &str,
        get: impl Fn(&T) -> bool + Send + Sync + 'static,
        set: impl Fn(&mut T, bool) + Send + Sync + 'static,
    ) -> &mut Self {
        self.boolean_out(name, description, get);
        self.settable(move |t, v| set(t, v[0].boolean()))
    }

    /// A boolean: the field `field` (see [`field!`](crate::field)).
    pub fn boolean_field(
        &mut self,
        name: &str,
        description: &str,
        field: Field<T, bool>,
    ) -> &mut Self {
        let (get, get_mut) = (field.get, field.get_mut);
        self.boolean(
            name,
            description,
            move |t| *get(t),
            move |t, v| *get_mut(t) = v,
        )
    }

    /// An integer in `[min, max]`.
    pub fn integer(
        &mut self,
        name: &str,
        (min, max): (i32, i32),
        description: &str,
        get: impl Fn(&T) -> i32 + Send + Sync + 'static,
        set: impl Fn(&mut T, i32) + Send + Sync + 'static,
    ) -> &mut Self {
        self.integer_of(
            Variable::new(name, description, Kind::Integer { min, max }),
            get,
            set,
        )
    }

    /// An item of the enumeration `e` (values 1-based).
    pub fn enumeration(
        &mut self,
        name: &str,
        e: &'static Enumeration,
        description: &str,
        get: impl Fn(&T) -> i32 + Send + Sync + 'static,
        set: impl Fn(&mut T, i32) + Send + Sync + 'static,
    ) -> &mut Self {
        self.integer_of(Variable::enumeration(name, e, description), get, set)
    }

    fn integer_of(
        &mut self,
        v: Variable,
        get: impl Fn(&T) -> i32 + Send + Sync + 'static,
        set: impl Fn(&mut T, i32) + Send + Sync + 'static,
    ) -> &mut Self {
        self.push(vec![v], None, move |t, out| {
            out[0] = NamedValue::Integer(get(t))
        });
        self.settable(move |t, v| set(t, v[0].integer()))
    }

    fn push(
        &mut self,
        variables: Vec<Variable>,
        array: Option<(String, String)>,
        get: impl Fn(&T, &mut [NamedValue]) + Send + Sync + 'static,
    ) -> &mut Self {
        self.entries.push(Entry {
            variables,
            array,
            get: Box::new(get),
            set: None,
        });
        self
    }

    fn settable(
        &mut self,
        set: impl Fn(&mut T, &[NamedValue]) + Send + Sync + 'static,
    ) -> &mut Self {
        if let Some(e) = self.entries.last_mut() {
            e.set = Some(Box::new(set));
        }
        self
    }

    fn last_variables(&mut self) -> &mut [Variable] {
        self.entries
            .last_mut()
            .map(|e| e.variables.as_mut_slice())
            .unwrap_or_default()
    }

    /// Gives the last entry's real variables the lower bound `m` (for physical quantities that
    /// must be positive; in their unit).
    pub fn min(&mut self, m: f64) -> &mut Self {
        for v in self.last_variables() {
            *v = v.clone().min(m);
        }
        self
    }

    /// Marks the last entry's variables as set by the table's preset parameter.
    pub fn following_preset(&mut self) -> &mut Self {
        for v in self.last_variables() {
            v.follows_preset = true;
        }
        self
    }

    /// Marks the last entry's variables as tunable: they may be changed while the model runs
    /// ([`Variable::tunable`]).
    pub fn tunable(&mut self) -> &mut Self {
        for v in self.last_variables() {
            v.tunable = true;
        }
        self
    }

    /// Marks every variable of the table as set by the preset parameter of the table it is
    /// [`embed`](Table::embed)ded in.
    pub fn all_following_preset(mut self) -> Self {
        for e in &mut self.entries {
            for v in &mut e.variables {
                v.follows_preset = true;
            }
        }
        self
    }

    /// Appends the entries of `inner`, a table over the part of `T` that `part` and `part_mut`
    /// give.
    pub fn embed<U: 'static>(
        &mut self,
        inner: Table<U>,
        part: impl Fn(&T) -> &U + Send + Sync + 'static,
        part_mut: impl Fn(&mut T) -> &mut U + Send + Sync + 'static,
    ) -> &mut Self {
        let (part, part_mut) = (Arc::new(part), Arc::new(part_mut));
        for e in inner.entries {
            let (get, p) = (e.get, part.clone());
            let set = e.set.map(|set| -> Set<T> {
                let p = part_mut.clone();
                Box::new(move |t, v| set(p(t), v))
            });
            self.entries.push(Entry {
                variables: e.variables,
                array: e.array,
                get: Box::new(move |t, out| get(p(t), out)),
                set,
            });
        }
        self
    }
}

/// The parameters of one model: a table over the configuration `T` they set, and the
/// configuration that gives their start values (and the values of what no parameter sets).
pub struct Parameters<T> {
    /// The model's name, for messages.
    pub model: &'static str,
    /// The table.
    pub table: Table<T>,
    /// The configuration with the start values.
    pub defaults: T,
}

impl<T: Clone + 'static> Parameters<T> {
    /// The configuration that the named values describe; parameters not named keep their start
    /// values. Fails naming a parameter that is not in the table or has the wrong type.
    pub fn from_named(&self, named: &[(String, NamedValue)]) -> Result<T, String> {
        self.table.from_named(self.model, &self.defaults, named)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Default, Debug, PartialEq)]
    struct S {
        a: f64,
        b: [f64; 2],
        on: bool,
        n: i32,
    }

    fn table() -> Table<S> {
        let mut t = Table::default();
        t.scalar("a", "m", "A", |s: &S| s.a, |s, v| s.a = v)
            .min(0.0)
            .array("b", "s", "B", |s: &S| s.b, |s, v| s.b = v)
            .boolean("on", "On", |s| s.on, |s, v| s.on = v)
            .integer("n", (0, 9), "N", |s| s.n, |s, v| s.n = v);
        t
    }

    #[test]
    fn variables_are_named_and_described_per_element() {
        let t = table();
        let names: Vec<_> = t.variables().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["a", "b[1]", "b[2]", "on", "n"]);
        let v: Vec<_> = t.variables().collect();
        assert_eq!(v[2].description, "B [2]");
        assert_eq!(
            v[0].kind,
            Kind::Real {
                unit: "m",
                min: Some(0.0)
            }
        );
        assert_eq!(
            v[1].kind,
            Kind::Real {
                unit: "s",
                min: None
            }
        );
    }

    #[test]
    fn get_and_set_round_trip() {
        let t = table();
        let s = S {
            a: 1.5,
            b: [2.0, 3.0],
            on: true,
            n: 4,
        };
        let mut back = S::default();
        t.set(&mut back, &t.get(&s));
        assert_eq!(back, s);
    }

    #[test]
    fn from_named_checks_names_and_types() {
        let t = table();
        let d = S::default();
        let named = |n: &str, v| vec![(n.to_owned(), v)];
        let s = t
            .from_named("M", &d, &named("b[2]", NamedValue::Real(7.0)))
            .unwrap();
        assert_eq!(s.b, [0.0, 7.0]);
        let e = t.from_named("M", &d, &named("c", NamedValue::Real(1.0)));
        assert_eq!(e.unwrap_err(), "`c` is not a variable of M");
        let e = t.from_named("M", &d, &named("on", NamedValue::Real(1.0)));
        assert_eq!(e.unwrap_err(), "`on` is of type Boolean, got Real(1.0)");
    }

    #[test]
    fn embed_reads_and_writes_the_part() {
        let mut outer: Table<(f64, S)> = Table::default();
        outer.scalar("x", "1", "X", |t: &(f64, S)| t.0, |t, v| t.0 = v);
        outer.embed(table(), |t| &t.1, |t| &mut t.1);
        let v = (
            9.0,
            S {
                a: 1.0,
                b: [2.0, 3.0],
                on: true,
                n: 5,
            },
        );
        let mut back = (0.0, S::default());
        outer.set(&mut back, &outer.get(&v));
        assert_eq!(back, v);
    }

    #[test]
    fn set_only_writes_the_chosen_entries() {
        let t = table();
        let mut s = S::default();
        let values = t.get(&S {
            a: 1.0,
            b: [2.0, 3.0],
            on: true,
            n: 4,
        });
        t.set_only(&mut s, &values, |v| v.name.starts_with('b'));
        assert_eq!(
            s,
            S {
                b: [2.0, 3.0],
                ..S::default()
            }
        );
    }

    #[test]
    fn tunable_marks_the_last_entry_only() {
        let mut t: Table<S> = Table::default();
        t.scalar("a", "m", "A", |s: &S| s.a, |s, v| s.a = v)
            .array("b", "s", "B", |s: &S| s.b, |s, v| s.b = v)
            .tunable()
            .boolean("on", "On", |s| s.on, |s, v| s.on = v);
        let tunable: Vec<_> = t
            .variables()
            .map(|v| (v.name.as_str(), v.tunable))
            .collect();
        assert_eq!(
            tunable,
            [("a", false), ("b[1]", true), ("b[2]", true), ("on", false)]
        );
        let mut outer: Table<(f64, S)> = Table::default();
        outer.embed(t, |t| &t.1, |t| &mut t.1);
        assert!(outer.variables().any(|v| v.name == "b[2]" && v.tunable));
    }

    #[test]
    #[should_panic(expected = "read-only")]
    fn outputs_cannot_be_set() {
        let mut t: Table<f64> = Table::default();
        t.scalar_out("y", "m", "Y", |x| *x);
        t.set(&mut 0.0, &[NamedValue::Real(1.0)]);
    }
}
