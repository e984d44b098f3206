//! Build script: reads the GUID from the committed modelDescription.xml (the FMU checks it
//! in fmi2Instantiate).

use std::path::Path;

fn guid_from_model_description(xml: &str) -> Option<String> {
    let start = xml.find("guid=\"")? + "guid=\"".len();
    let end = start + xml[start..].find('"')?;
    Some(xml[start..end].to_string())
}

fn main() {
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
}
