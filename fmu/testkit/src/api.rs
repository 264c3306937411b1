//! The 34 functions of the FMI 2.0 Co-Simulation API as a table of C function pointers: filled
//! from an FMU crate's exported `#[no_mangle]` functions by [`api!`](crate::api!), or from the
//! generic entry points of `aerial_arm_fmi2::api` for any [`Slave`] by [`Api::generic`] (for
//! the partner FMUs of a closed loop: two FMU crates cannot be linked into one test binary,
//! since both export the same C symbols).

use std::ffi::c_char;

use aerial_arm_fmi2::Slave;
use aerial_arm_fmi2::ffi::*;

/// `fmi2GetDirectionalDerivative`.
pub type GetDirectionalDerivative = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2ValueReference,
    usize,
    *const fmi2Real,
    *mut fmi2Real,
) -> fmi2Status;

/// `fmi2SetRealInputDerivatives`.
pub type SetRealInputDerivatives = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Integer,
    *const fmi2Real,
) -> fmi2Status;

/// `fmi2GetRealOutputDerivatives`.
pub type GetRealOutputDerivatives = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Integer,
    *mut fmi2Real,
) -> fmi2Status;

/// `fmi2Instantiate`.
pub type Instantiate = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;

/// `fmi2SetupExperiment`.
pub type SetupExperiment = unsafe extern "C" fn(
    fmi2Component,
    fmi2Boolean,
    fmi2Real,
    fmi2Real,
    fmi2Boolean,
    fmi2Real,
) -> fmi2Status;

type Get<T> =
    unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut T) -> fmi2Status;
type Set<T> =
    unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const T) -> fmi2Status;
type Call = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
type StatusOf<T> = unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut T) -> fmi2Status;

/// Pointers to the 34 FMI 2.0 Co-Simulation functions of one FMU.
#[derive(Debug, Clone, Copy)]
#[allow(missing_docs)]
pub struct Api {
    pub get_types_platform: unsafe extern "C" fn() -> *const c_char,
    pub get_version: unsafe extern "C" fn() -> *const c_char,
    pub set_debug_logging:
        unsafe extern "C" fn(fmi2Component, fmi2Boolean, usize, *const fmi2String) -> fmi2Status,
    pub instantiate: Instantiate,
    pub free_instance: unsafe extern "C" fn(fmi2Component),
    pub setup_experiment: SetupExperiment,
    pub enter_initialization_mode: Call,
    pub exit_initialization_mode: Call,
    pub terminate: Call,
    pub reset: Call,
    pub get_real: Get<fmi2Real>,
    pub get_integer: Get<fmi2Integer>,
    pub get_boolean: Get<fmi2Boolean>,
    pub get_string: Get<fmi2String>,
    pub set_real: Set<fmi2Real>,
    pub set_integer: Set<fmi2Integer>,
    pub set_boolean: Set<fmi2Boolean>,
    pub set_string: Set<fmi2String>,
    pub get_fmu_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    pub set_fmu_state: unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status,
    pub free_fmu_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    pub serialized_fmu_state_size:
        unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut usize) -> fmi2Status,
    pub serialize_fmu_state:
        unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut fmi2Byte, usize) -> fmi2Status,
    pub deserialize_fmu_state: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2Byte,
        usize,
        *mut fmi2FMUstate,
    ) -> fmi2Status,
    pub get_directional_derivative: GetDirectionalDerivative,
    pub set_real_input_derivatives: SetRealInputDerivatives,
    pub get_real_output_derivatives: GetRealOutputDerivatives,
    pub do_step: unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status,
    pub cancel_step: Call,
    pub get_status: StatusOf<fmi2Status>,
    pub get_real_status: StatusOf<fmi2Real>,
    pub get_integer_status: StatusOf<fmi2Integer>,
    pub get_boolean_status: StatusOf<fmi2Boolean>,
    pub get_string_status: StatusOf<fmi2String>,
}

