//! `--set KEY=VALUE`: a field of the problem file given on the command
//! line. The field is written into the file's TOML as if the file said
//! `KEY = VALUE` (missing tables are created), and the result is read and
//! validated exactly as a file is; a mistake in it is reported against the
//! `--set` that made it, a mistake elsewhere at its line of the file.

use std::fmt;
use std::str::FromStr;

use toml_edit::{DocumentMut, Item, Table, TableLike, Value};

/// One `--set KEY=VALUE`.
#[derive(Debug, Clone)]
pub struct Override {
    /// The field's dotted path, split (`["solver", "ald", "polish"]`).
    path: Vec<String>,
    value: Value,
    /// `KEY=VALUE` as given, for messages and records.
    given: String,
}

/// Why a `--set` argument is not of the form `KEY=VALUE`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0} (expected KEY=VALUE, e.g. solver.ald.schedule.initial_penalty=300 or solver.ald.variant=projected)")]
pub struct OverrideSyntax(String);

impl FromStr for Override {
    type Err = OverrideSyntax;

    /// `KEY=VALUE`: `KEY` a dotted path of bare TOML keys, `VALUE` a TOML
    /// value (`300`, `true`, `[1.0, 2.0]`, `"text"`), or, if it is none, a
    /// string (`projected`).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (key, value) = s
            .split_once('=')
            .ok_or_else(|| OverrideSyntax(format!("`{s}` has no `=`")))?;
        let key = key.trim();
        if key.contains('[') {
            return Err(OverrideSyntax(format!(
                "`{key}`: an array is set whole (e.g. limits.effort_max=[550, 700]), not by index"
            )));
        }
        let path: Vec<String> = key.split('.').map(|k| k.trim().to_string()).collect();
        let bare = |k: &String| {
            !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if let Some(bad) = path.iter().find(|k| !bare(k)) {
            return Err(OverrideSyntax(format!(
                "`{key}`: `{bad}` is not a key (letters, digits, `_` and `-`, joined by dots)"
            )));
        }
        let text = value.trim();
        if text.is_empty() {
            return Err(OverrideSyntax(format!("`{s}` gives no value")));
        }
        let mut value = text.parse::<Value>().unwrap_or_else(|_| Value::from(text));
        value.decor_mut().clear();
        Ok(Self {
            path,
            value,
            given: format!("{key}={text}"),
        })
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.given)
    }
}

impl Override {
    /// The field's dotted path.
    pub fn key(&self) -> String {
        self.path.join(".")
    }

    /// Whether a problem-file mistake at `field` (a dotted path, perhaps
    /// with indices: `limits.effort_max[1]`) is in what this override set.
    pub fn covers(&self, field: &str) -> bool {
        under(field, &self.key())
    }

    /// Writes the field into `doc` and returns the root of what it wrote:
    /// the first table on its path that the file lacked and it made, else
    /// the field itself (a mistake under the root is this override's: a
    /// misspelt table, say). Fails, naming the key, where a part of the path
    /// is a value rather than a table.
    pub fn apply(&self, doc: &mut DocumentMut) -> Result<String, String> {
        let mut made = None;
        set(doc.as_table_mut(), &self.path, &self.value, 0, &mut made).map_err(|depth| {
            format!(
                "`{}` is a value in the file, not a table (given by --set {})",
                self.path[..=depth].join("."),
                self.given
            )
        })?;
        Ok(self.path[..=made.unwrap_or(self.path.len() - 1)].join("."))
    }
}

/// Whether `field` is `root` or lies below it.
pub fn under(field: &str, root: &str) -> bool {
    field
        .strip_prefix(root)
        .is_some_and(|rest| rest.is_empty() || rest.starts_with('.') || rest.starts_with('['))
}

