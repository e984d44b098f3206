//! The DLLs a Windows PE32+ library imports (its import directory, what `objdump -p` lists
//! as "DLL Name"): Windows loads the library only if it finds each of them, so an import
//! of mingw's `libgcc_s_seh-1.dll` or `libwinpthread-1.dll` would make the FMU fail on
//! every machine without mingw-w64.

fn u16_at(bytes: &[u8], at: usize) -> Option<usize> {
    Some(u16::from_le_bytes(bytes.get(at..at + 2)?.try_into().ok()?) as usize)
}

fn u32_at(bytes: &[u8], at: usize) -> Option<usize> {
    Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?) as usize)
}

/// The names of the DLLs `bytes` (a PE32+ file) imports, in the order of its import table.
pub fn imported_dlls(bytes: &[u8]) -> Result<Vec<String>, String> {
    let truncated = || "truncated PE file".to_string();
    if bytes.get(..2) != Some(b"MZ") {
        return Err("not a PE file (no MZ header)".into());
    }
    let pe = u32_at(bytes, 0x3c).ok_or_else(truncated)?;
    if bytes.get(pe..pe + 4) != Some(b"PE\0\0") {
        return Err("not a PE file (no PE signature)".into());
    }
    let sections = u16_at(bytes, pe + 6).ok_or_else(truncated)?;
    let optional_size = u16_at(bytes, pe + 20).ok_or_else(truncated)?;
    let optional = pe + 24;
    if u16_at(bytes, optional) != Some(0x20b) {
        return Err("not a 64-bit (PE32+) file".into());
    }
    // Data directory 1 (imports) of a PE32+ optional header.
    let import_rva = u32_at(bytes, optional + 112 + 8).ok_or_else(truncated)?;
    let section_table = optional + optional_size;
    let offset_of = |rva: usize| -> Option<usize> {
        (0..sections).find_map(|i| {
            let header = section_table + 40 * i;
            let (virtual_size, address) = (u32_at(bytes, header + 8)?, u32_at(bytes, header + 12)?);
            let (raw_size, raw) = (u32_at(bytes, header + 16)?, u32_at(bytes, header + 20)?);
            (address <= rva && rva < address + virtual_size.max(raw_size)).then(|| rva - address + raw)
        })
    };
    let mut names = Vec::new();
    if import_rva == 0 {
        return Ok(names);
    }
    let mut descriptor = offset_of(import_rva).ok_or("the import directory lies in no section")?;
    loop {
        let name_rva = u32_at(bytes, descriptor + 12).ok_or_else(truncated)?;
        if name_rva == 0 {
            return Ok(names);
        }
        let start = offset_of(name_rva).ok_or("an imported DLL's name lies in no section")?;
        let tail = bytes.get(start..).ok_or_else(truncated)?;
        let end = tail.iter().position(|&b| b == 0).ok_or_else(truncated)?;
        names.push(String::from_utf8_lossy(&tail[..end]).into_owned());
        descriptor += 20;
    }
}

/// Whether Windows itself ships `dll` (System32 of Windows 10/11; `api-ms-win-*` are API
/// sets the loader resolves to system DLLs).
pub fn is_system_dll(dll: &str) -> bool {
    const SYSTEM: [&str; 10] =
        ["kernel32.dll", "ntdll.dll", "msvcrt.dll", "advapi32.dll", "bcrypt.dll", "bcryptprimitives.dll", "userenv.dll", "ws2_32.dll", "user32.dll", "shell32.dll"];
    let lower = dll.to_ascii_lowercase();
    SYSTEM.contains(&lower.as_str()) || lower.starts_with("api-ms-win-")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn other_files_are_refused() {
        assert!(imported_dlls(b"\x7fELF").unwrap_err().contains("MZ"));
        assert!(imported_dlls(b"MZ").unwrap_err().contains("truncated"));
    }

    #[test]
    fn mingw_runtime_dlls_are_not_system_dlls() {
        assert!(is_system_dll("KERNEL32.dll") && is_system_dll("api-ms-win-core-synch-l1-2-0.dll"));
        assert!(!is_system_dll("libgcc_s_seh-1.dll") && !is_system_dll("libwinpthread-1.dll") && !is_system_dll("VCRUNTIME140.dll"));
    }
}
