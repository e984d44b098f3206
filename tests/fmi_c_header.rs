//! The exported C signatures equal the official FMI 2.0 ones: `tests/c/check_header.c`
//! includes the vendored official `fmi2Functions.h` and the header cbindgen wrote from the
//! Rust exports, and must compile with -Werror (see the C file for what that proves).
//! Negative controls show that the check bites: one changed parameter type, or one wrong
//! struct size, must fail the compile.

use reflex_stance::fmi2::ffi::*;
use std::mem::{offset_of, size_of};
use std::path::{Path, PathBuf};
use std::process::Command;

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh directory holding the header under test.
fn work_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("reflexstance-header-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The values the C side compares with its own `sizeof`, `offsetof` and enumerators.
fn rust_layout_defines() -> Vec<(String, usize)> {
    let mut d = vec![
        ("RS_SIZEOF_STATUS", size_of::<fmi2Status>()),
        ("RS_SIZEOF_TYPE", size_of::<fmi2Type>()),
        ("RS_SIZEOF_STATUS_KIND", size_of::<fmi2StatusKind>()),
        ("RS_SIZEOF_CALLBACKS", size_of::<fmi2CallbackFunctions>()),
        ("RS_OFFSET_LOGGER", offset_of!(fmi2CallbackFunctions, logger)),
        ("RS_OFFSET_ALLOCATE", offset_of!(fmi2CallbackFunctions, allocateMemory)),
        ("RS_OFFSET_FREE", offset_of!(fmi2CallbackFunctions, freeMemory)),
        ("RS_OFFSET_STEP_FINISHED", offset_of!(fmi2CallbackFunctions, stepFinished)),
        ("RS_OFFSET_ENVIRONMENT", offset_of!(fmi2CallbackFunctions, componentEnvironment)),
        ("RS_FMI2_OK", fmi2Status::fmi2OK as usize),
        ("RS_FMI2_WARNING", fmi2Status::fmi2Warning as usize),
        ("RS_FMI2_DISCARD", fmi2Status::fmi2Discard as usize),
        ("RS_FMI2_ERROR", fmi2Status::fmi2Error as usize),
        ("RS_FMI2_FATAL", fmi2Status::fmi2Fatal as usize),
        ("RS_FMI2_PENDING", fmi2Status::fmi2Pending as usize),
        ("RS_FMI2_COSIMULATION", fmi2Type::fmi2CoSimulation.0 as usize),
        ("RS_FMI2_MODEL_EXCHANGE", fmi2Type::fmi2ModelExchange.0 as usize),
        ("RS_FMI2_DO_STEP_STATUS", fmi2StatusKind::fmi2DoStepStatus.0 as usize),
        ("RS_FMI2_PENDING_STATUS", fmi2StatusKind::fmi2PendingStatus.0 as usize),
        ("RS_FMI2_LAST_SUCCESSFUL_TIME", fmi2StatusKind::fmi2LastSuccessfulTime.0 as usize),
        ("RS_FMI2_TERMINATED", fmi2StatusKind::fmi2Terminated.0 as usize),
    ];
    d.iter_mut().map(|(k, v)| (k.to_string(), *v)).collect()
}

/// Compiles check_header.c against `header_dir/ReflexStance.h`; returns success and stderr.
fn compile(header_dir: &Path, defines: &[(String, usize)]) -> (bool, String) {
    let target = env!("REFLEXSTANCE_TARGET");
    let compiler = cc::Build::new()
        .cargo_metadata(false)
        .target(target)
        .host(target)
        .opt_level(0)
        .try_get_compiler()
        .expect("a C compiler (cc) is needed for the header check");
    let mut command: Command = compiler.to_command();
    command
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic-errors", "-c"])
        .arg("-I")
        .arg(manifest_dir().join("tests/c"))
        .arg("-I")
        .arg(header_dir)
        .arg(manifest_dir().join("tests/c/check_header.c"))
        .arg("-o")
        .arg(header_dir.join("check_header.o"));
    for (name, value) in defines {
        command.arg(format!("-D{name}={value}"));
    }
    let output = command.output().expect("the C compiler runs");
    (output.status.success(), String::from_utf8_lossy(&output.stderr).into_owned())
}

#[test]
fn generated_header_matches_the_official_fmi2_declarations() {
    let dir = work_dir("ok");
    std::fs::write(dir.join("ReflexStance.h"), reflex_stance::fmi2::C_HEADER).unwrap();
    let (ok, stderr) = compile(&dir, &rust_layout_defines());
    assert!(ok, "the generated header does not match fmi2Functions.h:\n{stderr}");
}

#[test]
fn generated_header_declares_all_34_functions_and_the_check_covers_them() {
    let header = reflex_stance::fmi2::C_HEADER;
    let c_file = std::fs::read_to_string(manifest_dir().join("tests/c/check_header.c")).unwrap();
    for function in reflex_stance::fmi2::Function::ALL {
        let name = function.name();
        let declared = [" ", "*"].iter().any(|before| header.contains(&format!("{before}{name}(")));
        assert!(declared, "{name} missing from ReflexStance.h");
        assert!(c_file.contains(&format!("CHECK({name})")), "{name} not checked in check_header.c");
    }
    assert_eq!(c_file.matches("\nCHECK(fmi2").count(), 34);
}

#[test]
fn a_changed_parameter_type_fails_the_check() {
    let dir = work_dir("wrong-signature");
    let original = "fmi2Real communicationStepSize";
    assert!(reflex_stance::fmi2::C_HEADER.contains(original));
    let broken = reflex_stance::fmi2::C_HEADER.replace(original, "float communicationStepSize");
    std::fs::write(dir.join("ReflexStance.h"), broken).unwrap();
    let (ok, stderr) = compile(&dir, &rust_layout_defines());
    assert!(!ok, "a float step size in fmi2DoStep compiled: the check does not bite");
    assert!(stderr.contains("fmi2DoStep"), "the compiler should name fmi2DoStep:\n{stderr}");
}

#[test]
fn a_wrong_struct_size_fails_the_check() {
    let dir = work_dir("wrong-size");
    std::fs::write(dir.join("ReflexStance.h"), reflex_stance::fmi2::C_HEADER).unwrap();
    let mut defines = rust_layout_defines();
    defines.iter_mut().find(|(k, _)| k == "RS_SIZEOF_CALLBACKS").unwrap().1 += 8;
    let (ok, stderr) = compile(&dir, &defines);
    assert!(!ok, "a wrong fmi2CallbackFunctions size compiled: the check does not bite");
    assert!(stderr.contains("fmi2CallbackFunctions size"), "{stderr}");
}
