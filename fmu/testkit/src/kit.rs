//! [`Kit`] (an FMU's function table with its declaration) and [`Instance`] (one live instance
//! with its own recording logger), with helpers by variable name.

use std::ffi::{CStr, CString, c_char};

use aerial_arm_fmi2::ffi::*;
use aerial_arm_fmi2::{Described, Slave, Status};
use aerial_arm_modeldescription::{BaseType, Causality, Declaration, Variable};

use crate::api::Api;
use crate::log::{Logbook, Record, callbacks};
use crate::status;

/// Sets an FMU's inputs before the outputs are read and the FMU stepped at communication point
/// `k` (0, 1, ...), so that runs exercise the inputs; the default sets nothing.
pub type Drive = fn(&Instance<'_>, usize);

/// An FMU under test: its C functions and its declaration.
#[derive(Debug, Clone, Copy)]
pub struct Kit {
    /// The C functions.
    pub api: Api,
    /// The declaration and GUID the binary expects.
    pub described: &'static Described,
    /// Sets inputs at each communication point of [`Instance::run`].
    pub drive: Drive,
    /// Drives a fresh instance into the Fatal state, for FMUs that can be made to panic
    /// (`None`: no panic is reachable through the FMU's API).
    pub to_fatal: Option<fn(&Instance<'_>)>,
}

fn no_drive(_: &Instance<'_>, _: usize) {}

/// Arguments of `fmi2Instantiate`, each replaceable (`None` = NULL).
#[derive(Debug, Clone)]
pub struct Args {
    /// `instanceName`.
    pub name: Option<CString>,
    /// `fmuType`.
    pub fmu_type: fmi2Type,
    /// `fmuGUID`.
    pub guid: Option<CString>,
    /// `fmuResourceLocation`.
    pub resources: Option<CString>,
    /// Whether the callbacks carry the recording logger (else a NULL logger).
    pub logger: bool,
    /// Whether `functions` is NULL.
    pub null_functions: bool,
    /// `loggingOn`.
    pub logging_on: bool,
}

impl Kit {
    /// The kit of an FMU crate: `Kit::new(testkit::api!(aerial_arm_plant), Plant::described())`.
    pub fn new(api: Api, described: &'static Described) -> Self {
        Kit {
            api,
            described,
            drive: no_drive,
            to_fatal: None,
        }
    }

    /// The kit of a [`Slave`] through the generic entry points.
    pub fn generic<M: Slave>() -> Self {
        Kit::new(Api::of::<M>(), M::described())
    }

    /// With a function setting inputs at each communication point of a run.
    pub fn with_drive(mut self, drive: Drive) -> Self {
        self.drive = drive;
        self
    }

    /// The GUID.
    pub fn guid(&self) -> &str {
        &self.described.guid
    }

    /// The declaration.
    pub fn declaration(&self) -> &'static Declaration {
        &self.described.declaration
    }

    /// The model identifier.
    pub fn id(&self) -> &'static str {
        &self.described.declaration.model_identifier
    }

    /// The variable of a name (panics if there is none).
    pub fn var(&self, name: &str) -> &'static Variable {
        self.described
            .declaration
            .variable(name)
            .unwrap_or_else(|| panic!("{} has no variable `{name}`", self.id()))
    }

    /// The communication step of the default experiment (s).
    pub fn step_size(&self) -> f64 {
        self.described
            .declaration
            .default_experiment
            .expect("a default experiment")
            .step_size
    }

    /// Variables of a causality and base type, in declaration order.
    pub fn vars(&self, c: Causality, t: BaseType) -> Vec<&'static Variable> {
        self.described
            .declaration
            .variables
            .iter()
            .filter(|v| v.causality == c && v.base_type() == t)
            .collect()
    }

    /// The default arguments: name "instance", Co-Simulation, the right GUID, no resources,
    /// the recording logger, logging off.
    pub fn args(&self) -> Args {
        Args {
            name: Some(c"instance".into()),
            fmu_type: fmi2CoSimulation,
            guid: Some(CString::new(self.guid()).expect("no NUL")),
            resources: None,
            logger: true,
            null_functions: false,
            logging_on: false,
        }
    }

    /// Calls `fmi2Instantiate` with `args`; the component may be NULL. The logbook records what
    /// the FMU logged (also when instantiation failed).
    pub fn try_instantiate(&self, args: &Args) -> (fmi2Component, Box<Logbook>) {
        let book = Box::<Logbook>::default();
        let cb = callbacks(args.logger, book.environment());
        let p = |s: &Option<CString>| s.as_ref().map_or(std::ptr::null(), |s| s.as_ptr());
        let functions: *const fmi2CallbackFunctions = if args.null_functions {
            std::ptr::null()
        } else {
            &cb
        };
        // SAFETY: every pointer is NULL or valid for the call; the FMU copies what it keeps.
        let c = unsafe {
            (self.api.instantiate)(
                p(&args.name),
                args.fmu_type,
                p(&args.guid),
                p(&args.resources),
                functions,
                fmi2False,
                fmi2Boolean::from(args.logging_on),
            )
        };
        (c, book)
    }

    /// Instantiates with `args` and panics if that fails.
    pub fn instantiate_with(&self, args: &Args) -> Instance<'_> {
        let (c, log) = self.try_instantiate(args);
        assert!(
            !c.is_null(),
            "{}: fmi2Instantiate failed: {:?}",
            self.id(),
            log.records()
        );
        Instance { kit: self, c, log }
    }

    /// A fresh instance with the default arguments ([`Kit::args`]).
    pub fn instantiate(&self) -> Instance<'_> {
        self.instantiate_with(&self.args())
    }

    /// A fresh instance with debug logging on or off.
    pub fn instantiate_logging(&self, on: bool) -> Instance<'_> {
        let mut a = self.args();
        a.logging_on = on;
        self.instantiate_with(&a)
    }

    /// A fresh instance set up from 0 s (no stop time), initialised: in Step Complete at t = 0.
    pub fn initialized(&self) -> Instance<'_> {
        let i = self.instantiate();
        i.init();
        i
    }
}

