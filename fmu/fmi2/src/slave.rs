//! What an FMU implements: the [`Slave`] trait, over a value store ([`Values`]) that the glue
//! fills and dispatches from the declaration.

use aerial_arm_modeldescription::{BaseType, Declaration, Start};

use crate::Status;

/// An FMU's declaration with what is derived from it once.
#[derive(Debug)]
pub struct Described {
    /// The declaration.
    pub declaration: Declaration,
    /// Its GUID ([`Declaration::guid`]).
    pub guid: String,
    /// Variables by base type and value reference (dense).
    pub(crate) index: [Vec<usize>; 3],
    /// Value references of the `Real` outputs.
    pub(crate) real_outputs: Vec<u32>,
    /// Whether some output depends on the inputs at the same communication point.
    pub(crate) feedthrough: bool,
}

impl Described {
    /// Derives the lookup tables of a declaration.
    /// Panics if the declaration's log categories are not the standard ones (the logger of
    /// `fmi2Instantiate` is made from those before the declaration exists).
    pub fn new(declaration: Declaration) -> Self {
        assert_eq!(
            declaration.log_categories,
            aerial_arm_modeldescription::standard_log_categories(),
            "{}: the log categories must be the standard ones",
            declaration.model_name
        );
        let mut index: [Vec<usize>; 3] = Default::default();
        for t in [BaseType::Real, BaseType::Integer, BaseType::Boolean] {
            let mut v = vec![usize::MAX; declaration.count(t)];
            for (i, var) in declaration.variables.iter().enumerate() {
                if var.base_type() == t {
                    v[var.value_reference as usize] = i;
                }
            }
            index[slot(t)] = v;
        }
        use aerial_arm_modeldescription::Causality;
        let outputs = || {
            declaration
                .variables
                .iter()
                .filter(|v| v.causality == Causality::Output)
        };
        let real_outputs = outputs()
            .filter(|v| v.base_type() == BaseType::Real)
            .map(|v| v.value_reference)
            .collect();
        let feedthrough = outputs().any(|v| v.feedthrough);
        Described {
            guid: declaration.guid(),
            real_outputs,
            feedthrough,
            declaration,
            index,
        }
    }

    /// The variable of a value reference.
    pub fn variable(&self, t: BaseType, vr: u32) -> Option<&aerial_arm_modeldescription::Variable> {
        let i = *self.index[slot(t)].get(vr as usize)?;
        self.declaration.variables.get(i)
    }
}

pub(crate) fn slot(t: BaseType) -> usize {
    match t {
        BaseType::Real => 0,
        BaseType::Integer => 1,
        BaseType::Boolean => 2,
    }
}

/// The values of every variable, by base type and value reference, with a flag per variable
/// telling whether the importer set it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Values {
    /// `Real` values.
    pub real: Vec<f64>,
    /// `Integer` and enumeration values.
    pub integer: Vec<i32>,
    /// `Boolean` values.
    pub boolean: Vec<bool>,
    /// Whether the importer set each value (by base type).
    pub set: [Vec<bool>; 3],
}

impl Values {
    /// The start values of a declaration (0 / false where there is none).
    pub fn start(d: &Declaration) -> Self {
        let mut v = Values {
            real: vec![0.0; d.count(BaseType::Real)],
            integer: vec![0; d.count(BaseType::Integer)],
            boolean: vec![false; d.count(BaseType::Boolean)],
            set: [
                vec![false; d.count(BaseType::Real)],
                vec![false; d.count(BaseType::Integer)],
                vec![false; d.count(BaseType::Boolean)],
            ],
        };
        for var in &d.variables {
            let vr = var.value_reference as usize;
            match &var.start {
                Start::Real(s) => v.real[vr] = s.unwrap_or(0.0),
                Start::Integer(s) => v.integer[vr] = s.unwrap_or(0),
                Start::Enumeration { start, .. } => v.integer[vr] = start.unwrap_or(1),
                Start::Boolean(s) => v.boolean[vr] = s.unwrap_or(false),
            }
        }
        v
    }

    /// A `Real` value.
    pub fn real(&self, vr: u32) -> f64 {
        self.real[vr as usize]
    }

    /// Writes `Real` values.
    pub fn set_reals(&mut self, vrs: &[u32], x: &[f64]) {
        for (vr, x) in vrs.iter().zip(x) {
            self.real[*vr as usize] = *x;
        }
    }

    /// An `Integer` or enumeration value.
    pub fn integer(&self, vr: u32) -> i32 {
        self.integer[vr as usize]
    }

    /// A `Boolean` value.
    pub fn boolean(&self, vr: u32) -> bool {
        self.boolean[vr as usize]
    }

    /// Whether the importer set this value since instantiation or reset.
    pub fn was_set(&self, t: BaseType, vr: u32) -> bool {
        self.set[slot(t)][vr as usize]
    }
}

