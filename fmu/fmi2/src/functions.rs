//! THE list of the 34 FMI 2.0 Co-Simulation functions (FMI 2.0.4 §2.1, §4.2), written once.
//!
//! Each entry gives the function's C name and signature, the [`Api`] field that points at it
//! and the one-line body that forwards it into [`api`](crate::api); the entries of the functions
//! that take an instance also name their [`Function`] variant. From this list, and from nothing
//! else, come:
//! - [`Function`]: the variants, their FMI names and [`Function::ALL`];
//! - [`cabi`]: every function as a generic `extern "C" fn fmi2X<M: Slave>`, defined once;
//! - [`Api`]: a table of C function pointers, filled with the [`cabi`] functions of any
//!   [`Slave`] ([`Api::of`]) or with an FMU crate's exported symbols ([`exported_api!`]);
//! - [`export_fmu!`](crate::export_fmu!): the `#[no_mangle]` C symbols, each a call of the
//!   [`cabi`] function of the same name.
//!
//! So an exported symbol, a test's function pointer and the calling-sequence table cannot drift
//! apart: they are all the same functions.

/// Expands `__fmi2_emit!` with `$mode` and the table. The internal arms of `__fmi2_emit!` are
/// the only consumers; nothing else writes the list again.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi2_functions {
    ($($mode:tt)*) => {
        $crate::__fmi2_emit! {
            [$($mode)*]
            // Functions that take no instance.
            plain {
                get_types_platform: fmi2GetTypesPlatform() -> *const ::std::ffi::c_char
                    = $crate::api::get_types_platform();
                get_version: fmi2GetVersion() -> *const ::std::ffi::c_char
                    = $crate::api::get_version();
                instantiate: fmi2Instantiate(
                    name: fmi2String,
                    ty: fmi2Type,
                    guid: fmi2String,
                    resources: fmi2String,
                    functions: *const fmi2CallbackFunctions,
                    visible: fmi2Boolean,
                    logging_on: fmi2Boolean
                ) -> fmi2Component
                    = $crate::api::instantiate::<M>(
                        name, ty, guid, resources, functions, visible, logging_on,
                    );
            }
            // Functions that take an instance: `Variant field: fmi2Name(...)`.
            instance {
                SetDebugLogging set_debug_logging: fmi2SetDebugLogging(
                    c: fmi2Component, on: fmi2Boolean, n: usize, categories: *const fmi2String
                ) -> fmi2Status
                    = $crate::api::set_debug_logging::<M>(c, on, n, categories);
                FreeInstance free_instance: fmi2FreeInstance(c: fmi2Component)
                    = $crate::api::free_instance::<M>(c);
                SetupExperiment setup_experiment: fmi2SetupExperiment(
                    c: fmi2Component,
                    tolerance_defined: fmi2Boolean,
                    tolerance: fmi2Real,
                    start: fmi2Real,
                    stop_defined: fmi2Boolean,
                    stop: fmi2Real
                ) -> fmi2Status
                    = $crate::api::setup_experiment::<M>(
                        c, tolerance_defined, tolerance, start, stop_defined, stop,
                    );
                EnterInitializationMode enter_initialization_mode:
                    fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status
                    = $crate::api::enter_initialization_mode::<M>(c);
                ExitInitializationMode exit_initialization_mode:
                    fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status
                    = $crate::api::exit_initialization_mode::<M>(c);
                Terminate terminate: fmi2Terminate(c: fmi2Component) -> fmi2Status
                    = $crate::api::terminate::<M>(c);
                Reset reset: fmi2Reset(c: fmi2Component) -> fmi2Status
                    = $crate::api::reset::<M>(c);
                GetReal get_real: fmi2GetReal(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut fmi2Real
                ) -> fmi2Status
                    = $crate::api::get_real::<M>(c, vr, n, v);
                GetInteger get_integer: fmi2GetInteger(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut fmi2Integer
                ) -> fmi2Status
                    = $crate::api::get_integer::<M>(c, vr, n, v);
                GetBoolean get_boolean: fmi2GetBoolean(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut fmi2Boolean
                ) -> fmi2Status
                    = $crate::api::get_boolean::<M>(c, vr, n, v);
                GetString get_string: fmi2GetString(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *mut fmi2String
                ) -> fmi2Status
                    = $crate::api::get_string::<M>(c, vr, n, v);
                SetReal set_real: fmi2SetReal(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const fmi2Real
                ) -> fmi2Status
                    = $crate::api::set_real::<M>(c, vr, n, v);
                SetInteger set_integer: fmi2SetInteger(
                    c: fmi2Component,
                    vr: *const fmi2ValueReference,
                    n: usize,
                    v: *const fmi2Integer
                ) -> fmi2Status
                    = $crate::api::set_integer::<M>(c, vr, n, v);
                SetBoolean set_boolean: fmi2SetBoolean(
                    c: fmi2Component,
                    vr: *const fmi2ValueReference,
                    n: usize,
                    v: *const fmi2Boolean
                ) -> fmi2Status
                    = $crate::api::set_boolean::<M>(c, vr, n, v);
                SetString set_string: fmi2SetString(
                    c: fmi2Component, vr: *const fmi2ValueReference, n: usize, v: *const fmi2String
                ) -> fmi2Status
                    = $crate::api::set_string::<M>(c, vr, n, v);
                GetFMUstate get_fmu_state: fmi2GetFMUstate(
                    c: fmi2Component, state: *mut fmi2FMUstate
                ) -> fmi2Status
                    = $crate::api::get_fmu_state::<M>(c, state);
                SetFMUstate set_fmu_state: fmi2SetFMUstate(
                    c: fmi2Component, state: fmi2FMUstate
                ) -> fmi2Status
                    = $crate::api::set_fmu_state::<M>(c, state);
                FreeFMUstate free_fmu_state: fmi2FreeFMUstate(
                    c: fmi2Component, state: *mut fmi2FMUstate
                ) -> fmi2Status
                    = $crate::api::free_fmu_state::<M>(c, state);
                SerializedFMUstateSize serialized_fmu_state_size: fmi2SerializedFMUstateSize(
                    c: fmi2Component, state: fmi2FMUstate, size: *mut usize
                ) -> fmi2Status
                    = $crate::api::serialized_fmu_state_size::<M>(c, state, size);
                SerializeFMUstate serialize_fmu_state: fmi2SerializeFMUstate(
                    c: fmi2Component, state: fmi2FMUstate, bytes: *mut fmi2Byte, size: usize
                ) -> fmi2Status
                    = $crate::api::serialize_fmu_state::<M>(c, state, bytes, size);
                DeSerializeFMUstate deserialize_fmu_state: fmi2DeSerializeFMUstate(
                    c: fmi2Component, bytes: *const fmi2Byte, size: usize, state: *mut fmi2FMUstate
                ) -> fmi2Status
                    = $crate::api::deserialize_fmu_state::<M>(c, bytes, size, state);
                GetDirectionalDerivative get_directional_derivative:
                    fmi2GetDirectionalDerivative(
                        c: fmi2Component,
                        _unknowns: *const fmi2ValueReference,
                        _n_unknowns: usize,
                        _knowns: *const fmi2ValueReference,
                        _n_knowns: usize,
                        _dv_known: *const fmi2Real,
                        _dv_unknown: *mut fmi2Real
                    ) -> fmi2Status
                    = $crate::api::refuse::<M>(
                        c,
                        $crate::Function::GetDirectionalDerivative,
                        "providesDirectionalDerivative=\"false\"",
                    );
                SetRealInputDerivatives set_real_input_derivatives: fmi2SetRealInputDerivatives(
                    c: fmi2Component,
                    _vr: *const fmi2ValueReference,
                    _n: usize,
                    _order: *const fmi2Integer,
                    _v: *const fmi2Real
                ) -> fmi2Status
                    = $crate::api::refuse::<M>(
                        c,
                        $crate::Function::SetRealInputDerivatives,
                        "canInterpolateInputs=\"false\"",
                    );
                GetRealOutputDerivatives get_real_output_derivatives:
                    fmi2GetRealOutputDerivatives(
                        c: fmi2Component,
                        _vr: *const fmi2ValueReference,
                        _n: usize,
                        _order: *const fmi2Integer,
                        _v: *mut fmi2Real
                    ) -> fmi2Status
                    = $crate::api::refuse::<M>(
                        c,
                        $crate::Function::GetRealOutputDerivatives,
                        "maxOutputDerivativeOrder=\"0\"",
                    );
                DoStep do_step: fmi2DoStep(
                    c: fmi2Component, t: fmi2Real, h: fmi2Real, _no_set_prior: fmi2Boolean
                ) -> fmi2Status
                    = $crate::api::do_step::<M>(c, t, h);
                CancelStep cancel_step: fmi2CancelStep(c: fmi2Component) -> fmi2Status
                    = $crate::api::refuse::<M>(
                        c,
                        $crate::Function::CancelStep,
                        "canRunAsynchronuously=\"false\": no step is ever in progress",
                    );
                GetStatus get_status: fmi2GetStatus(
                    c: fmi2Component, kind: fmi2StatusKind, _v: *mut fmi2Status
                ) -> fmi2Status
                    = $crate::api::get_other_status::<M>(c, $crate::Function::GetStatus, kind);
                GetRealStatus get_real_status: fmi2GetRealStatus(
                    c: fmi2Component, kind: fmi2StatusKind, v: *mut fmi2Real
                ) -> fmi2Status
                    = $crate::api::get_real_status::<M>(c, kind, v);
                GetIntegerStatus get_integer_status: fmi2GetIntegerStatus(
                    c: fmi2Component, kind: fmi2StatusKind, _v: *mut fmi2Integer
                ) -> fmi2Status
                    = $crate::api::get_other_status::<M>(
                        c, $crate::Function::GetIntegerStatus, kind,
                    );
                GetBooleanStatus get_boolean_status: fmi2GetBooleanStatus(
                    c: fmi2Component, kind: fmi2StatusKind, v: *mut fmi2Boolean
                ) -> fmi2Status
                    = $crate::api::get_boolean_status::<M>(c, kind, v);
                GetStringStatus get_string_status: fmi2GetStringStatus(
                    c: fmi2Component, kind: fmi2StatusKind, _v: *mut fmi2String
                ) -> fmi2Status
                    = $crate::api::get_other_status::<M>(
                        c, $crate::Function::GetStringStatus, kind,
                    );
            }
        }
    };
}

