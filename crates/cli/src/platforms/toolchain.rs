//! The tools the cross builds need, installed where that can be done without root and named
//! with the command that installs them where it cannot:
//! - the Rust standard library of each target: `rustup target add` (installed here, once);
//! - zig and cargo-zigbuild: from PyPI into `~/.cache/reflexstance/zigbuild` (once, as for
//!   `pack --portable`);
//! - mingw-w64's gcc for Windows and llvm-lipo for the universal macOS binary: system
//!   packages, asked for (`apt-get install gcc-mingw-w64-x86-64 llvm`).

use super::targets::{Linker, System, Target};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Whether the Rust standard library for `triple` is installed.
fn has_rust_std(triple: &str) -> bool {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let Ok(output) = Command::new(rustc).args(["--print", "target-libdir", "--target", triple]).output() else {
        return false;
    };
    let libdir = PathBuf::from(String::from_utf8_lossy(&output.stdout).trim());
    output.status.success()
        && std::fs::read_dir(libdir)
            .map(|entries| entries.flatten().any(|e| e.file_name().to_string_lossy().starts_with("libstd-")))
            .unwrap_or(false)
}

/// Installs the missing standard libraries with rustup (said on stderr), or says how to.
pub fn ensure_rust_targets(targets: &[Target]) -> Result<(), String> {
    let missing: Vec<&str> = targets.iter().map(|t| t.triple).filter(|t| !has_rust_std(t)).collect();
    if missing.is_empty() {
        return Ok(());
    }
    let command = format!("rustup target add {}", missing.join(" "));
    eprintln!("installing the Rust standard library for {} (once): {command}", missing.join(", "));
    match Command::new("rustup").arg("target").arg("add").args(&missing).status() {
        Ok(status) if status.success() && missing.iter().all(|t| has_rust_std(t)) => Ok(()),
        Ok(status) => Err(format!("`{command}` failed ({status}): the cross builds need these targets")),
        Err(e) => Err(format!("cannot run rustup ({e}): install the targets with `{command}`")),
    }
}

/// cargo-zigbuild and the PATH that finds its zig, if any target links with zig.
pub fn zigbuild(targets: &[Target], ui: &crate::progress::Ui) -> Result<Option<(PathBuf, std::ffi::OsString)>, String> {
    if !targets.iter().any(|t| matches!(t.linker, Linker::Zig { .. })) {
        return Ok(None);
    }
    let tools = super::super::portable::tools_dir()?;
    let zigbuild = super::super::portable::zigbuild(&tools, ui)?;
    // cargo-zigbuild runs zig as `python -m ziglang`: the tools venv's python first on PATH.
    let bin = super::super::portable::venv_bin(&tools);
    let path = std::env::join_paths(std::iter::once(bin).chain(std::env::var_os("PATH").iter().flat_map(std::env::split_paths)))
        .map_err(|e| format!("PATH: {e}"))?;
    Ok(Some((zigbuild, path)))
}

/// mingw-w64's gcc for the Windows target, if it is asked for.
pub fn mingw(targets: &[Target]) -> Result<Option<&'static str>, String> {
    const GCC: &str = "x86_64-w64-mingw32-gcc";
    if !targets.iter().any(|t| t.linker == Linker::Mingw) {
        return Ok(None);
    }
    match Command::new(GCC).arg("--version").output() {
        Ok(output) if output.status.success() => Ok(Some(GCC)),
        _ => Err(format!(
            "{GCC} (mingw-w64) links the Windows DLL and is not installed: \
             `apt-get install gcc-mingw-w64-x86-64` (Debian/Ubuntu) or `dnf install mingw64-gcc` (Fedora)"
        )),
    }
}

/// llvm-lipo (or Apple's lipo on macOS), if both macOS architectures are asked for.
pub fn lipo(targets: &[Target]) -> Result<Option<PathBuf>, String> {
    if targets.iter().filter(|t| t.system == System::Darwin).count() < 2 {
        return Ok(None);
    }
    let runs = |tool: &Path| Command::new(tool).arg("-version").output().is_ok_and(|o| o.status.success());
    let mut candidates = vec![PathBuf::from("llvm-lipo"), PathBuf::from("lipo")];
    // Debian and Ubuntu install llvm-lipo as /usr/lib/llvm-<version>/bin/llvm-lipo (the
    // unversioned name only with the `llvm` package): the newest first.
    let mut versioned: Vec<PathBuf> = std::fs::read_dir("/usr/lib")
        .map(|entries| entries.flatten().map(|e| e.path().join("bin/llvm-lipo")).filter(|p| p.is_file()).collect())
        .unwrap_or_default();
    versioned.sort_by_key(|p| std::cmp::Reverse(p.to_string_lossy().split("llvm-").nth(1).and_then(|v| v.split('/').next()?.parse::<u32>().ok())));
    candidates.extend(versioned);
    candidates.into_iter().find(|tool| runs(tool)).map(Some).ok_or_else(|| {
        "llvm-lipo makes the universal macOS binary (binaries/darwin64) and is not installed: \
         `apt-get install llvm` (Debian/Ubuntu), `dnf install llvm` (Fedora); Apple's lipo on macOS"
            .to_string()
    })
}
