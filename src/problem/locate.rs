//! Maps a field path (`robot.masses[1]`) to a line and column of the file,
//! and a byte offset back to the field it lies in, with toml_edit's spans.

use toml_edit::{Document, Item, Table, Value};

/// One step of a field path.
enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

fn parse_path(path: &str) -> Vec<Seg<'_>> {
    let mut segs = Vec::new();
    for part in path.split('.') {
        let (key, rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            segs.push(Seg::Key(key));
        }
        for idx in rest.split('[').filter(|s| !s.is_empty()) {
            if let Ok(i) = idx.trim_end_matches(']').parse() {
                segs.push(Seg::Index(i));
            }
        }
    }
    segs
}

/// 1-based (line, column) of a byte offset.
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The byte span of the deepest existing part of `path`: the element if it
/// exists, else its closest existing parent (a missing field points at its
/// table).
pub fn span_of(doc: &Document<&str>, path: &str) -> Option<std::ops::Range<usize>> {
    let mut best = None;
    let mut item: Option<&Item> = Some(doc.as_item());
    let mut value: Option<&Value> = None;
    for seg in parse_path(path) {
        match (seg, item, value) {
            (Seg::Key(k), Some(it), _) => {
                let next = match it {
                    Item::Table(t) => {
                        if let Some(key) = t.key(k) {
                            best = key.span().or(best);
                        }
                        t.get(k)
                    }
                    Item::Value(Value::InlineTable(t)) => {
                        value = t.get(k);
                        item = None;
                        best = value.and_then(|v| v.span()).or(best);
                        continue;
                    }
                    _ => None,
                };
                if let Some(n) = next {
                    best = n.span().or(best);
                }
                item = next;
                value = None;
                if item.is_none() {
                    break;
                }
            }
            (Seg::Key(k), None, Some(Value::InlineTable(t))) => {
                value = t.get(k);
                best = value.and_then(|v| v.span()).or(best);
            }
            (Seg::Index(i), Some(Item::Value(Value::Array(a))), _)
            | (Seg::Index(i), None, Some(Value::Array(a))) => {
                value = a.get(i);
                item = None;
                best = value.and_then(|v| v.span()).or(best);
            }
            (Seg::Index(i), Some(Item::ArrayOfTables(a)), _) => {
                let t = a.get(i);
                best = t.and_then(|t| t.span()).or(best);
                item = None;
                value = None;
                if t.is_none() {
                    break;
                }
            }
            _ => break,
        }
        if item.is_none() && value.is_none() {
            break;
        }
    }
    best
}

fn contains(span: Option<std::ops::Range<usize>>, offset: usize) -> bool {
    span.is_some_and(|s| s.start <= offset && offset < s.end.max(s.start + 1))
}

fn search_value(v: &Value, offset: usize, path: String) -> Option<String> {
    match v {
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                if contains(e.span(), offset) {
                    return search_value(e, offset, format!("{path}[{i}]"))
                        .or(Some(format!("{path}[{i}]")));
                }
            }
            None
        }
        Value::InlineTable(t) => {
            for (k, e) in t.iter() {
                let p = format!("{path}.{k}");
                if contains(e.span(), offset) || contains(t.key(k).and_then(|k| k.span()), offset) {
                    return search_value(e, offset, p.clone()).or(Some(p));
                }
            }
            None
        }
        _ => None,
    }
}

fn search_table(t: &Table, offset: usize, prefix: &str) -> Option<String> {
    for (k, item) in t.iter() {
        let p = if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        };
        match item {
            Item::Table(sub) => {
                if let Some(found) = search_table(sub, offset, &p) {
                    return Some(found);
                }
                // An error at a table's header (a missing field) names the table.
                if contains(sub.span(), offset) {
                    return Some(p);
                }
            }
            Item::Value(v)
                if (contains(t.key(k).and_then(|k| k.span()), offset)
                    || contains(v.span(), offset)) =>
            {
                return search_value(v, offset, p.clone()).or(Some(p));
            }
            _ => {}
        }
    }
    None
}

/// The dotted path of the field whose key or value contains `offset`.
pub fn field_at(doc: &Document<&str>, offset: usize) -> Option<String> {
    search_table(doc.as_table(), offset, "")
}
