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
    decode(bytes).with_context(|| format!("cannot read {}", path.display()))
}

/// Text from a file's bytes: UTF-8 (a byte-order mark dropped), UTF-16 with its byte-order
/// mark, or an XML file that declares ISO-8859-1 or US-ASCII in its `<?xml ...?>` line (as
/// GeNIe writes them). Anything else that is not UTF-8 is refused with the first bad byte.
pub fn decode(bytes: Vec<u8>) -> Result<String> {
    if let Some(rest) = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]) {
        return String::from_utf8(rest.to_vec()).map_err(|e| not_utf8(e.utf8_error().valid_up_to() + 3));
    }
    let utf16 = |big: bool, body: &[u8]| -> Result<String> {
        if !body.len().is_multiple_of(2) {
            bail!("UTF-16 text with an odd number of bytes");
        }
        let units = body
            .chunks_exact(2)
            .map(|p| if big { u16::from_be_bytes([p[0], p[1]]) } else { u16::from_le_bytes([p[0], p[1]]) });
        char::decode_utf16(units).collect::<Result<String, _>>().map_err(|e| anyhow::anyhow!("invalid UTF-16: {e}"))
    };
    match bytes.get(..2) {
        Some([0xFF, 0xFE]) => return utf16(false, &bytes[2..]),
        Some([0xFE, 0xFF]) => return utf16(true, &bytes[2..]),
        _ => {}
    }
    if let Some(encoding) = xml_encoding(&bytes) {
        let e = encoding.to_ascii_lowercase();
        if ["iso-8859-1", "iso8859-1", "latin1", "latin-1", "l1", "us-ascii", "ascii"].contains(&e.as_str()) {
            // Latin-1 is the first 256 code points, one byte each.
            return Ok(bytes.iter().map(|&b| char::from(b)).collect());
        }
        if !["utf-8", "utf8"].contains(&e.as_str()) {
            bail!("the XML declares the encoding `{encoding}`; sortie reads UTF-8, UTF-16 and ISO-8859-1");
        }
    }
    String::from_utf8(bytes).map_err(|e| not_utf8(e.utf8_error().valid_up_to()))
}

fn not_utf8(at: usize) -> anyhow::Error {
    anyhow::anyhow!("not UTF-8 text (invalid byte at offset {at}; UTF-16 needs a byte-order mark)")
}

