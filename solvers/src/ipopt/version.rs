//! Which IPOPT the loaded library is, for records and report headers.
//!
//! IPOPT 3.14 on has `GetIpoptVersion`; earlier ones say their version
//! only in their output ("This is Ipopt version 3.11.9, running with
//! linear solver mumps."). For those, a one-variable problem is solved
//! once with IPOPT's output sent to a new temporary file, which is read
//! and removed.

use std::sync::OnceLock;

use super::settings::OptionValue;
use super::{ffi, lock, Run};
use crate::error::EvalError;
use crate::nlp::{JacobianStructure, Nlp, NlpDims};
use crate::observer::Silent;
use crate::options::Deadline;
use crate::sparse::SparsityPattern;

static VERSION: OnceLock<Result<String, String>> = OnceLock::new();

/// The loaded IPOPT's version and, where it says, its linear solver
/// ("3.11.9, MUMPS"); `Err` where the library cannot be loaded.
pub fn version() -> Result<&'static str, String> {
    VERSION
        .get_or_init(|| {
            let lib = ffi::library()?;
            let _guard = lock();
            probe(lib)
        })
        .as_deref()
        .map_err(Clone::clone)
}

fn probe(lib: &ffi::Ipopt) -> Result<String, String> {
    if let Some(get) = lib.version {
        let (mut major, mut minor, mut release) = (0, 0, 0);
        // SAFETY: three ints written by the library.
        unsafe { get(&mut major, &mut minor, &mut release) };
        return Ok(format!("{major}.{minor}.{release}"));
    }
    let (path, file) = new_temporary_file()?;
    drop(file);
    let options = [
        ("print_level", OptionValue::Int(0)),
        ("max_iter", OptionValue::Int(1)),
    ];
    let run = Run {
        nlp: &Probe,
        w0: &[0.0],
        warm: None,
        options: &options,
        exact: false,
        deadline: Deadline::new(None),
        output_file: Some(&path),
    };
    let result = run.call(lib, &mut Silent);
    let text = std::fs::read_to_string(&path);
    // The file is this function's own: made new above.
    let _ = std::fs::remove_file(&path);
    result?;
    let text = text.map_err(|e| format!("cannot read IPOPT's output: {e}"))?;
    parse(&text).ok_or_else(|| "IPOPT's output does not say its version".to_string())
}

/// The version (and linear solver) in IPOPT's banner line.
fn parse(text: &str) -> Option<String> {
    let line = text.lines().find(|l| l.contains("Ipopt version"))?;
    let rest = &line[line.find("Ipopt version")? + "Ipopt version".len()..];
    let version: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '.')
        .collect();
    if version.is_empty() {
        return None;
    }
    let solver = line
        .split("linear solver")
        .nth(1)
        .map(|s| s.trim().trim_end_matches('.').to_uppercase());
    Some(match solver {
        Some(s) if !s.is_empty() => format!("{version}, {s}"),
        _ => version,
    })
}

/// A file made new (never one that was there) in the temporary folder.
fn new_temporary_file() -> Result<(std::path::PathBuf, std::fs::File), String> {
    let dir = std::env::temp_dir();
    for attempt in 0..100u32 {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let path = dir.join(format!(
            "trajbench-ipopt-{}-{nanos}-{attempt}.out",
            std::process::id()
        ));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(f) => return Ok((path, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(format!("cannot make a file in {}: {e}", dir.display())),
        }
    }
    Err(format!("cannot make a new file in {}", dir.display()))
}

/// `min (x − 1)²`, unconstrained.
struct Probe;

impl Nlp for Probe {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: 1,
            n_eq: 0,
            n_ineq: 0,
        }
    }
    fn lower_bounds(&self) -> &[f64] {
        &[f64::NEG_INFINITY]
    }
    fn upper_bounds(&self) -> &[f64] {
        &[f64::INFINITY]
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.0]
    }
    fn objective(&self, w: &[f64]) -> Result<f64, EvalError> {
        Ok((w[0] - 1.0).powi(2))
    }
    fn gradient(&self, w: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        grad[0] = 2.0 * (w[0] - 1.0);
        Ok(())
    }
    fn constraints(&self, _w: &[f64], _c: &mut [f64], _g: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure {
            eq: SparsityPattern::new(0, 1),
            ineq: SparsityPattern::new(0, 1),
        }
    }
    fn jacobian_values(
        &self,
        _w: &[f64],
        _jc: &mut [f64],
        _jg: &mut [f64],
    ) -> Result<(), EvalError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::parse;

    #[test]
    fn the_banner_line_gives_version_and_solver() {
        let text = "\nThis is Ipopt version 3.11.9, running with linear solver mumps.\n";
        assert_eq!(parse(text).as_deref(), Some("3.11.9, MUMPS"));
        assert_eq!(
            parse("This is Ipopt version 3.14.4\n").as_deref(),
            Some("3.14.4")
        );
        assert_eq!(parse("no banner here"), None);
    }
}
