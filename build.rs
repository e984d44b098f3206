//! Build script: reads the GUIDs and FMI 3 instantiation tokens from the committed
//! modelDescription*.xml files (the FMU checks them in fmi2Instantiate and
//! fmi3InstantiateCoSimulation), and writes the C header `$OUT_DIR/ReflexStance.h` from the
//! `extern "C"` exports with cbindgen.

use std::path::Path;

fn guid_from_model_description(xml: &str) -> Option<String> {
    let start = xml.find("guid=\"")? + "guid=\"".len();
    let end = start + xml[start..].find('"')?;
    Some(xml[start..end].to_string())
}

fn attribute(xml: &str, name: &str) -> Option<String> {
    let key = format!("{name}=\"");
    let start = xml.find(&key)? + key.len();
    let end = start + xml[start..].find('"')?;
    Some(xml[start..end].to_string())
}

fn main() {
    // macOS: the library's install name (LC_ID_DYLIB) is where a program linking it would
    // look, by default the build directory's absolute path; an FMU is only ever dlopen'ed by
    // its path, so a neutral @rpath name keeps build paths out of the shipped binary.
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("macos") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-install_name,@rpath/libreflex_stance.dylib");
    }
    let manifest_dir = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let md_path = Path::new(&manifest_dir).join("modelDescription.xml");
    println!("cargo:rerun-if-changed={}", md_path.display());
    let guid = std::fs::read_to_string(&md_path)
        .ok()
        .and_then(|xml| guid_from_model_description(&xml))
        .unwrap_or_else(|| {
            println!("cargo:warning=modelDescription.xml missing or without guid: run `reflex-stance model-description > modelDescription.xml`");
            "{00000000-0000-0000-0000-000000000000}".to_string()
        });
    println!("cargo:rustc-env=REFLEXSTANCE_GUID={guid}");
    // The ankle actuator (ReflexAnkle.fmu), hosted by the same library.
    let ankle_path = Path::new(&manifest_dir).join("modelDescription-ReflexAnkle.xml");
    println!("cargo:rerun-if-changed={}", ankle_path.display());
    let ankle_guid = std::fs::read_to_string(&ankle_path)
        .ok()
        .and_then(|xml| guid_from_model_description(&xml))
        .unwrap_or_else(|| {
            println!("cargo:warning=modelDescription-ReflexAnkle.xml missing or without guid: run `reflex-stance model-description --ankle > modelDescription-ReflexAnkle.xml`");
            "{00000000-0000-0000-0000-000000000001}".to_string()
        });
    println!("cargo:rustc-env=REFLEXANKLE_GUID={ankle_guid}");

    // The FMI 3 glue checks the instantiation token of the committed FMI 3 description.
    let md3_path = Path::new(&manifest_dir).join("modelDescription-fmi3.xml");
    println!("cargo:rerun-if-changed={}", md3_path.display());
    let token = std::fs::read_to_string(&md3_path)
        .ok()
        .and_then(|xml| attribute(&xml, "instantiationToken"))
        .unwrap_or_else(|| {
            println!("cargo:warning=modelDescription-fmi3.xml missing or without instantiationToken: run `reflex-stance model-description-fmi3 > modelDescription-fmi3.xml`");
            "{00000000-0000-0000-0000-000000000000}".to_string()
        });
    println!("cargo:rustc-env=REFLEXSTANCE_FMI3_TOKEN={token}");
    let ankle3_path = Path::new(&manifest_dir).join("modelDescription-ReflexAnkle-fmi3.xml");
    println!("cargo:rerun-if-changed={}", ankle3_path.display());
    let ankle_token = std::fs::read_to_string(&ankle3_path)
        .ok()
        .and_then(|xml| attribute(&xml, "instantiationToken"))
        .unwrap_or_else(|| {
            println!("cargo:warning=modelDescription-ReflexAnkle-fmi3.xml missing or without instantiationToken: run `reflex-stance model-description-fmi3 --ankle > modelDescription-ReflexAnkle-fmi3.xml`");
            "{00000000-0000-0000-0000-000000000001}".to_string()
        });
    println!("cargo:rustc-env=REFLEXANKLE_FMI3_TOKEN={ankle_token}");

    // The header compile test (tests/fmi_c_header.rs) asks the cc crate for the compiler
    // of this target.
    println!("cargo:rustc-env=REFLEXSTANCE_TARGET={}", std::env::var("TARGET").expect("cargo sets TARGET"));
    write_c_header(Path::new(&manifest_dir));
}

/// Types the official FMI headers define as enums and structs: the generated header uses
/// their names and leaves the definitions to `fmi2FunctionTypes.h`, which it includes (a C
/// compiler accepts an identical `typedef` twice, but not a second enum or struct). The
/// plain typedefs (fmi2Real, fmi2Boolean, ...) are written out, so a Rust type of the
/// wrong width would clash with the official typedef at compile time.
const TYPES_FROM_OFFICIAL_HEADERS: &[&str] = &[
    "fmi2Status",
    "fmi2Type",
    "fmi2StatusKind",
    "fmi2CallbackFunctions",
    "fmi2CallbackLogger",
    "fmi2CallbackAllocateMemory",
    "fmi2CallbackFreeMemory",
    "fmi2StepFinished",
    "fmi2True",
    "fmi2False",
];

fn write_c_header(manifest_dir: &Path) {
    let sources = [manifest_dir.join("src/fmi2/ffi.rs"), manifest_dir.join("src/fmi2/exports.rs")];
    for source in &sources {
        println!("cargo:rerun-if-changed={}", source.display());
    }
    let config = cbindgen::Config {
        language: cbindgen::Language::C,
        header: Some(
            "/* ReflexStance: FMI 2.0 Co-Simulation functions exported by the Rust crate reflex-stance.\n   \
             Include the official fmi2TypesPlatform.h and fmi2FunctionTypes.h on the include path. */"
                .to_string(),
        ),
        include_guard: Some("REFLEXSTANCE_H".to_string()),
        autogen_warning: Some("/* Generated by cbindgen from src/fmi2/exports.rs: do not edit. */".to_string()),
        includes: vec!["fmi2TypesPlatform.h".to_string(), "fmi2FunctionTypes.h".to_string()],
        sys_includes: vec!["stddef.h".to_string()],
        no_includes: true,
        usize_is_size_t: true,
        cpp_compat: true,
        documentation: true,
        export: cbindgen::ExportConfig {
            exclude: TYPES_FROM_OFFICIAL_HEADERS.iter().map(|s| s.to_string()).collect(),
            ..Default::default()
        },
        ..Default::default()
    };
    let out_dir = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    let header_path = Path::new(&out_dir).join("ReflexStance.h");
    let mut builder = cbindgen::Builder::new().with_config(config);
    for source in &sources {
        builder = builder.with_src(source);
    }
    match builder.generate() {
        Ok(bindings) => {
            bindings.write_to_file(&header_path);
        }
        Err(error) => panic!("cbindgen could not write ReflexStance.h: {error}"),
    }
}
