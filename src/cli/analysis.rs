//! `roots`, `chart`, `figures` (land with the analysis work).

pub fn run_roots(_args: &[String]) -> Result<(), String> {
    Err("`roots` is not implemented yet".into())
}

pub fn run_chart(_args: &[String]) -> Result<(), String> {
    Err("`chart` is not implemented yet".into())
}

pub fn run_figures(_args: &[String]) -> Result<(), String> {
    Err("`figures` is not implemented yet".into())
}