/// The `encoding` of an `<?xml ... ?>` declaration at the start of `bytes`, if any.
fn xml_encoding(bytes: &[u8]) -> Option<String> {
    let head = bytes.get(..bytes.len().min(200))?;
    if !head.starts_with(b"<?xml") {
        return None;
    }
    let end = head.windows(2).position(|w| w == b"?>")?;
    let decl = std::str::from_utf8(&head[..end]).ok()?;
    let at = decl.find("encoding")?;
    let rest = decl[at + "encoding".len()..].trim_start().strip_prefix('=')?.trim_start();
    let quote = rest.chars().next().filter(|c| *c == '"' || *c == '\'')?;
    let body = &rest[1..];
    Some(body[..body.find(quote)?].to_string())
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

/// The device and inode of an existing file: two spellings of one file (a hard link,
/// `../d/x.h` for `x.h`) have the same.
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

/// Refuses an output that is an input (by path, or by device and inode for links), lies
/// inside an input directory, or is a directory holding an input.
pub fn check_output(output: &Path, inputs: &[&Path]) -> Result<()> {
    let Some(out) = resolve(output) else { return Ok(()) };
    let out_id = identity(output);
    for input in inputs {
        let Some(inp) = resolve(input) else { continue };
        if out == inp || (out_id.is_some() && out_id == identity(input)) {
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

/// Refuses two outputs of one command that are the same file (`-o x.h --emit-c ../d/x.h`).
pub fn check_distinct(a: &Path, b: &Path) -> Result<()> {
    let same = match (resolve(a), resolve(b)) {
        (Some(x), Some(y)) => x == y || (identity(a).is_some() && identity(a) == identity(b)),
        _ => a == b,
    };
    if same {
        bail!("{} and {} are the same file; give two different outputs", a.display(), b.display());
    }
    Ok(())
}

/// Where an output goes: a regular file (or a new path) is replaced atomically; a character
/// device (`/dev/null`, `/dev/stdout`, a terminal) is written through, as `cp` does, so it
/// stays a device; anything else (a directory, a FIFO, a socket, a block device) is refused.
enum Target {
    File(PathBuf),
    Device,
}

fn target(path: &Path) -> Result<Target> {
    use std::os::unix::fs::FileTypeExt;
    let Ok(meta) = std::fs::metadata(path) else { return Ok(Target::File(path.to_path_buf())) };
    let kind = meta.file_type();
    if kind.is_file() {
        // Through a symbolic link, the file it names is replaced, not the link.
        return Ok(Target::File(path.canonicalize().unwrap_or_else(|_| path.to_path_buf())));
    }
    if kind.is_char_device() {
        return Ok(Target::Device);
    }
    let what = if kind.is_dir() {
        "a directory"
    } else if kind.is_fifo() {
        "a FIFO"
    } else if kind.is_socket() {
        "a socket"
    } else if kind.is_block_device() {
        "a block device"
    } else {
        "not a regular file"
    };
    bail!("cannot write {}: it is {what}; give a file path", path.display())
}

/// Writes `bytes` to `path` through a temporary name in the same directory, then renames
/// (or straight through a character device).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_via_temp(path, |tmp| std::fs::write(tmp, bytes).with_context(|| format!("cannot write {}", tmp.display())))
}

/// Lets `write` make the file under a temporary name beside `path` (same extension, so
/// encoders that go by it still do), then renames it into place; on failure the
/// temporary file is removed and `path` is untouched. A character device gets the bytes
/// written through it (from a temporary file in the system's temporary directory).
pub fn write_via_temp(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|x| format!(".{}", x.to_string_lossy())).unwrap_or_default();
    let name = format!(".{stem}.{}.tmp{ext}", std::process::id());
    match target(path)? {
        Target::File(file) => {
            let tmp = file.with_file_name(&name);
            if let Err(e) = write(&tmp) {
                let _ = std::fs::remove_file(&tmp);
                return Err(e);
            }
            std::fs::rename(&tmp, &file).with_context(|| {
                let _ = std::fs::remove_file(&tmp);
                format!("cannot write {}", path.display())
            })
        }
        Target::Device => {
            let tmp = std::env::temp_dir().join(&name);
            let res = write(&tmp).and_then(|()| {
                let bytes = std::fs::read(&tmp).with_context(|| format!("cannot read {}", tmp.display()))?;
                let mut dev = std::fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .with_context(|| format!("cannot write {}", path.display()))?;
                std::io::Write::write_all(&mut dev, &bytes).with_context(|| format!("cannot write {}", path.display()))
            });
            let _ = std::fs::remove_file(&tmp);
            res
        }
    }
}

/// Creates (or opens for rewriting) a file that is written progressively (`trace --truth`):
/// a regular file or new path is created under a temporary name and renamed into place by
/// `Progressive::finish`, so an interrupted run leaves no cut file; a device is written
/// through.
pub struct Progressive {
    file: std::io::BufWriter<std::fs::File>,
    rename: Option<(PathBuf, PathBuf)>,
}

impl Progressive {
    /// Opens `path` for writing.
    pub fn create(path: &Path) -> Result<Progressive> {
        let (open_at, rename) = match target(path)? {
            Target::File(file) => {
                let stem = file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let tmp = file.with_file_name(format!(".{stem}.{}.tmp", std::process::id()));
                crate::signals::remove_on_signal(&tmp);
                (tmp.clone(), Some((tmp, file)))
            }
            Target::Device => (path.to_path_buf(), None),
        };
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(&open_at)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Progressive { file: std::io::BufWriter::new(file), rename })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut impl std::io::Write {
        &mut self.file
    }

    /// Flushes and moves the file into place.
    pub fn finish(mut self) -> Result<()> {
        std::io::Write::flush(&mut self.file).context("cannot write the output")?;
        if let Some((tmp, file)) = self.rename.take() {
            std::fs::rename(&tmp, &file).with_context(|| format!("cannot write {}", file.display()))?;
            crate::signals::forget(&tmp);
        }
        Ok(())
    }
}

/// The file that marks a folder as a generator's output, listing what it wrote.
pub const MANIFEST: &str = ".sortie-output";

/// A multi-file output (`vectors`, `fpga`, `vision synth`) built in a temporary folder
/// beside its destination and renamed into place whole by `finish`: a run that fails or
/// is interrupted (even by SIGKILL) leaves the destination as it was. A destination that
/// exists must be a folder that is empty or was written by sortie (it holds `MANIFEST`),
/// so a user's own files are never replaced.
pub struct OutputDir {
    out: PathBuf,
    tmp: PathBuf,
    files: Vec<String>,
    done: bool,
}

impl OutputDir {
    /// Refuses `out` where `begin` would, before any work is done.
    pub fn check(out: &Path, inputs: &[&Path]) -> Result<()> {
        if out.exists() && !out.is_dir() {
            bail!("{} exists and is not a folder", out.display());
        }
        check_output(out, inputs)?;
        if out.exists() {
            let mut entries = std::fs::read_dir(out).with_context(|| format!("cannot read {}", out.display()))?;
            if entries.next().is_some() && !out.join(MANIFEST).is_file() {
                bail!("{} holds files sortie did not write (no {MANIFEST}); give a new or empty folder", out.display());
            }
        }
        Ok(())
    }

    /// Starts an output folder `out` that must not hold or be any of `inputs`.
    pub fn begin(out: &Path, inputs: &[&Path]) -> Result<OutputDir> {
        OutputDir::check(out, inputs)?;
        let out = resolve(out).unwrap_or_else(|| out.to_path_buf());
        let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let tmp = out.with_file_name(format!(".{name}.partial-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        crate::signals::remove_on_signal(&tmp);
        Ok(OutputDir { out, tmp, files: Vec::new(), done: false })
    }

    /// The folder being written (temporary until `finish`).
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Writes `rel` (a path inside the folder) and records it.
    pub fn write(&mut self, rel: &str, bytes: &[u8]) -> Result<()> {
        let path = self.tmp.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
        }
        std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", self.out.join(rel).display()))?;
        self.record(rel);
        Ok(())
    }

    /// Records a file something else wrote into `path()`.
    pub fn record(&mut self, rel: &str) {
        self.files.push(rel.to_string());
    }

    /// Writes the manifest and moves the folder into place, replacing an earlier output.
    pub fn finish(mut self) -> Result<()> {
        let mut manifest = format!(
            "# Written by sortie {}; the folder is replaced whole by the next run.\n",
            env!("CARGO_PKG_VERSION")
        );
        for f in &self.files {
            manifest.push_str(f);
            manifest.push('\n');
        }
        std::fs::write(self.tmp.join(MANIFEST), manifest)
            .with_context(|| format!("cannot write {}", self.out.display()))?;
        let old = self.tmp.with_file_name(format!(
            ".{}.old-{}",
            self.out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            std::process::id()
        ));
        let had = self.out.exists();
        if had {
            std::fs::rename(&self.out, &old).with_context(|| format!("cannot replace {}", self.out.display()))?;
        }
        if let Err(e) = std::fs::rename(&self.tmp, &self.out) {
            if had {
                let _ = std::fs::rename(&old, &self.out);
            }
            return Err(e).with_context(|| format!("cannot write {}", self.out.display()));
        }
        self.done = true;
        crate::signals::forget(&self.tmp);
        if had {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.tmp);
            crate::signals::forget(&self.tmp);
        }
    }
}
