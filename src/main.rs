//! The `trajbench` binary; see `trajbench --help`.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    // A closed pipe (`trajbench check f.toml | head`) ends the process
    // quietly, as it does for every Unix tool, instead of a panic in println!.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any other
    // thread exists; no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    cli::run(cli::Cli::parse())
}
