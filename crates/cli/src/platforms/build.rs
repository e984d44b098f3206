//! Builds the FMU library for other targets into the workspace's target directory (each under
//! `target/<triple>/release`, apart from the host build, so each is compiled once and then
//! only when the sources change), and checks what was built.
//!
//! Linux and macOS link with cargo-zigbuild; Windows with mingw-w64's gcc, Rust's default linker for `x86_64-pc-windows-gnu`.
//! The Windows DLL uses `msvcrt.dll` as its C runtime: it is the runtime Rust's standard
//! library for the GNU target is compiled against and mingw-w64 links by default, and a
//! component of every Windows since 2000 (System32), so the DLL needs no redistributable;
//! the MSVC target would need the Visual C++ build tools, which do not run here, and its
//! `vcruntime140.dll` unless linked statically. libgcc is linked statically by rustc (no
//! `libgcc_s_seh-1.dll`), which `pack` checks in the DLL's import table.

use super::targets::{Linker, System, Target};
use super::toolchain;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The libraries built, by target.
pub struct Built {
    pub libraries: Vec<(Target, PathBuf)>,
    /// The universal macOS library (`binaries/darwin64` of FMI 2), if any macOS target was built.
    pub darwin64: Option<PathBuf>,
}

fn run(command: &mut Command, what: &str) -> Result<(), String> {
    let shown = format!("{:?} {:?}", command.get_program(), command.get_args().collect::<Vec<_>>());
    match command.status() {
        Ok(status) if status.success() => Ok(()),
        Ok(status) => Err(format!("{what} failed ({status}): {shown}\nsee the compiler's messages above")),
        Err(e) => Err(format!("{what}: cannot run {shown}: {e}")),
    }
}

fn cargo() -> std::ffi::OsString {
    std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into())
}

/// `cargo build` (or `cargo zigbuild`) arguments for the FMU library of the workspace.
fn library_args(command: &mut Command, target_dir: &Path) {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../Cargo.toml");
    command.args(["--release", "-p", "reflex-stance", "--lib", "--manifest-path"]).arg(manifest).arg("--target-dir").arg(target_dir);
}

/// Builds `targets` (all of one kind or mixed); returns each library's path.
pub fn build(targets: &[Target], ui: &crate::progress::Ui) -> Result<Built, String> {
    toolchain::ensure_rust_targets(targets)?;
    let zigbuild = toolchain::zigbuild(targets, ui)?;
    let mingw = toolchain::mingw(targets)?;
    let lipo = toolchain::lipo(targets)?;
    let target_dir = super::super::pack::profile_dir()?.parent().ok_or("profile directory has no parent")?.to_path_buf();

    // One cargo run per target: in a run of several, cargo unifies the features the targets
    // enable (e.g. x86-64-only SIMD features of a dependency are then on for aarch64 too), so
    // a library would differ with the company it was built in; alone, `--target T` and
    // `--all-platforms` build the same file, and neither rebuilds after the other.
    if let Some((zigbuild, path)) = &zigbuild {
        for target in targets.iter().filter(|t| matches!(t.linker, Linker::Zig { .. })) {
            eprintln!("building the library for {} (cargo-zigbuild)", target.build_triple());
            let mut command = Command::new(zigbuild);
            command.arg("zigbuild").arg("--target").arg(target.build_triple()).env("PATH", path);
            if let Some(minimum) = target.macos_minimum() {
                command.env("MACOSX_DEPLOYMENT_TARGET", minimum);
            }
            library_args(&mut command, &target_dir);
            run(&mut command, "building with cargo-zigbuild")?;
        }
    }
    if let Some(gcc) = mingw {
        eprintln!("building the library for x86_64-pc-windows-gnu (mingw-w64)");
        let mut command = Command::new(cargo());
        command.args(["build", "--target", "x86_64-pc-windows-gnu"]).env("CARGO_TARGET_X86_64_PC_WINDOWS_GNU_LINKER", gcc);
        library_args(&mut command, &target_dir);
        run(&mut command, "building with mingw-w64")?;
    }

    let mut libraries = Vec::new();
    for target in targets {
        let path = target_dir.join(target.triple).join("release").join(target.cargo_file_name());
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e} (the build reported success)", path.display()))?;
        check(target, &bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        libraries.push((*target, path));
    }

    let darwin: Vec<&PathBuf> = libraries.iter().filter(|(t, _)| t.system == System::Darwin).map(|(_, p)| p).collect();
    let darwin64 = match (darwin.as_slice(), lipo) {
        ([], _) => None,
        ([only], _) => Some((*only).clone()),
        (all, Some(lipo)) => Some(universal_macos(&lipo, all, &target_dir)?),
        (_, None) => unreachable!("toolchain::lipo finds a lipo when two macOS targets are built"),
    };
    Ok(Built { libraries, darwin64 })
}

/// One Mach-O file with the code of every macOS architecture (`lipo -create`).
pub fn universal_macos(lipo: &Path, thin: &[&PathBuf], target_dir: &Path) -> Result<PathBuf, String> {
    let out = target_dir.join("universal-apple-darwin").join("release").join("libreflex_stance.dylib");
    std::fs::create_dir_all(out.parent().expect("a directory")).map_err(|e| format!("{}: {e}", out.display()))?;
    run(Command::new(lipo).arg("-create").args(thin).arg("-output").arg(&out), "making the universal macOS library with lipo")?;
    Ok(out)
}

/// What the loader of each system needs from the file: the right format and processor, and
/// for Linux no glibc newer than 2.17; for Windows no DLL outside the system's.
fn check(target: &Target, bytes: &[u8]) -> Result<(), String> {
    match target.system {
        System::Linux => {
            // e_machine: 62 x86-64, 183 AArch64.
            let machine = bytes.get(18..20).map(|b| u16::from_le_bytes([b[0], b[1]]));
            let expected = if target.arch == "x86_64" { 62 } else { 183 };
            if machine != Some(expected) {
                return Err(format!("not an ELF file for {} (e_machine {machine:?})", target.arch));
            }
            let needs = super::super::elf::version_needs(bytes)?;
            let newest = super::super::elf::newest_glibc(&needs);
            if newest.is_some_and(|(major, minor)| (major, minor) > (2, 17)) {
                return Err(format!("needs a glibc newer than {}: {needs:?}", super::targets::GLIBC));
            }
            Ok(())
        }
        System::Windows => {
            let imports = super::pe::imported_dlls(bytes)?;
            let foreign: Vec<&String> = imports.iter().filter(|dll| !super::pe::is_system_dll(dll)).collect();
            if foreign.is_empty() {
                Ok(())
            } else {
                Err(format!("imports DLLs Windows does not ship: {foreign:?} (all imports: {imports:?})"))
            }
        }
        System::Darwin => {
            // MH_MAGIC_64 and CPU_TYPE_X86_64 (0x01000007) or CPU_TYPE_ARM64 (0x0100000c).
            let word = |at: usize| bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
            let cpu = if target.arch == "x86_64" { 0x0100_0007 } else { 0x0100_000c };
            if word(0) == Some(0xfeed_facf) && word(4) == Some(cpu) {
                Ok(())
            } else {
                Err(format!("not a 64-bit Mach-O file for {}", target.arch))
            }
        }
    }
}
