//! `supertwist`: argument parsing, and nothing else.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use supertwist_lab::{LabError, build, builtin, output, run_all, table};

#[derive(Parser, Debug)]
#[command(
    name = "supertwist",
    version,
    about = "Super-twisting and RBF-network sliding-mode control of a flexible-joint robot: the paper's experiment, and yours"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Runs the paper's experiment (a built-in scenario) and writes metrics.json and CSVs.
    Paper {
        /// Which built-in scenario: `paper` (SPEC §6, the default) or `nominal`.
        #[arg(long, default_value = "paper")]
        scenario: String,
        /// Output directory (default: out/<scenario>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace the output directory even if it is not a supertwist output.
        #[arg(long)]
        force: bool,
        /// Worker threads (0: every core).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("supertwist: {e}");
            match e.downcast_ref::<LabError>() {
                Some(l) if l.is_usage() => ExitCode::from(2),
                _ => ExitCode::from(1),
            }
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Paper {
            scenario,
            out,
            force,
            jobs,
        } => {
            let Some(spec) = builtin(&scenario) else {
                let names: Vec<_> = supertwist_lab::BUILTINS.iter().map(|b| b.name).collect();
                return Err(LabError::Invalid {
                    origin: "--scenario".into(),
                    path: scenario,
                    message: format!("no such built-in scenario (allowed: {})", names.join(", ")),
                }
                .into());
            };
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(&spec.name));
            output::check_destination(&out, force)?;
            let origin = format!("scenarios/{}.toml", spec.name);
            let jobs_list = build(&spec, &origin, 0, &[])?;
            let results = run_all(&jobs_list, true, jobs);
            output::write_outputs(&out, &spec, &results, force)?;
            print!("{}", table::metrics_table(&results));
            println!("wrote {}", out.join(output::MARKER).display());
            Ok(())
        }
    }
}
