//! FMI 2.0 platforms: where in an FMU the binary for an operating system and processor lives
//! (`binaries/<folder>/<modelIdentifier>.<extension>`, FMI 2.0 standard, section 2.3), and
//! the name cargo gives the library it builds there.

/// An FMI 2.0 platform: the folder under `binaries/` and the shared library's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Platform {
    pub folder: &'static str,
    pub extension: &'static str,
}

/// Every platform folder FMI 2.0 names, with its library extension.
pub const FMI2_PLATFORMS: [Platform; 6] = [
    Platform { folder: "linux64", extension: "so" },
    Platform { folder: "linux32", extension: "so" },
    Platform { folder: "darwin64", extension: "dylib" },
    Platform { folder: "darwin32", extension: "dylib" },
    Platform { folder: "win64", extension: "dll" },
    Platform { folder: "win32", extension: "dll" },
];

fn named(folder: &str) -> Platform {
    *FMI2_PLATFORMS.iter().find(|p| p.folder == folder).expect("a folder of FMI2_PLATFORMS")
}

/// The FMI 2.0 platform for an operating system and processor as Rust names them
/// (`std::env::consts::OS`, `ARCH`, i.e. `target_os`, `target_arch`). FMI 2.0 knows only
/// 32- and 64-bit x86 by folder name, with one exception in practice: Apple silicon
/// binaries go to `darwin64` as well (importers on macOS look there; a universal binary
/// serves both processors), so `aarch64` is accepted on macOS and nowhere else.
pub fn platform_for(os: &str, arch: &str) -> Result<Platform, String> {
    match (os, arch) {
        ("linux", "x86_64") => Ok(named("linux64")),
        ("linux", "x86") => Ok(named("linux32")),
        ("macos", "x86_64" | "aarch64") => Ok(named("darwin64")),
        ("windows", "x86_64") => Ok(named("win64")),
        ("windows", "x86") => Ok(named("win32")),
        _ => Err(format!(
            "FMI 2.0 has no platform folder for {os} on {arch} (it names linux32/64, darwin64 and win32/64 only): \
             this FMU cannot be packed or loaded here"
        )),
    }
}

/// The platform this executable was built for.
pub fn host_platform() -> Result<Platform, String> {
    platform_for(std::env::consts::OS, std::env::consts::ARCH)
}

/// The platform of an FMU binary folder name (`binaries/<folder>/`), if FMI 2.0 names it.
pub fn platform_of_folder(folder: &str) -> Option<Platform> {
    FMI2_PLATFORMS.iter().copied().find(|p| p.folder == folder)
}

impl Platform {
    /// The library's path inside the FMU, e.g. `binaries/linux64/ReflexStance.so`.
    pub fn binary_path(&self, model_identifier: &str) -> String {
        format!("binaries/{}/{model_identifier}.{}", self.folder, self.extension)
    }
}

/// The file cargo writes for this crate's cdylib on the host: `libreflex_stance.so`,
/// `libreflex_stance.dylib`, `reflex_stance.dll`.
pub fn cargo_library_file_name() -> String {
    format!("{}reflex_stance{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_os_gets_its_fmi2_folder_and_extension() {
        let cases = [
            ("linux", "x86_64", "binaries/linux64/M.so"),
            ("linux", "x86", "binaries/linux32/M.so"),
            ("macos", "x86_64", "binaries/darwin64/M.dylib"),
            ("macos", "aarch64", "binaries/darwin64/M.dylib"),
            ("windows", "x86_64", "binaries/win64/M.dll"),
            ("windows", "x86", "binaries/win32/M.dll"),
        ];
        for (os, arch, path) in cases {
            assert_eq!(platform_for(os, arch).unwrap().binary_path("M"), path, "{os} {arch}");
        }
    }

    #[test]
    fn platforms_fmi2_does_not_name_are_refused_with_the_reason() {
        for (os, arch) in [("linux", "aarch64"), ("windows", "aarch64"), ("freebsd", "x86_64"), ("linux", "riscv64")] {
            let message = platform_for(os, arch).unwrap_err();
            assert!(message.contains(os) && message.contains(arch) && message.contains("FMI 2.0"), "{message}");
        }
    }

    #[test]
    fn the_host_platform_matches_the_compilation_target() {
        let host = host_platform().expect("the tests run on a platform FMI 2.0 names");
        let expected = if cfg!(target_os = "windows") {
            "dll"
        } else if cfg!(target_os = "macos") {
            "dylib"
        } else {
            "so"
        };
        assert_eq!(host.extension, expected);
        assert!(cargo_library_file_name().ends_with(&format!(".{expected}")));
        assert_eq!(platform_of_folder(host.folder), Some(host));
        assert_eq!(platform_of_folder("linux-x86_64"), None);
    }
}
