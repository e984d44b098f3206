//! Messages to the importer through its `fmi2CallbackLogger`.
//!
//! The logger is `printf`-like, the message being the format string. We format here and
//! pass the text as the format with every `%` doubled and no variadic arguments, so that
//! importers that run it through `vsnprintf` (C masters) and those that print it as it is
//! after their own formatting (fmpy) show the same text.
//!
//! Categories are those of the standard (FMI 2.0.4, section 2.2.4), declared in
//! modelDescription.xml `<LogCategories>`. Messages whose status is fmi2Discard or worse
//! are always logged: they explain a status the importer receives. Others (events,
//! warnings) only where fmi2Instantiate's `loggingOn` or fmi2SetDebugLogging enabled
//! their category.

use super::error::{FmiError, Status};
use super::ffi::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2String};
pub use super::text::printable;
use std::ffi::{CStr, CString};

/// A log category of the standard.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    Events,
    StatusWarning,
    StatusDiscard,
    StatusError,
    StatusFatal,
    StatusPending,
}

pub use reflex_sim::model_description::LOG_CATEGORIES;

const ALL_CATEGORIES: [Category; 6] = [
    Category::Events,
    Category::StatusWarning,
    Category::StatusDiscard,
    Category::StatusError,
    Category::StatusFatal,
    Category::StatusPending,
];

impl Category {
    pub fn name(self) -> &'static CStr {
        match self {
            Category::Events => c"logEvents",
            Category::StatusWarning => c"logStatusWarning",
            Category::StatusDiscard => c"logStatusDiscard",
            Category::StatusError => c"logStatusError",
            Category::StatusFatal => c"logStatusFatal",
            Category::StatusPending => c"logStatusPending",
        }
    }

    fn bit(self) -> u8 {
        1 << self as u8
    }

    fn of_status(status: Status) -> Category {
        match status {
            Status::Ok => Category::Events,
            Status::Warning => Category::StatusWarning,
            Status::Discard => Category::StatusDiscard,
            Status::Error => Category::StatusError,
            Status::Fatal => Category::StatusFatal,
        }
    }

    /// The categories a name given to fmi2SetDebugLogging stands for.
    fn parse(name: &str) -> Option<Vec<Category>> {
        if name == "logAll" {
            return Some(ALL_CATEGORIES.to_vec());
        }
        ALL_CATEGORIES.iter().copied().find(|c| c.name().to_bytes() == name.as_bytes()).map(|c| vec![c])
    }
}

/// FMI 3's `fmi3LogMessageCallback` (no instance name, not variadic, status an `int`-sized
/// enum). Declared here, not in `fmi3::ffi`, so that the one logger serves both interfaces
/// without this module depending on the FMI 3 glue built on it.
pub type Fmi3LogMessage = Option<
    unsafe extern "C" fn(
        instance_environment: *mut std::os::raw::c_void,
        status: std::os::raw::c_int,
        category: fmi2String,
        message: fmi2String,
    ),
>;

/// Where messages go: FMI 2's printf-like callback, or FMI 3's plain one with the glue's
/// rewording of the shared engine's texts (`fmi2SetReal` is `fmi3SetFloat64` there).
#[derive(Clone, Copy)]
enum Sink {
    Fmi2(fmi2CallbackLogger),
    Fmi3(Fmi3LogMessage, fn(&str) -> String),
}

/// The importer's logger and which categories it asked for.
pub struct Logger {
    sink: Sink,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    enabled: u8,
}

/// Makes `text` safe as a printf format: `%` doubled, NUL (which would cut the message)
/// shown as `\0`.
pub fn escape_for_printf(text: &str) -> CString {
    let escaped = text.replace('%', "%%").replace('\0', "\\0");
    CString::new(escaped).expect("NUL bytes were replaced")
}

