//! `pack --portable`: the linux64 library built against glibc 2.17 (manylinux2014), so the
//! FMU loads on the Linux systems users run sweeps on (RHEL/Rocky 8-9, Ubuntu 20.04,
//! Debian 11, HPC clusters). A library linked on this machine needs the glibc it was
//! linked against (2.35 here: `hypot@GLIBC_2.35`, `pthread_key_*@GLIBC_2.34`); zig links
//! against the symbol versions of any older glibc, and cargo-zigbuild makes it cargo's
//! linker for a target `x86_64-unknown-linux-gnu.2.17`. Both come from PyPI (the zig
//! toolchain ships in the `ziglang` wheel) and are installed into a cache the first time.
//!
//! The build goes to the same target directory as the normal one, under its own triple
//! (`target/x86_64-unknown-linux-gnu/release`): cargo keeps host and target artifacts
//! apart there, so each is compiled once and rebuilt only when the sources change.

use super::elf::{newest_glibc, version_needs};
use super::platform::Platform;
use super::progress::Ui;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The oldest glibc the library may need (manylinux2014; Rust's own minimum on Linux).
pub const GLIBC_VERSION: &str = "2.17";
const GLIBC: (u32, u32) = (2, 17);
/// The Rust target of the portable library; `linux64` in the FMU.
pub const RUST_TARGET: &str = "x86_64-unknown-linux-gnu";
pub const PORTABLE_PLATFORM: Platform = Platform { folder: "linux64", extension: "so" };
/// The versions the measured builds used (BENCHMARKS.md); a newer zig may link differently.
const TOOLS: [&str; 2] = ["ziglang==0.17.1", "cargo-zigbuild==0.24.1"];

/// Where the tools are installed: `$REFLEXSTANCE_TOOLS_DIR`, else
/// `$XDG_CACHE_HOME/reflexstance/zigbuild`, else `~/.cache/reflexstance/zigbuild` (outside
/// `target/`, so `cargo clean` does not download them again).
pub fn tools_dir() -> Result<PathBuf, String> {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(dir) = var("REFLEXSTANCE_TOOLS_DIR") {
        return Ok(dir);
    }
    let cache = var("XDG_CACHE_HOME").or_else(|| var("HOME").map(|home| home.join(".cache")));
    cache
        .map(|c| c.join("reflexstance").join("zigbuild"))
        .ok_or_else(|| "no cache directory for zig and cargo-zigbuild: set REFLEXSTANCE_TOOLS_DIR (or HOME)".into())
}

pub(crate) fn venv_bin(dir: &Path) -> PathBuf {
    dir.join(if cfg!(windows) { "Scripts" } else { "bin" })
}

/// Runs `command`, with its output shown; on failure says what failed and what to do.
fn run(command: &mut Command, what: &str, remedy: &str) -> Result<(), String> {
    let shown = format!("{command:?}");
    match command.status() {
        Ok(status) if status.success() => Ok(()),
        Ok(status) => Err(format!("{what} failed ({status}): {shown}\n{remedy}")),
        Err(e) => Err(format!("{what}: cannot run {shown}: {e}\n{remedy}")),
    }
}

/// The Rust standard library for [`RUST_TARGET`] must be installed: this machine cannot
/// fetch a toolchain, and cargo's own error for a missing target is about `core`.
fn check_rust_target() -> Result<(), String> {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let output = Command::new(&rustc)
        .args(["--print", "target-libdir", "--target", RUST_TARGET])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", rustc.to_string_lossy()))?;
    let libdir = PathBuf::from(String::from_utf8_lossy(&output.stdout).trim());
    let has_std = std::fs::read_dir(&libdir)
        .map(|entries| entries.flatten().any(|e| e.file_name().to_string_lossy().starts_with("libstd-")))
        .unwrap_or(false);
    if output.status.success() && has_std {
        Ok(())
    } else {
        Err(format!(
            "the Rust standard library for {RUST_TARGET} is not installed (looked in `{}`): `rustup target add {RUST_TARGET}`",
            libdir.display()
        ))
    }
}

/// `cargo-zigbuild` of the tools directory, installed there first if missing.
pub(crate) fn zigbuild(dir: &Path, ui: &Ui) -> Result<PathBuf, String> {
    let bin = venv_bin(dir);
    let zigbuild = bin.join(if cfg!(windows) { "cargo-zigbuild.exe" } else { "cargo-zigbuild" });
    let python = bin.join(if cfg!(windows) { "python.exe" } else { "python" });
    let zig_works = || Command::new(&python).args(["-m", "ziglang", "version"]).output().is_ok_and(|o| o.status.success());
    if zigbuild.is_file() && zig_works() {
        return Ok(zigbuild);
    }
    eprintln!("installing {} into {} (once)", TOOLS.join(" and "), dir.display());
    let system_python = std::env::var_os("PYTHON").unwrap_or_else(|| (if cfg!(windows) { "python" } else { "python3" }).into());
    run(
        Command::new(&system_python).arg("-m").arg("venv").arg(dir),
        "creating a Python virtual environment for zig and cargo-zigbuild",
        "pack --portable needs Python 3 with the venv module (Debian/Ubuntu: apt-get install python3-venv; or set PYTHON=/path/to/python3)",
    )?;
    // pip is quiet (its own bars would interleave with ours) for the ~1 min download.
    let spinner = ui.spinner("installing zig and cargo-zigbuild from PyPI");
    run(
        Command::new(&python).args(["-m", "pip", "install", "--disable-pip-version-check", "--quiet"]).args(TOOLS),
        "installing zig and cargo-zigbuild from PyPI",
        "pack --portable needs network access to PyPI once (or REFLEXSTANCE_TOOLS_DIR pointing to a venv that has both)",
    )?;
    drop(spinner);
    if !(zigbuild.is_file() && zig_works()) {
        return Err(format!("{} has no working cargo-zigbuild and zig after installing them", dir.display()));
    }
    Ok(zigbuild)
}

/// Builds the library for glibc 2.17 and checks it: returns its path.
/// Cargo draws its own progress (on a terminal) for the build, the long step when cold.
pub fn build_portable_library(ui: &Ui) -> Result<PathBuf, String> {
    check_rust_target()?;
    let tools = tools_dir()?;
    let zigbuild = zigbuild(&tools, ui)?;
    if ui.progress {
        eprintln!("building the library for glibc {GLIBC_VERSION} with cargo-zigbuild (the first build compiles every dependency: minutes)");
    }
    let target_dir = super::pack::profile_dir()?.parent().ok_or("profile directory has no parent")?.to_path_buf();
    // The workspace root: the FMU is its root package, reflex-stance.
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../Cargo.toml");
    // cargo-zigbuild runs zig as `python -m ziglang`: the venv's python first on PATH.
    let path = std::env::join_paths(std::iter::once(venv_bin(&tools)).chain(std::env::var_os("PATH").iter().flat_map(std::env::split_paths)))
        .map_err(|e| format!("PATH: {e}"))?;
    let versioned_target = format!("{RUST_TARGET}.{GLIBC_VERSION}");
    run(
        Command::new(&zigbuild)
            .args(["zigbuild", "--release", "-p", "reflex-stance", "--lib", "--target", &versioned_target, "--manifest-path"])
            .arg(&manifest)
            .arg("--target-dir")
            .arg(&target_dir)
            .env("PATH", path),
        &format!("building the library for {versioned_target} with cargo-zigbuild"),
        "see the compiler's messages above",
    )?;
    let library = target_dir.join(RUST_TARGET).join("release").join("libreflex_stance.so");
    let bytes = std::fs::read(&library).map_err(|e| format!("{}: {e} (cargo-zigbuild reported success)", library.display()))?;
    let needs = version_needs(&bytes).map_err(|e| format!("{}: {e}", library.display()))?;
    match newest_glibc(&needs) {
        Some(newest) if newest > GLIBC => Err(format!(
            "{} needs GLIBC_{}.{}, newer than {GLIBC_VERSION}: not packed ({needs:?})",
            library.display(),
            newest.0,
            newest.1
        )),
        _ => Ok(library),
    }
}
