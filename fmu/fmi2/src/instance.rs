//! One FMU instance and the safe implementation of every FMI operation on it. Raw pointers
//! stop at the entry points (`api.rs`); here everything is slices, strings and `Result`s.

use aerial_arm_modeldescription::{BaseType, Causality, Variability, Variable};
use serde::{Deserialize, Serialize};

use crate::Status;
use crate::logger::Logger;
use crate::slave::{Described, Slave, SlaveError, Values, slot};
use crate::state::{Function, State};

/// An instance of the FMU of model `M`. Everything it needs lives here: no global mutable
/// state, so any number of instances can run in any threads.
pub struct Instance<M: Slave> {
    pub(crate) described: &'static Described,
    pub(crate) logger: Logger,
    pub(crate) state: State,
    values: Values,
    model: Option<M>,
    dirty: bool,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    /// The master's `tolerance` of `fmi2SetupExperiment` (relative), when it gave a valid one.
    tolerance: Option<f64>,
    /// Worst status logged during the current call.
    pub(crate) worst: Status,
}

/// Marks a saved state as one of this FMU's (first field of [`Snapshot`]): derived from the
/// GUID, so that a state of another of these FMUs is told apart before it is used.
pub(crate) fn snapshot_magic(guid: &str) -> u64 {
    // FNV-1a, 64 bit: stable, and any two GUIDs differ.
    guid.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}
/// Header of a serialised state.
const SERIAL_MAGIC: &[u8; 8] = b"AAFMU2S1";
const SERIAL_VERSION: u32 = 1;

/// How a snapshot carries its model's state ([`Slave::save`]'s bytes): as a JSON string when
/// the bytes are UTF-8 (every model here saves JSON), else as an array of bytes; reading accepts
/// both. A string costs about one character a byte to write and parse, an array about four.
mod model_state {
    use serde::de::{self, SeqAccess, Visitor};
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(m: &Option<Vec<u8>>, s: S) -> Result<S::Ok, S::Error> {
        match m.as_deref().map(std::str::from_utf8) {
            None => s.serialize_none(),
            Some(Ok(text)) => s.serialize_some(text),
            Some(Err(_)) => s.serialize_some(m.as_deref().expect("Some")),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<u8>>, D::Error> {
        struct Bytes;
        impl<'de> Visitor<'de> for Bytes {
            type Value = Option<Vec<u8>>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("null, a string or an array of bytes")
            }
            fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
                Ok(None)
            }
            fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
                Ok(None)
            }
            fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
                d.deserialize_any(self)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                Ok(Some(v.as_bytes().to_vec()))
            }
            fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<Self::Value, E> {
                Ok(Some(v.to_vec()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::with_capacity(a.size_hint().unwrap_or(0).min(1 << 20));
                while let Some(b) = a.next_element::<u8>()? {
                    out.push(b);
                }
                Ok(Some(out))
            }
        }
        d.deserialize_option(Bytes)
    }
}
const HEADER_LEN: usize = 8 + 4 + 8 + 4;

/// A saved FMU state (`fmi2FMUstate` points to one).
#[repr(C)]
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Snapshot {
    #[serde(skip)]
    pub(crate) magic: u64,
    guid: String,
    state: State,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    #[serde(default)]
    tolerance: Option<f64>,
    values: Values,
    #[serde(with = "model_state")]
    model: Option<Vec<u8>>,
    /// The checked serialisation, made at the first `fmi2SerializedFMUstateSize` or
    /// `fmi2SerializeFMUstate` of this state and reused by the other (a master calls both).
    #[serde(skip)]
    pub(crate) serialized: Serialized,
}

/// A cache of a snapshot's serialisation: not part of its value (equal snapshots compare equal
/// whether or not they were serialised; a copy serialises afresh).
#[derive(Debug, Default)]
pub(crate) struct Serialized(std::sync::OnceLock<Vec<u8>>);

impl Clone for Serialized {
    fn clone(&self) -> Self {
        Serialized::default()
    }
}

fn err(message: impl Into<String>) -> SlaveError {
    SlaveError::error(message)
}

