//! `pack`: builds `target/fmu/ReflexStance.fmu` from the release cdylib next to this
//! executable (in the platform folder of the host: [`super::platform`]), the generated
//! modelDescription.xml, the repository's `resources/` and a generated
//! `documentation/index.html`; beside it the FMI 3.0 FMU `target/fmu/fmi3/ReflexStance.fmu`
//! with the same library ([`pack_fmu3`]), and the ankle actuator's ReflexAnkle.fmu in both
//! (`target/fmu/ReflexAnkle.fmu`, [`pack_ankle_fmu`]; `target/fmu/fmi3/ReflexAnkle.fmu`,
//! [`pack_ankle_fmu3`]). The `pack` command and its modes (`--portable`, `--merge`, `--cross-check`) are in
//! [`super::pack_command`].

use super::platform::{cargo_library_file_name, host_platform, Platform};
use reflex_sim::model_description::{self, xml_escape, MODEL_IDENTIFIER};
use reflex_sim::variables::{Binding, Causality, VARIABLES};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use zip::write::SimpleFileOptions;

/// Where the repository's `resources/` folder is (packed into the FMU).
const RESOURCES_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../resources");

/// The cargo profile directory this executable runs from (e.g. `target/release`).
pub(crate) fn profile_dir() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate this executable: {e}"))?;
    let dir = exe.parent().ok_or("executable has no parent directory")?;
    // `cargo test` runs binaries from target/<profile>/deps.
    Ok(if dir.ends_with("deps") { dir.parent().unwrap_or(dir).to_path_buf() } else { dir.to_path_buf() })
}

/// Default location of the packed FMU: `target/fmu/ReflexStance.fmu`.
pub fn default_fmu_path() -> Result<PathBuf, String> {
    let profile = profile_dir()?;
    let target = profile.parent().ok_or("profile directory has no parent")?;
    Ok(target.join("fmu").join(format!("{MODEL_IDENTIFIER}.fmu")))
}

fn shared_library() -> Result<PathBuf, String> {
    // Built as this crate's dependency (`cargo run -- pack`), the cdylib stays in deps/; built
    // as a workspace member (`cargo build --workspace`), cargo also copies it up. The newer
    // one is this build's.
    let profile = profile_dir()?;
    let candidates = [profile.join("deps").join(cargo_library_file_name()), profile.join(cargo_library_file_name())];
    let modified = |path: &Path| std::fs::metadata(path).and_then(|m| m.modified()).ok();
    candidates
        .iter()
        .filter(|path| path.is_file())
        .max_by_key(|path| modified(path))
        .cloned()
        .ok_or_else(|| {
            format!("{} not found: build the library first (`cargo run --release -- pack` does)", candidates[1].display())
        })
}

/// Lists files under `dir` recursively, sorted, as paths relative to `dir`.
fn files_under(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(current) = pending.pop() {
        let entries = std::fs::read_dir(&current).map_err(|e| format!("{}: {e}", current.display()))?;
        for entry in entries {
            let path = entry.map_err(|e| e.to_string())?.path();
            if path.is_dir() {
                pending.push(path);
            } else {
                out.push(path.strip_prefix(dir).map_err(|e| e.to_string())?.to_path_buf());
            }
        }
    }
    out.sort();
    Ok(out)
}

