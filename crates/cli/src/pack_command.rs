//! The `pack` command: the FMU for this platform ([`super::pack`]), or `--portable`,
//! `--merge`, `--cross-check` ([`super::portable`], [`super::merge`], [`super::cross_check`]).
//! Apart from the packing itself, which those modules use, so that none of them depends on
//! another's command.

use super::pack::{default_fmu_path, pack_fmu, pack_fmu_with};
use reflex_sim::model_description::MODEL_IDENTIFIER;
use std::path::PathBuf;

const USAGE: &str = "reflex-stance pack [-o PATH]
         the FMU for this platform (binaries/linux64|darwin64|win64), default target/fmu/ReflexStance.fmu,
         and (without -o) the FMI 3.0 FMU target/fmu/fmi3/ReflexStance.fmu (binaries/x86_64-linux|...);
         beside each, the ankle actuator ReflexAnkle.fmu (FMI 2.0 and FMI 3.0) from the same library
       reflex-stance pack --portable [-o PATH]
         Linux: a linux64 binary that needs glibc 2.17 at most (manylinux2014), built with
         cargo-zigbuild and zig (installed from PyPI into a cache if missing),
         default target/fmu/portable/ReflexStance.fmu
       reflex-stance pack --all-platforms [-o DIR]
       reflex-stance pack --target T [--target T ...] [-o DIR]
         every FMU (ReflexStance, ReflexAnkle; FMI 2.0 and 3.0) with the binaries of x86-64 and
         aarch64 Linux (glibc 2.17), x86-64 Windows, x86-64 and aarch64 macOS, or of the targets
         T (x86_64-pc-windows-gnu or x86_64-windows, ...), cross-compiled here; default
         target/fmu/all-platforms/ (docs/platforms.md)
       reflex-stance pack --merge A.fmu B.fmu ... -o OUT.fmu
         one FMU with the binaries of FMUs of the same model built on different platforms
       reflex-stance pack --cross-check DIR
         the FMI Cross-Check package under DIR/fmus/2.0/cs/<platform>/ReflexStance/<version>/";

/// Build target/fmu/ReflexStance.fmu; --portable (glibc 2.17), --merge A.fmu B.fmu -o
/// OUT.fmu, --cross-check DIR.
#[derive(clap::Args)]
#[command(after_help = USAGE)]
pub struct PackArgs {
    /// where the FMU goes
    #[arg(short = 'o', long = "out", value_name = "PATH")]
    out: Option<PathBuf>,
    /// a linux64 binary that needs glibc 2.17 at most
    #[arg(long)]
    portable: bool,
    /// one FMU with the binaries of the FMUs given
    #[arg(long)]
    merge: bool,
    /// every FMU with the binaries of every platform (cross-compiled)
    #[arg(long)]
    all_platforms: bool,
    /// every FMU with the binaries of this target (repeatable)
    #[arg(long = "target", value_name = "T")]
    targets: Vec<String>,
    /// the FMI Cross-Check package under DIR
    #[arg(long)]
    cross_check: bool,
    /// the FMUs to merge, or the cross-check DIR
    #[arg(value_name = "FILE")]
    operands: Vec<PathBuf>,
}

/// What `pack` was asked to do.
#[derive(Debug, PartialEq)]
enum PackRequest {
    Host { out: Option<PathBuf> },
    Portable { out: Option<PathBuf> },
    Platforms { dir: Option<PathBuf>, targets: Vec<String> },
    Merge { inputs: Vec<PathBuf>, out: PathBuf },
    CrossCheck { dir: PathBuf },
}

fn parse(args: &PackArgs) -> Result<PackRequest, String> {
    let out = args.out.clone();
    let operands = args.operands.clone();
    let modes: Vec<&str> = [
        (args.portable, "--portable"),
        (args.merge, "--merge"),
        (args.cross_check, "--cross-check"),
        (args.all_platforms || !args.targets.is_empty(), if args.all_platforms { "--all-platforms" } else { "--target" }),
    ]
        .into_iter()
        .filter_map(|(given, name)| given.then_some(name))
        .collect();
    if let [first, second, ..] = modes[..] {
        return Err(format!("pack: {first} and {second} cannot be combined\n\n{USAGE}"));
    }
    let mode = modes.first().copied();
    let no_operands = |what: &str| {
        if operands.is_empty() {
            Ok(())
        } else {
            Err(format!("pack{what}: unexpected arguments {operands:?}\n\n{USAGE}"))
        }
    };
    match mode {
        None => no_operands("").map(|_| PackRequest::Host { out }),
        Some("--portable") => no_operands(" --portable").map(|_| PackRequest::Portable { out }),
        Some(mode @ ("--all-platforms" | "--target")) => {
            if args.all_platforms && !args.targets.is_empty() {
                return Err(format!("pack: --all-platforms and --target cannot be combined (--target chooses some)\n\n{USAGE}"));
            }
            no_operands(&format!(" {mode}")).map(|_| PackRequest::Platforms { dir: out, targets: args.targets.clone() })
        }
        Some("--merge") => {
            let out = out.ok_or_else(|| format!("pack --merge: the merged FMU needs -o OUT.fmu\n\n{USAGE}"))?;
            if operands.len() < 2 {
                return Err(format!("pack --merge: needs at least two FMUs to merge, got {}\n\n{USAGE}", operands.len()));
            }
            Ok(PackRequest::Merge { inputs: operands, out })
        }
        Some(_) => {
            if out.is_some() {
                return Err(format!("pack --cross-check: writes under DIR, takes no -o\n\n{USAGE}"));
            }
            match <[PathBuf; 1]>::try_from(operands) {
                Ok([dir]) => Ok(PackRequest::CrossCheck { dir }),
                Err(_) => Err(format!("pack --cross-check: needs one directory DIR\n\n{USAGE}")),
            }
        }
    }
}

