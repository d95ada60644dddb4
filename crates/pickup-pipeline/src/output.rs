//! Writing a set of output files all or nothing.
//!
//! [`write_set`] writes every file into a fresh temporary directory beside the target (same
//! parent, so the same file system, unique name), then puts the set in place:
//!
//! - **The target does not exist**: one `rename` of the temporary directory onto it. The
//!   target appears complete or not at all.
//! - **The target is a directory** (an earlier run): the rule is that the new set *replaces
//!   the files of the set*: every name the caller owns (`owned`, e.g. every file `pickup plan`
//!   can write) is first moved aside into a backup directory beside the target, then the new
//!   files are renamed in. Owned names the new set does not contain are left out, so the
//!   target never mixes two runs (a failed plan's `report.json` next to an earlier run's
//!   `trajectory.csv`). Files the caller does not own are untouched. Every step is a
//!   `rename` inside one file system and is journaled: when a step fails, the steps done so
//!   far are undone in reverse order and the old files are back where they were. Only when
//!   the whole set is in place is the backup deleted.
//!
//! What is not covered: a process killed (or a machine losing power) in the middle of the
//! swap, which is a handful of renames, can leave the old files in the backup directory
//! `.NAME.pickup-old-PID-N` beside the target; and a target that is the mount point of
//! another file system cannot take renames from beside it (the swap fails cleanly with the
//! old state kept).

use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Why a set of outputs was not written. The target is left as it was.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The target exists and is not a directory.
    #[error("cannot write the outputs into `{}`: it exists and is not a directory", path.display())]
    NotADirectory {
        /// The target.
        path: PathBuf,
    },
    /// A component of the target's path is a file, not a directory.
    #[error(
        "cannot write the outputs into `{}`: a component of the path is a file, not a directory",
        path.display()
    )]
    UnderAFile {
        /// The target.
        path: PathBuf,
    },
    /// An output name inside the target is taken by something that is not a file.
    #[error(
        "cannot write `{}`: the name is taken by a directory or another non-file; nothing was \
         changed",
        path.display()
    )]
    NameTaken {
        /// The taken path.
        path: PathBuf,
    },
    /// An output file name is not one plain file name.
    #[error("output name `{name}` is not a plain file name")]
    BadName {
        /// The name.
        name: String,
    },
    /// A file-system operation failed; nothing of the new set was left behind.
    #[error("cannot {action} `{}`: {source}", path.display())]
    Io {
        /// What was being done ("create the directory", "write", ...).
        action: &'static str,
        /// The path it was done to.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A step failed and undoing the steps before it failed too: the old files that could
    /// not be put back are in `backup`.
    #[error(
        "{cause}; restoring the earlier files failed too ({source}): they are in `{}`",
        backup.display()
    )]
    Rollback {
        /// The failure that started the rollback.
        cause: Box<OutputError>,
        /// Where the old files are kept.
        backup: PathBuf,
        /// The error of the rollback.
        source: std::io::Error,
    },
}

/// Most attempts at a unique temporary directory name.
const MAX_TEMP_ATTEMPTS: u32 = 1000;

/// One step of putting a set in place, handed to the test hook before it is done.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    /// Writing file `i` of the set into the temporary directory.
    Write(usize),
    /// Renaming the temporary directory onto a target that does not exist.
    RenameDir,
    /// Moving an old file aside (index into the owned names).
    MoveAside(usize),
    /// Renaming new file `i` into the target.
    PlaceNew(usize),
}

fn io(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> OutputError {
    let path = path.to_path_buf();
    move |source| OutputError::Io {
        action,
        path,
        source,
    }
}

/// A fresh directory `parent/.NAME.pickup-TAG-PID-N`.
fn unique_dir(parent: &Path, name: &str, tag: &str) -> Result<PathBuf, OutputError> {
    let mut last = None;
    for n in 0..MAX_TEMP_ATTEMPTS {
        let dir = parent.join(format!(".{name}.pickup-{tag}-{}-{n}", std::process::id()));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(dir),
            Err(e) => return Err(io("create the temporary directory", &dir)(e)),
        }
    }
    let dir = last.unwrap_or_else(|| parent.to_path_buf());
    Err(io("create the temporary directory", &dir)(
        std::io::Error::from(std::io::ErrorKind::AlreadyExists),
    ))
}

