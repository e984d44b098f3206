//! A minimal FMI 2.0 Co-Simulation importer: opens a packed `.fmu`, loads its binary for
//! this platform (`binaries/linux64/*.so`, `darwin64/*.dylib`, `win64/*.dll`: [`super::platform`])
//! with libloading (dlopen or LoadLibrary) and drives it through the standard C API, the way
//! any importer would. It reads value references from the FMU's own modelDescription.xml, not from this
//! crate's variable table, so it exercises exactly what users get.

use std::collections::HashMap;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::io::Read;
use std::path::{Path, PathBuf};

type Component = *mut c_void;
type Status = c_int;
const STATUS_NAMES: [&str; 6] = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"];

/// Why an FMU could not be opened or a call failed.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{}: {source}", path.display())]
    Open { path: PathBuf, source: std::io::Error },
    #[error("{}: {source}", path.display())]
    Archive { path: PathBuf, source: zip::result::ZipError },
    #[error("unpacking {}: {source}", path.display())]
    Unpack { path: PathBuf, source: zip::result::ZipError },
    #[error("modelDescription.xml: {0}")]
    ModelDescription(std::io::Error),
    /// A required attribute of modelDescription.xml is missing.
    #[error("{0}")]
    MissingAttribute(&'static str),
    #[error("{0}")]
    Platform(String),
    #[error("{} has no binary for this platform ({binary})", fmu.display())]
    NoBinary { fmu: PathBuf, binary: String },
    #[error("loading {}: {source}", path.display())]
    Load { path: PathBuf, source: libloading::Error },
    #[error("symbol {name} not found in the FMU binary: {source}")]
    Symbol { name: &'static str, source: libloading::Error },
    #[error(transparent)]
    Nul(#[from] std::ffi::NulError),
    #[error("fmi2Instantiate returned NULL")]
    InstantiateReturnedNull,
    #[error("the FMU has no variable `{0}`")]
    NoVariable(String),
    /// An FMI call returned Error or Fatal (or a status the standard does not define).
    #[error("{function} returned fmi2{}", STATUS_NAMES.get(*status as usize).copied().unwrap_or("?"))]
    Status { function: String, status: Status },
}

/// The command line's FMU steps (packing, experiments) report text.
impl From<ImportError> for String {
    fn from(error: ImportError) -> String {
        error.to_string()
    }
}

/// The C logger type (variadic in C). The FMU formats its messages itself and passes no
/// variadic arguments, so the non-variadic [`print_log`] behind this pointer type is sound
/// on the SysV x86_64 and AArch64 ABIs for the calls it receives.
type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char);

#[repr(C)]
struct CallbackFunctions {
    logger: Logger,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

unsafe extern "C" fn print_log(
    _env: *mut c_void,
    instance: *const c_char,
    status: Status,
    category: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| if p.is_null() { String::new() } else { CStr::from_ptr(p).to_string_lossy().into_owned() };
    let status = STATUS_NAMES.get(status as usize).copied().unwrap_or("?");
    eprintln!("[{}] {} {}: {}", text(instance), status, text(category), text(message).replace("%%", "%"));
}

struct Api {
    instantiate: unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, c_int, c_int) -> Component,
    free_instance: unsafe extern "C" fn(Component),
    setup_experiment: unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> Status,
    enter_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    exit_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    terminate: unsafe extern "C" fn(Component) -> Status,
    set_real: unsafe extern "C" fn(Component, *const u32, usize, *const f64) -> Status,
    get_real: unsafe extern "C" fn(Component, *const u32, usize, *mut f64) -> Status,
    do_step: unsafe extern "C" fn(Component, f64, f64, c_int) -> Status,
    get_real_status: unsafe extern "C" fn(Component, c_int, *mut f64) -> Status,
}

/// fmi2StatusKind fmi2LastSuccessfulTime.
const LAST_SUCCESSFUL_TIME: c_int = 2;

/// A loaded FMU: its unpacked directory, library, variables and one instance.
pub struct LoadedFmu {
    api: Api,
    component: Component,
    callbacks: Box<CallbackFunctions>,
    value_references: HashMap<String, u32>,
    /// fmi2ExitInitializationMode succeeded: fmi2Terminate is legal (before it, the FMU
    /// logged an illegal-call error on every drop after a failed set-up).
    initialized: bool,
    /// Unloaded after the instance is freed (drop runs first), before the directory is
    /// removed (fields drop in order; Windows cannot delete a loaded DLL).
    library: Option<libloading::Library>,
    _dir: TempDir,
}

struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The value of the first attribute `name="..."` in `tag` (enough for modelDescription.xml
/// as tools write it: no entities in the attributes read here).
pub(crate) fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let end = start + tag[start..].find('"')?;
    Some(&tag[start..end])
}

/// Value references by name, from the `<ScalarVariable ...>` tags of a model description.
fn value_references(xml: &str) -> HashMap<String, u32> {
    xml.split("<ScalarVariable")
        .skip(1)
        .filter_map(|chunk| {
            let tag = &chunk[..chunk.find('>')?];
            Some((attribute(tag, "name")?.to_string(), attribute(tag, "valueReference")?.parse().ok()?))
        })
        .collect()
}

fn symbol<T: Copy>(library: &libloading::Library, name: &'static str) -> Result<T, ImportError> {
    // SAFETY: the caller names the C function type of the symbol (the FMI 2.0 signature);
    // the copied pointer is used only while `library` stays loaded (LoadedFmu owns both).
    unsafe { library.get::<T>(name.as_bytes()) }.map(|s| *s).map_err(|source| ImportError::Symbol { name, source })
}

/// Loads a shared library, resolving all its symbols now and keeping them out of the global
/// namespace on Unix (instances of different FMUs must not bind to each other's functions).
fn load_library(path: &Path) -> Result<libloading::Library, ImportError> {
    #[cfg(unix)]
    // SAFETY: loading runs the library's initialisers; it is the FMU binary we just unpacked.
    let library = unsafe {
        use libloading::os::unix::{Library, RTLD_LOCAL, RTLD_NOW};
        Library::open(Some(path), RTLD_NOW | RTLD_LOCAL).map(libloading::Library::from)
    };
    #[cfg(not(unix))]
    // SAFETY: as above.
    let library = unsafe { libloading::Library::new(path) };
    library.map_err(|source| ImportError::Load { path: path.to_path_buf(), source })
}

fn check(status: Status, what: &str) -> Result<Status, ImportError> {
    if status <= 1 {
        Ok(status)
    } else {
        Err(ImportError::Status { function: what.to_string(), status })
    }
}

impl LoadedFmu {
    /// Unpacks `fmu`, loads `binaries/<platform>/<modelIdentifier>.<so|dylib|dll>` for this
    /// platform and instantiates it for co-simulation.
    pub fn open(fmu: &Path, instance_name: &str) -> Result<Self, ImportError> {
        let file = std::fs::File::open(fmu).map_err(|source| ImportError::Open { path: fmu.to_path_buf(), source })?;
        let mut archive = zip::ZipArchive::new(file).map_err(|source| ImportError::Archive { path: fmu.to_path_buf(), source })?;
        let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
        let dir = TempDir(std::env::temp_dir().join(format!("reflexstance-{}-{stamp}", std::process::id())));
        archive.extract(&dir.0).map_err(|source| ImportError::Unpack { path: fmu.to_path_buf(), source })?;
        let mut xml = String::new();
        std::fs::File::open(dir.0.join("modelDescription.xml"))
            .and_then(|mut f| f.read_to_string(&mut xml))
            .map_err(ImportError::ModelDescription)?;
        let guid = attribute(&xml, "guid").ok_or(ImportError::MissingAttribute("modelDescription.xml has no guid"))?.to_string();
        let identifier = attribute(&xml, "modelIdentifier").ok_or(ImportError::MissingAttribute("no CoSimulation modelIdentifier"))?.to_string();
        let platform = super::platform::host_platform().map_err(ImportError::Platform)?;
        let binary = platform.binary_path(&identifier);
        let library_path = dir.0.join(&binary);
        if !library_path.is_file() {
            return Err(ImportError::NoBinary { fmu: fmu.to_path_buf(), binary });
        }
        let library = load_library(&library_path)?;
        let api = Api {
            instantiate: symbol(&library, "fmi2Instantiate")?,
            free_instance: symbol(&library, "fmi2FreeInstance")?,
            setup_experiment: symbol(&library, "fmi2SetupExperiment")?,
            enter_initialization_mode: symbol(&library, "fmi2EnterInitializationMode")?,
            exit_initialization_mode: symbol(&library, "fmi2ExitInitializationMode")?,
            terminate: symbol(&library, "fmi2Terminate")?,
            set_real: symbol(&library, "fmi2SetReal")?,
            get_real: symbol(&library, "fmi2GetReal")?,
            do_step: symbol(&library, "fmi2DoStep")?,
            get_real_status: symbol(&library, "fmi2GetRealStatus")?,
        };
        let callbacks = Box::new(CallbackFunctions {
            logger: print_log,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        });
        let name = CString::new(instance_name)?;
        let cguid = CString::new(guid)?;
        let resources = CString::new(file_uri(&dir.0.join("resources")))?;
        // SAFETY: all pointers are valid C strings / a live callbacks struct for the call.
        let component = unsafe { (api.instantiate)(name.as_ptr(), 1, cguid.as_ptr(), resources.as_ptr(), &*callbacks, 0, 0) };
        if component.is_null() {
            return Err(ImportError::InstantiateReturnedNull);
        }
        Ok(LoadedFmu { api, component, callbacks, value_references: value_references(&xml), initialized: false, library: Some(library), _dir: dir })
    }

    pub fn value_reference(&self, name: &str) -> Result<u32, ImportError> {
        self.value_references.get(name).copied().ok_or_else(|| ImportError::NoVariable(name.to_string()))
    }

    pub fn set_real(&mut self, name: &str, value: f64) -> Result<(), ImportError> {
        let vr = self.value_reference(name)?;
        // SAFETY: live component, one value.
        check(unsafe { (self.api.set_real)(self.component, &vr, 1, &value) }, &format!("fmi2SetReal({name})")).map(|_| ())
    }

    /// fmi2SetReal by value references (no name lookup or message formatting per call:
    /// for loops that set an input every step).
    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), ImportError> {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: live component, buffers of matching length.
        let status = unsafe { (self.api.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        if status <= 1 { Ok(()) } else { check(status, "fmi2SetReal").map(|_| ()) }
    }

    pub fn get_reals(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), ImportError> {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: live component, buffers of matching length.
        check(unsafe { (self.api.get_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) }, "fmi2GetReal").map(|_| ())
    }

    pub fn initialize(&mut self, start_time: f64, tolerance: Option<f64>) -> Result<(), ImportError> {
        // SAFETY: live component.
        unsafe {
            check((self.api.setup_experiment)(self.component, tolerance.is_some() as c_int, tolerance.unwrap_or(0.0), start_time, 0, 0.0), "fmi2SetupExperiment")?;
            check((self.api.enter_initialization_mode)(self.component), "fmi2EnterInitializationMode")?;
            check((self.api.exit_initialization_mode)(self.component), "fmi2ExitInitializationMode")?;
        }
        self.initialized = true;
        Ok(())
    }

    /// One communication step; returns the status (Discard is not an error here).
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<Status, ImportError> {
        // SAFETY: live component.
        let status = unsafe { (self.api.do_step)(self.component, t, h, 1) };
        if status == 2 { Ok(status) } else { check(status, "fmi2DoStep") }
    }
}

impl LoadedFmu {
    /// fmi2GetRealStatus(fmi2LastSuccessfulTime): after a discarded step, the time the
    /// FMU reached (for this FMU: the fall).
    pub fn last_successful_time(&mut self) -> Result<f64, ImportError> {
        let mut time = f64::NAN;
        // SAFETY: live component, one value.
        check(unsafe { (self.api.get_real_status)(self.component, LAST_SUCCESSFUL_TIME, &mut time) }, "fmi2GetRealStatus")?;
        Ok(time)
    }
}

impl Drop for LoadedFmu {
    fn drop(&mut self) {
        // SAFETY: component and handle are live; the callbacks outlive the instance.
        unsafe {
            if self.initialized {
                (self.api.terminate)(self.component);
            }
            (self.api.free_instance)(self.component);
        }
        drop(self.library.take());
        let _ = &self.callbacks;
    }
}

/// Status value of fmi2Discard.
pub const DISCARD: Status = 2;

/// A `file://` URI for a local directory, as FMI 2.0 wants the resource location:
/// `file:///tmp/x` on Unix, `file:///C:/Users/x` on Windows (backslashes become slashes;
/// characters a URI path cannot hold are percent-encoded).
pub fn file_uri(path: &Path) -> String {
    let text = path.to_string_lossy().replace('\\', "/");
    let mut uri = String::from(if text.starts_with('/') { "file://" } else { "file:///" });
    for byte in text.bytes() {
        match byte {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' | b':' => uri.push(byte as char),
            other => uri.push_str(&format!("%{other:02X}")),
        }
    }
    uri
}

#[cfg(test)]
mod tests {
    use super::file_uri;
    use std::path::Path;

    #[test]
    fn resource_locations_are_file_uris_on_every_platform() {
        assert_eq!(file_uri(Path::new("/tmp/a b/resources")), "file:///tmp/a%20b/resources");
        assert_eq!(file_uri(Path::new(r"C:\Users\me\resources")), "file:///C:/Users/me/resources");
    }
}