/// Whether a value fits its variable: finite and within the declared `[min, max]`. Returns the
/// reason otherwise, to follow the variable's name and value in a message.
fn check_value(v: &Variable, x: f64) -> Result<(), String> {
    if !x.is_finite() {
        return Err(": the value is not finite".into());
    }
    if v.min.is_some_and(|m| x < m) || v.max.is_some_and(|m| x > m) {
        return Err(format!(
            " is outside [{}, {}]",
            v.min.map_or("-inf".into(), |m| m.to_string()),
            v.max.map_or("inf".into(), |m| m.to_string())
        ));
    }
    Ok(())
}

fn kind(v: &Variable) -> &'static str {
    match v.causality {
        Causality::Output => "an output",
        Causality::CalculatedParameter => "a calculated parameter",
        Causality::Local => "a local variable",
        Causality::Input => "an input",
        Causality::Parameter => "a parameter",
    }
}

impl<M: Slave> Instance<M> {
    /// A just-instantiated instance.
    pub(crate) fn new(logger: Logger) -> Self {
        let described = M::described();
        Instance {
            described,
            logger,
            state: State::Instantiated,
            values: Values::start(&described.declaration),
            model: None,
            dirty: true,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: None,
            worst: Status::Ok,
        }
    }

    /// Whether `f` may be called now (the calling-sequence table).
    pub(crate) fn allowed(&self, f: Function) -> Result<(), SlaveError> {
        if f.allowed_in(self.state) {
            Ok(())
        } else {
            Err(err(format!(
                "illegal call sequence: not allowed in state {:?}",
                self.state
            )))
        }
    }

    /// The state after `f` failed with `status`: `fmi2Error` and `fmi2Fatal` move the instance
    /// to their states, `fmi2Discard` from `fmi2DoStep` to Step Failed; Fatal is final.
    pub(crate) fn failed(&mut self, f: Function, status: Status) {
        if self.state != State::Fatal {
            match status {
                Status::Error => self.state = State::Error,
                Status::Fatal => self.state = State::Fatal,
                Status::Discard if f == Function::DoStep => self.state = State::StepFailed,
                _ => {}
            }
        }
    }

    /// Logs a debug event (mode changes) when enabled.
    pub(crate) fn event(&self, message: impl FnOnce() -> String) {
        if self.logger.wants("logEvents") {
            self.logger.log(Status::Ok, "logEvents", &message());
        }
    }

    /// Logs the model's events (always drained, logged when `logEvents` is enabled).
    fn log_events(&self, model: &mut M) {
        for e in model.events() {
            self.logger.log(Status::Ok, "logEvents", &e);
        }
    }

    /// Logs a warning and keeps it as the call's worst status so far.
    pub(crate) fn warn(&mut self, message: &str) {
        self.logger
            .log(Status::Warning, "logStatusWarning", message);
        self.worst = self.worst.max(Status::Warning);
    }