/// The [`Api`] of an FMU crate's exported functions: `testkit::api!(aerial_arm_plant)`.
#[macro_export]
macro_rules! api {
    ($k:ident) => {
        $crate::Api {
            get_types_platform: $k::fmi2GetTypesPlatform,
            get_version: $k::fmi2GetVersion,
            set_debug_logging: $k::fmi2SetDebugLogging,
            instantiate: $k::fmi2Instantiate,
            free_instance: $k::fmi2FreeInstance,
            setup_experiment: $k::fmi2SetupExperiment,
            enter_initialization_mode: $k::fmi2EnterInitializationMode,
            exit_initialization_mode: $k::fmi2ExitInitializationMode,
            terminate: $k::fmi2Terminate,
            reset: $k::fmi2Reset,
            get_real: $k::fmi2GetReal,
            get_integer: $k::fmi2GetInteger,
            get_boolean: $k::fmi2GetBoolean,
            get_string: $k::fmi2GetString,
            set_real: $k::fmi2SetReal,
            set_integer: $k::fmi2SetInteger,
            set_boolean: $k::fmi2SetBoolean,
            set_string: $k::fmi2SetString,
            get_fmu_state: $k::fmi2GetFMUstate,
            set_fmu_state: $k::fmi2SetFMUstate,
            free_fmu_state: $k::fmi2FreeFMUstate,
            serialized_fmu_state_size: $k::fmi2SerializedFMUstateSize,
            serialize_fmu_state: $k::fmi2SerializeFMUstate,
            deserialize_fmu_state: $k::fmi2DeSerializeFMUstate,
            get_directional_derivative: $k::fmi2GetDirectionalDerivative,
            set_real_input_derivatives: $k::fmi2SetRealInputDerivatives,
            get_real_output_derivatives: $k::fmi2GetRealOutputDerivatives,
            do_step: $k::fmi2DoStep,
            cancel_step: $k::fmi2CancelStep,
            get_status: $k::fmi2GetStatus,
            get_real_status: $k::fmi2GetRealStatus,
            get_integer_status: $k::fmi2GetIntegerStatus,
            get_boolean_status: $k::fmi2GetBooleanStatus,
            get_string_status: $k::fmi2GetStringStatus,
        }
    };
}

/// C-ABI forwards to the generic entry points, the same one-liners as `export_fmu!` but
/// without `#[no_mangle]` (so any number of FMU types can live in one binary).
mod generic {
    use std::ffi::c_char;

    use aerial_arm_fmi2::ffi::*;
    use aerial_arm_fmi2::{Function, Slave, api};