fn write_file(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    f.write_all(contents)?;
    f.sync_all()
}

/// Writes `files` (`(file name, contents)`) into the directory `target`, all or nothing
/// (module docs: a new target appears whole; an existing one has its `owned` names replaced
/// by the new set, undone on failure). `owned` lists every name the caller may write there;
/// the names of `files` are added to it.
///
/// # Errors
/// [`OutputError`]; the target is then as it was and no temporary directory is left.
pub fn write_set(
    target: &Path,
    files: &[(&str, &[u8])],
    owned: &[&str],
) -> Result<Vec<PathBuf>, OutputError> {
    write_set_with(target, files, owned, &mut |_| Ok(()))
}

fn write_set_with(
    target: &Path,
    files: &[(&str, &[u8])],
    owned: &[&str],
    hook: &mut dyn FnMut(Step) -> std::io::Result<()>,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut names: Vec<&str> = owned.to_vec();
    for (name, _) in files {
        if !names.contains(name) {
            names.push(name);
        }
    }
    for name in &names {
        let plain = Path::new(name).file_name().is_some_and(|f| f == *name);
        if !plain || name.starts_with('.') {
            return Err(OutputError::BadName {
                name: (*name).to_string(),
            });
        }
    }
    let existing = match std::fs::metadata(target) {
        Ok(m) if m.is_dir() => true,
        Ok(_) => {
            return Err(OutputError::NotADirectory {
                path: target.to_path_buf(),
            });
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
        Err(e) if e.kind() == std::io::ErrorKind::NotADirectory => {
            return Err(OutputError::UnderAFile {
                path: target.to_path_buf(),
            });
        }
        Err(e) => return Err(io("inspect", target)(e)),
    };
    let base = target
        .file_name()
        .map_or_else(|| "out".to_string(), |n| n.to_string_lossy().into_owned());
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if existing {
        // Refuse before touching anything when a name of the set is not a file.
        for name in &names {
            let path = target.join(name);
            if let Ok(m) = std::fs::symlink_metadata(&path)
                && m.is_dir()
            {
                return Err(OutputError::NameTaken { path });
            }
        }
    } else {
        std::fs::create_dir_all(&parent).map_err(io("create the directory", &parent))?;
    }
    let tmp = unique_dir(&parent, &base, "new")?;
    let written = (|| {
        for (i, (name, contents)) in files.iter().enumerate() {
            let path = tmp.join(name);
            hook(Step::Write(i))
                .and_then(|()| write_file(&path, contents))
                .map_err(io("write", &path))?;
        }
        if existing {
            swap_files(target, &parent, &base, &tmp, files, &names, hook)
        } else {
            hook(Step::RenameDir)
                .and_then(|()| std::fs::rename(&tmp, target))
                .map_err(io("rename the new outputs into", target))
        }
    })();
    // The temporary directory is empty (or gone) after a success, partial after a failure.
    let _ = std::fs::remove_dir_all(&tmp);
    written?;
    // Best effort: make the renames durable.
    if let Ok(d) = std::fs::File::open(&parent) {
        let _ = d.sync_all();
    }
    Ok(files.iter().map(|(name, _)| target.join(name)).collect())
}

/// Replaces the `names` in the existing directory `target` by `files` from `tmp`, through a
/// backup directory; undoes every step on failure.
fn swap_files(
    target: &Path,
    parent: &Path,
    base: &str,
    tmp: &Path,
    files: &[(&str, &[u8])],
    names: &[&str],
    hook: &mut dyn FnMut(Step) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let backup = unique_dir(parent, base, "old")?;
    let mut moved: Vec<&str> = Vec::new();
    let mut placed: Vec<&str> = Vec::new();
    let result = (|| {
        for (i, name) in names.iter().enumerate() {
            let from = target.join(name);
            if std::fs::symlink_metadata(&from).is_err() {
                continue;
            }
            hook(Step::MoveAside(i))
                .and_then(|()| std::fs::rename(&from, backup.join(name)))
                .map_err(io("move aside", &from))?;
            moved.push(name);
        }
        for (i, (name, _)) in files.iter().enumerate() {
            let to = target.join(name);
            hook(Step::PlaceNew(i))
                .and_then(|()| std::fs::rename(tmp.join(name), &to))
                .map_err(io("rename into place", &to))?;
            placed.push(name);
        }
        Ok(())
    })();
    match result {
        Ok(()) => {
            let _ = std::fs::remove_dir_all(&backup);
            Ok(())
        }
        Err(cause) => {
            let undo = (|| -> std::io::Result<()> {
                for name in placed.iter().rev() {
                    std::fs::remove_file(target.join(name))?;
                }
                for name in moved.iter().rev() {
                    std::fs::rename(backup.join(name), target.join(name))?;
                }
                Ok(())
            })();
            match undo {
                Ok(()) => {
                    let _ = std::fs::remove_dir_all(&backup);
                    Err(cause)
                }
                Err(source) => Err(OutputError::Rollback {
                    cause: Box::new(cause),
                    backup,
                    source,
                }),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("pickup-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir
    }

    /// Every entry of `dir` with its contents (directories as `<dir>`), sorted.
    fn listing(dir: &Path) -> Vec<(String, String)> {
        let mut out: Vec<(String, String)> = std::fs::read_dir(dir)
            .expect("read dir")
            .map(|e| {
                let e = e.expect("entry");
                let path = e.path();
                let contents = if path.is_dir() {
                    "<dir>".to_string()
                } else {
                    std::fs::read_to_string(&path).expect("read")
                };
                (e.file_name().to_string_lossy().into_owned(), contents)
            })
            .collect();
        out.sort();
        out
    }

    const OWNED: &[&str] = &["a.txt", "b.txt", "c.txt"];

    #[test]
    fn a_new_target_appears_whole_and_no_temporary_is_left() {
        let root = scratch("new");
        let target = root.join("deep/out");
        let files: [(&str, &[u8]); 2] = [("a.txt", b"A1"), ("b.txt", b"B1")];
        let written = write_set(&target, &files, OWNED).expect("write");
        assert_eq!(written, vec![target.join("a.txt"), target.join("b.txt")]);
        assert_eq!(
            listing(&target),
            vec![("a.txt".into(), "A1".into()), ("b.txt".into(), "B1".into())]
        );
        assert_eq!(
            listing(&root.join("deep")),
            vec![("out".into(), "<dir>".into())]
        );
    }

    #[test]
    fn an_existing_target_has_its_owned_files_replaced_and_others_kept() {
        let root = scratch("replace");
        let target = root.join("out");
        std::fs::create_dir_all(&target).expect("dir");
        for (name, text) in [("a.txt", "A0"), ("c.txt", "C0"), ("mine.txt", "M")] {
            std::fs::write(target.join(name), text).expect("seed");
        }
        let files: [(&str, &[u8]); 2] = [("a.txt", b"A1"), ("b.txt", b"B1")];
        write_set(&target, &files, OWNED).expect("write");
        // c.txt belonged to the earlier run and is not in the new set: it is gone.
        assert_eq!(
            listing(&target),
            vec![
                ("a.txt".into(), "A1".into()),
                ("b.txt".into(), "B1".into()),
                ("mine.txt".into(), "M".into())
            ]
        );
        assert_eq!(listing(&root), vec![("out".into(), "<dir>".into())]);
    }

    #[test]
    fn a_failure_at_any_step_leaves_the_old_state_and_no_temporary() {
        let files: [(&str, &[u8]); 3] = [("a.txt", b"A1"), ("b.txt", b"B1"), ("c.txt", b"C1")];
        for existing in [false, true] {
            // Count the steps of a successful run, then fail each one in turn.
            let root = scratch(&format!("count-{existing}"));
            let target = root.join("out");
            let seed = |target: &Path| {
                std::fs::create_dir_all(target).expect("dir");
                std::fs::write(target.join("a.txt"), "A0").expect("seed");
                std::fs::write(target.join("c.txt"), "C0").expect("seed");
                std::fs::write(target.join("mine.txt"), "M").expect("seed");
            };
            if existing {
                seed(&target);
            }
            let mut steps = Vec::new();
            write_set_with(&target, &files, OWNED, &mut |s| {
                steps.push(s);
                Ok(())
            })
            .expect("write");
            assert!(steps.len() > files.len(), "{steps:?}");
            for (fail, step) in steps.iter().enumerate() {
                let root = scratch(&format!("fail-{existing}-{fail}"));
                let target = root.join("out");
                if existing {
                    seed(&target);
                }
                let before = target.exists().then(|| listing(&target));
                let mut n = 0;
                let err = write_set_with(&target, &files, OWNED, &mut |_| {
                    n += 1;
                    if n == fail + 1 {
                        Err(std::io::Error::other("injected"))
                    } else {
                        Ok(())
                    }
                })
                .expect_err("the injected failure");
                assert!(err.to_string().contains("injected"), "{err}");
                assert_eq!(
                    target.exists().then(|| listing(&target)),
                    before,
                    "{existing}, step {fail}: {step:?}"
                );
                let left: Vec<String> = listing(&root).into_iter().map(|(n, _)| n).collect();
                let want: Vec<String> = if existing {
                    vec!["out".into()]
                } else {
                    Vec::new()
                };
                assert_eq!(left, want, "{existing}, step {fail}: temporaries left");
            }
        }
    }

    #[test]
    fn a_target_that_is_a_file_or_under_a_file_is_refused_untouched() {
        let root = scratch("file");
        let file = root.join("taken");
        std::fs::write(&file, "x").expect("file");
        let files: [(&str, &[u8]); 1] = [("a.txt", b"A1")];
        let err = write_set(&file, &files, OWNED).expect_err("a file");
        assert!(matches!(err, OutputError::NotADirectory { .. }), "{err}");
        let err = write_set(&file.join("sub"), &files, OWNED).expect_err("under a file");
        assert!(matches!(err, OutputError::UnderAFile { .. }), "{err}");
        assert_eq!(std::fs::read_to_string(&file).expect("file"), "x");
        assert_eq!(listing(&root), vec![("taken".into(), "x".into())]);
    }

    #[test]
    fn an_output_name_taken_by_a_directory_changes_nothing() {
        let root = scratch("taken");
        let target = root.join("out");
        std::fs::create_dir_all(target.join("b.txt")).expect("dir");
        std::fs::write(target.join("a.txt"), "A0").expect("seed");
        let files: [(&str, &[u8]); 2] = [("a.txt", b"A1"), ("b.txt", b"B1")];
        let err = write_set(&target, &files, OWNED).expect_err("taken");
        assert!(matches!(err, OutputError::NameTaken { .. }), "{err}");
        assert_eq!(
            listing(&target),
            vec![
                ("a.txt".into(), "A0".into()),
                ("b.txt".into(), "<dir>".into())
            ]
        );
        assert_eq!(listing(&root), vec![("out".into(), "<dir>".into())]);
    }

    #[test]
    fn names_that_are_not_plain_file_names_are_refused() {
        let root = scratch("names");
        for bad in ["../x", "a/b", ".hidden", ""] {
            let files: [(&str, &[u8]); 1] = [(bad, b"x")];
            let err = write_set(&root.join("out"), &files, &[]).expect_err(bad);
            assert!(matches!(err, OutputError::BadName { .. }), "{bad}: {err}");
        }
        assert!(listing(&root).is_empty());
    }
}
