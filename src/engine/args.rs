//! The checked reading of C arguments: strings, arrays and output pointers. Safety rests on
//! the importer keeping the standard's promises (arrays of the stated length); what can be
//! checked (NULL, absurd lengths) is checked, and refused with the argument's name.

use super::error::FmiError;
use std::ffi::CStr;
use std::os::raw::c_char;

/// A C string as Rust text (invalid UTF-8 replaced), or None for NULL.
///
/// # Safety
/// `s` is NULL or NUL-terminated.
pub unsafe fn c_string(s: *const c_char) -> Option<String> {
    (!s.is_null()).then(|| CStr::from_ptr(s).to_string_lossy().into_owned())
}

fn check_length<T>(n: usize, argument: &'static str) -> Result<(), FmiError> {
    if n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(FmiError::InvalidExperiment(format!("{argument}: length {n} is impossible")));
    }
    Ok(())
}

/// An input array of `n` elements (NULL allowed when `n` is 0).
///
/// # Safety
/// `ptr` is NULL or points to `n` valid elements.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize, argument: &'static str) -> Result<&'a [T], FmiError> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(FmiError::NullArgument { argument });
    }
    check_length::<T>(n, argument)?;
    Ok(std::slice::from_raw_parts(ptr, n))
}

/// An output array of `n` elements (NULL allowed when `n` is 0).
///
/// # Safety
/// `ptr` is NULL or points to `n` writable elements.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, argument: &'static str) -> Result<&'a mut [T], FmiError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(FmiError::NullArgument { argument });
    }
    check_length::<T>(n, argument)?;
    Ok(std::slice::from_raw_parts_mut(ptr, n))
}

/// A single output value.
///
/// # Safety
/// `ptr` is NULL or writable.
pub unsafe fn out<'a, T>(ptr: *mut T, argument: &'static str) -> Result<&'a mut T, FmiError> {
    ptr.as_mut().ok_or(FmiError::NullArgument { argument })
}

/// The categories array of SetDebugLogging.
///
/// # Safety
/// `ptr` is NULL or points to `n` NULL-or-NUL-terminated strings.
pub unsafe fn strings(ptr: *const *const c_char, n: usize) -> Result<Vec<String>, FmiError> {
    slice(ptr, n, "categories[]")?
        .iter()
        .map(|&s| c_string(s).ok_or(FmiError::NullArgument { argument: "categories[i]" }))
        .collect()
}