/// An error of the model, with the status to return.
#[derive(Debug, Clone, PartialEq)]
pub struct SlaveError {
    /// `Warning`, `Discard`, `Error` or `Fatal`.
    pub status: Status,
    /// What happened, naming the variable or value.
    pub message: String,
}

impl SlaveError {
    /// An `fmi2Error`.
    pub fn error(message: impl Into<String>) -> Self {
        SlaveError {
            status: Status::Error,
            message: message.into(),
        }
    }
}

/// The model behind an FMU. The glue owns the [`Values`]; the model reads its parameters and
/// inputs from them and writes its outputs into them. Implementations are plain safe Rust.
pub trait Slave: Sized + 'static {
    /// The declaration, built once.
    fn described() -> &'static Described;

    /// Builds the model from the parameter and input values, at the start time (s). Called at
    /// `fmi2ExitInitializationMode`, and in Initialization Mode to compute initial outputs.
    fn build(values: &Values, start_time: f64) -> Result<Self, SlaveError>;

    /// [`Slave::build`], given a model of the same FMU built before (the instance's current
    /// one, or for a component restored in place of another, that one's), from which it may
    /// take what depends only on values the two share, as a cache: the result must be the
    /// model `build` makes. The glue builds a model afresh at every
    /// computation in Initialization Mode and for every FMU state it restores or deserialises,
    /// so a model that is costly to build (the controller's mass scale) saves that here. The
    /// default builds afresh.
    fn build_like(values: &Values, start_time: f64, _like: &Self) -> Result<Self, SlaveError> {
        Self::build(values, start_time)
    }

    /// Computes the outputs at `time` (s) into `values` from the inputs in `values` and the
    /// model's state, without advancing the state (outputs with direct feedthrough are
    /// evaluated here).
    fn calculate(&mut self, values: &mut Values, time: f64) -> Result<(), SlaveError>;

    /// Advances the model from `time` by `h` (s) with the inputs in `values`. For an FMU with
    /// direct feedthrough, [`Slave::calculate`] has run at `time` with these inputs; otherwise
    /// it may have run before the inputs were last set (the outputs do not depend on them).
    fn do_step(&mut self, values: &mut Values, time: f64, h: f64) -> Result<(), SlaveError>;

    /// The master's relative tolerance from `fmi2SetupExperiment` (`None`: it gave none, or
    /// an invalid one, which was logged), passed right after [`Slave::build`]. FMUs that do not
    /// integrate ignore it.
    fn set_tolerance(&mut self, _tolerance: Option<f64>) -> Result<(), SlaveError> {
        Ok(())
    }

    /// A warning about the outputs [`Slave::calculate`] just computed (returned with
    /// `fmi2Warning` and logged; the outputs are still delivered), e.g. a value that is finite
    /// but not exact.
    fn warning(&mut self) -> Option<String> {
        None
    }

    /// Events of the model since the last call (e.g. gains a sampled controller applied),
    /// each logged with `fmi2OK` under `logEvents`; drained after every
    /// [`Slave::calculate`] and [`Slave::do_step`].
    fn events(&mut self) -> Vec<String> {
        Vec::new()
    }

    /// Called after the importer set values while the model exists (after initialisation):
    /// a sampled model learns that its inputs are fresh.
    fn inputs_set(&mut self) {}

    /// Called after the importer set a parameter before initialisation (e.g. a preset that
    /// rewrites the defaults of dependent parameters).
    fn on_set(_values: &mut Values, _t: BaseType, _vr: u32) {}

    /// The data the FMU built on first use ([`crate::Built`], e.g. its declaration), freed by
    /// the library's unload hook.
    fn built() -> Vec<&'static dyn crate::Release> {
        Vec::new()
    }

    /// The model's dynamic state, serialised.
    fn save(&self) -> Vec<u8>;

    /// Restores a state saved by [`Slave::save`] of a model built from the same values;
    /// validates it (never trusts it).
    fn restore(&mut self, state: &[u8]) -> Result<(), SlaveError>;

    /// [`Slave::restore`], given a model of the same FMU (as for [`Slave::build_like`]), from
    /// which it may take what depends only on values the two share: the result must be that
    /// of `restore`. For a composite, whose restore builds its components.
    /// The default restores.
    fn restore_like(&mut self, state: &[u8], _like: &Self) -> Result<(), SlaveError> {
        self.restore(state)
    }

    /// Called after [`Slave::restore`] of a state in Step Complete (one the instance steps on
    /// from) with its time (s): a model that keeps a clock of its own (a composite's
    /// components) refuses a state in which that clock is not where the instance's time puts
    /// it, as its next step would be refused. (A state saved after a failed step, in the error
    /// state, may hold components that moved on: it restores, and cannot step.)
    fn check_time(&self, _time: f64) -> Result<(), SlaveError> {
        Ok(())
    }
}
