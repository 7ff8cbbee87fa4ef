//! Every file in `tests/bad_inputs/` gets the answer its `# expect:` line
//! names: a located validation error, exit code 3, never a panic.

use std::path::Path;
use std::process::Command;

fn trajbench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trajbench"))
}

#[test]
fn every_bad_input_gets_a_located_error_and_no_panic() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 50, "only {} bad inputs", files.len());
    let mut wrong = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: no expect line", f.display()));
        let mut parts = expect.split_whitespace();
        let (kind, field) = (parts.next().unwrap(), parts.next().unwrap());
        let out = trajbench()
            .arg("check")
            .arg("--json")
            .arg(&f)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(3),
            "{}: exit {:?}, stderr {stderr}",
            f.display(),
            out.status.code()
        );
        assert!(!stderr.contains("panicked"), "{}: {stderr}", f.display());
        let err: serde_json::Value = serde_json::from_str(stderr.trim())
            .unwrap_or_else(|e| panic!("{}: {e}: {stderr}", f.display()));
        let issue = &err["error"]["issues"][0];
        if issue["kind"] != kind || (field != "-" && issue["field"] != field) {
            wrong.push(format!(
                "{}: expected {kind} {field}, got {stderr}",
                f.display()
            ));
            continue;
        }
        if issue["line"].as_u64().is_none() {
            wrong.push(format!("{}: no line: {stderr}", f.display()));
            continue;
        }
        assert!(err["error"]["file"]
            .as_str()
            .unwrap()
            .ends_with(f.file_name().unwrap().to_str().unwrap()));
        // The human form names file:line:column.
        let out = trajbench().arg("check").arg(&f).output().unwrap();
        let human = String::from_utf8_lossy(&out.stderr);
        let line = issue["line"].as_u64().unwrap();
        assert!(
            human.contains(&format!(".toml:{line}:")),
            "{}: {human}",
            f.display()
        );
    }
    assert!(
        wrong.is_empty(),
        "{} files got another answer:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
