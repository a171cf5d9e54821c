//! The shipped weights. They are compiled into the binary and written out once, as a whole
//! folder, into the user's cache, so that an installed binary flies after its source tree is
//! gone, and the loaders (which read files, beside their JSON sidecars) stay one way.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::files::sha256_hex;

/// Every shipped file, by name.
const SHIPPED: [(&str, &[u8]); 8] = [
    (
        "ridge.safetensors",
        include_bytes!("../../assets/ridge.safetensors"),
    ),
    ("ridge.json", include_bytes!("../../assets/ridge.json")),
    (
        "e2e.safetensors",
        include_bytes!("../../assets/e2e.safetensors"),
    ),
    ("e2e.json", include_bytes!("../../assets/e2e.json")),
    (
        "vae.safetensors",
        include_bytes!("../../assets/vae.safetensors"),
    ),
    ("vae.json", include_bytes!("../../assets/vae.json")),
    (
        "vae_head.safetensors",
        include_bytes!("../../assets/vae_head.safetensors"),
    ),
    (
        "vae_head.json",
        include_bytes!("../../assets/vae_head.json"),
    ),
];

/// The shipped weights could not be written out.
#[derive(Debug, thiserror::Error)]
#[error(
    "cannot write the shipped weights into '{}' ({source}); set RIVERNAV_ASSETS to a folder \
     that holds them, or XDG_CACHE_HOME to a writable folder",
    dir.display()
)]
pub struct AssetsError {
    /// The folder.
    pub dir: PathBuf,
    /// Why.
    #[source]
    pub source: std::io::Error,
}

/// The folder of weights flown when none are named: `$RIVERNAV_ASSETS` when set, else the
/// shipped weights, written out on first use into `$XDG_CACHE_HOME/rivernav` (or
/// `~/.cache/rivernav`, or the temporary folder) under a name that changes with their content.
pub fn assets_dir() -> Result<PathBuf, AssetsError> {
    if let Some(dir) = std::env::var_os("RIVERNAV_ASSETS") {
        return Ok(PathBuf::from(dir));
    }
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    if let Some(dir) = DIR.get() {
        return Ok(dir.clone());
    }
    let dir = cache_root().join(format!("assets-{}", content_hash()));
    if !complete(&dir) {
        write_out(&dir)?;
    }
    Ok(DIR.get_or_init(|| dir).clone())
}

fn cache_root() -> PathBuf {
    let home_cache = std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache"));
    std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or(home_cache)
        .unwrap_or_else(std::env::temp_dir)
        .join("rivernav")
}

/// The first 16 hex digits of the SHA-256 of every shipped file, names included.
fn content_hash() -> String {
    let mut all = Vec::new();
    for (name, bytes) in SHIPPED {
        all.extend_from_slice(name.as_bytes());
        all.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        all.extend_from_slice(bytes);
    }
    sha256_hex(&all)[..16].to_string()
}

/// Whether `dir` holds every shipped file at its size (a folder is only ever renamed into
/// place whole, so a size mismatch means someone edited it: it is then written again).
fn complete(dir: &Path) -> bool {
    SHIPPED.iter().all(|(name, bytes)| {
        std::fs::metadata(dir.join(name)).is_ok_and(|m| m.len() == bytes.len() as u64)
    })
}

/// Writes every file into a folder of this process's own, then renames it to `dir`, so that
/// a kill or a second process at the same moment never leaves a half-written set.
fn write_out(dir: &Path) -> Result<(), AssetsError> {
    let fail = |source| AssetsError {
        dir: dir.to_path_buf(),
        source,
    };
    let parent = dir.parent().expect("the cache folder has a parent");
    std::fs::create_dir_all(parent).map_err(fail)?;
    let own = parent.join(format!(
        ".{}.{}",
        dir.file_name().unwrap_or_default().to_string_lossy(),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&own);
    std::fs::create_dir(&own).map_err(fail)?;
    for (name, bytes) in SHIPPED {
        std::fs::write(own.join(name), bytes).map_err(fail)?;
    }
    if dir.exists() {
        // An edited or damaged set: replaced by the shipped one.
        let _ = std::fs::remove_dir_all(dir);
    }
    match std::fs::rename(&own, dir) {
        Ok(()) => Ok(()),
        // Another process renamed its complete set into place first.
        Err(_) if complete(dir) => {
            let _ = std::fs::remove_dir_all(&own);
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&own);
            Err(fail(e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_set_is_written_whole_and_rewritten_when_edited() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("assets-x");
        write_out(&target).unwrap();
        assert!(complete(&target));
        std::fs::write(target.join("vae.json"), b"{}").unwrap();
        assert!(!complete(&target));
        write_out(&target).unwrap();
        assert!(complete(&target));
        for (name, bytes) in SHIPPED {
            assert_eq!(std::fs::read(target.join(name)).unwrap(), bytes, "{name}");
        }
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(leftovers, ["assets-x"]);
    }
}
