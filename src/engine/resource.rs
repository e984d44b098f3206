//! Resource locations as importers write them, read without touching the file system (the
//! model reads no resources: a location is only refused where it cannot be one).

use super::error::Status;
use super::logger::Logger;
use super::text::printable;
use std::path::PathBuf;

/// What a resource location (FMI 2 `fmuResourceLocation`, FMI 3 `resourcePath`) names. The model reads no resources, so a location is only
/// refused where it cannot be one; where it names no local directory, it is noted.
#[derive(Clone, Debug, PartialEq)]
pub enum ResourceLocation {
    /// NULL or "": the importer gives none (fine, nothing is read).
    NotGiven,
    /// A local directory.
    Directory(PathBuf),
    /// A location this FMU could not read from (another scheme, another host).
    NotLocal,
}

/// The resource directory an instantiation names: `argument` is how the importer's user
/// knows the argument (e.g. "fmi2Instantiate: fmuResourceLocation"); a location that names
/// no local directory is accepted with a warning (nothing is read).
pub fn resource_dir_of(location: &str, argument: &str, logger: &Logger) -> Result<Option<PathBuf>, &'static str> {
    Ok(match parse_resource_location(location)? {
        ResourceLocation::Directory(dir) => Some(dir),
        ResourceLocation::NotGiven => None,
        ResourceLocation::NotLocal => {
            logger.log(
                Status::Warning,
                &format!("{argument} '{}' names no local directory; this FMU reads no resources, so it is accepted", printable(location)),
            );
            None
        }
    })
}

/// Reads a resource location as importers write it: a file URI in any of its forms
/// (`file:///abs`, `file:/abs`, `file://localhost/abs`, the scheme and host in any case,
/// percent-escapes decoded), a plain absolute path (older importers pass one), or NULL / ""
/// when the importer gives none. Refused only what cannot be a location: a relative path
/// (relative to nothing the standard defines), a broken percent-escape.
pub fn parse_resource_location(location: &str) -> Result<ResourceLocation, &'static str> {
    if location.is_empty() {
        return Ok(ResourceLocation::NotGiven);
    }
    let Some((scheme, rest)) = uri_scheme(location) else {
        // A plain path, taken literally (no percent-decoding: '%' may be in a file name).
        return if std::path::Path::new(location).is_absolute() {
            Ok(ResourceLocation::Directory(PathBuf::from(location)))
        } else {
            Err("it is neither a URI (such as file:///abs/path) nor an absolute path, and a relative path has no defined base")
        };
    };
    if !scheme.eq_ignore_ascii_case("file") {
        return Ok(ResourceLocation::NotLocal);
    }
    let path = match rest.strip_prefix("//") {
        Some(authority_and_path) => {
            let (host, path) = authority_and_path.split_at(authority_and_path.find('/').unwrap_or(authority_and_path.len()));
            if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                return Ok(ResourceLocation::NotLocal);
            }
            if path.is_empty() { "/" } else { path }
        }
        None if rest.starts_with('/') => rest,
        None => return Err("a file URI names an absolute path, but after file: comes a relative one"),
    };
    let mut bytes = Vec::with_capacity(path.len());
    let mut remaining = path.as_bytes();
    while let Some((&b, tail)) = remaining.split_first() {
        if b == b'%' {
            let hex = tail.get(..2).and_then(|h| std::str::from_utf8(h).ok()).ok_or("a percent-escape (%XX) is cut short")?;
            bytes.push(u8::from_str_radix(hex, 16).map_err(|_| "a percent-escape (%XX) is not two hexadecimal digits")?);
            remaining = &tail[2..];
        } else {
            bytes.push(b);
            remaining = tail;
        }
    }
    Ok(ResourceLocation::Directory(local_path(bytes)))
}

/// The scheme of a URI and what follows its colon, or None for a plain path. A single
/// letter before the colon is a Windows drive (C:\...), not a scheme.
fn uri_scheme(location: &str) -> Option<(&str, &str)> {
    let (scheme, rest) = location.split_once(':')?;
    let mut chars = scheme.chars();
    let starts_with_letter = chars.next().is_some_and(|c| c.is_ascii_alphabetic());
    let valid = starts_with_letter && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
    (valid && scheme.len() > 1).then_some((scheme, rest))
}

/// A decoded file-URI path as a path of this platform: bytes as they are on Unix; on
/// Windows /C:/dir is C:/dir.
fn local_path(bytes: Vec<u8>) -> PathBuf {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        PathBuf::from(std::ffi::OsString::from_vec(bytes))
    }
    #[cfg(not(unix))]
    {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let is_drive = |t: &str| t.len() >= 3 && t.as_bytes()[0] == b'/' && t.as_bytes()[1].is_ascii_alphabetic() && t.as_bytes()[2] == b':';
        PathBuf::from(if is_drive(&text) { text[1..].to_string() } else { text })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ResourceLocation::*;

    fn dir(path: &str) -> Result<ResourceLocation, &'static str> {
        Ok(Directory(PathBuf::from(path)))
    }

    #[test]
    fn file_uris_in_every_form_name_the_same_directory() {
        for uri in ["file:///tmp/r", "file:/tmp/r", "file://localhost/tmp/r", "FILE://LocalHost/tmp/r", "file:///tmp/%72", "/tmp/r"] {
            assert_eq!(parse_resource_location(uri), dir("/tmp/r"), "{uri}");
        }
        assert_eq!(parse_resource_location("file://"), dir("/"));
        assert_eq!(parse_resource_location("/tmp/100%"), dir("/tmp/100%"), "a plain path is taken literally");
        assert_eq!(parse_resource_location("file:///a%20b/%C3%A9"), dir("/a b/\u{e9}"));
    }

    #[test]
    fn nothing_given_and_other_places() {
        assert_eq!(parse_resource_location(""), Ok(NotGiven));
        assert_eq!(parse_resource_location("http://example.org/r"), Ok(NotLocal));
        assert_eq!(parse_resource_location("file://server/share/r"), Ok(NotLocal));
    }

    #[test]
    fn what_cannot_be_a_location_is_refused_with_the_reason() {
        assert!(parse_resource_location("relative/dir").unwrap_err().contains("relative path has no defined base"));
        assert!(parse_resource_location("file:relative").unwrap_err().contains("after file: comes a relative one"));
        assert!(parse_resource_location("file:///a%2").unwrap_err().contains("cut short"));
        assert!(parse_resource_location("file:///a%zz").unwrap_err().contains("not two hexadecimal digits"));
    }

    #[test]
    fn a_drive_letter_is_no_scheme() {
        assert_eq!(uri_scheme("C:\\dir"), None);
        assert_eq!(uri_scheme("file:/x"), Some(("file", "/x")));
        assert_eq!(uri_scheme("/plain"), None);
    }
}
