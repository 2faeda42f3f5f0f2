//! The verdict cache: a command that flies a spec (`run`, `fly`, `build`, `simulate`)
//! needs it to check clean, and the check takes a second; a clean verdict of the same
//! bytes by the same build is remembered, so a re-run starts at once.
//!
//! An entry is keyed by the SHA-256 of the spec's text, this sortie's version and the
//! identity of its executable (length and modification time: a rebuilt binary with other
//! obligations never trusts an old verdict), and the check's options. Only clean verdicts
//! are stored: anything else is re-checked, so its messages are printed as before. An entry
//! is a few text lines with their own digest; one that fails it, or names another key, is
//! ignored (and replaced). Entries are written to a temporary name and renamed, so
//! concurrent processes never read half an entry.
//!
//! The directory: `SORTIE_CACHE_DIR`, else `$XDG_CACHE_HOME/sortie`, else
//! `$HOME/.cache/sortie`; `--no-cache` bypasses it.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The first line of an entry; a new layout changes it.
const FORMAT: &str = "sortie verdict 1";

/// Where entries live, if anywhere.
fn directory() -> Option<PathBuf> {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    var("SORTIE_CACHE_DIR")
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("sortie")))
        .or_else(|| var("HOME").map(|d| d.join(".cache").join("sortie")))
        .map(|d| d.join("verdicts"))
}

/// This executable's identity: a rebuilt sortie has another. `None` when it cannot be
/// read; then nothing is cached, since an old build's verdict could not be told apart.
fn build_identity() -> Option<String> {
    let m = std::env::current_exe().and_then(std::fs::metadata).ok()?;
    let mtime = m.modified().ok()?.duration_since(std::time::UNIX_EPOCH).ok()?;
    Some(format!("{} {}", m.len(), mtime.as_nanos()))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The key of a check of `src` with `options` (a description of what changes verdicts).
pub fn key(src: &str, options: &str) -> String {
    key_of(src, options, &build_identity().unwrap_or_default())
}

fn key_of(src: &str, options: &str, build: &str) -> String {
    let mut h = Sha256::new();
    for part in [FORMAT, env!("CARGO_PKG_VERSION"), build, options] {
        h.update(part.as_bytes());
        h.update([0]);
    }
    h.update(src.as_bytes());
    hex(&h.finalize())
}

/// An entry's text: the key, the verdict and their digest.
fn entry(key: &str) -> String {
    let body = format!("{FORMAT}\nkey {key}\nverdict clean\n");
    let digest = hex(&Sha256::digest(body.as_bytes()));
    format!("{body}digest {digest}\n")
}

/// Whether the cache in `dir` holds a clean verdict for `key` (an entry that reads back whole).
pub fn is_clean_in(dir: &Path, key: &str) -> bool {
    let path = dir.join(key);
    // An entry is a few hundred bytes: anything larger is not read.
    let small = std::fs::metadata(&path).is_ok_and(|m| m.is_file() && m.len() <= 1024);
    small && std::fs::read_to_string(path).is_ok_and(|text| text == entry(key))
}

/// Remembers a clean verdict for `key` in `dir`; a cache that cannot be written is no error.
pub fn remember_in(dir: &Path, key: &str) {
    if std::fs::create_dir_all(dir).is_err() {
        return;
    }
    let tmp = dir.join(format!(".{key}.{}", std::process::id()));
    if std::fs::write(&tmp, entry(key)).is_ok() && std::fs::rename(&tmp, dir.join(key)).is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
}

/// The cache's directory when caching is on.
pub fn dir(enabled: bool) -> Option<PathBuf> {
    if enabled && build_identity().is_some() { directory() } else { None }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_entry_reads_back_and_a_damaged_one_does_not() {
        let dir = std::env::temp_dir().join(format!("sortie-verdicts-{}", std::process::id()));
        let k = key("mission m {}", "opts");
        assert!(!is_clean_in(&dir, &k));
        remember_in(&dir, &k);
        assert!(is_clean_in(&dir, &k));
        // Another spec, other options: other keys.
        assert_ne!(k, key("mission m { }", "opts"));
        assert_ne!(k, key("mission m {}", "other"));
        // Another build of sortie.
        assert_ne!(key_of("mission m {}", "opts", "1 2"), key_of("mission m {}", "opts", "1 3"));
        assert!(!is_clean_in(&dir, &key("mission m { }", "opts")));
        // A flipped character, a truncated file, another key's entry under this name.
        let path = dir.join(&k);
        let good = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, good.replace("clean", "clea_")).unwrap();
        assert!(!is_clean_in(&dir, &k));
        std::fs::write(&path, &good[..good.len() - 3]).unwrap();
        assert!(!is_clean_in(&dir, &k));
        std::fs::write(&path, entry(&key("x", "y"))).unwrap();
        assert!(!is_clean_in(&dir, &k));
        remember_in(&dir, &k);
        assert!(is_clean_in(&dir, &k));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
