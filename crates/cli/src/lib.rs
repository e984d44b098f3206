//! The `reflex-stance` command line, on clap. Each subcommand lives in its own module with
//! its options; this one only dispatches.

pub mod analysis;
pub mod cross_check;
pub mod cycle;
pub mod elf;
pub mod error;
pub mod importer;
pub mod merge;
pub mod options;
pub mod pack;
pub mod pack_command;
pub mod platform;
pub mod platforms;
pub mod portable;
pub mod progress;
pub mod pulse;
pub mod simulate;

use clap::error::ErrorKind;
use error::CliError;
use progress::Ui;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

/// The reflex-stance command line: the FMU, experiments on it, and the stability analysis
/// of the human-stance model.
#[derive(Parser)]
#[command(name = "reflex-stance", arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Commands,
    /// no progress bars on stderr (they are drawn only when stderr is a terminal; warnings
    /// are always printed)
    #[arg(long, short = 'q', global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Commands {
    Pack(pack_command::PackArgs),
    /// Print modelDescription.xml generated from the variable table
    ModelDescription {
        /// The ankle actuator's (ReflexAnkle.fmu; committed as modelDescription-ReflexAnkle.xml)
        #[arg(long)]
        ankle: bool,
    },
    /// Print the FMI 3.0 modelDescription.xml (modelDescription-fmi3.xml) from the same table
    ModelDescriptionFmi3 {
        /// The ankle actuator's (committed as modelDescription-ReflexAnkle-fmi3.xml)
        #[arg(long)]
        ankle: bool,
    },
    /// Print the model's parameters (name, symbol, unit, default, range) as Markdown
    Parameters,
    Pulse(pulse::PulseArgs),
    Simulate(simulate::SimulateArgs),
    Roots(analysis::RootsArgs),
    Chart(analysis::ChartArgs),
    Figures(analysis::FiguresArgs),
    Cycle(cycle::CycleArgs),
    CycleBranch(cycle::BranchArgs),
    CycleMap(cycle::MapArgs),
    /// Print a shell completion script (e.g. `reflex-stance completions bash > /etc/bash_completion.d/reflex-stance`)
    Completions {
        shell: clap_complete::Shell,
    },
}

/// Runs the command line; errors are printed to stderr with a non-zero exit: 2 without a
/// command, 1 for any other error (help on stdout, exit 0).
pub fn main(args: Vec<String>) -> ExitCode {
    let matches = Cli::command().try_get_matches_from(args).and_then(|m| Cli::from_arg_matches(&m));
    let cli = match matches {
        Ok(cli) => cli,
        Err(error) => {
            let _ = error.print();
            return match error.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => ExitCode::SUCCESS,
                ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => ExitCode::from(2),
                _ => ExitCode::from(1),
            };
        }
    };
    let ui = Ui::new(cli.quiet);
    let result: Result<(), CliError> = match &cli.command {
        Commands::Pack(options) => pack_command::run_pack(options, &ui).map_err(CliError::from),
        Commands::ModelDescription { ankle: false } => {
            print!("{}", reflex_sim::model_description::generate());
            Ok(())
        }
        Commands::ModelDescriptionFmi3 { ankle: false } => {
            print!("{}", reflex_sim::model_description3::generate());
            Ok(())
        }
        Commands::ModelDescriptionFmi3 { ankle: true } => {
            print!("{}", reflex_sim::model_description3::generate_for(&reflex_sim::model_description3::ANKLE));
            Ok(())
        }
        Commands::ModelDescription { ankle: true } => {
            print!("{}", reflex_sim::model_description::generate_for(&reflex_sim::ankle::DESCRIPTION));
            Ok(())
        }
        Commands::Parameters => emit(&reflex_model::params::markdown_table()),
        Commands::Pulse(options) => pulse::run_pulse(options).map_err(CliError::from),
        Commands::Simulate(options) => simulate::run_simulate(options),
        Commands::Roots(options) => analysis::run_roots(options, &ui),
        Commands::Chart(options) => analysis::run_chart(options),
        Commands::Figures(options) => analysis::run_figures(options, &ui),
        Commands::Cycle(options) => cycle::run_cycle(options),
        Commands::CycleBranch(options) => cycle::run_cycle_branch(options, &ui),
        Commands::CycleMap(options) => cycle::run_cycle_map(options, &ui),
        Commands::Completions { shell } => {
            clap_complete::generate(*shell, &mut Cli::command(), "reflex-stance", &mut std::io::stdout());
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

/// Writes to stdout; a closed pipe (`| head`) ends the output quietly instead of panicking.
pub(crate) fn emit(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::Stdout(e)),
    }
}

/// Writes `value` to stdout as pretty JSON (one object, a final newline).
pub(crate) fn emit_json(value: &impl serde::Serialize) -> Result<(), CliError> {
    emit(&(serde_json::to_string_pretty(value)? + "\n"))
}

/// A rightmost characteristic root as the commands print it ("a +- bj" or "a (real)", in
/// 1/s and rad/s) and the posture's verdict from its real part.
pub(crate) fn rightmost_root_and_verdict(re: f64, im: f64) -> (String, &'static str) {
    let root = if im.abs() > 0.0 { format!("{re:.4} +- {:.4}j", im.abs()) } else { format!("{re:.4} (real)") };
    (root, if re < 0.0 { "stable" } else { "unstable" })
}