    pub extern "C" fn types_platform() -> *const c_char {
        api::get_types_platform()
    }
    pub extern "C" fn version() -> *const c_char {
        api::get_version()
    }
    pub unsafe extern "C" fn set_debug_logging<M: Slave>(
        c: fmi2Component,
        on: fmi2Boolean,
        n: usize,
        cats: *const fmi2String,
    ) -> fmi2Status {
        unsafe { api::set_debug_logging::<M>(c, on, n, cats) }
    }
    pub unsafe extern "C" fn instantiate<M: Slave>(
        name: fmi2String,
        ty: fmi2Type,
        guid: fmi2String,
        res: fmi2String,
        f: *const fmi2CallbackFunctions,
        visible: fmi2Boolean,
        on: fmi2Boolean,
    ) -> fmi2Component {
        unsafe { api::instantiate::<M>(name, ty, guid, res, f, visible, on) }
    }
    pub unsafe extern "C" fn free_instance<M: Slave>(c: fmi2Component) {
        unsafe { api::free_instance::<M>(c) }
    }
    pub unsafe extern "C" fn setup_experiment<M: Slave>(
        c: fmi2Component,
        td: fmi2Boolean,
        tol: fmi2Real,
        start: fmi2Real,
        sd: fmi2Boolean,
        stop: fmi2Real,
    ) -> fmi2Status {
        unsafe { api::setup_experiment::<M>(c, td, tol, start, sd, stop) }
    }
    pub unsafe extern "C" fn enter<M: Slave>(c: fmi2Component) -> fmi2Status {
        unsafe { api::enter_initialization_mode::<M>(c) }
    }
    pub unsafe extern "C" fn exit<M: Slave>(c: fmi2Component) -> fmi2Status {
        unsafe { api::exit_initialization_mode::<M>(c) }
    }
    pub unsafe extern "C" fn terminate<M: Slave>(c: fmi2Component) -> fmi2Status {
        unsafe { api::terminate::<M>(c) }
    }
    pub unsafe extern "C" fn reset<M: Slave>(c: fmi2Component) -> fmi2Status {
        unsafe { api::reset::<M>(c) }
    }
    pub unsafe extern "C" fn get_real<M: Slave>(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        v: *mut fmi2Real,
    ) -> fmi2Status {
        unsafe { api::get_real::<M>(c, vr, n, v) }
    }
    pub unsafe extern "C" fn get_integer<M: Slave>(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        v: *mut fmi2Integer,
    ) -> fmi2Status {
        unsafe { api::get_integer::<M>(c, vr, n, v) }
    }
    pub unsafe extern "C" fn get_boolean<M: Slave>(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        v: *mut fmi2Boolean,
    ) -> fmi2Status {
        unsafe { api::get_boolean::<M>(c, vr, n, v) }
    }
    pub unsafe extern "C" fn get_string<M: Slave>(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        v: *mut fmi2String,
    ) -> fmi2Status {
        unsafe { api::get_string::<M>(c, vr, n, v) }
    }
    pub unsafe extern "C" fn set_real<M: Slave>(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        v: *const fmi2Real,
    ) -> fmi2Status {
        unsafe { api::set_real::<M>(c, vr, n, v) }
    }
    pub unsafe extern "C" fn set_integer<M: Slave>(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        v: *const fmi2Integer,
    ) -> fmi2Status {
        unsafe { api::set_integer::<M>(c, vr, n, v) }
    }
    pub unsafe extern "C" fn set_boolean<M: Slave>(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        v: *const fmi2Boolean,
    ) -> fmi2Status {
        unsafe { api::set_boolean::<M>(c, vr, n, v) }
    }
    pub unsafe extern "C" fn set_string<M: Slave>(
        c: fmi2Component,
        vr: *const fmi2ValueReference,
        n: usize,
        v: *const fmi2String,
    ) -> fmi2Status {
        unsafe { api::set_string::<M>(c, vr, n, v) }
    }
    pub unsafe extern "C" fn get_fmu_state<M: Slave>(
        c: fmi2Component,
        s: *mut fmi2FMUstate,
    ) -> fmi2Status {
        unsafe { api::get_fmu_state::<M>(c, s) }
    }
    pub unsafe extern "C" fn set_fmu_state<M: Slave>(
        c: fmi2Component,
        s: fmi2FMUstate,
    ) -> fmi2Status {
        unsafe { api::set_fmu_state::<M>(c, s) }
    }
    pub unsafe extern "C" fn free_fmu_state<M: Slave>(
        c: fmi2Component,
        s: *mut fmi2FMUstate,
    ) -> fmi2Status {
        unsafe { api::free_fmu_state::<M>(c, s) }
    }
    pub unsafe extern "C" fn serialized_size<M: Slave>(
        c: fmi2Component,
        s: fmi2FMUstate,
        size: *mut usize,
    ) -> fmi2Status {
        unsafe { api::serialized_fmu_state_size::<M>(c, s, size) }
    }
    pub unsafe extern "C" fn serialize<M: Slave>(
        c: fmi2Component,
        s: fmi2FMUstate,
        b: *mut fmi2Byte,
        size: usize,
    ) -> fmi2Status {
        unsafe { api::serialize_fmu_state::<M>(c, s, b, size) }
    }
    pub unsafe extern "C" fn deserialize<M: Slave>(
        c: fmi2Component,
        b: *const fmi2Byte,
        size: usize,
        s: *mut fmi2FMUstate,
    ) -> fmi2Status {
        unsafe { api::deserialize_fmu_state::<M>(c, b, size, s) }
    }
    pub unsafe extern "C" fn get_directional_derivative<M: Slave>(
        c: fmi2Component,
        _u: *const fmi2ValueReference,
        _nu: usize,
        _k: *const fmi2ValueReference,
        _nk: usize,
        _dk: *const fmi2Real,
        _du: *mut fmi2Real,
    ) -> fmi2Status {
        unsafe {
            api::refuse::<M>(
                c,
                Function::GetDirectionalDerivative,
                "providesDirectionalDerivative=\"false\"",
            )
        }
    }
    pub unsafe extern "C" fn set_real_input_derivatives<M: Slave>(
        c: fmi2Component,
        _vr: *const fmi2ValueReference,
        _n: usize,
        _o: *const fmi2Integer,
        _v: *const fmi2Real,
    ) -> fmi2Status {
        unsafe {
            api::refuse::<M>(
                c,
                Function::SetRealInputDerivatives,
                "canInterpolateInputs=\"false\"",
            )
        }
    }
    pub unsafe extern "C" fn get_real_output_derivatives<M: Slave>(
        c: fmi2Component,
        _vr: *const fmi2ValueReference,
        _n: usize,
        _o: *const fmi2Integer,
        _v: *mut fmi2Real,
    ) -> fmi2Status {
        unsafe {
            api::refuse::<M>(
                c,
                Function::GetRealOutputDerivatives,
                "maxOutputDerivativeOrder=\"0\"",
            )
        }
    }
    pub unsafe extern "C" fn do_step<M: Slave>(
        c: fmi2Component,
        t: fmi2Real,
        h: fmi2Real,
        _np: fmi2Boolean,
    ) -> fmi2Status {
        unsafe { api::do_step::<M>(c, t, h) }
    }
    pub unsafe extern "C" fn cancel_step<M: Slave>(c: fmi2Component) -> fmi2Status {
        unsafe { api::refuse::<M>(c, Function::CancelStep, "canRunAsynchronuously=\"false\"") }
    }
    pub unsafe extern "C" fn get_status<M: Slave>(
        c: fmi2Component,
        k: fmi2StatusKind,
        _v: *mut fmi2Status,
    ) -> fmi2Status {
        unsafe { api::get_other_status::<M>(c, Function::GetStatus, k) }
    }
    pub unsafe extern "C" fn get_real_status<M: Slave>(
        c: fmi2Component,
        k: fmi2StatusKind,
        v: *mut fmi2Real,
    ) -> fmi2Status {
        unsafe { api::get_real_status::<M>(c, k, v) }
    }
    pub unsafe extern "C" fn get_integer_status<M: Slave>(
        c: fmi2Component,
        k: fmi2StatusKind,
        _v: *mut fmi2Integer,
    ) -> fmi2Status {
        unsafe { api::get_other_status::<M>(c, Function::GetIntegerStatus, k) }
    }
    pub unsafe extern "C" fn get_boolean_status<M: Slave>(
        c: fmi2Component,
        k: fmi2StatusKind,
        v: *mut fmi2Boolean,
    ) -> fmi2Status {
        unsafe { api::get_boolean_status::<M>(c, k, v) }
    }
    pub unsafe extern "C" fn get_string_status<M: Slave>(
        c: fmi2Component,
        k: fmi2StatusKind,
        _v: *mut fmi2String,
    ) -> fmi2Status {
        unsafe { api::get_other_status::<M>(c, Function::GetStringStatus, k) }
    }
}

