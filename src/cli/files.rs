//! The command line's file IO: bounded reads of regular files only, outputs that never
//! land on an input, and atomic writes (a temporary name, then a rename), so a failed run
//! leaves no half output.

use anyhow::{Context, Result, bail};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Reads a regular file of at most `limit` bytes as UTF-8. Devices, FIFOs and directories
/// are refused before they are opened (a FIFO would block, `/dev/zero` never ends), and
/// the read itself stops past the limit in case the file grows meanwhile.
pub fn read_text(path: &Path, limit: u64) -> Result<String> {
    let bytes = read_bytes(path, limit)?;
    String::from_utf8(bytes).with_context(|| format!("{} is not UTF-8 text", path.display()))
}

/// As `read_text`, the raw bytes.
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).with_context(|| format!("cannot read {}", path.display()))?;
    if !meta.is_file() {
        bail!("{} is not a regular file", path.display());
    }
    if meta.len() > limit {
        bail!("{} is {} bytes, the limit is {limit}", path.display(), meta.len());
    }
    let file = std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1).read_to_end(&mut bytes).with_context(|| format!("cannot read {}", path.display()))?;
    if bytes.len() as u64 > limit {
        bail!("{} is more than {limit} bytes, the limit", path.display());
    }
    Ok(bytes)
}

/// The absolute, symlink-free form of a path that may not exist yet (its parent must).
fn resolve(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = path.canonicalize() {
        return Some(p);
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.canonicalize().ok()?,
        _ => std::env::current_dir().ok()?,
    };
    Some(parent.join(path.file_name()?))
}

/// Refuses an output that is an input, lies inside an input directory, or is a directory
/// holding an input.
pub fn check_output(output: &Path, inputs: &[&Path]) -> Result<()> {
    let Some(out) = resolve(output) else { return Ok(()) };
    for input in inputs {
        let Some(inp) = resolve(input) else { continue };
        if out == inp {
            bail!("the output {} is the input {}; choose another path", output.display(), input.display());
        }
        if out.starts_with(&inp) && inp.is_dir() {
            bail!("the output {} is inside the input directory {}", output.display(), input.display());
        }
        if inp.starts_with(&out) {
            bail!("the output directory {} holds the input {}", output.display(), input.display());
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` through a temporary name in the same directory, then renames.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_via_temp(path, |tmp| std::fs::write(tmp, bytes).with_context(|| format!("cannot write {}", tmp.display())))
}

/// Lets `write` make the file under a temporary name beside `path` (same extension, so
/// encoders that go by it still do), then renames it into place; on failure the
/// temporary file is removed and `path` is untouched.
pub fn write_via_temp(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|x| format!(".{}", x.to_string_lossy())).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{stem}.{}.tmp{ext}", std::process::id()));
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path).with_context(|| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot write {}", path.display())
    })
}
