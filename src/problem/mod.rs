//! Problem files: read a TOML file with serde, validate it, and report
//! every mistake with its file, line, column and field.

mod checker;
mod error;
pub mod file;
mod locate;
mod validate;

pub use error::{Issue, IssueKind, ProblemError};
pub use validate::{default_via_indices, MAX_STEPS};

use std::path::Path;

use crate::ocp::Problem;

/// Reads and validates the problem file at `path`.
pub fn load(path: &Path) -> Result<Problem, ProblemError> {
    let display = path.display().to_string();
    let src = std::fs::read_to_string(path).map_err(|e| ProblemError {
        file: display.clone(),
        issues: vec![Issue {
            kind: IssueKind::Io,
            line: None,
            column: None,
            field: None,
            reason: format!("cannot read the file: {e}"),
        }],
    })?;
    let stem = path
        .file_stem()
        .map_or("problem".into(), |s| s.to_string_lossy().into_owned());
    parse(&src, &display, &stem)
}

/// Parses and validates problem-file text; `file` names it in errors and
/// `default_name` names the problem if the file does not.
pub fn parse(src: &str, file: &str, default_name: &str) -> Result<Problem, ProblemError> {
    let err = |issues| ProblemError {
        file: file.to_string(),
        issues,
    };
    let doc = match toml_edit::Document::parse(src) {
        Ok(doc) => doc,
        Err(e) => {
            let (line, column) = e.span().map(|s| locate::line_col(src, s.start)).unzip();
            return Err(err(vec![Issue {
                kind: IssueKind::Syntax,
                line,
                column,
                field: None,
                reason: format!("invalid TOML: {}", e.message().trim()),
            }]));
        }
    };
    let raw: file::ProblemFile = match toml::from_str(src) {
        Ok(raw) => raw,
        Err(e) => {
            let span = e.span();
            let (line, column) = span.clone().map(|s| locate::line_col(src, s.start)).unzip();
            let field = span.and_then(|s| locate::field_at(&doc, s.start));
            return Err(err(vec![Issue {
                kind: IssueKind::Schema,
                line,
                column,
                field,
                reason: e.message().trim().to_string(),
            }]));
        }
    };
    validate::validate(raw, default_name).map_err(|issues| {
        err(issues
            .into_iter()
            .map(|(field, reason)| {
                let (line, column) = locate::span_of(&doc, &field)
                    .map(|s| locate::line_col(src, s.start))
                    .unzip();
                Issue {
                    kind: IssueKind::Invalid,
                    line,
                    column,
                    field: Some(field),
                    reason,
                }
            })
            .collect())
    })
}