/// `documentation/index.html`: what the model is, every variable with its unit, how to run it.
pub fn documentation_html() -> String {
    let mut rows = String::new();
    for v in VARIABLES {
        let causality = match v.causality {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculated parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        };
        let start = match (v.binding, v.start()) {
            (Binding::Param(_) | Binding::Input(_), Some(s)) => format!("{s}"),
            _ => String::new(),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            xml_escape(v.name),
            causality,
            v.variability,
            xml_escape(if v.unit.is_empty() { "1" } else { v.unit }),
            start,
            xml_escape(v.description)
        ));
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{id}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}td,th{{padding:2px 8px;border-bottom:1px solid #ddd;text-align:left}}</style>
</head><body>
<h1>{id} {version}</h1>
<p>Human stance as an inverted pendulum held by a tibialis anterior and a soleus Hill-type muscle
in each leg, with reflex feedback of muscle length (gain <code>kp</code>, 1/m), velocity
(<code>kv</code>, s/m) and force (<code>kf</code>, 1/N) through a time delay <code>tau</code> (s):
Verdaasdonk, Koopman, van Gils, van der Helm, "Bifurcation and stability analysis in
musculoskeletal systems: a study in human stance", Biological Cybernetics (2004), Appendix A,
with the tanh smoothing of Appendix B (steepness <code>SC</code>). The model is a delay
differential equation with six states; the FMU integrates it with DOPRI5 (explicit, order 5) while
it is not stiff and the L-stable linearly implicit Rosenbrock method ROS34PW2 while it is, with error
control (tolerance from <code>fmi2SetupExperiment</code>, default 1e-5, errors of about the tolerance times the motion; above 1e-2 it is held at 1e-2, below 1e-12 at 1e-12,
with a warning). <code>tau</code> is 0 (no delay) or up to 1 s; <code>theta_fall</code> at most pi/2
rad.</p>
<p>At initialization the muscles start at the upright equilibrium for <code>u</code> and
<code>kf</code> (the angle at <code>theta_0</code>, the velocity at <code>omega_0</code>); the history
before the start time is this initial state. Drive the perturbation moment <code>M_p</code> (N.m)
and read the sway <code>theta</code> (rad). <code>kp</code>, <code>kv</code>, <code>kf</code>,
<code>u</code> are tunable during the run. The calculated parameters <code>lambda_re</code>,
<code>lambda_im</code> report the rightmost characteristic root of the upright equilibrium,
<code>kp_min</code> the fold gain (NaN with <code>fmi2OK</code> and the reason logged as a warning where
the reflexes cannot act, e.g. <code>u</code> = 0), <code>K_ankle</code> the total static ankle
stiffness. Where the excitation sits exactly on its clip at the equilibrium (<code>u</code> = 1
or <code>u</code> = <code>a_min</code> with <code>kf</code> = 0) no linearisation exists and all
four are NaN with <code>fmi2OK</code> and the reason, as they are for <code>SC</code> above
about 1e9 (the rounding of the equilibrium, amplified by the switch, would move the roots);
the simulation is unaffected.
When |theta| reaches <code>theta_fall</code> the body has fallen: <code>fmi2DoStep</code> returns
<code>fmi2Discard</code> and <code>fmi2Terminated</code> is true.</p>
<h2>Coupling with other models</h2>
<p><code>M_p</code> is held between communication points (discrete: a table of pushes is a
table of steps). A coupled model's moment goes to <code>M_ext</code> (N.m, added to
<code>M_p</code>), which like <code>du_ta</code> and <code>du_sol</code> is continuous
(<code>canInterpolateInputs</code>): first and second time derivatives set with
<code>fmi2SetRealInputDerivatives</code> at a communication point make the input the Taylor
polynomial about that point, until the input is set again (a new value without derivatives at a
later point is held). <code>fmi2GetRealOutputDerivatives</code> gives the first and second time
derivatives of every output (<code>maxOutputDerivativeOrder</code> = 2), exact for the model, with
the inputs as set at the current point. A master extrapolating with derivatives of order p
couples with an error of order h<sup>p+1</sup>.</p>
<h2>Example (fmpy)</h2>
<pre>from fmpy import simulate_fmu
import numpy as np
sig = np.array([(0.0, 0.0), (1.0, 10.0), (1.1, 0.0)], dtype=[('time', float), ('M_p', float)])
res = simulate_fmu('{id}.fmu', fmi_type='CoSimulation', stop_time=10, output_interval=1e-3,
                   start_values={{'kp': 50, 'kv': 10}}, input=sig, output=['theta', 'omega', 'F_sol'])</pre>
<h2>Variables</h2>
<table><tr><th>name</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}</table>
</body></html>
"#,
        id = MODEL_IDENTIFIER,
        version = env!("CARGO_PKG_VERSION"),
        rows = rows
    )
}

fn read_library(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("reading the library {}: {e}", path.display()))
}

/// An FMU being written: a zip archive whose entries are deflated in the order added (every
/// FMU here is written by this one writer). It is written to a file of its own beside `out`
/// and renamed onto `out` when complete, so that a command reading the FMU while another
/// packs it (`pulse` packs before it runs: two at once, or the tests in parallel) never
/// opens a half-written archive.
struct FmuArchive {
    out: PathBuf,
    partial: PathBuf,
    zip: Option<zip::ZipWriter<File>>,
}

