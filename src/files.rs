//! Output files that appear under their name only when complete, and file checksums. Data
//! goes to `NAME.partial` first and is renamed on commit, so a killed run leaves
//! `NAME.partial` (readable up to its last flush), never a file that looks complete. Every
//! writer in rivernav (recordings, weights, data set chunks, reports) goes through here.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// A file that cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The path cannot hold the file (a folder, a missing folder, a file in the way).
    #[error("cannot write '{}': {problem}", path.display())]
    Unusable {
        /// The path asked for.
        path: PathBuf,
        /// What is in the way.
        problem: String,
    },
    /// The operating system refused.
    #[error("cannot {action} '{}'", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done (`write`, `read`, `rename`, `create the folder of`).
        action: &'static str,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
}

impl FileError {
    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            FileError::Unusable { path, .. } | FileError::Io { path, .. } => path,
        }
    }

    /// Maps an OS error while doing `action` to `path`.
    pub fn io(path: &Path, action: &'static str) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.to_path_buf();
        move |source| FileError::Io {
            path,
            action,
            source,
        }
    }
}

/// An output file being written.
#[derive(Debug)]
pub struct PendingFile {
    path: PathBuf,
    partial: PathBuf,
    committed: bool,
}

impl PendingFile {
    /// Checks that `path` can be written (by creating its `.partial` sibling).
    pub fn create(path: &Path) -> Result<Self, FileError> {
        let unusable = |problem: String| FileError::Unusable {
            path: path.to_path_buf(),
            problem,
        };
        if path.is_dir() {
            return Err(unusable("it is a directory".into()));
        }
        let parent = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !parent.is_dir() {
            return Err(unusable(file_in_the_way(parent).unwrap_or_else(|| {
                format!("folder '{}' does not exist", parent.display())
            })));
        }
        if path.file_name().is_none() {
            return Err(unusable("no file name".into()));
        }
        let partial = partial_path(path);
        fs::File::create(&partial).map_err(FileError::io(path, "write"))?;
        Ok(Self {
            path: path.to_path_buf(),
            partial,
            committed: false,
        })
    }

    /// Like `create`, making the file's missing folders first.
    pub fn create_in_new_folder(path: &Path) -> Result<Self, FileError> {
        create_parent(path)?;
        Self::create(path)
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
    pub fn commit(mut self) -> Result<PathBuf, FileError> {
        fs::rename(&self.partial, &self.path).map_err(FileError::io(&self.path, "rename"))?;
        self.committed = true;
        Ok(self.path.clone())
    }
}

impl Drop for PendingFile {
    /// An uncommitted file is removed when the run ends with an error it handled.
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_file(&self.partial);
        }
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
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<PathBuf, FileError> {
    write_atomically_with(path, |partial| {
        let mut f = fs::File::create(partial).map_err(FileError::io(path, "write"))?;
        f.write_all(bytes).map_err(FileError::io(path, "write"))?;
        f.sync_all().map_err(FileError::io(path, "write"))
    })
}

/// Like `write_atomically`, with `write` filling the partial file it is given (a library
/// that writes files by path, such as safetensors).
pub fn write_atomically_with<E: From<FileError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<PathBuf, E> {
    create_parent(path)?;
    let file = PendingFile::create(path)?;
    write(file.partial_path())?;
    let done = file.commit()?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && let Ok(d) = fs::File::open(dir)
    {
        // Make the rename itself durable.
        let _ = d.sync_all();
    }
    Ok(done)
}

/// Creates the folders `path` needs.
fn create_parent(path: &Path) -> Result<(), FileError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(|source| match file_in_the_way(dir) {
            Some(problem) => FileError::Unusable {
                path: path.to_path_buf(),
                problem,
            },
            None => FileError::Io {
                path: dir.to_path_buf(),
                action: "create the folder",
                source,
            },
        })?;
    }
    Ok(())
}

/// A file standing where folder `dir` or one of its parents should be, said as such.
fn file_in_the_way(dir: &Path) -> Option<String> {
    dir.ancestors()
        .find(|a| a.exists())
        .filter(|a| !a.is_dir())
        .map(|a| format!("'{}' is a file, not a folder", a.display()))
}

/// SHA-256 of `bytes`, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// SHA-256 of a file, lower-case hex (for recordings: which weights flew).
pub fn sha256_file(path: &Path) -> Result<String, FileError> {
    let bytes = fs::read(path).map_err(FileError::io(path, "read"))?;
    Ok(sha256_hex(&bytes))
}

/// What is wrong with the file system that holds `path`, when something is: read-only, or
/// less than 1 MiB free. Explains a write that failed without saying why (rerun's file
/// sink reports only that its writer stopped).
pub fn disk_trouble(path: &Path) -> Option<String> {
    use std::os::unix::ffi::OsStrExt;
    let dir = path
        .ancestors()
        .skip(1)
        .find(|d| d.as_os_str().is_empty() || d.exists())?;
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a NUL-terminated path and `st` a writable statvfs.
    if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
        return None;
    }
    if st.f_flag & libc::ST_RDONLY != 0 {
        return Some(format!("{} is on a read-only file system", dir.display()));
    }
    let free = st.f_bavail as u64 * st.f_frsize as u64;
    (free < 1 << 20).then(|| format!("the disk is full: {free} bytes free in {}", dir.display()))
}
