//! Problem files: read a TOML file with serde, validate it, and report
//! every mistake with its file, line, column and field.

mod checker;
mod error;
pub mod file;
mod locate;
mod overrides;
mod validate;

pub use error::{Issue, IssueKind, ProblemError};
pub use overrides::{Override, OverrideSyntax};
pub use validate::{default_via_indices, MAX_STEPS};

use std::path::Path;

use crate::ocp::Problem;

/// Reads and validates the problem file at `path`.
pub fn load(path: &Path) -> Result<Problem, ProblemError> {
    load_with(path, &[]).map(|(p, _)| p)
}

/// Reads the problem file at `path` with `overrides` applied (`--set`), and
/// validates it; also returns the text read, the overrides written into it.
pub fn load_with(path: &Path, overrides: &[Override]) -> Result<(Problem, String), ProblemError> {
    let display = path.display().to_string();
    let src = crate::fsio::read_capped(path, crate::fsio::MAX_PROBLEM_FILE).map_err(|reason| {
        ProblemError {
            file: display.clone(),
            issues: vec![Issue {
                kind: IssueKind::Io,
                line: None,
                column: None,
                field: None,
                reason,
            }],
        }
    })?;
    let stem = path
        .file_stem()
        .map_or("problem".into(), |s| s.to_string_lossy().into_owned());
    parse_with(&src, &display, &stem, overrides)
}

/// Parses and validates problem-file text; `file` names it in errors and
/// `default_name` names the problem if the file does not.
pub fn parse(src: &str, file: &str, default_name: &str) -> Result<Problem, ProblemError> {
    parse_with(src, file, default_name, &[]).map(|(p, _)| p)
}

/// [`parse`] with `overrides` written into the text first. A mistake in
/// what an override wrote (its field, or a table it made) names the
/// `--set` instead of a line; any other keeps its line and column in `src`. Returns the problem and the
/// text it was read from (`src` itself without overrides).
pub fn parse_with(
    src: &str,
    file: &str,
    default_name: &str,
    overrides: &[Override],
) -> Result<(Problem, String), ProblemError> {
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
    // What each override wrote ([`Override::apply`]'s root), for the
    // issues it answers for.
    let mut roots = Vec::with_capacity(overrides.len());
    let text = if overrides.is_empty() {
        src.to_string()
    } else {
        let mut edited: toml_edit::DocumentMut = doc.clone().into_mut();
        for o in overrides {
            let root = o.apply(&mut edited).map_err(|reason| {
                err(vec![Issue {
                    kind: IssueKind::Schema,
                    line: None,
                    column: None,
                    field: Some(o.key()),
                    reason,
                }])
            })?;
            roots.push((root, o));
        }
        edited.to_string()
    };
    // Where an issue at `field` (or, lacking one, at byte `offset` of
    // `text`) is: the override that set the field, or the file's line.
    let place = |field: Option<&str>, offset: Option<usize>, reason: String| {
        let set = field.and_then(|f| {
            roots
                .iter()
                .rev()
                .find(|(root, _)| overrides::under(f, root))
        });
        if let Some((_, o)) = set {
            return (None, format!("{reason} (given by --set {o})"));
        }
        // `offset` is in `text`, which is `src` unless overridden.
        let at = match (offset, field) {
            (Some(o), _) if overrides.is_empty() => Some(o),
            (_, Some(f)) => locate::span_of(&doc, f).map(|s| s.start),
            _ => None,
        };
        (at.map(|o| locate::line_col(src, o)), reason)
    };
    let raw: file::ProblemFile = match toml::from_str(&text) {
        Ok(raw) => raw,
        Err(e) => {
            let span = e.span();
            let field =
                span.clone()
                    .and_then(|s| match toml_edit::Document::parse(text.as_str()) {
                        Ok(d) => locate::field_at(&d, s.start),
                        Err(_) => None,
                    });
            let reason = schema_reason(e.message().trim(), span.clone().and_then(|s| text.get(s)));
            let (at, reason) = place(field.as_deref(), span.map(|s| s.start), reason);
            let (line, column) = at.unzip();
            return Err(err(vec![Issue {
                kind: IssueKind::Schema,
                line,
                column,
                field,
                reason,
            }]));
        }
    };
    let problem = validate::validate(raw, default_name).map_err(|issues| {
        err(issues
            .into_iter()
            .map(|(field, reason)| {
                let (at, reason) = place(Some(&field), None, reason);
                let (line, column) = at.unzip();
                Issue {
                    kind: IssueKind::Invalid,
                    line,
                    column,
                    field: Some(field),
                    reason,
                }
            })
            .collect())
    })?;
    Ok((problem, text))
}

/// serde's message for a value of the wrong type, said in the file's own
/// terms where serde's are misleading: a TOML date-time reaches serde as a
/// table ("invalid type: map").
fn schema_reason(message: &str, value: Option<&str>) -> String {
    let is_datetime = value.is_some_and(|v| {
        let v = v.trim();
        v.len() >= 8 && v.as_bytes()[..4].iter().all(u8::is_ascii_digit) && v.as_bytes()[4] == b'-'
            || v.len() >= 8 && v.as_bytes()[2] == b':'
    });
    match message.strip_prefix("invalid type: map, ") {
        Some(rest) if is_datetime => format!("a date-time, {rest}"),
        _ => message.to_string(),
    }
}
