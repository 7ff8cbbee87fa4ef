//! Errors of a problem file: each names the file, the line and column where
//! they are known, the field and the reason.

use std::fmt;

/// What kind of mistake an [`Issue`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IssueKind {
    /// The file could not be read.
    Io,
    /// The text is not valid TOML.
    Syntax,
    /// Valid TOML that does not fit the format: unknown field, wrong type,
    /// missing field.
    Schema,
    /// Fields that fit the format but not each other or the physics:
    /// a negative mass, inverted limits, an unreachable target.
    Invalid,
}

/// One mistake in a problem file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Issue {
    pub kind: IssueKind,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// 1-based column, where known.
    pub column: Option<usize>,
    /// The field, as a dotted path (`robot.masses[1]`), where known.
    pub field: Option<String>,
    pub reason: String,
}

/// A problem file that cannot be used, with every mistake found in it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, thiserror::Error)]
pub struct ProblemError {
    pub file: String,
    pub issues: Vec<Issue>,
}

impl fmt::Display for ProblemError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, issue) in self.issues.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{}", self.file)?;
            if let Some(line) = issue.line {
                write!(f, ":{line}")?;
                if let Some(col) = issue.column {
                    write!(f, ":{col}")?;
                }
            }
            write!(f, ": ")?;
            if let Some(field) = &issue.field {
                write!(f, "{field}: ")?;
            }
            write!(f, "{}", issue.reason)?;
        }
        Ok(())
    }
}
