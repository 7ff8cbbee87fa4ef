//! How trajbench reads and writes files without losing a user's data:
//!
//! - every file is written to a new temporary name in its own folder and
//!   renamed over the target only once it is whole ([`write_atomic`]), so
//!   a full disk or an interruption never leaves a partial file under a
//!   complete one's name;
//! - every file is read with a size limit ([`read_capped`]), so that a
//!   huge or endless input (`/dev/zero`) is an error, not an exhausted
//!   machine;
//! - an output that is one of the command's inputs is refused
//!   ([`same_file`]);
//! - an output folder is replaced only when every file in it is one this
//!   tool wrote there, and only once the new one is complete
//!   ([`FolderSwap`]).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The largest problem file read (bytes): a bundled one is about 2 kB, a
/// hundred via points would be 10 kB.
pub const MAX_PROBLEM_FILE: u64 = 1 << 20;

/// The largest warm-start record, run record, model or manifest read
/// (bytes): far above any the tool writes (a record of N = 1000 in
/// multiple shooting is about 2 MB).
pub const MAX_TEXT_FILE: u64 = 64 << 20;

/// The largest dataset CSV read (bytes): 200 000 rows of 8 numbers are
/// about 40 MB.
pub const MAX_DATA_FILE: u64 = 1 << 30;

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A name in `path`'s folder that no other writer uses: hidden, with this
/// process's id and a counter.
fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or("out".into(), |n| n.to_string_lossy().into_owned());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// Writes `bytes` to `path` whole or not at all: to a new temporary file
/// beside it, flushed to disk, then renamed over `path`. On failure the
/// temporary file (this function's own) is removed and `path` is as it
/// was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temporary_name(path);
    let result = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// [`write_atomic`], making the parent folders first.
pub fn write_atomic_in(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)?;
    }
    write_atomic(path, bytes)
}

/// Reads `path` as UTF-8 text of at most `limit` bytes. The error says
/// why (it cannot be read, it passes the limit, it is not text), without
/// the path, which the caller puts where its messages put it.
pub fn read_capped(path: &Path, limit: u64) -> Result<String, String> {
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read the file: {e}"))?;
    let mut bytes = Vec::new();
    f.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read the file: {e}"))?;
    if bytes.len() as u64 > limit {
        let size = if limit >= 1 << 20 {
            format!("{} MiB", limit >> 20)
        } else {
            format!("{} KiB", limit >> 10)
        };
        return Err(format!(
            "larger than {size}, the most a file of this kind may hold"
        ));
    }
    String::from_utf8(bytes).map_err(|e| format!("not UTF-8 text: {e}"))
}

/// Whether `a` and `b` name the same existing file (through links, `..`
/// or another spelling).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Refuses an output path that is one of the command's inputs.
pub fn refuse_input_as_output(output: &Path, inputs: &[&Path]) -> Result<(), String> {
    match inputs.iter().find(|i| same_file(output, i)) {
        Some(i) => Err(format!(
            "the output {} is the input {}: choose another output path",
            output.display(),
            i.display()
        )),
        None => Ok(()),
    }
}

/// Whether `name` may stand for a file or folder inside a folder of the
/// tool's (a manifest's problem key, a study's case): no path separator,
/// not empty, not starting with `.` (so neither `..` nor a hidden name),
/// so that every path made from it stays inside that folder.
pub fn is_plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && !name.chars().any(|c| matches!(c, '/' | '\\' | '\0'))
}