impl Logger {
    pub fn new(
        callback: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Logger {
        let mut logger = Logger {
            sink: Sink::Fmi2(callback),
            environment,
            instance_name: escape_for_printf(instance_name),
            enabled: 0,
        };
        logger.set_all(logging_on);
        logger
    }

    /// A logger for FMI 3's callback. FMI 3 messages are not formats: only `#`, the
    /// standard's escape for value references (`#12#`), is doubled; `reword` turns the
    /// shared engine's FMI 2 function names into the FMI 3 ones.
    pub fn new_fmi3(
        callback: Fmi3LogMessage,
        environment: *mut std::os::raw::c_void,
        instance_name: &str,
        logging_on: bool,
        reword: fn(&str) -> String,
    ) -> Logger {
        let mut logger = Logger {
            sink: Sink::Fmi3(callback, reword),
            environment,
            instance_name: escape_for_printf(instance_name),
            enabled: 0,
        };
        logger.set_all(logging_on);
        logger
    }

    fn set_all(&mut self, on: bool) {
        self.enabled = if on { ALL_CATEGORIES.iter().fold(0, |bits, c| bits | c.bit()) } else { 0 };
    }

    #[inline]
    pub fn is_enabled(&self, category: Category) -> bool {
        self.enabled & category.bit() != 0
    }

    /// fmi2SetDebugLogging: no categories means all of them. An unknown category refuses
    /// the whole call, leaving the settings as they were.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), FmiError> {
        if categories.is_empty() {
            self.set_all(on);
            return Ok(());
        }
        let mut chosen = Vec::new();
        for name in categories {
            let parsed = Category::parse(name).ok_or_else(|| FmiError::UnknownLogCategory {
                category: name.clone(),
                known: "logEvents, logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, logStatusPending, logAll",
            })?;
            chosen.extend(parsed);
        }
        for category in chosen {
            if on {
                self.enabled |= category.bit();
            } else {
                self.enabled &= !category.bit();
            }
        }
        Ok(())
    }

    /// Logs `message` with the category of `status`, if that category is to be logged.
    pub fn log(&self, status: Status, message: &str) {
        let category = Category::of_status(status);
        if status >= Status::Discard || self.is_enabled(category) {
            self.send(status, category, message);
        }
    }

    /// Logs `message` with the category of `status` whatever the logging settings: for the
    /// one explanation of a value the importer could not otherwise understand (a NaN).
    pub fn log_always(&self, status: Status, message: &str) {
        self.send(status, Category::of_status(status), message);
    }

    /// Logs an event (category logEvents) if debug logging asked for it. The message is
    /// only formatted when it will be sent.
    // Inlined: the check is the whole call on the hot path (fmi2SetReal every step).
    #[inline]
    pub fn event(&self, message: impl FnOnce() -> String) {
        if self.is_enabled(Category::Events) {
            self.send(Status::Ok, Category::Events, &message());
        }
    }

    #[cold]
    #[inline(never)]
    fn send(&self, status: Status, category: Category, message: &str) {
        let callback = match self.sink {
            Sink::Fmi2(Some(callback)) => callback,
            Sink::Fmi2(None) | Sink::Fmi3(None, _) => return,
            Sink::Fmi3(Some(callback), reword) => {
                let text = reword(message).replace('#', "##").replace('\0', "\\0");
                let text = CString::new(text).expect("NUL bytes were replaced");
                // SAFETY: as below; FMI 3's callback takes exactly these four arguments.
                unsafe { callback(self.environment, status as std::os::raw::c_int, category.name().as_ptr(), text.as_ptr()) };
                return;
            }
        };
        let text = escape_for_printf(message);
        let name: fmi2String = self.instance_name.as_ptr();
        // SAFETY: the importer promised a valid logger for the lifetime of the instance;
        // all strings are NUL-terminated and outlive the call; no variadic arguments are
        // passed, matching the format string whose `%` are all escaped.
        unsafe { callback(self.environment, name, status.to_c(), category.name().as_ptr(), text.as_ptr()) };
    }
}
