//! Atomic output files: a reader never sees a half-written result, and a crash leaves the old file intact.
//!
//! The content goes to a temporary file in the destination's directory (same file system, so the final
//! rename is atomic on POSIX), which is flushed to disk (`fsync`) and then renamed over the destination; the
//! directory is synced as well where the platform allows it, so that the rename itself survives a crash.
//!
//! [`write_atomic`] does both halves at once. [`stage`] and [`commit`] split them for `rtkwave batch`: a
//! worker stages a baseline's outputs and goes on computing while another thread commits them. `fsync`
//! waits for the disk (1–25 ms per call on this machine's ext4, ≈ 0.22 s of a 1.1 s two-thread batch of 8
//! baselines, serialised by the journal across threads) and was what kept the batch below a 2× speed-up.

use crate::Error;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically (module docs). On failure the temporary file is removed and the
/// destination is left as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    commit(vec![stage(path, bytes)?])
}

/// An output written to its temporary file and not yet in place: [`commit`] syncs it and renames it over its
/// destination. Dropped without a commit, it removes its temporary file (the destination is never touched).
#[derive(Debug)]
pub struct Staged {
    /// The temporary file, open (None once committed).
    file: Option<File>,
    tmp: PathBuf,
    path: PathBuf,
    dir: PathBuf,
}

impl Staged {
    /// The destination.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// The first half of [`write_atomic`]: `bytes` go to a new temporary file next to `path`, without `fsync`.
/// Nothing is visible at `path` until [`commit`].
pub fn stage(path: &Path, bytes: &[u8]) -> Result<Staged, Error> {
    let err = |source| Error::Write { path: path.to_path_buf(), source };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "the output path names no file")))?;
    let (tmp, file) = create_temp(&dir, &name.to_string_lossy()).map_err(err)?;
    // From here on a drop (the error return below included) removes the temporary file.
    let mut staged = Staged { file: Some(file), tmp, path: path.to_path_buf(), dir };
    if let Some(f) = staged.file.as_mut() {
        f.write_all(bytes).map_err(err)?;
    }
    Ok(staged)
}

/// The second half of [`write_atomic`] for several staged outputs: each temporary file is flushed to disk
/// (`fsync`; after the first, on a journalling file system, mostly a no-op: one journal commit carries them
/// all), then renamed over its destination, then each directory involved is synced once. Stops at the first
/// failure, naming the file; the outputs not yet renamed keep their old content and lose their temporary files.
pub fn commit(staged: Vec<Staged>) -> Result<(), Error> {
    let mut dirs: Vec<PathBuf> = Vec::new();
    for mut s in staged {
        let err = |source| Error::Write { path: s.path.clone(), source };
        let Some(file) = s.file.take() else { continue };
        let result = file.sync_all().and_then(|()| {
            drop(file);
            fs::rename(&s.tmp, &s.path)
        });
        if let Err(e) = result {
            let _ = fs::remove_file(&s.tmp);
            return Err(err(e));
        }
        if !dirs.contains(&s.dir) {
            dirs.push(std::mem::take(&mut s.dir));
        }
    }
    // Persist the directory entries (best effort: not every platform lets a directory be opened and synced).
    for dir in dirs {
        if let Ok(d) = File::open(&dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Creates a new, exclusive temporary file `.<name>.<pid>.<n>.tmp` in `dir`.
fn create_temp(dir: &Path, name: &str) -> std::io::Result<(PathBuf, File)> {
    let pid = std::process::id();
    let mut last = None;
    for n in 0..100u32 {
        let tmp = dir.join(format!(".{name}.{pid}.{n}.tmp"));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::other("no temporary file name available")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rtkwave-output-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let d = scratch("replace");
        let p = d.join("out.csv");
        fs::write(&p, "old").unwrap();
        write_atomic(&p, b"new content").unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "new content");
        let names: Vec<_> = fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "{names:?}");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn staged_outputs_appear_only_at_commit_and_vanish_when_dropped() {
        let d = scratch("staged");
        let (a, b, c) = (d.join("a.pos"), d.join("b.json"), d.join("c.json"));
        fs::write(&a, "old a").unwrap();
        let sa = stage(&a, b"new a").unwrap();
        let sb = stage(&b, b"new b").unwrap();
        assert_eq!(sb.path(), b.as_path());
        // Before the commit the destinations are as they were.
        assert_eq!(fs::read_to_string(&a).unwrap(), "old a");
        assert!(!b.exists());
        commit(vec![sa, sb]).unwrap();
        assert_eq!(fs::read_to_string(&a).unwrap(), "new a");
        assert_eq!(fs::read_to_string(&b).unwrap(), "new b");
        // Dropped uncommitted: no destination, no temporary left.
        drop(stage(&c, b"never").unwrap());
        assert!(!c.exists());
        let mut names: Vec<_> = fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
        names.sort();
        assert_eq!(names, ["a.pos", "b.json"], "{names:?}");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn failure_names_the_file_and_keeps_nothing() {
        let d = scratch("fail");
        let p = d.join("no-such-dir").join("out.json");
        let e = write_atomic(&p, b"x").unwrap_err().to_string();
        assert!(e.contains("out.json") && e.contains("cannot write"), "{e}");
        // A directory as destination: the rename fails and the temporary file is removed.
        let target = d.join("adir");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("keep"), "x").unwrap();
        assert!(write_atomic(&target, b"x").is_err());
        let names: Vec<_> = fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "{names:?}");
        fs::remove_dir_all(&d).unwrap();
    }
}
