//! The symbol versions an ELF shared library needs (`.gnu.version_r`, what `objdump -p`
//! lists under "Version References"): the dynamic loader refuses a library needing a
//! `GLIBC_2.x` newer than the system's, so this says on which Linux systems it loads.
//! 64-bit little-endian ELF only (x86_64, AArch64 Linux).

/// `SHT_GNU_verneed`: the section of version references.
const SECTION_VERSION_NEEDS: u32 = 0x6fff_fffe;

fn u16_at(bytes: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(bytes.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(bytes: &[u8], at: usize) -> Option<usize> {
    usize::try_from(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?)).ok()
}

fn c_string(bytes: &[u8], at: usize) -> Option<String> {
    let tail = bytes.get(at..)?;
    let end = tail.iter().position(|&b| b == 0)?;
    Some(String::from_utf8_lossy(&tail[..end]).into_owned())
}

struct Section {
    kind: u32,
    offset: usize,
    link: usize,
    info: usize,
}

/// `(library, version)` pairs the ELF file needs, e.g. `("libc.so.6", "GLIBC_2.17")`.
pub fn version_needs(bytes: &[u8]) -> Result<Vec<(String, String)>, String> {
    if bytes.get(..4) != Some(b"\x7fELF") {
        return Err("not an ELF file".into());
    }
    if bytes.get(4..6) != Some(&[2, 1]) {
        return Err("not a 64-bit little-endian ELF file".into());
    }
    let truncated = || "truncated ELF file".to_string();
    let section_table = u64_at(bytes, 0x28).ok_or_else(truncated)?;
    let entry_size = u16_at(bytes, 0x3a).ok_or_else(truncated)? as usize;
    let count = u16_at(bytes, 0x3c).ok_or_else(truncated)? as usize;
    let section = |index: usize| -> Option<Section> {
        let at = section_table + index * entry_size;
        Some(Section { kind: u32_at(bytes, at + 4)?, offset: u64_at(bytes, at + 0x18)?, link: u32_at(bytes, at + 0x28)? as usize, info: u32_at(bytes, at + 0x2c)? as usize })
    };
    let mut needs = Vec::new();
    for index in 0..count {
        let needs_section = section(index).ok_or_else(truncated)?;
        if needs_section.kind != SECTION_VERSION_NEEDS {
            continue;
        }
        let strings = section(needs_section.link).ok_or_else(truncated)?.offset;
        // Elf64_Verneed: version u16, count u16, file u32, aux u32, next u32;
        // Elf64_Vernaux: hash u32, flags u16, other u16, name u32, next u32.
        let mut entry = needs_section.offset;
        for _ in 0..needs_section.info {
            let aux_count = u16_at(bytes, entry + 2).ok_or_else(truncated)?;
            let file = c_string(bytes, strings + u32_at(bytes, entry + 4).ok_or_else(truncated)? as usize).ok_or_else(truncated)?;
            let mut aux = entry + u32_at(bytes, entry + 8).ok_or_else(truncated)? as usize;
            for _ in 0..aux_count {
                let name = c_string(bytes, strings + u32_at(bytes, aux + 8).ok_or_else(truncated)? as usize).ok_or_else(truncated)?;
                needs.push((file.clone(), name));
                aux += u32_at(bytes, aux + 12).ok_or_else(truncated)? as usize;
            }
            let next = u32_at(bytes, entry + 12).ok_or_else(truncated)? as usize;
            if next == 0 {
                break;
            }
            entry += next;
        }
    }
    Ok(needs)
}

/// The newest `GLIBC_major.minor` among `needs`, as (major, minor).
pub fn newest_glibc(needs: &[(String, String)]) -> Option<(u32, u32)> {
    needs
        .iter()
        .filter_map(|(_, version)| {
            let (major, minor) = version.strip_prefix("GLIBC_")?.split_once('.')?;
            let minor = minor.split('.').next()?;
            Some((major.parse().ok()?, minor.parse().ok()?))
        })
        .max()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(all(target_os = "linux", target_env = "gnu", target_pointer_width = "64"))]
    #[test]
    fn this_test_binary_needs_glibc_versions_of_libc() {
        let bytes = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        let needs = version_needs(&bytes).unwrap();
        assert!(needs.iter().any(|(file, version)| file == "libc.so.6" && version.starts_with("GLIBC_2.")), "{needs:?}");
        let (major, minor) = newest_glibc(&needs).unwrap();
        assert!(major == 2 && minor >= 2, "{major}.{minor}");
    }

    #[test]
    fn versions_compare_as_numbers_not_text() {
        let needs: Vec<(String, String)> =
            ["GLIBC_2.9", "GLIBC_2.17", "GLIBC_2.2.5", "GCC_3.0", "GLIBC_PRIVATE"].iter().map(|v| ("libc.so.6".to_string(), v.to_string())).collect();
        assert_eq!(newest_glibc(&needs), Some((2, 17)));
    }

    #[test]
    fn other_files_are_refused() {
        assert!(version_needs(b"#!/bin/sh\n").unwrap_err().contains("not an ELF"));
        assert!(version_needs(b"\x7fELF\x01\x01").unwrap_err().contains("64-bit"));
        assert!(version_needs(b"\x7fELF\x02\x01\x01").unwrap_err().contains("truncated"));
    }
}
