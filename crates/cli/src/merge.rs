//! `pack --merge A.fmu B.fmu ... -o OUT.fmu`: one FMU with the binaries of FMUs of the same
//! model built on different platforms (cargo builds the library for one platform at a time,
//! so an FMU for Linux, macOS and Windows is packed on each and merged).
//!
//! The FMUs must describe the same model exactly: the same modelDescription.xml, byte for
//! byte (so the same GUID, which the binaries check in fmi2Instantiate). Every other file
//! (documentation, resources) must be the same wherever it appears, and a platform folder
//! `binaries/<platform>/` comes whole from one build: two FMUs with different files in the
//! same platform folder are two builds for one platform, and which to keep is the user's
//! choice, not ours.

use super::importer::attribute;
use super::platform::platform_of_folder;
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use zip::write::SimpleFileOptions;

const MODEL_DESCRIPTION: &str = "modelDescription.xml";

/// The files of an FMU (directories left out), by path inside the archive.
fn read_fmu(path: &Path) -> Result<BTreeMap<String, Vec<u8>>, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| format!("{}: not a zip archive ({e})", path.display()))?;
    let mut files = BTreeMap::new();
    for index in 0..archive.len() {
        let mut entry = archive.by_index(index).map_err(|e| format!("{}: {e}", path.display()))?;
        if entry.is_dir() {
            continue;
        }
        let name = entry.name().map_err(|e| format!("{}: {e}", path.display()))?.to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).map_err(|e| format!("{}: {name}: {e}", path.display()))?;
        files.insert(name, bytes);
    }
    Ok(files)
}

/// The first line where two texts differ, as "line N: `a` vs `b`" (each cut to 100 chars).
fn first_difference(a: &str, b: &str) -> String {
    let cut = |line: Option<&str>| line.map(|l| l.trim().chars().take(100).collect::<String>()).unwrap_or_else(|| "(end of file)".into());
    let (mut lines_a, mut lines_b) = (a.lines(), b.lines());
    let mut number = 1;
    loop {
        let (line_a, line_b) = (lines_a.next(), lines_b.next());
        if line_a != line_b {
            return format!("line {number}: `{}` vs `{}`", cut(line_a), cut(line_b));
        }
        number += 1;
    }
}

/// The platform folder of a path `binaries/<folder>/...`.
fn binary_folder(name: &str) -> Option<&str> {
    let rest = name.strip_prefix("binaries/")?;
    let (folder, file) = rest.split_once('/')?;
    (!file.is_empty()).then_some(folder)
}