impl FmuArchive {
    fn create(out: &Path) -> Result<FmuArchive, String> {
        static SERIAL: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        if let Some(parent) = out.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        let name = out.file_name().map_or_else(|| "fmu".into(), |n| n.to_string_lossy().into_owned());
        let serial = SERIAL.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let partial = out.with_file_name(format!(".{name}.{}.{serial}.partial", std::process::id()));
        let file = File::create(&partial).map_err(|e| format!("{}: {e}", partial.display()))?;
        Ok(FmuArchive { out: out.to_path_buf(), partial, zip: Some(zip::ZipWriter::new(file)) })
    }

    fn zip(&mut self) -> &mut zip::ZipWriter<File> {
        self.zip.as_mut().expect("an archive is written until finish takes it")
    }

    fn add(&mut self, name: &str, bytes: &[u8]) -> Result<(), String> {
        let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        self.zip().start_file(name, options).map_err(|e| format!("zip {name}: {e}"))?;
        self.zip().write_all(bytes).map_err(|e| format!("zip {name}: {e}"))
    }

    /// Every file under the repository's `resources/` as `resources/...`.
    fn add_resources(&mut self) -> Result<(), String> {
        let resources = Path::new(RESOURCES_DIR);
        if resources.is_dir() {
            for relative in files_under(resources)? {
                let bytes = std::fs::read(resources.join(&relative)).map_err(|e| e.to_string())?;
                self.add(&format!("resources/{}", relative.to_string_lossy()), &bytes)?;
            }
        }
        Ok(())
    }

    fn finish(mut self) -> Result<PathBuf, String> {
        let zip = self.zip.take().expect("finished once");
        let written = zip.finish().map_err(|e| format!("zip: {e}")).and_then(|_| {
            std::fs::rename(&self.partial, &self.out).map_err(|e| format!("{} -> {}: {e}", self.partial.display(), self.out.display()))
        });
        if written.is_err() {
            let _ = std::fs::remove_file(&self.partial);
        }
        written.map(|()| self.out.clone())
    }
}

