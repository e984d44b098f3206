//! Messages to the importer, with the categories of the standards (FMI 2.0.4, 2.2.4; FMI
//! 3.0 keeps their names), declared in every modelDescription `<LogCategories>`.
//!
//! Messages whose status is Discard or worse are always logged: they explain a status the
//! importer receives. Others (events, warnings) only where the instantiation's `loggingOn`
//! or SetDebugLogging enabled their category.
//!
//! How a message reaches the importer is the standard's: each gives a [`Send`] function
//! (FMI 2's printf-like callback with `%` escaped, FMI 3's plain one with `#` escaped) and
//! the importer's callback, kept here untyped.

use super::error::{FmiError, Status};
use std::ffi::{CStr, CString};
use std::os::raw::c_void;

pub use reflex_sim::model_description::LOG_CATEGORIES;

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

    /// The categories a name given to SetDebugLogging stands for.
    fn parse(name: &str) -> Option<Vec<Category>> {
        if name == "logAll" {
            return Some(ALL_CATEGORIES.to_vec());
        }
        ALL_CATEGORIES.iter().copied().find(|c| c.name().to_bytes() == name.as_bytes()).map(|c| vec![c])
    }
}

/// One standard's way of handing a message to the importer's `callback` (never NULL here).
///
/// # Safety
/// `callback` is the importer's callback of that standard, type-erased by [`Logger::new`].
pub type Send = unsafe fn(callback: *const (), environment: *mut c_void, instance_name: &CStr, status: Status, category: &CStr, message: &str);

/// The importer's logger and which categories it asked for.
pub struct Logger {
    /// The importer's callback, type-erased; NULL where it gave none.
    callback: *const (),
    send: Send,
    environment: *mut c_void,
    instance_name: CString,
    enabled: u8,
}

impl Logger {
    /// A logger that hands messages to `callback` (an importer's function pointer cast to
    /// `*const ()`, or NULL) through `send`.
    pub fn new(callback: *const (), send: Send, environment: *mut c_void, instance_name: CString, logging_on: bool) -> Logger {
        let mut logger = Logger { callback, send, environment, instance_name, enabled: 0 };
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

    /// SetDebugLogging: no categories means all of them. An unknown category refuses the
    /// whole call, leaving the settings as they were.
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
    // Inlined: the check is the whole call on the hot path (a set call every step).
    #[inline]
    pub fn event(&self, message: impl FnOnce() -> String) {
        if self.is_enabled(Category::Events) {
            self.send(Status::Ok, Category::Events, &message());
        }
    }

    #[cold]
    #[inline(never)]
    fn send(&self, status: Status, category: Category, message: &str) {
        if self.callback.is_null() {
            return;
        }
        // SAFETY: the importer promised a valid logger for the lifetime of the instance, and
        // `send` is the one its standard gave with it.
        unsafe { (self.send)(self.callback, self.environment, &self.instance_name, status, category.name(), message) }
    }
}
