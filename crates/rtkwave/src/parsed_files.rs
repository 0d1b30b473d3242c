//! Parsed RINEX files shared by several runs of one process: `rtkwave batch` reads a file that several
//! baselines name (typically one base station and its navigation file for many rovers) once, up front and in
//! parallel, and every baseline that names it uses the same parsed value ([`std::sync::Arc`]).
//!
//! Only files named at least twice are kept ([`ParsedFiles::read_shared`]); a file named once is read by its
//! own baseline, as `rtkwave solve` would, so the memory held for the whole batch is that of the shared files
//! only. Files are matched by their canonical path (`std::fs::canonicalize`), so `a/../base.obs` and
//! `base.obs` are one file. A shared file that fails to read is not kept: each baseline naming it reads it again
//! and fails with its own error, exactly as it would alone. The values are those `read_obs` / `read_nav` return,
//! so a baseline's outputs are byte-identical with and without sharing (`tests/batch.rs`).

use rayon::prelude::*;
use rtkwave_rinex_io::{read_nav, read_obs, NavFile, ObsFile, RinexIoError};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Observation and navigation files already parsed, by canonical path.
#[derive(Debug, Default)]
pub struct ParsedFiles {
    obs: HashMap<PathBuf, Arc<ObsFile>>,
    nav: HashMap<PathBuf, Arc<NavFile>>,
}

/// What a path names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FileKind {
    /// An observation file (`read_obs`).
    Observation,
    /// A navigation file (`read_nav`).
    Navigation,
}

/// One parsed file of [`ParsedFiles::read_shared`].
enum Parsed {
    Obs(Arc<ObsFile>),
    Nav(Arc<NavFile>),
}

impl ParsedFiles {
    /// No file parsed: every lookup reads its file.
    pub fn none() -> Self {
        Self::default()
    }

    /// Parses, in parallel on the current rayon pool, every file that `named` names at least twice (same kind,
    /// same canonical path); files that cannot be canonicalised or read are left out (see the module docs).
    pub fn read_shared(named: &[(FileKind, PathBuf)]) -> Self {
        let mut count: HashMap<(FileKind, PathBuf), usize> = HashMap::new();
        for (kind, path) in named {
            if let Ok(c) = std::fs::canonicalize(path) {
                *count.entry((*kind, c)).or_default() += 1;
            }
        }
        let mut shared: Vec<(FileKind, PathBuf)> = count.into_iter().filter(|&(_, n)| n >= 2).map(|(k, _)| k).collect();
        // Largest first, so that the parallel reads end together.
        shared.sort_by_key(|(_, p)| std::cmp::Reverse(std::fs::metadata(p).map_or(0, |m| m.len())));
        let parsed: Vec<(PathBuf, Option<Parsed>)> = shared
            .into_par_iter()
            .map(|(kind, path)| {
                let value = match kind {
                    FileKind::Observation => read_obs(&path).ok().map(|f| Parsed::Obs(Arc::new(f))),
                    FileKind::Navigation => read_nav(&path).ok().map(|f| Parsed::Nav(Arc::new(f))),
                };
                (path, value)
            })
            .collect();
        let mut out = Self::default();
        for (path, value) in parsed {
            match value {
                Some(Parsed::Obs(f)) => {
                    out.obs.insert(path, f);
                }
                Some(Parsed::Nav(f)) => {
                    out.nav.insert(path, f);
                }
                None => {}
            }
        }
        out
    }

    /// Number of files held.
    pub fn len(&self) -> usize {
        self.obs.len() + self.nav.len()
    }

    /// True when no file is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frees the held files on a thread of its own and returns at once (inline if no thread can be started).
    /// Freeing is one `free` per satellite record: 6–10 ms for the two UPC files (≈ 80 k records, long out of
    /// cache), which `rtkwave batch` would otherwise spend after its last baseline, with every other worker idle;
    /// when the process ends first, the kernel takes the memory back whole.
    pub fn release_in_background(self) {
        if self.is_empty() {
            return;
        }
        // On failure the closure, and with it `self`, is dropped here.
        let _ = std::thread::Builder::new().name("rtkwave-release".into()).spawn(move || drop(self));
    }

    /// True when a file of `kind` at `path` (matched by canonical path) is held.
    pub fn holds(&self, kind: FileKind, path: &Path) -> bool {
        match kind {
            FileKind::Observation => self.held(&self.obs, path).is_some(),
            FileKind::Navigation => self.held(&self.nav, path).is_some(),
        }
    }

    /// The observation file at `path`: the parsed one if held, else read now.
    pub fn obs(&self, path: &Path) -> Result<Arc<ObsFile>, RinexIoError> {
        if let Some(f) = self.held(&self.obs, path) {
            return Ok(f);
        }
        read_obs(path).map(Arc::new)
    }

    /// The navigation file at `path`: the parsed one if held, else read now.
    pub fn nav(&self, path: &Path) -> Result<Arc<NavFile>, RinexIoError> {
        if let Some(f) = self.held(&self.nav, path) {
            return Ok(f);
        }
        read_nav(path).map(Arc::new)
    }

    fn held<T>(&self, map: &HashMap<PathBuf, Arc<T>>, path: &Path) -> Option<Arc<T>> {
        if map.is_empty() {
            return None;
        }
        let c = std::fs::canonicalize(path).ok()?;
        map.get(&c).cloned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn testdata(p: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../testdata").join(p)
    }

    #[test]
    fn only_files_named_twice_are_held_and_lookups_return_the_same_value() {
        let rover = testdata("sim/s1/rover.rnx.gz");
        let base = testdata("sim/s1/base.rnx.gz");
        let nav = testdata("sim/s1/nav.rnx");
        // The base through another spelling of its path: one canonical file.
        let base_alias = testdata("sim/s1/../s1/base.rnx.gz");
        let named = [
            (FileKind::Observation, rover.clone()),
            (FileKind::Observation, base.clone()),
            (FileKind::Observation, base_alias.clone()),
            (FileKind::Navigation, nav.clone()),
            (FileKind::Navigation, nav.clone()),
            (FileKind::Observation, testdata("sim/s1/missing.rnx")),
            (FileKind::Observation, testdata("sim/s1/missing.rnx")),
        ];
        let files = ParsedFiles::read_shared(&named);
        assert_eq!(files.len(), 2, "the base and the nav file are shared; the rover is named once");
        let a = files.obs(&base).expect("base");
        let b = files.obs(&base_alias).expect("base alias");
        assert!(Arc::ptr_eq(&a, &b), "one parsed value for both spellings");
        let direct = read_obs(&base).expect("direct read");
        assert_eq!(a.epochs, direct.epochs, "the held value is what read_obs returns");
        assert_eq!(files.obs(&rover).expect("rover").epochs, read_obs(&rover).expect("rover").epochs);
        let n = files.nav(&nav).expect("nav");
        assert_eq!(n.ephemerides.len(), read_nav(&nav).expect("nav").ephemerides.len());
        // A file that cannot be read fails at lookup with its own error, naming it.
        let e = files.obs(&testdata("sim/s1/missing.rnx")).expect_err("missing file");
        assert!(e.to_string().contains("missing.rnx"), "{e}");
    }
}