pub fn run_pack(args: &PackArgs, ui: &super::progress::Ui) -> Result<(), String> {
    match parse(args)? {
        PackRequest::Host { out } => {
            let out = match out {
                Some(path) => path,
                None => default_fmu_path()?,
            };
            println!("packed {}", pack_fmu(&out)?.display());
            // The FMI 3.0 FMU beside it, with the same library (only for the default path:
            // `-o` names one file).
            if args.out.is_none() {
                println!("packed {}", super::pack::pack_fmu3(&super::pack::default_fmu3_path()?)?.display());
            }
            // The ankle actuator, from the same library, beside it.
            let ankle = out.with_file_name(format!("{}.fmu", reflex_sim::ankle::MODEL_IDENTIFIER));
            println!("packed {}", super::pack::pack_ankle_fmu(&ankle)?.display());
            if args.out.is_none() {
                println!("packed {}", super::pack::pack_ankle_fmu3(&super::pack::default_ankle_fmu3_path()?)?.display());
            }
        }
        PackRequest::Portable { out } => {
            let out = match out {
                Some(path) => path,
                None => default_fmu_path()?.parent().ok_or("no FMU directory")?.join("portable").join(format!("{MODEL_IDENTIFIER}.fmu")),
            };
            let library = super::portable::build_portable_library(ui)?;
            let path = pack_fmu_with(&out, &library, super::portable::PORTABLE_PLATFORM)?;
            println!("packed {} (binaries/linux64 needs glibc {} at most)", path.display(), super::portable::GLIBC_VERSION);
        }
        PackRequest::Platforms { dir, targets } => {
            let targets = super::platforms::targets_named(&targets)?;
            let dir = match dir {
                Some(dir) => dir,
                None => super::platforms::default_dir()?,
            };
            for line in super::platforms::pack_all(&dir, &targets, ui)? {
                println!("{line}");
            }
        }
        PackRequest::Merge { inputs, out } => {
            let folders = super::merge::merge_fmus(&inputs, &out)?;
            println!("merged {} FMUs into {}: binaries for {}", inputs.len(), out.display(), folders.join(", "));
        }
        PackRequest::CrossCheck { dir } => {
            let fmu = pack_fmu(&default_fmu_path()?)?;
            for line in super::cross_check::write_package(&fmu, &dir)? {
                println!("{line}");
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{PackArgs, PackRequest};
    use clap::{Args, FromArgMatches};
    use std::path::PathBuf;

    fn parse(text: &str) -> Result<PackRequest, String> {
        let command = PackArgs::augment_args(clap::Command::new("pack"));
        let matches = command.try_get_matches_from(std::iter::once("pack").chain(text.split_whitespace())).map_err(|e| e.to_string())?;
        super::parse(&PackArgs::from_arg_matches(&matches).map_err(|e| e.to_string())?)
    }

    #[test]
    fn the_pack_modes_parse() {
        assert_eq!(parse("").unwrap(), PackRequest::Host { out: None });
        assert_eq!(parse("-o x.fmu").unwrap(), PackRequest::Host { out: Some("x.fmu".into()) });
        assert_eq!(parse("--portable -o p.fmu").unwrap(), PackRequest::Portable { out: Some("p.fmu".into()) });
        assert_eq!(
            parse("--merge a.fmu b.fmu -o out.fmu").unwrap(),
            PackRequest::Merge { inputs: vec![PathBuf::from("a.fmu"), PathBuf::from("b.fmu")], out: "out.fmu".into() }
        );
        assert_eq!(parse("--cross-check xc").unwrap(), PackRequest::CrossCheck { dir: "xc".into() });
        assert_eq!(parse("--all-platforms").unwrap(), PackRequest::Platforms { dir: None, targets: vec![] });
        assert_eq!(
            parse("--target x86_64-windows --target aarch64-linux -o d").unwrap(),
            PackRequest::Platforms { dir: Some("d".into()), targets: vec!["x86_64-windows".into(), "aarch64-linux".into()] }
        );
    }

    #[test]
    fn wrong_pack_arguments_say_what_is_wrong() {
        for (text, expected) in [
            ("--merge a.fmu b.fmu", "needs -o"),
            ("--merge a.fmu -o o.fmu", "at least two"),
            ("--portable --merge a b -o c", "cannot be combined"),
            ("--portable --all-platforms", "cannot be combined"),
            ("--all-platforms --target x86_64-windows", "cannot be combined"),
            ("--all-platforms stray", "unexpected arguments"),
            ("--cross-check", "one directory"),
            ("--cross-check a b", "one directory"),
            ("--cross-check d -o x", "no -o"),
            ("stray", "unexpected arguments"),
            ("-o", "a value is required"),
            ("--fast", "unexpected argument '--fast'"),
        ] {
            let message = parse(text).unwrap_err();
            assert!(message.contains(expected), "`{text}`: {message}");
        }
    }
}