/// What the table of [`__fmi2_functions!`] expands to, one arm per use. Internal.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi2_emit {
    // [`Function`]: the functions that take an instance.
    (
        [function_enum]
        plain { $($pf:ident : $pn:ident ( $($pa:ident : $pt:ty),* ) $(-> $pr:ty)? = $pb:expr ;)* }
        instance {
            $($v:ident $f:ident : $n:ident ( $($a:ident : $t:ty),* ) $(-> $r:ty)? = $b:expr ;)*
        }
    ) => {
        /// Every FMI 2.0 Co-Simulation function that takes an instance.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[allow(missing_docs)]
        pub enum Function {
            $($v),*
        }

        impl Function {
            /// The FMI name, for messages.
            pub fn name(self) -> &'static str {
                match self {
                    $(Function::$v => stringify!($n)),*
                }
            }

            /// Every function, for exhaustive tests.
            pub const ALL: [Function; [$(stringify!($v)),*].len()] = [$(Function::$v),*];
        }
    };
    // [`cabi`]: every function as a generic C-ABI forward.
    (
        [cabi]
        plain { $($pf:ident : $pn:ident ( $($pa:ident : $pt:ty),* ) $(-> $pr:ty)? = $pb:expr ;)* }
        instance {
            $($v:ident $f:ident : $n:ident ( $($a:ident : $t:ty),* ) $(-> $r:ty)? = $b:expr ;)*
        }
    ) => {
        $(
            #[doc = concat!("`", stringify!($pn), "` for the FMU `M`.")]
            ///
            /// # Safety
            /// The pointer arguments as FMI 2.0 requires of the importer.
            pub unsafe extern "C" fn $pn<M: Slave>($($pa: $pt),*) $(-> $pr)? {
                unsafe { $pb }
            }
        )*
        $(
            #[doc = concat!("`", stringify!($n), "` for the FMU `M`.")]
            ///
            /// # Safety
            /// The instance must be NULL or one that `fmi2Instantiate` of `M` returned and that
            /// has not been freed; the other pointers as FMI 2.0 requires of the importer.
            pub unsafe extern "C" fn $n<M: Slave>($($a: $t),*) $(-> $r)? {
                unsafe { $b }
            }
        )*
    };
    // [`Api`]: the table of function pointers and its constructor from [`cabi`].
    (
        [api]
        plain { $($pf:ident : $pn:ident ( $($pa:ident : $pt:ty),* ) $(-> $pr:ty)? = $pb:expr ;)* }
        instance {
            $($v:ident $f:ident : $n:ident ( $($a:ident : $t:ty),* ) $(-> $r:ty)? = $b:expr ;)*
        }
    ) => {
        /// Pointers to the 34 FMI 2.0 Co-Simulation functions of one FMU, each field named
        /// after its function (`get_real`: `fmi2GetReal`).
        #[derive(Debug, Clone, Copy)]
        pub struct Api {
            $(
                #[doc = concat!("`", stringify!($pn), "`.")]
                pub $pf: unsafe extern "C" fn($($pt),*) $(-> $pr)?,
            )*
            $(
                #[doc = concat!("`", stringify!($n), "`.")]
                pub $f: unsafe extern "C" fn($($t),*) $(-> $r)?,
            )*
        }

        impl Api {
            /// The functions of the FMU `M`: the same functions that
            /// [`export_fmu!`](crate::export_fmu!) exports under the C names, without the
            /// names (so any number of FMU types can live in one binary).
            pub fn of<M: Slave>() -> Api {
                Api {
                    $($pf: cabi::$pn::<M>,)*
                    $($f: cabi::$n::<M>,)*
                }
            }
        }
    };
    // The [`Api`] of an FMU crate's exported symbols.
    (
        [exported $k:ident]
        plain { $($pf:ident : $pn:ident ( $($pa:ident : $pt:ty),* ) $(-> $pr:ty)? = $pb:expr ;)* }
        instance {
            $($v:ident $f:ident : $n:ident ( $($a:ident : $t:ty),* ) $(-> $r:ty)? = $b:expr ;)*
        }
    ) => {
        $crate::Api {
            $($pf: $k::$pn,)*
            $($f: $k::$n,)*
        }
    };
    // The `#[no_mangle]` C symbols of the FMU type `$m`.
    (
        [export $m:ty]
        plain { $($pf:ident : $pn:ident ( $($pa:ident : $pt:ty),* ) $(-> $pr:ty)? = $pb:expr ;)* }
        instance {
            $($v:ident $f:ident : $n:ident ( $($a:ident : $t:ty),* ) $(-> $r:ty)? = $b:expr ;)*
        }
    ) => {
        #[allow(non_snake_case, missing_docs, clippy::missing_safety_doc, clippy::too_many_arguments)]
        mod fmi2_exports {
            #[allow(unused_imports)]
            use super::*;
            use $crate::ffi::*;
            type M = $m;
            $(
                #[unsafe(no_mangle)]
                pub unsafe extern "C" fn $pn($($pa: $pt),*) $(-> $pr)? {
                    unsafe { $crate::cabi::$pn::<M>($($pa),*) }
                }
            )*
            $(
                #[unsafe(no_mangle)]
                pub unsafe extern "C" fn $n($($a: $t),*) $(-> $r)? {
                    unsafe { $crate::cabi::$n::<M>($($a),*) }
                }
            )*
        }
        pub use fmi2_exports::*;
    };
}

crate::__fmi2_functions!(function_enum);

/// Every FMI 2.0 Co-Simulation function as a generic C-ABI function over the model: what
/// [`export_fmu!`](crate::export_fmu!) exports under the C names and [`Api::of`] points at.
#[allow(non_snake_case, unused_unsafe, clippy::too_many_arguments)]
pub mod cabi {
    use crate::Slave;
    use crate::ffi::*;

    crate::__fmi2_functions!(cabi);
}

use crate::Slave;
use crate::ffi::*;

crate::__fmi2_functions!(api);

/// The [`Api`] of an FMU crate's exported `#[no_mangle]` functions, as an importer would find
/// them with `dlsym`: `exported_api!(aerial_arm_plant)`.
#[macro_export]
macro_rules! exported_api {
    ($k:ident) => {
        $crate::__fmi2_functions!(exported $k)
    };
}