/// Sets `path[depth..]` below `table` to `value`; on failure, the depth of
/// the part that is not a table.
/// `made` gets the depth of the first table it makes.
fn set(
    table: &mut dyn TableLike,
    path: &[String],
    value: &Value,
    depth: usize,
    made: &mut Option<usize>,
) -> Result<(), usize> {
    let key = &path[depth];
    if depth + 1 == path.len() {
        table.insert(key, Item::Value(value.clone()));
        return Ok(());
    }
    if table.get(key).is_none() {
        made.get_or_insert(depth);
        let mut t = Table::new();
        t.set_implicit(true);
        table.insert(key, Item::Table(t));
    }
    match table.get_mut(key).and_then(Item::as_table_like_mut) {
        Some(t) => set(t, path, value, depth + 1, made),
        None => Err(depth),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn applied(src: &str, sets: &[&str]) -> Result<String, String> {
        let mut doc: DocumentMut = src.parse().unwrap();
        for s in sets {
            s.parse::<Override>().unwrap().apply(&mut doc)?;
        }
        Ok(doc.to_string())
    }

    #[test]
    fn the_root_is_the_first_table_made_or_else_the_field() {
        let root = |set: &str| {
            let mut doc: DocumentMut = "[grid]\nsteps = 3\n[solver.ald]\npolish = true\n"
                .parse()
                .unwrap();
            set.parse::<Override>().unwrap().apply(&mut doc).unwrap()
        };
        assert_eq!(root("grid.steps=4"), "grid.steps");
        assert_eq!(
            root("solver.ald.schedule.initial_penalty=3"),
            "solver.ald.schedule"
        );
        assert_eq!(root("solvers.ald.polish=false"), "solvers");
        assert_eq!(root("limits.step_min=0.1"), "limits");
    }

    #[test]
    fn values_parse_as_toml_or_else_as_strings() {
        let v = |s: &str| s.parse::<Override>().unwrap().value.to_string();
        assert_eq!(v("a=300"), "300");
        assert_eq!(v("a = 1e-3"), "1e-3");
        assert_eq!(v("a=[1, 2.5]"), "[1, 2.5]");
        assert_eq!(v("a=true"), "true");
        assert_eq!(v("a=projected"), "\"projected\"");
        assert_eq!(v("a=\"x y\""), "\"x y\"");
    }

    #[test]
    fn malformed_arguments_say_what_is_wrong() {
        let e = |s: &str| s.parse::<Override>().unwrap_err().to_string();
        assert!(e("solver.ald.polish").contains("has no `=`"));
        assert!(e("limits.effort_max[1]=3").contains("set whole"));
        assert!(e("solver..ald=3").contains("is not a key"));
        assert!(e("a b=3").contains("`a b` is not a key"));
        assert!(e("grid.steps=").contains("gives no value"));
    }

    #[test]
    fn a_field_is_replaced_or_added_and_missing_tables_are_made() {
        let src = "name = \"p\"\n\n[grid]\nsteps = 30\n\n[limits]\ntorque = [1, 2]\n";
        let out = applied(
            src,
            &[
                "grid.steps=40",
                "solver.ald.schedule.initial_penalty=300",
                "limits.rate=[3, 4]",
            ],
        )
        .unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(doc["grid"]["steps"].as_integer(), Some(40));
        assert_eq!(
            doc["solver"]["ald"]["schedule"]["initial_penalty"].as_integer(),
            Some(300)
        );
        assert_eq!(doc["limits"]["torque"].as_array().unwrap().len(), 2);
        assert_eq!(doc["limits"]["rate"].as_array().unwrap().len(), 2);
        assert_eq!(doc["name"].as_str(), Some("p"));
    }

    #[test]
    fn inline_tables_are_descended_into() {
        let out = applied(
            "solver = { ald = { polish = true } }\n",
            &["solver.ald.polish=false"],
        )
        .unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(doc["solver"]["ald"]["polish"].as_bool(), Some(false));
    }

    #[test]
    fn a_value_on_the_path_is_refused_with_its_key() {
        let e = applied("[grid]\nsteps = 30\n", &["grid.steps.max=3"]).unwrap_err();
        assert_eq!(
            e,
            "`grid.steps` is a value in the file, not a table (given by --set grid.steps.max=3)"
        );
    }

    #[test]
    fn covers_the_field_and_what_lies_below_it_only() {
        let o: Override = "limits.effort_max=[1, 2]".parse().unwrap();
        assert!(o.covers("limits.effort_max"));
        assert!(o.covers("limits.effort_max[1]"));
        assert!(!o.covers("limits.effort_max_x"));
        assert!(!o.covers("limits"));
    }
}
