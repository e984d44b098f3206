//! The platforms `pack --all-platforms` builds for: each one's Rust target, how it is linked,
//! and where its library goes in an FMU of each standard.
//!
//! FMI 3.0 (section 2.5.1.4.1) names a platform `<arch>-<os>`: `x86_64-windows`,
//! `x86_64-linux`, `aarch64-linux`, `x86_64-darwin`, `aarch64-darwin`. FMI 2.0 names
//! `win64`, `linux64` and `darwin64` for x86-64 and (2.0.4, section 2.3) lets any other
//! platform take the FMI 3.0 tuple: `aarch64-linux`, `aarch64-darwin`. `darwin64` holds a
//! universal binary of every macOS architecture built ([`super::build::universal_macos`]):
//! fmpy 0.3.32 loads `binaries/darwin64` for FMI 2 on Apple silicon as well as on Intel
//! Macs, and older importers know no other macOS folder.

/// How a target's library is linked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Linker {
    /// cargo-zigbuild: zig links against the symbol versions of `glibc` (Linux), or against
    /// the libSystem stubs zig ships (macOS, no SDK needed).
    Zig { glibc: Option<&'static str> },
    /// mingw-w64's gcc (Rust's default linker for the `*-windows-gnu` targets).
    Mingw,
}

/// The operating system of a target, as the FMI folders name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum System {
    Linux,
    Windows,
    Darwin,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Target {
    /// Rust's name of the target, e.g. `aarch64-unknown-linux-gnu`.
    pub triple: &'static str,
    /// FMI 3.0's processor name: `x86_64`, `aarch64`.
    pub arch: &'static str,
    pub system: System,
    pub linker: Linker,
}

/// The glibc the Linux libraries need at most (manylinux2014, Rust's own minimum on Linux).
pub const GLIBC: &str = super::super::portable::GLIBC_VERSION;

/// Every target, in the order they are built and listed.
pub const TARGETS: [Target; 5] = [
    Target { triple: "x86_64-unknown-linux-gnu", arch: "x86_64", system: System::Linux, linker: Linker::Zig { glibc: Some(GLIBC) } },
    Target { triple: "aarch64-unknown-linux-gnu", arch: "aarch64", system: System::Linux, linker: Linker::Zig { glibc: Some(GLIBC) } },
    Target { triple: "x86_64-pc-windows-gnu", arch: "x86_64", system: System::Windows, linker: Linker::Mingw },
    Target { triple: "x86_64-apple-darwin", arch: "x86_64", system: System::Darwin, linker: Linker::Zig { glibc: None } },
    Target { triple: "aarch64-apple-darwin", arch: "aarch64", system: System::Darwin, linker: Linker::Zig { glibc: None } },
];

impl System {
    fn name(self) -> &'static str {
        match self {
            System::Linux => "linux",
            System::Windows => "windows",
            System::Darwin => "darwin",
        }
    }

    /// The shared library's extension in an FMU.
    pub fn extension(self) -> &'static str {
        match self {
            System::Linux => "so",
            System::Windows => "dll",
            System::Darwin => "dylib",
        }
    }
}

impl Target {
    /// FMI 3.0's platform tuple, e.g. `x86_64-windows`.
    pub fn fmi3_folder(&self) -> String {
        format!("{}-{}", self.arch, self.system.name())
    }

    /// FMI 2.0's folder for this target alone: `linux64`, `win64`, or the FMI 3.0 tuple;
    /// `None` for x86-64 macOS, whose FMI 2 folder is the universal `darwin64`.
    pub fn fmi2_folder(&self) -> Option<String> {
        match (self.system, self.arch) {
            (System::Linux, "x86_64") => Some("linux64".into()),
            (System::Windows, "x86_64") => Some("win64".into()),
            (System::Darwin, "x86_64") => None,
            _ => Some(self.fmi3_folder()),
        }
    }

    /// The file cargo writes for the cdylib: `libreflex_stance.so`, `reflex_stance.dll`, ...
    pub fn cargo_file_name(&self) -> String {
        let prefix = if self.system == System::Windows { "" } else { "lib" };
        format!("{prefix}reflex_stance.{}", self.system.extension())
    }

    /// The oldest macOS the library loads on (`MACOSX_DEPLOYMENT_TARGET`): Rust's own
    /// minimum for the target (`rustc --print deployment-target`), 10.12 on Intel, 11.0 on
    /// Apple silicon (the first macOS that runs on it). Without it zig would mark the
    /// library for the newest macOS it knows (15.0).
    pub fn macos_minimum(&self) -> Option<&'static str> {
        match (self.system, self.arch) {
            (System::Darwin, "x86_64") => Some("10.12"),
            (System::Darwin, _) => Some("11.0"),
            _ => None,
        }
    }

    /// The `--target` cargo-zigbuild is given: the triple, with the glibc version for Linux.
    pub fn build_triple(&self) -> String {
        match self.linker {
            Linker::Zig { glibc: Some(glibc) } => format!("{}.{glibc}", self.triple),
            _ => self.triple.to_string(),
        }
    }
}

/// The target a user names on the command line: its Rust triple or its FMI 3.0 tuple.
pub fn find_target(name: &str) -> Result<Target, String> {
    TARGETS.iter().copied().find(|t| t.triple == name || t.fmi3_folder() == name).ok_or_else(|| {
        let known: Vec<String> = TARGETS.iter().map(|t| format!("{} ({})", t.triple, t.fmi3_folder())).collect();
        format!("pack --target: unknown target '{name}'; the targets are {}", known.join(", "))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_target_has_the_folders_each_standard_names() {
        let folders: Vec<(String, Option<String>)> = TARGETS.iter().map(|t| (t.fmi3_folder(), t.fmi2_folder())).collect();
        let expected = [
            ("x86_64-linux", Some("linux64")),
            ("aarch64-linux", Some("aarch64-linux")),
            ("x86_64-windows", Some("win64")),
            ("x86_64-darwin", None),
            ("aarch64-darwin", Some("aarch64-darwin")),
        ];
        for ((fmi3, fmi2), (want3, want2)) in folders.iter().zip(expected) {
            assert_eq!((fmi3.as_str(), fmi2.as_deref()), (want3, want2));
        }
    }

    #[test]
    fn targets_are_found_by_triple_or_tuple_and_unknown_ones_listed() {
        assert_eq!(find_target("x86_64-windows").unwrap().triple, "x86_64-pc-windows-gnu");
        assert_eq!(find_target("aarch64-unknown-linux-gnu").unwrap().build_triple(), "aarch64-unknown-linux-gnu.2.17");
        assert_eq!(find_target("aarch64-apple-darwin").unwrap().cargo_file_name(), "libreflex_stance.dylib");
        let message = find_target("riscv64-linux").unwrap_err();
        assert!(message.contains("riscv64-linux") && message.contains("x86_64-pc-windows-gnu (x86_64-windows)"), "{message}");
    }
}
