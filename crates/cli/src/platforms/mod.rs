//! `pack --all-platforms` and `pack --target T`: every FMU (ReflexStance and ReflexAnkle,
//! FMI 2.0 and FMI 3.0) with the library of each platform, built here by cross-compiling
//! ([`build`]): x86-64 and aarch64 Linux (glibc 2.17), x86-64 Windows, x86-64 and aarch64
//! macOS, in the folders each standard names ([`targets`]). The FMUs are the ones `pack`
//! writes (the same modelDescription.xml, GUID and token, documentation and resources) with
//! their `binaries/` replaced: one library serves all four, as in `pack`.
//! docs/platforms.md says what is installed, what is run and how.

pub mod build;
pub mod pe;
pub mod targets;
pub mod toolchain;

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use targets::{System, Target, TARGETS};
use zip::write::SimpleFileOptions;

/// Default directory of the multi-platform FMUs: `target/fmu/all-platforms/`.
pub fn default_dir() -> Result<PathBuf, String> {
    let fmu = super::pack::default_fmu_path()?;
    Ok(fmu.parent().ok_or("no FMU directory")?.join("all-platforms"))
}

/// The targets of `--target` names (Rust triples or FMI 3.0 tuples), or all of them.
pub fn targets_named(names: &[String]) -> Result<Vec<Target>, String> {
    if names.is_empty() {
        return Ok(TARGETS.to_vec());
    }
    let mut chosen: Vec<Target> = names.iter().map(|n| targets::find_target(n)).collect::<Result<_, _>>()?;
    chosen.dedup();
    // Built and listed in the table's order whatever the order given.
    Ok(TARGETS.iter().copied().filter(|t| chosen.contains(t)).collect())
}

/// `(path in the FMU, library)` of every binary of an FMU of `fmi_version` for `model`.
fn binaries(built: &build::Built, fmi_version: u8, model: &str) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    for (target, library) in &built.libraries {
        let ext = target.system.extension();
        let folder = if fmi_version == 3 { Some(target.fmi3_folder()) } else { target.fmi2_folder() };
        if let Some(folder) = folder {
            out.push((format!("binaries/{folder}/{model}.{ext}"), library.clone()));
        }
    }
    if let (2, Some(universal)) = (fmi_version, &built.darwin64) {
        out.push((format!("binaries/darwin64/{model}.dylib"), universal.clone()));
    }
    out.sort();
    out
}

/// Rewrites the FMU at `path` with `binaries` in place of its own `binaries/` (every other
/// entry kept, in its order).
fn replace_binaries(path: &Path, binaries: &[(String, PathBuf)]) -> Result<(), String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut kept = Vec::new();
    for index in 0..archive.len() {
        let mut entry = archive.by_index(index).map_err(|e| format!("{}: {e}", path.display()))?;
        let name = entry.name().map_err(|e| format!("{}: {e}", path.display()))?.to_string();
        if name.starts_with("binaries/") || entry.is_dir() {
            continue;
        }
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).map_err(|e| format!("{}: {name}: {e}", path.display()))?;
        kept.push((name, bytes));
    }
    let partial = path.with_extension("fmu.partial");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&partial).map_err(|e| format!("{}: {e}", partial.display()))?);
    let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let mut add = |name: &str, bytes: &[u8]| -> Result<(), String> {
        zip.start_file(name, options).map_err(|e| format!("zip {name}: {e}"))?;
        zip.write_all(bytes).map_err(|e| format!("zip {name}: {e}"))
    };
    // modelDescription.xml first (as `pack` writes it), then the binaries, then the rest.
    let (description, rest): (Vec<_>, Vec<_>) = kept.into_iter().partition(|(name, _)| name == "modelDescription.xml");
    for (name, bytes) in &description {
        add(name, bytes)?;
    }
    for (name, library) in binaries {
        add(name, &std::fs::read(library).map_err(|e| format!("{}: {e}", library.display()))?)?;
    }
    for (name, bytes) in &rest {
        add(name, bytes)?;
    }
    zip.finish().map_err(|e| format!("zip: {e}"))?;
    std::fs::rename(&partial, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Builds `targets` and writes the four FMUs under `dir` (`ReflexStance.fmu`,
/// `ReflexAnkle.fmu`, `fmi3/ReflexStance.fmu`, `fmi3/ReflexAnkle.fmu`); returns one line per
/// FMU with its platform folders.
pub fn pack_all(dir: &Path, targets: &[Target], ui: &crate::progress::Ui) -> Result<Vec<String>, String> {
    use super::pack::{pack_ankle_fmu, pack_ankle_fmu3, pack_fmu, pack_fmu3};
    let built = build::build(targets, ui)?;
    let stance = reflex_sim::model_description::MODEL_IDENTIFIER;
    let ankle = reflex_sim::ankle::MODEL_IDENTIFIER;
    type Packer = fn(&Path) -> Result<PathBuf, String>;
    let fmus: [(PathBuf, Packer, u8, &str); 4] = [
        (dir.join(format!("{stance}.fmu")), pack_fmu, 2, stance),
        (dir.join(format!("{ankle}.fmu")), pack_ankle_fmu, 2, ankle),
        (dir.join("fmi3").join(format!("{stance}.fmu")), pack_fmu3, 3, stance),
        (dir.join("fmi3").join(format!("{ankle}.fmu")), pack_ankle_fmu3, 3, ankle),
    ];
    let mut lines = Vec::new();
    for (path, pack, version, model) in fmus {
        pack(&path)?;
        let binaries = binaries(&built, version, model);
        replace_binaries(&path, &binaries)?;
        let mut folders: Vec<&str> = binaries.iter().filter_map(|(name, _)| name.split('/').nth(1)).collect();
        folders.dedup();
        lines.push(format!("packed {} (FMI {version}.0): binaries for {}", path.display(), folders.join(", ")));
    }
    if built.libraries.iter().filter(|(t, _)| t.system == System::Darwin).count() > 1 {
        lines.push("binaries/darwin64 of the FMI 2.0 FMUs is a universal binary (x86_64 and arm64)".into());
    }
    Ok(lines)
}
