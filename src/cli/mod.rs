//! The command-line interface. Exit codes (documented in the README):
//! 0 success, 1 a failure while computing, 2 a usage error (clap),
//! 3 an invalid problem file.

mod check;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit code of a problem file that cannot be used.
pub const EXIT_INVALID_PROBLEM: u8 = 3;
/// Exit code of a failure while computing.
pub const EXIT_FAILURE: u8 = 1;

/// trajbench: optimal trajectories for robot manipulators, planned by
/// several NLP backends and compared.
///
/// A problem file (TOML, see docs/problem-format.md) describes a robot, a
/// task and its limits; `problems/` holds the scenarios of the thesis.
#[derive(Debug, Parser)]
#[command(name = "trajbench", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a problem file, print the NLP's dimensions and evaluate the
    /// initial guess (objective, time, energy, worst violation per
    /// constraint family, peak effort ratio per actuator).
    ///
    /// An invalid file gets one line per mistake on stderr,
    /// `file:line:column: field: reason`, and exit code 3.
    Check {
        /// The problem file (TOML).
        problem: PathBuf,
        /// Print one JSON object on stdout instead of the table (errors
        /// too are then a JSON object, on stderr).
        #[arg(long)]
        json: bool,
    },
}

/// Runs the CLI and maps the outcome to an exit code.
pub fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Check { problem, json } => check::run(&problem, json),
    }
}