    pub(crate) fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), SlaveError> {
        if !start.is_finite() {
            return Err(err(format!("startTime = {start} is not finite")));
        }
        if let Some(stop) = stop
            && !(stop.is_finite() && stop >= start)
        {
            return Err(err(format!(
                "stopTime = {stop} must be finite and not before startTime = {start}"
            )));
        }
        self.tolerance = None;
        if let Some(tol) = tolerance {
            if tol.is_finite() && tol > 0.0 {
                self.tolerance = Some(tol);
            } else {
                self.warn(&format!(
                    "tolerance = {tol} ignored (not finite and > 0): the FMU's default is used"
                ));
            }
        }
        self.start_time = start;
        self.time = start;
        self.stop_time = stop;
        Ok(())
    }

    /// Builds the model from the values, at the start time, with the master's tolerance.
    fn build(&self) -> Result<M, SlaveError> {
        let mut m = build_like(&self.values, self.start_time, self.model.as_ref())?;
        m.set_tolerance(self.tolerance)?;
        Ok(m)
    }

    pub(crate) fn enter_initialization_mode(&mut self) -> Result<(), SlaveError> {
        self.state = State::InitializationMode;
        self.time = self.start_time;
        self.dirty = true;
        self.event(|| format!("enter Initialization Mode at t = {} s", self.start_time));
        Ok(())
    }

    /// Computes the outputs and checks them: a non-finite output is an `fmi2Error` naming it,
    /// never a value handed to the importer. A computation that fails changes no output: the
    /// importer keeps reading the last good ones (found by the fmi_calls fuzzer: the NaN of a
    /// failed computation was returned with `fmi2OK` by the next `fmi2GetReal` in the Error
    /// state).
    fn calculate(&mut self, model: &mut M) -> Result<(), SlaveError> {
        let before: Vec<f64> = self
            .described
            .real_outputs
            .iter()
            .map(|&vr| self.values.real[vr as usize])
            .collect();
        let result = self.calculate_unguarded(model);
        if result.is_err() {
            for (&vr, &x) in self.described.real_outputs.iter().zip(&before) {
                self.values.real[vr as usize] = x;
            }
        }
        result
    }

    fn calculate_unguarded(&mut self, model: &mut M) -> Result<(), SlaveError> {
        let calculated = model.calculate(&mut self.values, self.time);
        self.log_events(model);
        calculated?;
        if let Some(w) = model.warning() {
            self.warn(&w);
        }
        if let Some(&vr) = self
            .described
            .real_outputs
            .iter()
            .find(|&&vr| !self.values.real[vr as usize].is_finite())
        {
            let name = self
                .described
                .variable(BaseType::Real, vr)
                .map_or("?", |v| v.name.as_str());
            return Err(err(format!(
                "output `{name}` = {} at t = {} s is not finite (check the parameters)",
                self.values.real[vr as usize], self.time
            )));
        }
        Ok(())
    }

    pub(crate) fn exit_initialization_mode(&mut self) -> Result<(), SlaveError> {
        let mut model = self.build()?;
        self.calculate(&mut model)?;
        self.model = Some(model);
        self.dirty = false;
        self.state = State::StepComplete;
        self.event(|| "exit Initialization Mode: model built".into());
        Ok(())
    }

    pub(crate) fn terminate(&mut self) -> Result<(), SlaveError> {
        self.state = State::Terminated;
        self.event(|| format!("terminated at t = {} s", self.time));
        Ok(())
    }

    /// Back to the just-instantiated state, every field (the logger's settings included).
    pub(crate) fn reset(&mut self) -> Result<(), SlaveError> {
        self.logger.reset();
        self.state = State::Instantiated;
        self.values = Values::start(&self.described.declaration);
        self.model = None;
        self.dirty = true;
        self.time = 0.0;
        self.start_time = 0.0;
        self.stop_time = None;
        self.tolerance = None;
        self.event(|| "reset to the instantiated state".into());
        Ok(())
    }

    /// Recomputes the outputs if an input or parameter changed since the last computation.
    fn ensure_calculated(&mut self) -> Result<(), SlaveError> {
        if !self.dirty {
            return Ok(());
        }
        match self.state {
            State::InitializationMode => {
                let mut m = self.build()?;
                self.calculate(&mut m)?;
                self.model = Some(m);
            }
            State::StepComplete | State::StepFailed | State::Terminated => {
                if let Some(mut m) = self.model.take() {
                    let r = self.calculate(&mut m);
                    self.model = Some(m);
                    r?;
                }
            }
            // Error: the last values are returned as they are, for diagnosis.
            _ => return Ok(()),
        }
        self.dirty = false;
        Ok(())
    }

    fn lookup(&self, t: BaseType, vr: u32) -> Result<&'static Variable, SlaveError> {
        self.described.variable(t, vr).ok_or_else(|| {
            err(format!(
                "unknown value reference {vr} for type {t:?} (this FMU has {} {t:?} variables)",
                self.described.index[slot(t)].len()
            ))
        })
    }

    /// Reads values of one base type.
    pub(crate) fn get<T: Copy>(
        &mut self,
        t: BaseType,
        vrs: &[u32],
        out: &mut [T],
        read: impl Fn(&Values, u32) -> T,
    ) -> Result<(), SlaveError> {
        let mut computed = false;
        for &vr in vrs {
            let v = self.lookup(t, vr)?;
            computed |= !matches!(v.causality, Causality::Parameter | Causality::Input);
        }
        // Parameters and inputs are read as set: only computed variables need the model (and
        // reading a parameter must never fail on a model that cannot be built yet).
        if computed {
            self.ensure_calculated()?;
        }
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = read(&self.values, vr);
        }
        Ok(())
    }

    /// Whether a variable may be set now (FMI 2.0.4 §2.2.7, "fmi2SetXXX can be called").
    fn may_set(&self, v: &Variable) -> Result<(), SlaveError> {
        if v.variability == Variability::Constant {
            return Err(err(format!("`{}` is a constant and cannot be set", v.name)));
        }
        match v.causality {
            Causality::Input => Ok(()),
            Causality::Parameter => match (self.state, v.variability) {
                (State::Instantiated | State::InitializationMode, _) => Ok(()),
                (State::StepComplete, Variability::Tunable) => Ok(()),
                (_, Variability::Tunable) => Err(err(format!(
                    "`{}` is a tunable parameter: it can be set before fmi2ExitInitializationMode or between steps (state {:?})",
                    v.name, self.state
                ))),
                _ => Err(err(format!(
                    "`{}` is a fixed parameter: it can only be set before fmi2ExitInitializationMode",
                    v.name
                ))),
            },
            _ => Err(err(format!(
                "`{}` is {} and cannot be set",
                v.name,
                kind(v)
            ))),
        }
    }

    /// Sets values of one base type: all are checked (reference, permission, finiteness,
    /// range) before any is written, so a rejected call changes nothing.
    pub(crate) fn set<T: Copy + std::fmt::Debug>(
        &mut self,
        t: BaseType,
        vrs: &[u32],
        vals: &[T],
        as_f64: impl Fn(T) -> f64,
        write: impl Fn(&mut Values, u32, T),
    ) -> Result<(), SlaveError> {
        for (&vr, &x) in vrs.iter().zip(vals) {
            let v = self.lookup(t, vr)?;
            self.may_set(v)?;
            check_value(v, as_f64(x)).map_err(|why| err(format!("`{}` = {x:?}{why}", v.name)))?;
        }
        let before_init = matches!(self.state, State::Instantiated | State::InitializationMode);
        for (&vr, &x) in vrs.iter().zip(vals) {
            write(&mut self.values, vr, x);
            self.values.set[slot(t)][vr as usize] = true;
            if before_init && self.lookup(t, vr)?.causality == Causality::Parameter {
                M::on_set(&mut self.values, t, vr);
            }
        }
        // Outputs change with a parameter (before initialisation, or a tunable one after), or
        // with an input when some output has direct feedthrough; otherwise the inputs only
        // matter to the next step.
        let parameter = vrs.iter().any(|&vr| {
            self.described
                .variable(t, vr)
                .is_some_and(|v| v.causality == Causality::Parameter)
        });
        if before_init || parameter || self.described.feedthrough {
            self.dirty = true;
        }
        if !vrs.is_empty()
            && let Some(m) = self.model.as_mut()
        {
            m.inputs_set();
        }
        Ok(())
    }

    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> Result<(), SlaveError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(err(format!(
                "communicationStepSize = {h} must be finite and > 0"
            )));
        }
        if !time_matches(t, self.time) {
            return Err(err(format!(
                "currentCommunicationPoint = {t} s does not match the FMU's time {} s",
                self.time
            )));
        }
        // Without a stop time, nothing else bounds the step's end: a step from 1e308 s by 1e308 s
        // would put the FMU at an infinite time, whose state cannot be saved and restored, and
        // at which no step can start.
        if !(t + h).is_finite() {
            return Err(err(format!(
                "a step from {t:e} s by {h:e} s ends at {:e} s: the FMU's time must stay finite",
                t + h
            )));
        }
        if let Some(stop) = self.stop_time
            && t + h > stop + time_tolerance(t, self.time)
        {
            return Err(err(format!(
                "a step from {t} s by {h} s passes the stop time {stop} s of fmi2SetupExperiment"
            )));
        }
        self.ensure_calculated()?;
        let model = self
            .model
            .as_mut()
            .ok_or_else(|| err("no model: initialisation did not complete"))?;
        let stepped = model.do_step(&mut self.values, t, h);
        for e in model.events() {
            self.logger.log(Status::Ok, "logEvents", &e);
        }
        stepped?;
        self.time = t + h;
        self.dirty = true;
        Ok(())
    }

    /// The model, once built.
    pub(crate) fn model(&self) -> Option<&M> {
        self.model.as_ref()
    }

    /// `fmi2LastSuccessfulTime`.
    pub(crate) fn time(&self) -> f64 {
        self.time
    }

    pub(crate) fn snapshot(&self) -> Snapshot {
        Snapshot {
            magic: snapshot_magic(&self.described.guid),
            guid: self.described.guid.clone(),
            state: self.state,
            time: self.time,
            start_time: self.start_time,
            stop_time: self.stop_time,
            tolerance: self.tolerance,
            values: self.values.clone(),
            model: self.model.as_ref().map(|m| m.save()),
            serialized: Serialized::default(),
        }
    }

    /// Checks that a snapshot belongs to this FMU and rebuilds its model (which validates the
    /// model state); does not change the instance.
    fn rebuild(&self, s: &Snapshot) -> Result<Option<M>, SlaveError> {
        self.rebuild_like(s, self.model.as_ref())
    }

    /// [`Instance::rebuild`], with a model of the FMU to build like ([`Slave::build_like`]):
    /// the instance's, or, for an instance restored in place of another, that one's.
    fn rebuild_like(&self, s: &Snapshot, like: Option<&M>) -> Result<Option<M>, SlaveError> {
        if s.magic != snapshot_magic(&self.described.guid) {
            return Err(err("not an FMU state of this FMU (bad magic)"));
        }
        if s.guid != self.described.guid {
            return Err(err(format!(
                "the FMU state belongs to another FMU (GUID {} instead of {})",
                s.guid, self.described.guid
            )));
        }
        let d = &self.described.declaration;
        let dims_ok = s.values.real.len() == d.count(BaseType::Real)
            && s.values.integer.len() == d.count(BaseType::Integer)
            && s.values.boolean.len() == d.count(BaseType::Boolean)
            && s.values.set[0].len() == s.values.real.len()
            && s.values.set[1].len() == s.values.integer.len()
            && s.values.set[2].len() == s.values.boolean.len();
        if !dims_ok {
            return Err(err(
                "the FMU state's value arrays do not fit this FMU's variables",
            ));
        }
        if !(s.time.is_finite() && s.start_time.is_finite())
            || s.stop_time.is_some_and(|t| !t.is_finite())
        {
            return Err(err("the FMU state holds a non-finite time"));
        }
        if matches!(s.state, State::Fatal) {
            return Err(err("a state saved after a fatal error cannot be restored"));
        }
        // Every value the importer could have set must be one it could have set: finite and
        // within its declared range (enumerations included).
        for v in &d.variables {
            if !matches!(v.causality, Causality::Parameter | Causality::Input) {
                continue;
            }
            let vr = v.value_reference as usize;
            let x = match v.base_type() {
                BaseType::Real => s.values.real[vr],
                BaseType::Integer => f64::from(s.values.integer[vr]),
                BaseType::Boolean => continue,
            };
            check_value(v, x)
                .map_err(|why| err(format!("the FMU state holds `{}` = {x}{why}", v.name)))?;
        }
        // The time runs from the start time to the stop time, each within a step's tolerance
        // (a step may start that much before the start time).
        let stop = s.stop_time.unwrap_or(f64::INFINITY);
        if !(s.start_time - time_tolerance(s.time, s.start_time) <= s.time
            && s.time <= stop + 1e-9 * (1.0 + stop.abs()))
        {
            return Err(err(format!(
                "the FMU state's time {} s is outside [{} s, {stop} s]",
                s.time, s.start_time
            )));
        }
        if let Some(tol) = s.tolerance
            && !(tol.is_finite() && tol > 0.0)
        {
            return Err(err(format!(
                "the FMU state's tolerance {tol} is not finite and > 0"
            )));
        }
        match &s.model {
            Some(bytes) => {
                let restored = build_like(&s.values, s.start_time, like).and_then(|mut m| {
                    m.set_tolerance(s.tolerance)?;
                    match like {
                        Some(like) => m.restore_like(bytes, like)?,
                        None => m.restore(bytes)?,
                    }
                    Ok(m)
                });
                // Before initialisation ends, the model is built afresh from the values at the
                // next computation, and the saved one is not used: values set after the last
                // computation may be ones no model can be built from, or make a model the saved
                // state does not fit (another RBF layout). Such a state restores without a
                // model, and its next computation fails, or builds, as the saved instance's
                // would have. So does the error state (such values make
                // fmi2ExitInitializationMode fail), where nothing computes.
                if restored.is_err()
                    && matches!(
                        s.state,
                        State::Instantiated | State::InitializationMode | State::Error
                    )
                {
                    return Ok(None);
                }
                let m = restored?;
                if matches!(s.state, State::StepComplete) {
                    m.check_time(s.time)?;
                }
                Ok(Some(m))
            }
            None if matches!(
                s.state,
                State::StepComplete | State::StepFailed | State::Terminated
            ) =>
            {
                Err(err(
                    "the FMU state has no model state for a simulating instance",
                ))
            }
            None => Ok(None),
        }
    }

    pub(crate) fn restore(&mut self, s: &Snapshot) -> Result<(), SlaveError> {
        let model = self.rebuild(s)?;
        self.restore_built(s, model);
        Ok(())
    }

    /// [`Instance::restore`] with the model [`Instance::rebuild`] already made from `s`.
    fn restore_built(&mut self, s: &Snapshot, model: Option<M>) {
        self.state = s.state;
        self.time = s.time;
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.tolerance = s.tolerance;
        self.values = s.values.clone();
        self.model = model;
        self.dirty = true;
        self.event(|| format!("FMU state restored at t = {} s", s.time));
    }

    /// The current state as its JSON payload alone (no header, no checksum, unchecked): for a
    /// state nested in another FMU's state, which carries the header and checks the whole
    /// ([`crate::Embedded::save`]).
    pub(crate) fn save_json(&self) -> String {
        serde_json::to_string(&self.snapshot()).expect("a snapshot always serialises")
    }

    /// Restores a payload of [`Instance::save_json`], validated completely (GUID, dimensions,
    /// the model state) before anything changes, with one rebuild of the model.
    pub(crate) fn restore_json(&mut self, json: &str) -> Result<(), SlaveError> {
        let s = self.parse_payload(json.as_bytes())?;
        let model = self.rebuild(&s)?;
        self.restore_built(&s, model);
        Ok(())
    }

    /// [`Instance::restore_json`], building the model like `like` (another instance's model,
    /// [`Slave::build_like`]) rather than like its own.
    pub(crate) fn restore_json_like(
        &mut self,
        json: &str,
        like: Option<&M>,
    ) -> Result<(), SlaveError> {
        let s = self.parse_payload(json.as_bytes())?;
        let model = self.rebuild_like(&s, like)?;
        self.restore_built(&s, model);
        Ok(())
    }

    /// `fmi2SerializeFMUstate`'s bytes, refused when they would not read back (a non-finite
    /// value, which JSON cannot carry): what serialises always deserialises.
    /// [`Instance::serialize_checked`], made once per snapshot.
    pub(crate) fn serialized<'a>(&self, s: &'a Snapshot) -> Result<&'a [u8], SlaveError> {
        if let Some(b) = s.serialized.0.get() {
            return Ok(b);
        }
        let bytes = self.serialize_checked(s)?;
        Ok(s.serialized.0.get_or_init(|| bytes))
    }

    pub(crate) fn serialize_checked(&self, s: &Snapshot) -> Result<Vec<u8>, SlaveError> {
        let bytes = Self::serialize(s);
        self.deserialize(&bytes).map_err(|e| {
            err(format!(
                "this FMU state cannot be serialized (it would not read back: {})",
                e.message
            ))
        })?;
        Ok(bytes)
    }

    /// `fmi2SerializeFMUstate`'s bytes: magic, version, payload length, CRC-32, JSON payload.
    pub(crate) fn serialize(s: &Snapshot) -> Vec<u8> {
        let payload = serde_json::to_vec(s).expect("a snapshot always serialises");
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
        out.extend_from_slice(SERIAL_MAGIC);
        out.extend_from_slice(&SERIAL_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Parses and fully validates serialised bytes (never trusted: header, length, checksum,
    /// GUID, dimensions, and a trial rebuild of the model state).
    pub(crate) fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot, SlaveError> {
        if bytes.len() < HEADER_LEN || &bytes[..8] != SERIAL_MAGIC {
            return Err(err("not a serialized FMU state of these FMUs (bad header)"));
        }
        let word = |a: usize, b: usize| bytes[a..b].to_vec();
        let version = u32::from_le_bytes(word(8, 12).try_into().expect("4 bytes"));
        if version != SERIAL_VERSION {
            return Err(err(format!(
                "serialized FMU state format {version} is not supported"
            )));
        }
        let len = u64::from_le_bytes(word(12, 20).try_into().expect("8 bytes"));
        let crc = u32::from_le_bytes(word(20, 24).try_into().expect("4 bytes"));
        let payload = &bytes[HEADER_LEN..];
        if payload.len() as u64 != len {
            return Err(err(format!(
                "serialized FMU state is truncated or padded: {} payload bytes, header says {len}",
                payload.len()
            )));
        }
        if crc32fast::hash(payload) != crc {
            return Err(err("serialized FMU state is corrupt (checksum mismatch)"));
        }
        let snapshot = self.parse_payload(payload)?;
        self.rebuild(&snapshot)?;
        Ok(snapshot)
    }

    /// A state's JSON payload as a snapshot of this FMU (its magic set; not yet validated:
    /// [`Instance::rebuild`] does that).
    fn parse_payload(&self, payload: &[u8]) -> Result<Snapshot, SlaveError> {
        let mut snapshot: Snapshot = serde_json::from_slice(payload)
            .map_err(|e| err(format!("serialized FMU state does not parse: {e}")))?;
        snapshot.magic = snapshot_magic(&self.described.guid);
        Ok(snapshot)
    }
}

/// [`Slave::build_like`] when there is a model to build like, else [`Slave::build`].
fn build_like<M: Slave>(
    values: &Values,
    start_time: f64,
    like: Option<&M>,
) -> Result<M, SlaveError> {
    match like {
        Some(like) => M::build_like(values, start_time, like),
        None => M::build(values, start_time),
    }
}

/// How far (s) a time `t` may be from the instance's time `own` and still be taken as it: 1e-9
/// (1 + |t|) s, which allows the rounding of a master's `t += h`.
fn time_tolerance(t: f64, own: f64) -> f64 {
    1e-9 * (1.0 + t.abs().max(own.abs()))
}

/// Whether a step's `currentCommunicationPoint` `t` (s) is the instance's time `own` (s), to
/// within 1e-9 (1 + |t|) s.
pub fn time_matches(t: f64, own: f64) -> bool {
    t.is_finite() && (t - own).abs() <= time_tolerance(t, own)
}

#[cfg(test)]
mod tests {
    use super::{model_state, snapshot_magic};
    use serde::{Deserialize, Serialize};

    /// The magic is FNV-1a 64: the test vectors of its reference (L. C. Noll, "FNV Hash",
    /// http://www.isthe.com/chongo/tech/comp/fnv/, and the IETF draft draft-eastlake-fnv).
    #[test]
    fn the_snapshot_magic_is_fnv1a_64() {
        assert_eq!(snapshot_magic(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(snapshot_magic("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(snapshot_magic("foobar"), 0x8594_4171_f739_67e8);
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Holder(#[serde(with = "model_state")] Option<Vec<u8>>);

    #[test]
    fn a_model_state_is_a_string_when_utf8_and_bytes_otherwise_and_reads_back() {
        let cases: [(Option<Vec<u8>>, &str); 4] = [
            (None, "null"),
            (
                Some(br#"{"x":[1.5,"a\"b"]}"#.to_vec()),
                r#""{\"x\":[1.5,\"a\\\"b\"]}""#,
            ),
            (Some(vec![0xff, 0x00, 0x80]), "[255,0,128]"),
            (Some(Vec::new()), r#""""#),
        ];
        for (bytes, json) in cases {
            let h = Holder(bytes);
            assert_eq!(serde_json::to_string(&h).unwrap(), json);
            assert_eq!(serde_json::from_str::<Holder>(json).unwrap(), h);
        }
        // The array form of UTF-8 bytes (what format 1 wrote) still reads.
        assert_eq!(
            serde_json::from_str::<Holder>("[123,125]").unwrap(),
            Holder(Some(b"{}".to_vec()))
        );
        // Not bytes: refused, saying what was expected.
        for bad in ["[256]", "[-1]", "1.5", "{}", "[\"a\"]"] {
            assert!(serde_json::from_str::<Holder>(bad).is_err(), "{bad}");
        }
        for bad in ["1.5", "{}", "true"] {
            let e = serde_json::from_str::<Holder>(bad).unwrap_err().to_string();
            assert!(
                e.contains("null, a string or an array of bytes"),
                "{bad}: {e}"
            );
        }
        // A format with a byte type (not JSON) hands the bytes over as they are.
        use serde::de::value::{BytesDeserializer, Error};
        assert_eq!(
            model_state::deserialize(BytesDeserializer::<Error>::new(&[0xff, 0x00])).unwrap(),
            Some(vec![0xff, 0x00])
        );
    }
}
