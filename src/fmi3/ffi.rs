//! The C types of the FMI 3.0 interface (`fmi3PlatformTypes.h`, `fmi3FunctionTypes.h`),
//! spelled with the C names.
//!
//! As in FMI 2's C types, nothing the importer passes in is a Rust enum: `fmi3Status`
//! only goes out. `fmi3Boolean` is C's `bool` (one byte, 0 or 1), which Rust's `bool`
//! matches in size and ABI; an importer passing another byte value in a `bool` would
//! already be undefined behaviour in C.

#![allow(non_camel_case_types, non_upper_case_globals, non_snake_case)]

use std::os::raw::{c_char, c_void};

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
pub type fmi3Float32 = f32;
pub type fmi3Float64 = f64;
pub type fmi3Int8 = i8;
pub type fmi3UInt8 = u8;
pub type fmi3Int16 = i16;
pub type fmi3UInt16 = u16;
pub type fmi3Int32 = i32;
pub type fmi3UInt32 = u32;
pub type fmi3Int64 = i64;
pub type fmi3UInt64 = u64;
pub type fmi3Boolean = bool;
pub type fmi3Char = c_char;
pub type fmi3String = *const fmi3Char;
pub type fmi3Byte = u8;
pub type fmi3Binary = *const fmi3Byte;
pub type fmi3Clock = bool;

/// Result of every FMI 3 function (FMI 3.0, 2.2.3). The values equal FMI 2's (without
/// fmi2Pending, which FMI 3 dropped).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum fmi3Status {
    fmi3OK = 0,
    fmi3Warning = 1,
    fmi3Discard = 2,
    fmi3Error = 3,
    fmi3Fatal = 4,
}

/// `fmi3IntervalQualifier` (clocks: none here).
pub type fmi3IntervalQualifier = std::os::raw::c_int;

/// The importer's logger: not variadic in FMI 3, and without the instance name.
pub type fmi3LogMessageCallback = Option<
    unsafe extern "C" fn(instanceEnvironment: fmi3InstanceEnvironment, status: std::os::raw::c_int, category: fmi3String, message: fmi3String),
>;

/// The intermediate-update callback: accepted and never called (providesIntermediateUpdate
/// is false).
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        instanceEnvironment: fmi3InstanceEnvironment,
        intermediateUpdateTime: fmi3Float64,
        intermediateVariableSetRequested: fmi3Boolean,
        intermediateVariableGetAllowed: fmi3Boolean,
        intermediateStepFinished: fmi3Boolean,
        canReturnEarly: fmi3Boolean,
        earlyReturnRequested: *mut fmi3Boolean,
        earlyReturnTime: *mut fmi3Float64,
    ),
>;