/// A live instance; freed on drop (`fmi2FreeInstance`), before its logbook.
#[derive(Debug)]
pub struct Instance<'k> {
    /// The FMU.
    pub kit: &'k Kit,
    c: fmi2Component,
    log: Box<Logbook>,
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        if !self.c.is_null() {
            // SAFETY: a live instance of this FMU, freed once.
            unsafe { (self.kit.api.free_instance)(self.c) };
        }
    }
}

impl<'k> Instance<'k> {
    /// The component pointer.
    pub fn c(&self) -> fmi2Component {
        self.c
    }

    /// The C functions.
    pub fn api(&self) -> &'k Api {
        &self.kit.api
    }

    /// The logbook (its address is the `componentEnvironment`).
    pub fn log(&self) -> &Logbook {
        &self.log
    }

    /// Calls `fmi2FreeInstance` now.
    pub fn free(mut self) {
        let c = std::mem::replace(&mut self.c, std::ptr::null_mut());
        // SAFETY: a live instance of this FMU, freed once.
        unsafe { (self.kit.api.free_instance)(c) };
    }

    /// Marks the instance as freed by a direct call of `fmi2FreeInstance`.
    pub fn forget(mut self) {
        self.c = std::ptr::null_mut();
    }

    // ---- logging -------------------------------------------------------------------------

    /// Every record so far; asserts that each was logged with this instance's environment and
    /// name and the `"%s"` format.
    pub fn records(&self) -> Vec<Record> {
        let rs = self.log.records();
        for r in &rs {
            assert_eq!(
                r.environment,
                self.log.environment() as usize,
                "{}: logger got a foreign componentEnvironment: {r:?}",
                self.kit.id()
            );
            assert_eq!(
                r.format.as_deref(),
                Some("%s"),
                "{}: logger format must be \"%s\": {r:?}",
                self.kit.id()
            );
            assert!(r.message.is_some(), "{}: no message: {r:?}", self.kit.id());
        }
        rs
    }

    /// The messages logged with status Error or Fatal.
    pub fn errors(&self) -> Vec<String> {
        self.records()
            .into_iter()
            .filter(|r| r.status >= Status::Error.raw())
            .map(|r| r.text().to_owned())
            .collect()
    }

    /// Forgets the records so far.
    pub fn clear_log(&self) {
        self.log.clear();
    }

    /// Asserts that `s` is `fmi2Error` and that an error message logged since the last
    /// [`Instance::clear_log`] contains every one of `needles`; clears the log.
    #[track_caller]
    pub fn assert_error(&self, s: Status, needles: &[&str]) {
        let errors = self.errors();
        assert_eq!(
            s,
            Status::Error,
            "{}: expected fmi2Error with {needles:?}, got {s:?}; log {errors:?}",
            self.kit.id()
        );
        assert!(
            errors.iter().any(|m| needles.iter().all(|n| m.contains(n))),
            "{}: no error message contains {needles:?}: {errors:?}",
            self.kit.id()
        );
        self.clear_log();
    }

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&self, on: bool, categories: &[&str]) -> Status {
        let cs: Vec<CString> = categories
            .iter()
            .map(|c| CString::new(*c).expect("no NUL"))
            .collect();
        let ps: Vec<*const c_char> = cs.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: `ps` holds `len` valid strings.
        status(unsafe {
            (self.api().set_debug_logging)(
                self.c,
                fmi2Boolean::from(on),
                ps.len(),
                if ps.is_empty() {
                    std::ptr::null()
                } else {
                    ps.as_ptr()
                },
            )
        })
    }

    // ---- modes ---------------------------------------------------------------------------

    /// `fmi2SetupExperiment` without tolerance.
    pub fn setup(&self, start: f64, stop: Option<f64>) -> Status {
        self.setup_with(None, start, stop)
    }

    /// `fmi2SetupExperiment` with the master's relative tolerance (`None`: none defined).
    pub fn setup_with(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        // SAFETY: a live instance.
        status(unsafe {
            (self.api().setup_experiment)(
                self.c,
                fmi2Boolean::from(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start,
                fmi2Boolean::from(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        })
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter(&self) -> Status {
        // SAFETY: a live instance.
        status(unsafe { (self.api().enter_initialization_mode)(self.c) })
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit(&self) -> Status {
        // SAFETY: a live instance.
        status(unsafe { (self.api().exit_initialization_mode)(self.c) })
    }

    /// `fmi2Terminate`.
    pub fn terminate(&self) -> Status {
        // SAFETY: a live instance.
        status(unsafe { (self.api().terminate)(self.c) })
    }

    /// `fmi2Reset`.
    pub fn reset(&self) -> Status {
        // SAFETY: a live instance.
        status(unsafe { (self.api().reset)(self.c) })
    }

    /// Setup from 0 s without stop time, enter and exit Initialization Mode; asserts OK.
    #[track_caller]
    pub fn init(&self) {
        self.init_with(0.0, None);
    }

    /// Setup, enter and exit Initialization Mode; asserts OK.
    #[track_caller]
    pub fn init_with(&self, start: f64, stop: Option<f64>) {
        let r = (self.setup(start, stop), self.enter(), self.exit());
        assert_eq!(
            r,
            (Status::Ok, Status::Ok, Status::Ok),
            "{}: initialisation failed: {:?}",
            self.kit.id(),
            self.errors()
        );
    }

    /// `fmi2DoStep`.
    pub fn step(&self, t: f64, h: f64) -> Status {
        // SAFETY: a live instance.
        status(unsafe { (self.api().do_step)(self.c, t, h, fmi2True) })
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`; asserts OK.
    #[track_caller]
    pub fn time(&self) -> f64 {
        let mut t = f64::NAN;
        // SAFETY: a live instance and a valid out pointer.
        let s =
            status(unsafe { (self.api().get_real_status)(self.c, fmi2LastSuccessfulTime, &mut t) });
        assert_eq!(s, Status::Ok, "fmi2GetRealStatus: {:?}", self.errors());
        t
    }

    // ---- values --------------------------------------------------------------------------

    /// The value reference of a variable.
    pub fn vr(&self, name: &str) -> u32 {
        self.kit.var(name).value_reference
    }

    fn vrs(&self, names: &[&str], t: BaseType) -> Vec<u32> {
        names
            .iter()
            .map(|n| {
                let v = self.kit.var(n);
                assert_eq!(v.base_type(), t, "`{n}` is not of type {t:?}");
                v.value_reference
            })
            .collect()
    }

    /// `fmi2SetReal` by value references.
    pub fn set_reals_vr(&self, vrs: &[u32], xs: &[f64]) -> Status {
        assert_eq!(vrs.len(), xs.len());
        // SAFETY: both arrays hold `len` elements.
        status(unsafe { (self.api().set_real)(self.c, vrs.as_ptr(), vrs.len(), xs.as_ptr()) })
    }

    /// `fmi2GetReal` by value references: the status and the values.
    pub fn get_reals_vr(&self, vrs: &[u32]) -> (Status, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: both arrays hold `len` elements.
        let s = status(unsafe {
            (self.api().get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
        });
        (s, out)
    }

    /// `fmi2SetReal` by names.
    pub fn set_reals(&self, names: &[&str], xs: &[f64]) -> Status {
        self.set_reals_vr(&self.vrs(names, BaseType::Real), xs)
    }

    /// `fmi2SetReal` of one variable.
    pub fn set_real(&self, name: &str, x: f64) -> Status {
        self.set_reals(&[name], &[x])
    }

    /// `fmi2GetReal` by names; asserts OK.
    #[track_caller]
    pub fn get_reals(&self, names: &[&str]) -> Vec<f64> {
        let (s, v) = self.get_reals_vr(&self.vrs(names, BaseType::Real));
        assert_eq!(s, Status::Ok, "fmi2GetReal {names:?}: {:?}", self.errors());
        v
    }

    /// `fmi2GetReal` of one variable; asserts OK.
    #[track_caller]
    pub fn get_real(&self, name: &str) -> f64 {
        self.get_reals(&[name])[0]
    }

    /// `fmi2SetInteger` of one variable (also enumerations).
    pub fn set_integer(&self, name: &str, x: i32) -> Status {
        let vr = self.vrs(&[name], BaseType::Integer);
        // SAFETY: one element each.
        status(unsafe { (self.api().set_integer)(self.c, vr.as_ptr(), 1, &x) })
    }

    /// `fmi2GetInteger` of one variable; asserts OK.
    #[track_caller]
    pub fn get_integer(&self, name: &str) -> i32 {
        let vr = self.vrs(&[name], BaseType::Integer);
        let mut x = i32::MIN;
        // SAFETY: one element each.
        let s = status(unsafe { (self.api().get_integer)(self.c, vr.as_ptr(), 1, &mut x) });
        assert_eq!(s, Status::Ok, "fmi2GetInteger {name}: {:?}", self.errors());
        x
    }

    /// `fmi2SetBoolean` of one variable.
    pub fn set_boolean(&self, name: &str, x: bool) -> Status {
        let vr = self.vrs(&[name], BaseType::Boolean);
        let b = fmi2Boolean::from(x);
        // SAFETY: one element each.
        status(unsafe { (self.api().set_boolean)(self.c, vr.as_ptr(), 1, &b) })
    }

    /// `fmi2GetBoolean` of one variable; asserts OK.
    #[track_caller]
    pub fn get_boolean(&self, name: &str) -> bool {
        let vr = self.vrs(&[name], BaseType::Boolean);
        let mut x = -1;
        // SAFETY: one element each.
        let s = status(unsafe { (self.api().get_boolean)(self.c, vr.as_ptr(), 1, &mut x) });
        assert_eq!(s, Status::Ok, "fmi2GetBoolean {name}: {:?}", self.errors());
        x != 0
    }

    /// The bits of every output (Real outputs, then Boolean outputs as 0/1), for bit-exact
    /// comparisons; asserts OK.
    #[track_caller]
    pub fn outputs(&self) -> Vec<u64> {
        let real: Vec<u32> = self
            .kit
            .vars(Causality::Output, BaseType::Real)
            .iter()
            .map(|v| v.value_reference)
            .collect();
        let (s, r) = self.get_reals_vr(&real);
        assert_eq!(s, Status::Ok, "fmi2GetReal outputs: {:?}", self.errors());
        let boolean: Vec<u32> = self
            .kit
            .vars(Causality::Output, BaseType::Boolean)
            .iter()
            .map(|v| v.value_reference)
            .collect();
        let mut b = vec![-1; boolean.len()];
        // SAFETY: both arrays hold `len` elements.
        let s = status(unsafe {
            (self.api().get_boolean)(self.c, boolean.as_ptr(), boolean.len(), b.as_mut_ptr())
        });
        assert_eq!(s, Status::Ok, "fmi2GetBoolean outputs: {:?}", self.errors());
        r.iter()
            .map(|x| x.to_bits())
            .chain(b.iter().map(|&x| x as u64))
            .collect()
    }

    /// `n` communication steps of `h` from the FMU's current time: at each point the kit's
    /// [`Drive`] sets the inputs (with the point's index counted from `k0`), the outputs are
    /// recorded, then the FMU steps. Returns the outputs at each of the `n` points and after the
    /// last step (n + 1 rows). Time advances by repeated addition, as in a master.
    #[track_caller]
    pub fn run_from(&self, k0: usize, n: usize, h: f64) -> Vec<Vec<u64>> {
        let mut t = self.time();
        let mut rows = Vec::with_capacity(n + 1);
        for k in 0..n {
            (self.kit.drive)(self, k0 + k);
            rows.push(self.outputs());
            let s = self.step(t, h);
            assert_eq!(
                s,
                Status::Ok,
                "{}: fmi2DoStep({t}, {h}): {:?}",
                self.kit.id(),
                self.errors()
            );
            t += h;
        }
        (self.kit.drive)(self, k0 + n);
        rows.push(self.outputs());
        rows
    }

    /// [`Instance::run_from`] with the default step, counting points from 0.
    #[track_caller]
    pub fn run(&self, n: usize) -> Vec<Vec<u64>> {
        self.run_from(0, n, self.kit.step_size())
    }

    /// For benchmarks: runs `body(t)` `iters` times at successive communication points
    /// (`t += h`), restoring the FMU state `s0` before every `every` calls (untimed), and returns
    /// the time spent in `body` only.
    pub fn timed_steps(
        &self,
        s0: fmi2FMUstate,
        h: f64,
        iters: u64,
        every: u64,
        mut body: impl FnMut(f64),
    ) -> std::time::Duration {
        let mut total = std::time::Duration::ZERO;
        let mut done = 0;
        while done < iters {
            assert_eq!(self.set_state(s0), Status::Ok, "{:?}", self.errors());
            let mut t = self.time();
            let n = every.min(iters - done);
            let start = std::time::Instant::now();
            for _ in 0..n {
                body(t);
                t += h;
            }
            total += start.elapsed();
            done += n;
        }
        total
    }

    // ---- FMU state -----------------------------------------------------------------------

    /// `fmi2GetFMUstate` into `*s` (a new state when it is NULL).
    pub fn get_state_into(&self, s: &mut fmi2FMUstate) -> Status {
        // SAFETY: a valid pointer to an fmi2FMUstate.
        status(unsafe { (self.api().get_fmu_state)(self.c, s) })
    }

    /// A new FMU state; asserts OK.
    #[track_caller]
    pub fn get_state(&self) -> fmi2FMUstate {
        let mut s = std::ptr::null_mut();
        let st = self.get_state_into(&mut s);
        assert_eq!(st, Status::Ok, "fmi2GetFMUstate: {:?}", self.errors());
        assert!(!s.is_null());
        s
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&self, s: fmi2FMUstate) -> Status {
        // SAFETY: a state of this FMU (or NULL, which it must reject).
        status(unsafe { (self.api().set_fmu_state)(self.c, s) })
    }

    /// `fmi2FreeFMUstate`.
    pub fn free_state(&self, s: &mut fmi2FMUstate) -> Status {
        // SAFETY: a valid pointer to an fmi2FMUstate of this FMU or NULL.
        status(unsafe { (self.api().free_fmu_state)(self.c, s) })
    }

    /// `fmi2SerializedFMUstateSize`: the status and the size.
    pub fn serialized_size(&self, s: fmi2FMUstate) -> (Status, usize) {
        let mut size = 0usize;
        // SAFETY: a state of this FMU (or NULL) and a valid out pointer.
        let st = status(unsafe { (self.api().serialized_fmu_state_size)(self.c, s, &mut size) });
        (st, size)
    }

    /// `fmi2SerializedFMUstateSize` and `fmi2SerializeFMUstate`; asserts OK.
    #[track_caller]
    pub fn serialize(&self, s: fmi2FMUstate) -> Vec<u8> {
        let mut size = usize::MAX;
        // SAFETY: a state of this FMU and a valid out pointer.
        let st = status(unsafe { (self.api().serialized_fmu_state_size)(self.c, s, &mut size) });
        assert_eq!(
            st,
            Status::Ok,
            "fmi2SerializedFMUstateSize: {:?}",
            self.errors()
        );
        let mut bytes = vec![0u8; size];
        // SAFETY: `bytes` holds `size` bytes.
        let st = status(unsafe {
            (self.api().serialize_fmu_state)(self.c, s, bytes.as_mut_ptr().cast(), size)
        });
        assert_eq!(st, Status::Ok, "fmi2SerializeFMUstate: {:?}", self.errors());
        bytes
    }

    /// `fmi2DeSerializeFMUstate` into `*s` (a new state when it is NULL).
    pub fn deserialize_into(&self, bytes: &[u8], s: &mut fmi2FMUstate) -> Status {
        // SAFETY: `bytes` holds `len` bytes; `s` is a valid pointer.
        status(unsafe {
            (self.api().deserialize_fmu_state)(self.c, bytes.as_ptr().cast(), bytes.len(), s)
        })
    }

    /// `fmi2DeSerializeFMUstate` into a new state: the status and the state (NULL on failure).
    pub fn deserialize(&self, bytes: &[u8]) -> (Status, fmi2FMUstate) {
        let mut s = std::ptr::null_mut();
        let st = self.deserialize_into(bytes, &mut s);
        (st, s)
    }

    /// The serialized bytes of the instance's current state (get, serialize, free).
    #[track_caller]
    pub fn state_bytes(&self) -> Vec<u8> {
        let mut s = self.get_state();
        let b = self.serialize(s);
        assert_eq!(self.free_state(&mut s), Status::Ok);
        b
    }

    /// Restores serialized bytes the FMU may refuse (a forged state): deserialize, then set and
    /// free the state if that was OK. The status of the first call that was not OK, else OK.
    pub fn try_restore_bytes(&self, bytes: &[u8]) -> Status {
        let (st, mut s) = self.deserialize(bytes);
        if st != Status::Ok {
            return st;
        }
        let set = self.set_state(s);
        self.free_state(&mut s);
        set
    }

    /// Restores serialized bytes (deserialize, set, free); asserts OK.
    #[track_caller]
    pub fn restore_bytes(&self, bytes: &[u8]) {
        let (st, mut s) = self.deserialize(bytes);
        assert_eq!(
            st,
            Status::Ok,
            "fmi2DeSerializeFMUstate: {:?}",
            self.errors()
        );
        assert_eq!(
            self.set_state(s),
            Status::Ok,
            "fmi2SetFMUstate: {:?}",
            self.errors()
        );
        assert_eq!(self.free_state(&mut s), Status::Ok);
    }
}

/// A C string of a Rust string (panics on NUL).
pub fn cstr(s: &str) -> CString {
    CString::new(s).expect("no NUL")
}

/// A Rust string of a static C string returned by the FMU.
///
/// # Safety
/// `p` must be NULL or a NUL-terminated string.
pub unsafe fn from_c(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: per the contract.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}