/// Every file under `dir`, relative to it (folders are not listed).
pub fn files_under(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let here = dir.join(&rel);
        let entries = std::fs::read_dir(&here)
            .map_err(|e| format!("{}: cannot list: {e}", here.display()))?;
        for e in entries {
            let e = e.map_err(|e| format!("{}: cannot list: {e}", here.display()))?;
            let kind = e
                .file_type()
                .map_err(|err| format!("{}: {err}", here.display()))?;
            let r = rel.join(e.file_name());
            if kind.is_dir() {
                stack.push(r);
            } else {
                out.push(r);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Lists the files of an earlier output in a folder (relative paths), or
/// says why the folder holds none (a bench's manifest, read).
type Owned = Box<dyn Fn(&Path) -> Result<Vec<PathBuf>, String>>;

/// An output folder built beside its target and swapped in when complete.
///
/// [`FolderSwap::begin`] checks the target: absent, empty, or holding only
/// files that `owned` (which reads the folder's own index, a bench's
/// manifest) names as this tool's; anything else is refused before any
/// work. The new folder is built in a hidden sibling; [`FolderSwap::finish`]
/// checks the target again (it may have changed while the work ran:
/// another run of the tool replaced it, or a file of someone else's came
/// in), moves the old folder aside, the new one into place, and then
/// removes the old folder's files (only those `owned` named) and its
/// emptied folders. An interruption before `finish` leaves the old folder
/// as it was.
pub struct FolderSwap {
    target: PathBuf,
    staging: PathBuf,
    what: String,
    owned: Owned,
    /// Folders beside the target that interrupted runs left (`.NAME.partial-PID`).
    pub stale: Vec<PathBuf>,
}

/// The files of the output in `target` that may be replaced: `None` where
/// `target` is absent or empty; `Err` where it holds anything `owned`
/// does not name.
fn replaceable(target: &Path, what: &str, owned: &Owned) -> Result<Option<Vec<PathBuf>>, String> {
    if !target.exists() {
        return Ok(None);
    }
    let present = files_under(target)?;
    if present.is_empty() && std::fs::read_dir(target).map_or(true, |mut d| d.next().is_none()) {
        return Ok(None);
    }
    let known = owned(target).map_err(|why| {
        format!(
            "{} is not empty and holds no {what} this tool can read ({why}): choose another folder",
            target.display()
        )
    })?;
    if let Some(f) = present.iter().find(|f| !known.contains(f)) {
        return Err(format!(
            "{} holds {}, which no {what} wrote: choose another folder, or move that file away",
            target.display(),
            f.display()
        ));
    }
    Ok(Some(present))
}

impl FolderSwap {
    /// Prepares to replace `target`. `owned(dir)` lists the files of an
    /// earlier output in `dir` (relative paths), or says why `dir` holds
    /// none; `what` names such an output in messages ("bench").
    pub fn begin(
        target: &Path,
        what: &str,
        owned: impl Fn(&Path) -> Result<Vec<PathBuf>, String> + 'static,
    ) -> Result<FolderSwap, String> {
        let owned: Owned = Box::new(owned);
        replaceable(target, what, &owned)?;
        let name = target
            .file_name()
            .map_or("out".into(), |n| n.to_string_lossy().into_owned());
        let staging = target.with_file_name(format!(".{name}.partial-{}", std::process::id()));
        if staging.exists() {
            return Err(format!("{} exists: remove it first", staging.display()));
        }
        let prefix = format!(".{name}.partial-");
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let stale = std::fs::read_dir(parent)
            .map(|d| {
                d.filter_map(Result::ok)
                    .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                    .map(|e| e.path())
                    .collect()
            })
            .unwrap_or_default();
        std::fs::create_dir_all(&staging)
            .map_err(|e| format!("{}: cannot create: {e}", staging.display()))?;
        Ok(FolderSwap {
            target: target.to_path_buf(),
            staging,
            what: what.to_string(),
            owned,
            stale,
        })
    }

    /// The folder to build the new output in.
    pub fn dir(&self) -> &Path {
        &self.staging
    }

    /// Swaps the new folder in and removes the old one's files.
    pub fn finish(self) -> Result<(), String> {
        let e = |p: &Path| {
            let p = p.display().to_string();
            move |err: std::io::Error| format!("{p}: {err}")
        };
        // The target as it is now, not as `begin` found it. Where it can
        // no longer be replaced, the new output stays where it was built.
        let old = replaceable(&self.target, &self.what, &self.owned).map_err(|why| {
            format!(
                "{why}; the new {} is left in {}",
                self.what,
                self.staging.display()
            )
        })?;
        match old {
            None => {
                if self.target.exists() {
                    std::fs::remove_dir(&self.target).map_err(e(&self.target))?;
                }
                std::fs::rename(&self.staging, &self.target).map_err(e(&self.target))
            }
            Some(files) => {
                let name = self
                    .target
                    .file_name()
                    .map_or("out".into(), |n| n.to_string_lossy().into_owned());
                let aside = self
                    .target
                    .with_file_name(format!(".{name}.old-{}", std::process::id()));
                std::fs::rename(&self.target, &aside).map_err(e(&self.target))?;
                std::fs::rename(&self.staging, &self.target).map_err(e(&self.target))?;
                remove_owned(&aside, &files)
            }
        }
    }
}

/// Removes `files` (relative to `dir`), then every folder under `dir`
/// that is left empty, deepest first, and `dir` itself if empty.
fn remove_owned(dir: &Path, files: &[PathBuf]) -> Result<(), String> {
    for f in files {
        let p = dir.join(f);
        match std::fs::remove_file(&p) {
            // Gone already is what was wanted.
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(format!("{}: {e}", p.display()))
            }
            _ => {}
        }
    }
    let mut dirs: Vec<PathBuf> = files
        .iter()
        .flat_map(|f| {
            f.ancestors()
                .skip(1)
                .map(Path::to_path_buf)
                .collect::<Vec<_>>()
        })
        .collect();
    dirs.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
    dirs.dedup();
    for d in dirs {
        // Only empty folders go: `remove_dir` refuses any other.
        let _ = std::fs::remove_dir(dir.join(d));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_names_stay_inside_the_folder() {
        for good in ["pkm-line", "serial3r_line.v2", "my problem ä"] {
            assert!(is_plain_name(good), "{good}");
        }
        for bad in ["", "..", "../../ESC", "a/b", ".hidden", "a\\b", "a\0b"] {
            assert!(!is_plain_name(bad), "{bad}");
        }
    }

    #[test]
    fn an_atomic_write_replaces_whole_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        std::fs::write(&p, "old").unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        assert_eq!(files_under(dir.path()).unwrap(), [PathBuf::from("a.json")]);
        // A write into a folder that does not exist fails and leaves nothing.
        assert!(write_atomic(&dir.path().join("no/b.json"), b"x").is_err());
        assert_eq!(files_under(dir.path()).unwrap().len(), 1);
    }

    #[test]
    fn reads_are_capped() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.toml");
        std::fs::write(&p, vec![b'a'; 2048]).unwrap();
        assert!(read_capped(&p, 4096).is_ok());
        let e = read_capped(&p, 1024).unwrap_err();
        assert!(e.contains("larger than"), "{e}");
        #[cfg(unix)]
        assert!(read_capped(Path::new("/dev/zero"), 1 << 20).is_err());
    }

    /// An earlier output in `dir/out`: its index and one run file,
    /// `runs/a`.
    fn earlier_output(dir: &Path) -> PathBuf {
        let target = dir.join("out");
        std::fs::create_dir_all(target.join("runs")).unwrap();
        std::fs::write(target.join("index"), "").unwrap();
        std::fs::write(target.join("runs/a"), "").unwrap();
        target
    }

    #[test]
    fn a_folder_is_replaced_only_if_every_file_is_owned() {
        let dir = tempfile::tempdir().unwrap();
        let target = earlier_output(dir.path());
        let owned = |_: &Path| Ok(vec![PathBuf::from("index"), PathBuf::from("runs/a")]);
        let swap = FolderSwap::begin(&target, "output", owned).unwrap();
        std::fs::write(swap.dir().join("index"), "new").unwrap();
        swap.finish().unwrap();
        assert_eq!(
            std::fs::read_to_string(target.join("index")).unwrap(),
            "new"
        );
        assert!(!target.join("runs").exists());
        // Only `out` is left beside: the old folder is gone, all of it ours.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

        // A user's file makes the folder not ours: refused, untouched.
        std::fs::write(target.join("notes.txt"), "mine").unwrap();
        let e = FolderSwap::begin(&target, "output", |_: &Path| {
            Ok(vec![PathBuf::from("index")])
        })
        .err()
        .unwrap();
        assert!(e.contains("notes.txt"), "{e}");
        assert_eq!(
            std::fs::read_to_string(target.join("notes.txt")).unwrap(),
            "mine"
        );
        let e = FolderSwap::begin(&target, "output", |_: &Path| Err("no index".into()))
            .err()
            .unwrap();
        assert!(e.contains("no index"), "{e}");
    }

    /// The target is checked again when the new folder is swapped in: a
    /// second run of the tool that replaced it meanwhile leaves a folder
    /// whose files differ from those `begin` saw (removed as they are
    /// now), and a file of someone else's that came in keeps the target
    /// as it is and the new output where it was built.
    #[test]
    fn the_swap_checks_the_target_again_when_it_finishes() {
        let dir = tempfile::tempdir().unwrap();
        let target = earlier_output(dir.path());
        // What the folder's index names: "index" and every file under runs/.
        let owned = |d: &Path| {
            let mut f = vec![PathBuf::from("index")];
            f.extend(
                files_under(&d.join("runs"))?
                    .into_iter()
                    .map(|r| Path::new("runs").join(r)),
            );
            Ok(f)
        };
        let swap = FolderSwap::begin(&target, "output", owned).unwrap();
        std::fs::write(swap.dir().join("index"), "new").unwrap();
        std::fs::create_dir_all(swap.dir().join("runs")).unwrap();
        std::fs::write(swap.dir().join("runs/c"), "").unwrap();
        // Meanwhile another run replaced the folder: runs/a gone, runs/b in.
        std::fs::remove_file(target.join("runs/a")).unwrap();
        std::fs::write(target.join("runs/b"), "").unwrap();
        swap.finish().unwrap();
        assert_eq!(
            std::fs::read_to_string(target.join("index")).unwrap(),
            "new"
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

        let swap = FolderSwap::begin(&target, "output", owned).unwrap();
        std::fs::write(swap.dir().join("index"), "newer").unwrap();
        std::fs::write(target.join("notes.txt"), "mine").unwrap();
        let staging = swap.dir().to_path_buf();
        let e = swap.finish().unwrap_err();
        assert!(
            e.contains("notes.txt") && e.contains(&staging.display().to_string()),
            "{e}"
        );
        assert_eq!(
            std::fs::read_to_string(target.join("index")).unwrap(),
            "new"
        );
        assert_eq!(
            std::fs::read_to_string(target.join("notes.txt")).unwrap(),
            "mine"
        );
        assert_eq!(
            std::fs::read_to_string(staging.join("index")).unwrap(),
            "newer"
        );
    }
}
