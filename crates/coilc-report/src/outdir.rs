//! A results folder a run owns.
//!
//! A run writes everything into a fresh folder beside the target
//! (`.NAME.coilc-tmp-PID`) and renames it into place only when every file
//! is written, so the target is always either the previous complete result
//! or the new one — never a mix, never half-written (after Ctrl-C, a
//! failure or a kill). A folder that coilc made carries a small manifest
//! ([`MANIFEST`]); a run replaces such a folder and refuses any other
//! non-empty one, so it never deletes files it did not write.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// Name of the manifest file in every results folder coilc writes.
pub const MANIFEST: &str = ".coilc-results.json";

/// What the target held before this run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Previous {
    /// Nothing (absent or an empty folder).
    Nothing,
    /// An earlier coilc result.
    Result,
}

/// A results folder being written.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    tmp: PathBuf,
    previous: Previous,
    committed: bool,
}

/// `true` when process `pid` is alive (Linux `/proc`; elsewhere assume so).
fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

fn prefix_of(target: &Path) -> Result<(PathBuf, String)> {
    let name = target
        .file_name()
        .with_context(|| format!("`{}` does not name a folder", target.display()))?
        .to_string_lossy()
        .to_string();
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((parent, format!(".{name}.coilc-tmp-")))
}

impl Staging {
    /// Checks that `target` may be written (absent, empty, or a coilc
    /// result) and makes the fresh folder beside it. Stale folders of
    /// killed runs are removed.
    pub fn begin(target: &Path) -> Result<Self> {
        let previous = if target.exists() {
            if !target.is_dir() {
                bail!("`{}` exists and is not a folder", target.display());
            }
            let empty = fs::read_dir(target)
                .with_context(|| format!("reading {}", target.display()))?
                .next()
                .is_none();
            if empty {
                Previous::Nothing
            } else if target.join(MANIFEST).is_file() {
                Previous::Result
            } else {
                bail!(
                    "`{}` is not empty and was not written by coilc (no {MANIFEST}); \
                     choose another --out folder or empty it",
                    target.display()
                );
            }
        } else {
            Previous::Nothing
        };
        let (parent, prefix) = prefix_of(target)?;
        fs::create_dir_all(&parent).with_context(|| format!("creating {}", parent.display()))?;
        // Folders of runs that were killed (their process is gone).
        if let Ok(entries) = fs::read_dir(&parent) {
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if let Some(pid) = n.strip_prefix(&prefix).and_then(|p| p.parse::<u32>().ok()) {
                    if pid != std::process::id() && !alive(pid) {
                        let _ = fs::remove_dir_all(e.path());
                    }
                }
            }
        }
        let tmp = parent.join(format!("{prefix}{}", std::process::id()));
        let _ = fs::remove_dir_all(&tmp);
        fs::create_dir(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        Ok(Self {
            target: target.to_path_buf(),
            tmp,
            previous,
            committed: false,
        })
    }

    /// The folder to write into.
    pub fn dir(&self) -> &Path {
        &self.tmp
    }

    /// Writes the manifest and renames the folder into place (replacing an
    /// earlier coilc result).
    pub fn commit(mut self, manifest: &str) -> Result<()> {
        write_atomic(&self.tmp.join(MANIFEST), manifest.as_bytes())?;
        let old = self.tmp.with_file_name(format!(
            "{}old",
            self.tmp
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().to_string())
        ));
        if self.target.exists() {
            fs::rename(&self.target, &old).with_context(|| {
                format!("moving the previous result {} aside", self.target.display())
            })?;
        }
        if let Err(e) = fs::rename(&self.tmp, &self.target) {
            // Put the previous result back.
            let _ = fs::rename(&old, &self.target);
            return Err(e)
                .with_context(|| format!("renaming the results into {}", self.target.display()));
        }
        self.committed = true;
        let _ = fs::remove_dir_all(&old);
        sync_dir(self.target.parent().unwrap_or(Path::new(".")));
        Ok(())
    }

    /// A sentence on what the target holds now that the run did not
    /// finish.
    pub fn left_behind(&self) -> String {
        match self.previous {
            Previous::Result => format!(
                "{} still holds the previous complete result",
                self.target.display()
            ),
            Previous::Nothing => format!("{} was not written", self.target.display()),
        }
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.tmp);
        }
    }
}

fn sync_dir(dir: &Path) {
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Writes `contents` to `path` atomically ([`coilc::persist::write_atomic`]),
/// with the path in the error.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    coilc::persist::write_atomic(path, contents)
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_replaces_and_leaves_no_temporary_files() {
        let dir = std::env::temp_dir().join(format!("coilc-atomic-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "two");
        let names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.txt")]);
        // A folder in the way: an error naming the file, nothing left behind.
        let d = dir.join("sub");
        fs::create_dir_all(d.join("x")).unwrap();
        fs::write(d.join("x").join("f"), b"f").unwrap();
        assert!(write_atomic(&d.join("x"), b"no").is_err());
        let left: Vec<_> = fs::read_dir(&d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("x")]);
        let _ = fs::remove_dir_all(&dir);
    }
}
