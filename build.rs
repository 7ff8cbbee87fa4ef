//! Records the commit the binary is built from (`git describe --dirty`), so
//! that a report names the code that computed its numbers.

use std::process::Command;

fn main() {
    let commit = Command::new("git")
        .args(["describe", "--always", "--dirty=+dirty", "--abbrev=12"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=TRAJBENCH_COMMIT={commit}");
    for path in [
        ".git/HEAD",
        ".git/index",
        ".git/refs",
        "src",
        "solvers/src",
        "Cargo.toml",
    ] {
        println!("cargo:rerun-if-changed={path}");
    }
}