impl Drop for FmuArchive {
    /// An archive not finished (an error on the way) leaves no partial file behind.
    fn drop(&mut self) {
        if self.zip.is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// Writes the FMU with the library built next to this executable, for the host platform,
/// to `out` and returns its path.
pub fn pack_fmu(out: &Path) -> Result<PathBuf, String> {
    pack_fmu_with(out, &shared_library()?, host_platform()?)
}

/// Writes the FMU with `library` as its binary for `platform` to `out`.
pub fn pack_fmu_with(out: &Path, library: &Path, platform: Platform) -> Result<PathBuf, String> {
    let xml = model_description::generate();
    if model_description::generated_guid() != reflex_stance::fmi2::GUID {
        return Err(format!(
            "modelDescription.xml at the repository root is stale (GUID {} compiled in, {} generated): \
             run `cargo run --release -- model-description > modelDescription.xml` and rebuild",
            reflex_stance::fmi2::GUID,
            model_description::generated_guid()
        ));
    }
    let library = read_library(library)?;
    let mut archive = FmuArchive::create(out)?;
    archive.add("modelDescription.xml", xml.as_bytes())?;
    archive.add(&platform.binary_path(MODEL_IDENTIFIER), &library)?;
    archive.add("documentation/index.html", documentation_html().as_bytes())?;
    archive.add_resources()?;
    archive.finish()
}

/// FMI 3.0's platform tuple of the host (`<arch>-<os>`, FMI 3.0 2.5.1.4.1), e.g. x86_64-linux.
pub fn fmi3_platform_tuple() -> Result<String, String> {
    let arch = match std::env::consts::ARCH {
        a @ ("x86_64" | "aarch64" | "x86") => a,
        other => return Err(format!("FMI 3.0 names no platform tuple for the architecture {other}")),
    };
    let os = match std::env::consts::OS {
        "linux" => "linux",
        "macos" => "darwin",
        "windows" => "windows",
        other => return Err(format!("FMI 3.0 names no platform tuple for the system {other}")),
    };
    Ok(format!("{arch}-{os}"))
}

/// Default location of the FMI 3.0 FMU: `target/fmu/fmi3/ReflexStance.fmu`.
pub fn default_fmu3_path() -> Result<PathBuf, String> {
    let fmu2 = default_fmu_path()?;
    let dir = fmu2.parent().ok_or("no FMU directory")?;
    Ok(dir.join("fmi3").join(format!("{MODEL_IDENTIFIER}.fmu")))
}

/// `documentation/index.html` of the FMI 3.0 FMU: the FMI 2 page with what differs first.
pub fn documentation3_html() -> String {
    let note = "<p><b>This is the FMI 3.0 Co-Simulation FMU</b> (the same library and numbers as the FMI 2.0 one). \
The text below names the FMI 2 functions; in FMI 3: <code>fmi3EnterInitializationMode</code> takes the experiment, \
values are <code>Float64</code> (<code>fmi3GetFloat64</code>, <code>fmi3SetFloat64</code>), output derivatives come from \
<code>fmi3GetOutputDerivatives</code>, and inputs are held over a step (FMI 3 has no input derivatives). \
When the body falls, <code>fmi3DoStep</code> returns <code>fmi3OK</code> with <code>terminateSimulation = true</code> and \
<code>lastSuccessfulTime</code> at the fall; with <code>earlyReturnAllowed</code> it returns there early \
(<code>earlyReturn = true</code>). Call <code>fmi3Terminate</code> next. The independent variable <code>time</code> (s) \
has value reference 1000000.</p>\n";
    documentation_html().replacen("</h1>\n", &format!("</h1>\n{note}"), 1)
}

/// Writes the FMI 3.0 FMU with the library built next to this executable to `out`.
pub fn pack_fmu3(out: &Path) -> Result<PathBuf, String> {
    pack_fmu3_with(out, &shared_library()?, &fmi3_platform_tuple()?)
}

/// Writes the FMI 3.0 FMU with `library` in `binaries/<tuple>/` to `out`: the same library
/// as the FMI 2.0 FMU's (it exports both interfaces).
pub fn pack_fmu3_with(out: &Path, library: &Path, tuple: &str) -> Result<PathBuf, String> {
    use reflex_sim::model_description3;
    if model_description3::generated_token() != reflex_stance::fmi3::TOKEN {
        return Err(format!(
            "modelDescription-fmi3.xml at the repository root is stale (token {} compiled in, {} generated): \
             run `cargo run --release -- model-description-fmi3 > modelDescription-fmi3.xml` and rebuild",
            reflex_stance::fmi3::TOKEN,
            model_description3::generated_token()
        ));
    }
    let library = read_library(library)?;
    let mut archive = FmuArchive::create(out)?;
    archive.add("modelDescription.xml", model_description3::generate().as_bytes())?;
    archive.add(&format!("binaries/{tuple}/{MODEL_IDENTIFIER}{}", std::env::consts::DLL_SUFFIX), &library)?;
    archive.add("documentation/index.html", documentation3_html().as_bytes())?;
    archive.add_resources()?;
    archive.finish()
}

/// Writes ReflexAnkle.fmu (the ankle actuator: reflex_sim::ankle) to `out` with the library
/// built next to this executable: the same binary as ReflexStance.fmu's, under the ankle's
/// modelIdentifier (the library picks the model by the GUID at fmi2Instantiate).
pub fn pack_ankle_fmu(out: &Path) -> Result<PathBuf, String> {
    let description = &reflex_sim::ankle::DESCRIPTION;
    let xml = model_description::generate_for(description);
    if model_description::guid_for(description) != reflex_stance::fmi2::ANKLE_GUID {
        return Err(format!(
            "modelDescription-ReflexAnkle.xml at the repository root is stale (GUID {} compiled in, {} generated): \
             run `cargo run --release -- model-description --ankle > modelDescription-ReflexAnkle.xml` and rebuild",
            reflex_stance::fmi2::ANKLE_GUID,
            model_description::guid_for(description)
        ));
    }
    let library = read_library(&shared_library()?)?;
    let mut archive = FmuArchive::create(out)?;
    archive.add("modelDescription.xml", xml.as_bytes())?;
    archive.add(&host_platform()?.binary_path(description.model_identifier), &library)?;
    archive.add("documentation/index.html", ankle_documentation_html().as_bytes())?;
    archive.finish()
}

/// Default location of the FMI 3.0 ankle actuator FMU: `target/fmu/fmi3/ReflexAnkle.fmu`.
pub fn default_ankle_fmu3_path() -> Result<PathBuf, String> {
    Ok(default_fmu3_path()?.with_file_name(format!("{}.fmu", reflex_sim::ankle::MODEL_IDENTIFIER)))
}

/// Writes the FMI 3.0 ReflexAnkle.fmu to `out`: the ankle's FMI 3 description
/// (`model_description3::ANKLE`, the same table as its FMI 2 one) and the same library as
/// every other FMU here, under the ankle's modelIdentifier in `binaries/<tuple>/`
/// (fmi3InstantiateCoSimulation picks the model by the instantiation token).
pub fn pack_ankle_fmu3(out: &Path) -> Result<PathBuf, String> {
    use reflex_sim::model_description3::{generate_for, token_for, ANKLE};
    if token_for(&ANKLE) != reflex_stance::fmi3::ANKLE_TOKEN {
        return Err(format!(
            "modelDescription-ReflexAnkle-fmi3.xml at the repository root is stale (token {} compiled in, {} generated): \
             run `cargo run --release -- model-description-fmi3 --ankle > modelDescription-ReflexAnkle-fmi3.xml` and rebuild",
            reflex_stance::fmi3::ANKLE_TOKEN,
            token_for(&ANKLE)
        ));
    }
    let library = read_library(&shared_library()?)?;
    let mut archive = FmuArchive::create(out)?;
    archive.add("modelDescription.xml", generate_for(&ANKLE).as_bytes())?;
    let binary = format!("binaries/{}/{}{}", fmi3_platform_tuple()?, ANKLE.base.model_identifier, std::env::consts::DLL_SUFFIX);
    archive.add(&binary, &library)?;
    archive.add("documentation/index.html", ankle_documentation3_html().as_bytes())?;
    archive.finish()
}

/// The FMI 3.0 ReflexAnkle.fmu's page: the FMI 2 one with what differs first.
fn ankle_documentation3_html() -> String {
    let note = "<p><b>This is the FMI 3.0 Co-Simulation FMU</b> (the same library, table and numbers as the FMI 2.0 \
ReflexAnkle.fmu). The text below names the FMI 2 functions; in FMI 3: <code>fmi3EnterInitializationMode</code> takes the \
experiment, values are <code>Float64</code> (<code>fmi3GetFloat64</code>, <code>fmi3SetFloat64</code>), output derivatives \
come from <code>fmi3GetOutputDerivatives</code>, and <b>inputs are held over a step</b>: FMI 3 has no input derivatives, so \
the coupling error falls linearly with the step (as the FMI 2 FMU's without input derivatives). The actuator cannot fall: \
every <code>fmi3DoStep</code> ends where it was asked to. The independent variable <code>time</code> (s) has value \
reference 1000000.</p>\n";
    ankle_documentation_html().replacen("</h1>\n", &format!("</h1>\n{note}"), 1)
}

/// ReflexAnkle.fmu's `documentation/index.html`: the coupling contract and the variables.
fn ankle_documentation_html() -> String {
    let mut rows = String::new();
    for v in reflex_sim::ankle::VARIABLES {
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td></tr>\n",
            xml_escape(v.name),
            v.causality,
            v.variability,
            xml_escape(if v.unit.is_empty() { "1" } else { v.unit }),
            xml_escape(v.description)
        ));
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>ReflexAnkle</title></head><body>
<h1>ReflexAnkle {version}</h1>
<p>The tibialis anterior and soleus of both legs with activation and contraction dynamics and
delayed reflex feedback of muscle length, velocity and force (Verdaasdonk et al., Appendix A; the
same model code as ReflexStance.fmu, without the pendulum), as an actuator for another body model.
Connect the body's ankle angle to <code>theta</code> (rad, forward positive) and its angular
velocity to <code>omega</code> (rad/s), and apply <code>M_mus</code> (N.m, both legs, positive tilts
forward) to the body's ankle joint. <code>M_mus</code>, <code>F_ta</code>, <code>F_sol</code> depend
directly on <code>theta</code> (the tendons): read them after setting <code>theta</code> at a
communication point. Set the first and second derivatives of <code>theta</code> and <code>omega</code>
(fmi2SetRealInputDerivatives) to let the FMU follow the body within a step: the coupling error then
falls as the square (or faster) of the step instead of linearly. The delayed reflexes see the inputs
as received (held or polynomial, piece by piece), kept in the FMU state. At initialization each
muscle is at isometric rest at the initial <code>theta</code>; before the start the inputs are
constant. See docs/coupling.md of the repository.</p>
<table><tr><th>name</th><th>causality</th><th>variability</th><th>unit</th><th>description</th></tr>
{rows}</table></body></html>
"#,
        version = env!("CARGO_PKG_VERSION"),
    )
}
