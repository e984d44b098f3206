//! fmi3InstantiateCoSimulation: the checks of its arguments, the model picked by the
//! instantiation token, and the new instance; a refusal is logged and gives NULL (so do
//! fmi3InstantiateModelExchange and fmi3InstantiateScheduledExecution, with the reason).
//! And the logger through FMI 3's callback.

use super::ffi::{fmi3Instance, fmi3InstanceEnvironment, fmi3LogMessageCallback, fmi3String};
use super::instance::{Instance, VOCABULARY};
use crate::engine::args::c_string;
use crate::engine::guard::panic_message;
use crate::engine::logger::Logger;
use crate::engine::model::{Hosted, ANKLE_TOKEN, TOKEN};
use crate::engine::resource::resource_dir_of;
use crate::engine::text::printable;
use crate::engine::{Engine, Status};
use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::simulation::Simulation;
use std::ffi::{CStr, CString};
use std::os::raw::{c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// Why fmi3InstantiateCoSimulation returned NULL.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InstantiateError {
    #[error("argument instanceName is NULL or empty")]
    MissingInstanceName,
    #[error("argument instantiationToken is NULL")]
    MissingToken,
    #[error("instantiationToken '{}' does not match the token of either model this library hosts (ReflexStance {}, ReflexAnkle {}): modelDescription.xml and binary from different builds?", printable(.given), TOKEN, ANKLE_TOKEN)]
    TokenMismatch { given: String },
    #[error("eventModeUsed = true, but this FMU declares hasEventMode = false (it has no events to handle: the fall ends the run through terminateSimulation)")]
    EventModeNotProvided,
    #[error("{n} required intermediate variables given, but providesIntermediateUpdate is false and no variable has intermediateUpdate = true")]
    IntermediateVariables { n: usize },
    #[error("resourcePath '{}' cannot be a location: {reason}", printable(.location))]
    BadResourceLocation { location: String, reason: &'static str },
    #[error("{what} is not provided: this FMU implements Co-Simulation only")]
    NotCoSimulation { what: &'static str },
    #[error("internal error (a panic, caught): {0}")]
    Panic(String),
}

/// The arguments of fmi3InstantiateCoSimulation that this FMU reads.
struct Arguments {
    name: Option<String>,
    token: Option<String>,
    resource_path: Option<String>,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    n_required_intermediate: usize,
    environment: *mut std::os::raw::c_void,
    log_message: fmi3LogMessageCallback,
}

/// The checks of fmi3InstantiateCoSimulation and the new instance.
fn instantiate(args: Arguments) -> Result<fmi3Instance, (Logger, InstantiateError)> {
    let logger = logger(args.log_message, args.environment, args.logging_on);
    let Some(name) = args.name.filter(|n| !n.trim().is_empty()) else {
        return Err((logger, InstantiateError::MissingInstanceName));
    };
    let Some(token) = args.token else {
        return Err((logger, InstantiateError::MissingToken));
    };
    if token != TOKEN && token != ANKLE_TOKEN {
        return Err((logger, InstantiateError::TokenMismatch { given: token }));
    }
    if args.event_mode_used {
        return Err((logger, InstantiateError::EventModeNotProvided));
    }
    if args.n_required_intermediate > 0 {
        return Err((logger, InstantiateError::IntermediateVariables { n: args.n_required_intermediate }));
    }
    let location = args.resource_path.unwrap_or_default();
    let resource_dir = match resource_dir_of(&location, "fmi3InstantiateCoSimulation: resourcePath", &logger) {
        Ok(dir) => dir,
        Err(reason) => return Err((logger, InstantiateError::BadResourceLocation { location, reason })),
    };
    fn build<S: Hosted>(name: String, logger: Logger, resource_dir: Option<PathBuf>, early_return_allowed: bool) -> fmi3Instance {
        let engine = Engine::<S>::new(name, logger, resource_dir, &VOCABULARY);
        engine.logger.event(|| format!("fmi3InstantiateCoSimulation: instance '{}' of {} (token {}) created", printable(&engine.name), S::MODEL_IDENTIFIER, S::FMI3.id));
        Box::into_raw(Box::new(Instance::<S>::new(engine, early_return_allowed))) as fmi3Instance
    }
    Ok(if token == ANKLE_TOKEN {
        build::<AnkleSimulation>(name, logger, resource_dir, args.early_return_allowed)
    } else {
        build::<Simulation>(name, logger, resource_dir, args.early_return_allowed)
    })
}

/// fmi3InstantiateCoSimulation behind `catch_unwind`; a refusal is logged and gives NULL.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `log_message` is valid for the instance's life.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_guarded(
    name: fmi3String,
    token: fmi3String,
    resource_path: fmi3String,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    n_required_intermediate: usize,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let args = Arguments {
            name: c_string(name),
            token: c_string(token),
            resource_path: c_string(resource_path),
            logging_on,
            event_mode_used,
            early_return_allowed,
            n_required_intermediate,
            environment,
            log_message,
        };
        match instantiate(args) {
            Ok(instance) => instance,
            Err((logger, error)) => {
                logger.log(Status::Error, &format!("fmi3InstantiateCoSimulation: {error}"));
                std::ptr::null_mut()
            }
        }
    }));
    outcome.unwrap_or_else(|payload| {
        refuse_instantiation(environment, log_message, "fmi3InstantiateCoSimulation", InstantiateError::Panic(panic_message(&*payload)));
        std::ptr::null_mut()
    })
}

/// Logs why an instantiation gave NULL, through the importer's logger if it gave one.
pub fn refuse_instantiation(environment: fmi3InstanceEnvironment, log_message: fmi3LogMessageCallback, function: &str, error: InstantiateError) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        logger(log_message, environment, false).log(Status::Error, &format!("{function}: {error}"))
    }));
}


/// A logger through FMI 3's `fmi3LogMessageCallback`. FMI 3 messages are not formats: only
/// `#`, the standard's escape for value references (`#12#`), is doubled.
pub fn logger(callback: fmi3LogMessageCallback, environment: *mut c_void, logging_on: bool) -> Logger {
    let callback = callback.map_or(std::ptr::null(), |f| f as *const ());
    // FMI 3's callback takes no instance name.
    Logger::new(callback, send, environment, CString::default(), logging_on)
}

type Callback = unsafe extern "C" fn(*mut c_void, c_int, *const std::os::raw::c_char, *const std::os::raw::c_char);

unsafe fn send(callback: *const (), environment: *mut c_void, _instance_name: &CStr, status: Status, category: &CStr, message: &str) {
    // SAFETY: `callback` is the importer's fmi3LogMessageCallback, cast by `logger`.
    let callback = std::mem::transmute::<*const (), Callback>(callback);
    let text = CString::new(message.replace('#', "##").replace('\0', "\\0")).expect("NUL bytes were replaced");
    // SAFETY: the strings are NUL-terminated and outlive the call; FMI 3's callback takes
    // exactly these four arguments.
    callback(environment, status as c_int, category.as_ptr(), text.as_ptr());
}
