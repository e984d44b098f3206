//! fmi2Instantiate: the checks of its arguments, the model picked by the GUID, and the new
//! instance; a refusal is logged and gives NULL.

use super::ffi::{fmi2Boolean, fmi2CallbackFunctions, fmi2Component, fmi2String, fmi2Type};
use super::instance::{logger, Instance, VOCABULARY};
use crate::engine::args::c_string;
use crate::engine::guard::panic_message;
use crate::engine::logger::Logger;
use crate::engine::model::{Hosted, ANKLE_GUID, GUID};
use crate::engine::resource::resource_dir_of;
use crate::engine::text::printable;
use crate::engine::{Engine, Status};
use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::simulation::Simulation;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// Why fmi2Instantiate returned NULL.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InstantiateError {
    #[error("argument instanceName is NULL or empty")]
    MissingInstanceName,
    #[error("argument fmuGUID is NULL")]
    MissingGuid,
    #[error("fmuGUID '{}' does not match the GUID of this FMU, {expected} (modelDescription.xml and binary from different builds?)", printable(.given))]
    GuidMismatch { given: String, expected: &'static str },
    #[error("fmuType = {0} is not supported: this FMU implements Co-Simulation (fmi2CoSimulation = 1) only")]
    UnsupportedFmuType(i32),
    #[error("fmuResourceLocation '{}' cannot be a location: {reason}", printable(.location))]
    BadResourceLocation { location: String, reason: &'static str },
    #[error("internal error (a panic, caught): {0}")]
    Panic(String),
}

/// The checks of fmi2Instantiate and the new instance.
fn instantiate(
    name: Option<String>,
    fmu_type: fmi2Type,
    guid: Option<String>,
    resource_location: Option<String>,
    callbacks: &fmi2CallbackFunctions,
    logging_on: bool,
) -> Result<fmi2Component, (Logger, InstantiateError)> {
    let logger = logger(callbacks.logger, callbacks.componentEnvironment, name.as_deref().unwrap_or("?"), logging_on);
    let Some(name) = name.filter(|n| !n.is_empty()) else {
        return Err((logger, InstantiateError::MissingInstanceName));
    };
    if fmu_type != fmi2Type::fmi2CoSimulation {
        return Err((logger, InstantiateError::UnsupportedFmuType(fmu_type.0)));
    }
    let Some(guid) = guid else {
        return Err((logger, InstantiateError::MissingGuid));
    };
    if guid != GUID && guid != ANKLE_GUID {
        return Err((logger, InstantiateError::GuidMismatch { given: guid, expected: GUID }));
    }
    let location = resource_location.unwrap_or_default();
    let resource_dir = match resource_dir_of(&location, "fmi2Instantiate: fmuResourceLocation", &logger) {
        Ok(dir) => dir,
        Err(reason) => return Err((logger, InstantiateError::BadResourceLocation { location, reason })),
    };
    fn build<S: Hosted>(name: String, logger: Logger, resource_dir: Option<PathBuf>) -> fmi2Component {
        let instance = Box::new(Instance::<S>::new(Engine::new(name, logger, resource_dir, &VOCABULARY)));
        let engine = &instance.engine;
        engine.logger.event(|| format!("fmi2Instantiate: instance '{}' of {} (GUID {}) created", printable(&engine.name), S::MODEL_IDENTIFIER, S::FMI2.id));
        Box::into_raw(instance) as fmi2Component
    }
    Ok(if guid == ANKLE_GUID {
        build::<AnkleSimulation>(name, logger, resource_dir)
    } else {
        build::<Simulation>(name, logger, resource_dir)
    })
}

/// fmi2Instantiate behind `catch_unwind`; a refusal is logged and gives NULL.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` is NULL or valid for the call (its
/// logger for the life of the instance).
pub unsafe fn instantiate_guarded(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    let callbacks = *functions;
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let name = c_string(instance_name);
        match instantiate(name, fmu_type, c_string(guid), c_string(resource_location), &callbacks, logging_on != 0) {
            Ok(instance) => instance,
            Err((logger, error)) => {
                logger.log(Status::Error, &format!("fmi2Instantiate: {error}"));
                std::ptr::null_mut()
            }
        }
    }));
    outcome.unwrap_or_else(|payload| {
        let error = InstantiateError::Panic(panic_message(&*payload));
        let _ = catch_unwind(AssertUnwindSafe(|| {
            logger(callbacks.logger, callbacks.componentEnvironment, "?", false).log(Status::Error, &format!("fmi2Instantiate: {error}"))
        }));
        std::ptr::null_mut()
    })
}