impl Api {
    /// The API of any [`Slave`] through the generic entry points (what `export_fmu!` exports,
    /// minus the C symbol names).
    pub fn generic<M: Slave>() -> Api {
        use generic as g;
        Api {
            get_types_platform: g::types_platform,
            get_version: g::version,
            set_debug_logging: g::set_debug_logging::<M>,
            instantiate: g::instantiate::<M>,
            free_instance: g::free_instance::<M>,
            setup_experiment: g::setup_experiment::<M>,
            enter_initialization_mode: g::enter::<M>,
            exit_initialization_mode: g::exit::<M>,
            terminate: g::terminate::<M>,
            reset: g::reset::<M>,
            get_real: g::get_real::<M>,
            get_integer: g::get_integer::<M>,
            get_boolean: g::get_boolean::<M>,
            get_string: g::get_string::<M>,
            set_real: g::set_real::<M>,
            set_integer: g::set_integer::<M>,
            set_boolean: g::set_boolean::<M>,
            set_string: g::set_string::<M>,
            get_fmu_state: g::get_fmu_state::<M>,
            set_fmu_state: g::set_fmu_state::<M>,
            free_fmu_state: g::free_fmu_state::<M>,
            serialized_fmu_state_size: g::serialized_size::<M>,
            serialize_fmu_state: g::serialize::<M>,
            deserialize_fmu_state: g::deserialize::<M>,
            get_directional_derivative: g::get_directional_derivative::<M>,
            set_real_input_derivatives: g::set_real_input_derivatives::<M>,
            get_real_output_derivatives: g::get_real_output_derivatives::<M>,
            do_step: g::do_step::<M>,
            cancel_step: g::cancel_step::<M>,
            get_status: g::get_status::<M>,
            get_real_status: g::get_real_status::<M>,
            get_integer_status: g::get_integer_status::<M>,
            get_boolean_status: g::get_boolean_status::<M>,
            get_string_status: g::get_string_status::<M>,
        }
    }
}
