//! The `reflex-stance` command line. Each subcommand lives in its own module; this one only
//! dispatches.

pub mod analysis;
pub mod cross_check;
pub mod cycle;
pub mod elf;
pub mod importer;
pub mod merge;
pub mod options;
pub mod pack;
pub mod platform;
pub mod portable;
pub mod pulse;
pub mod simulate;

use std::process::ExitCode;

const USAGE: &str = "reflex-stance <command> [options]

commands:
  pack                 build target/fmu/ReflexStance.fmu (run through `cargo run --release -- pack`);
                       --portable (glibc 2.17), --merge A.fmu B.fmu -o OUT.fmu, --cross-check DIR
  model-description    print modelDescription.xml generated from the variable table
  parameters           print the model's parameters (name, symbol, unit, default, range) as Markdown
  pulse                pack the FMU, run the reference pulse experiment on it, write CSV and SVG
  simulate             the pulse experiment on the native simulation, with integrator statistics
  roots                rightmost characteristic roots of the upright equilibrium
  chart                fold and Hopf curves in the (kp, kv) plane
  figures              regenerate all figures of the paper into a directory
  cycle                the limit cycle (clonus) at one parameter point: period, Hz, amplitude, multipliers
  cycle-branch         continue the limit cycles from a Hopf point in kp, kv, tau or u; chart
  cycle-map            clonus frequency over region IV of the (kp, kv) plane, by stability (Fig. 6)

`reflex-stance <command> --help` for options.";

/// Runs the command line; errors are printed to stderr with a non-zero exit.
pub fn main(args: Vec<String>) -> ExitCode {
    let Some(command) = args.get(1) else {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    };
    // `<command> --help`: the usage, which the commands return as their error, is no error.
    let help_asked = args[2..].iter().any(|a| a == "-h" || a == "--help");
    let help_only = ["--help".to_string()];
    let rest = if help_asked { &help_only[..] } else { &args[2..] };
    let result = match command.as_str() {
        "pack" => pack::run_pack(rest),
        "model-description" if !rest.is_empty() && !help_asked => {
            Err(format!("model-description: unexpected arguments {rest:?}; usage: reflex-stance model-description"))
        }
        "model-description" => {
            print!("{}", reflex_sim::model_description::generate());
            Ok(())
        }
        "parameters" if !rest.is_empty() && !help_asked => {
            Err(format!("parameters: unexpected arguments {rest:?}; usage: reflex-stance parameters"))
        }
        "parameters" => emit(&reflex_model::params::markdown_table()),
        "pulse" => pulse::run_pulse(rest),
        "simulate" => simulate::run_simulate(rest),
        "roots" => analysis::run_roots(rest),
        "chart" => analysis::run_chart(rest),
        "figures" => analysis::run_figures(rest),
        "cycle" => cycle::run_cycle(rest),
        "cycle-branch" => cycle::run_cycle_branch(rest),
        "cycle-map" => cycle::run_cycle_map(rest),
        "-h" | "--help" | "help" => {
            println!("{USAGE}");
            Ok(())
        }
        other => Err(format!("unknown command `{other}`\n\n{USAGE}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(usage) if help_asked && command != "model-description" && command != "parameters" => {
            println!("{}", usage.trim_start_matches("usage: "));
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

/// Writes to stdout; a closed pipe (`| head`) ends the output quietly instead of panicking.
pub(crate) fn emit(text: &str) -> Result<(), String> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(format!("cannot write to stdout: {e}")),
    }
}

/// A rightmost characteristic root as the commands print it ("a +- bj" or "a (real)", in
/// 1/s and rad/s) and the posture's verdict from its real part.
pub(crate) fn rightmost_root_and_verdict(re: f64, im: f64) -> (String, &'static str) {
    let root = if im.abs() > 0.0 { format!("{re:.4} +- {:.4}j", im.abs()) } else { format!("{re:.4} (real)") };
    (root, if re < 0.0 { "stable" } else { "unstable" })
}
