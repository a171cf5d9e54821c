//! Output files that appear under their name only when complete: data goes to
//! `NAME.partial` first and is renamed on commit. A killed run leaves `NAME.partial`
//! (readable up to its last flush), never a file that looks complete.

use std::fs;
use std::path::{Path, PathBuf};

/// An output file being written.
#[derive(Debug)]
pub struct PendingFile {
    path: PathBuf,
    partial: PathBuf,
    committed: bool,
}

/// An output path that cannot be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write '{}': {reason}", path.display())]
pub struct OutputError {
    /// The path asked for.
    pub path: PathBuf,
    /// Why not.
    pub reason: String,
}

impl PendingFile {
    /// Checks that `path` can be written (by creating its `.partial` sibling).
    pub fn create(path: &Path) -> Result<Self, OutputError> {
        let err = |reason: String| OutputError {
            path: path.to_path_buf(),
            reason,
        };
        if path.is_dir() {
            return Err(err("it is a directory".into()));
        }
        let parent = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !parent.is_dir() {
            return Err(err(file_in_the_way(parent).unwrap_or_else(|| {
                format!("folder '{}' does not exist", parent.display())
            })));
        }
        if path.file_name().is_none() {
            return Err(err("no file name".into()));
        }
        let partial = partial_path(path);
        fs::File::create(&partial).map_err(|e| err(e.to_string()))?;
        Ok(Self {
            path: path.to_path_buf(),
            partial,
            committed: false,
        })
    }

    /// Where the data is being written now.
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Moves the finished file to its final name.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        fs::rename(&self.partial, &self.path).map_err(|e| OutputError {
            path: self.path.clone(),
            reason: e.to_string(),
        })?;
        self.committed = true;
        Ok(self.path.clone())
    }
}

/// `NAME.partial` beside `path`: where `PendingFile` writes it until it is complete.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `bytes` to `path` atomically and durably: into `NAME.partial` (creating missing
/// folders), synced, then renamed; a kill at any moment leaves the old file or the new one.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<PathBuf, OutputError> {
    let err = |e: std::io::Error| OutputError {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(|e| OutputError {
            path: path.to_path_buf(),
            reason: file_in_the_way(dir)
                .unwrap_or_else(|| format!("cannot create folder '{}': {e}", dir.display())),
        })?;
    }
    let file = PendingFile::create(path)?;
    {
        use std::io::Write;
        let mut f = fs::File::create(file.partial_path()).map_err(err)?;
        f.write_all(bytes).map_err(err)?;
        f.sync_all().map_err(err)?;
    }
    let done = file.commit()?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && let Ok(d) = fs::File::open(dir)
    {
        // Make the rename itself durable.
        let _ = d.sync_all();
    }
    Ok(done)
}

/// A file standing where folder `dir` or one of its parents should be, said as such.
fn file_in_the_way(dir: &Path) -> Option<String> {
    dir.ancestors()
        .find(|a| a.exists())
        .filter(|a| !a.is_dir())
        .map(|a| format!("'{}' is a file, not a folder", a.display()))
}

impl Drop for PendingFile {
    /// An uncommitted file is removed when the run ends with an error it handled.
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_file(&self.partial);
        }
    }
}