/// Merges `inputs` into `out`; returns the platform folders of the merged FMU.
pub fn merge_fmus(inputs: &[PathBuf], out: &Path) -> Result<Vec<String>, String> {
    if inputs.len() < 2 {
        return Err(format!("--merge needs at least two FMUs, got {}", inputs.len()));
    }
    let fmus: Vec<(&PathBuf, BTreeMap<String, Vec<u8>>)> =
        inputs.iter().map(|path| read_fmu(path).map(|files| (path, files))).collect::<Result<_, _>>()?;
    let description = |(path, files): &(&PathBuf, BTreeMap<String, Vec<u8>>)| -> Result<String, String> {
        let bytes = files.get(MODEL_DESCRIPTION).ok_or_else(|| format!("{} has no {MODEL_DESCRIPTION}: not an FMU", path.display()))?;
        String::from_utf8(bytes.clone()).map_err(|_| format!("{}: {MODEL_DESCRIPTION} is not UTF-8", path.display()))
    };
    let first_path = fmus[0].0;
    let first_xml = description(&fmus[0])?;
    // FMI 2.0's guid, FMI 3.0's instantiationToken: what the binary checks at instantiation.
    let guid_of = |xml: &str, path: &Path| {
        attribute(xml, "guid")
            .or_else(|| attribute(xml, "instantiationToken"))
            .map(str::to_string)
            .ok_or_else(|| format!("{}: {MODEL_DESCRIPTION} has no guid (FMI 2.0) or instantiationToken (FMI 3.0)", path.display()))
    };
    let first_guid = guid_of(&first_xml, first_path)?;
    for fmu in &fmus[1..] {
        let xml = description(fmu)?;
        let guid = guid_of(&xml, fmu.0)?;
        if guid != first_guid {
            return Err(format!(
                "{} has GUID {guid} and {} has GUID {first_guid}: they are different models or versions of the model, \
                 and a binary refuses an instance whose GUID is not its own; pack all platforms from the same commit",
                fmu.0.display(),
                first_path.display()
            ));
        }
        if xml != first_xml {
            return Err(format!(
                "{MODEL_DESCRIPTION} of {} differs from that of {} ({}), though the GUIDs agree: one FMU was edited after packing",
                fmu.0.display(),
                first_path.display(),
                first_difference(&first_xml, &xml)
            ));
        }
    }

    // Each platform folder whole from the first FMU that has it; the same folder elsewhere
    // must be the same files.
    let mut folder_source: BTreeMap<String, (&PathBuf, BTreeMap<&str, &Vec<u8>>)> = BTreeMap::new();
    let mut merged: BTreeMap<&str, (&Vec<u8>, &PathBuf)> = BTreeMap::new();
    for (path, files) in &fmus {
        let mut folders: BTreeMap<String, BTreeMap<&str, &Vec<u8>>> = BTreeMap::new();
        for (name, bytes) in files {
            if let Some(folder) = binary_folder(name) {
                folders.entry(folder.to_string()).or_default().insert(name, bytes);
                continue;
            }
            match merged.get(name.as_str()) {
                Some((existing, source)) if *existing != bytes => {
                    return Err(format!("{name} differs between {} and {}: the FMUs were packed from different sources", source.display(), path.display()));
                }
                Some(_) => {}
                None => {
                    merged.insert(name, (bytes, path));
                }
            }
        }
        for (folder, contents) in folders {
            match folder_source.get(&folder) {
                Some((source, existing)) if *existing != contents => {
                    return Err(format!(
                        "conflicting binaries for platform {folder}: {} and {} both have binaries/{folder}/ with different files \
                         (two builds for one platform; merge only one of them)",
                        source.display(),
                        path.display()
                    ));
                }
                Some(_) => {}
                None => {
                    folder_source.insert(folder, (path, contents));
                }
            }
        }
    }
    let identifier = attribute(&first_xml, "modelIdentifier").ok_or("modelDescription.xml has no modelIdentifier")?;
    for (folder, (source, contents)) in &folder_source {
        if let Some(platform) = platform_of_folder(folder) {
            let expected = platform.binary_path(identifier);
            if !contents.contains_key(expected.as_str()) {
                return Err(format!("{}: binaries/{folder}/ has no {expected}: importers on {folder} would find no binary", source.display()));
            }
        }
    }
    for (source, contents) in folder_source.values() {
        for (name, bytes) in contents {
            merged.insert(name, (bytes, source));
        }
    }

    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let mut add = |name: &str, bytes: &[u8]| -> Result<(), String> {
        zip.start_file(name, options).map_err(|e| format!("zip {name}: {e}"))?;
        zip.write_all(bytes).map_err(|e| format!("zip {name}: {e}"))
    };
    add(MODEL_DESCRIPTION, first_xml.as_bytes())?;
    for (name, (bytes, _)) in &merged {
        if *name != MODEL_DESCRIPTION {
            add(name, bytes)?;
        }
    }
    zip.finish().map_err(|e| format!("zip: {e}"))?;
    Ok(folder_source.into_keys().collect())
}

#[cfg(test)]
mod tests {
    use super::{binary_folder, first_difference};

    #[test]
    fn binary_folders_are_the_directory_under_binaries() {
        assert_eq!(binary_folder("binaries/linux64/ReflexStance.so"), Some("linux64"));
        assert_eq!(binary_folder("binaries/win64/sub/x.dll"), Some("win64"));
        assert_eq!(binary_folder("binaries/linux64/"), None);
        assert_eq!(binary_folder("resources/binaries/linux64/x"), None);
    }

    #[test]
    fn the_first_difference_names_the_line() {
        assert_eq!(first_difference("a\nb\nc", "a\nB\nc"), "line 2: `b` vs `B`");
        assert_eq!(first_difference("a", "a\nextra"), "line 2: `(end of file)` vs `extra`");
    }
}
