//! Reading frames a person gives us: PNG, PGM or JPEG files (colour converted to gray),
//! single images or a directory of frames in name order, all the same size.

use super::GrayImage;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why frames could not be read.
#[derive(Debug)]
pub enum FrameError {
    /// The file could not be read or decoded.
    Decode {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        reason: String,
    },
    /// A frame's size differs from the first frame's.
    WrongSize {
        /// The file.
        path: PathBuf,
        /// Its size.
        got: (u32, u32),
        /// The sequence's size.
        want: (u32, u32),
    },
    /// The directory has no image files.
    Empty(PathBuf),
    /// The directory could not be listed.
    Io(PathBuf, std::io::Error),
    /// The image has more pixels than the limit (checked from its header, before decoding).
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: (u32, u32),
        /// The limit in pixels.
        max: u64,
    },
    /// The path is not a regular file (a directory, device or FIFO).
    NotAFile(PathBuf),
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameError::Decode { path, reason } => write!(f, "{}: cannot read the image: {reason}", path.display()),
            FrameError::WrongSize { path, got, want } => {
                write!(f, "{}: the frame is {}x{}, the sequence is {}x{}", path.display(), got.0, got.1, want.0, want.1)
            }
            FrameError::Empty(dir) => write!(f, "{}: no .png, .pgm, .jpg or .jpeg frames", dir.display()),
            FrameError::Io(dir, e) => write!(f, "{}: {e}", dir.display()),
            FrameError::TooLarge { path, size, max } => write!(
                f,
                "{}: {}x{} is {} pixels, above the limit of {max} (raise it with --max-pixels)",
                path.display(),
                size.0,
                size.1,
                size.0 as u64 * size.1 as u64
            ),
            FrameError::NotAFile(path) => write!(f, "{}: not a regular file", path.display()),
        }
    }
}

impl std::error::Error for FrameError {}

const EXTENSIONS: [&str; 5] = ["png", "pgm", "jpg", "jpeg", "ppm"];

/// The default pixel limit of one frame: 64 Mpixel (a 720x480 frame is 0.35 Mpixel).
pub const DEFAULT_MAX_PIXELS: u64 = 64 << 20;

static MAX_PIXELS: AtomicU64 = AtomicU64::new(DEFAULT_MAX_PIXELS);

/// Sets the pixel limit of every frame read from now on (`--max-pixels`).
pub fn set_max_pixels(max: u64) {
    MAX_PIXELS.store(max, Ordering::Relaxed);
}

/// An image's size from its header, after checking it is a regular file within the pixel
/// limit: nothing is decoded, so a huge image costs nothing to refuse.
pub fn dimensions(path: &Path) -> Result<(u32, u32), FrameError> {
    let decode = |e: &dyn std::fmt::Display| FrameError::Decode { path: path.to_path_buf(), reason: e.to_string() };
    let meta = std::fs::metadata(path).map_err(|e| decode(&e))?;
    if !meta.is_file() {
        return Err(FrameError::NotAFile(path.to_path_buf()));
    }
    let reader =
        image::io::Reader::open(path).map_err(|e| decode(&e))?.with_guessed_format().map_err(|e| decode(&e))?;
    let size = reader.into_dimensions().map_err(|e| decode(&e))?;
    let max = MAX_PIXELS.load(Ordering::Relaxed);
    if size.0 as u64 * size.1 as u64 > max {
        return Err(FrameError::TooLarge { path: path.to_path_buf(), size, max });
    }
    Ok(size)
}

/// Reads one image as 8-bit gray (refused before decoding above the pixel limit).
pub fn read_gray(path: &Path) -> Result<GrayImage, FrameError> {
    dimensions(path)?;
    let img = image::open(path).map_err(|e| FrameError::Decode { path: path.to_path_buf(), reason: e.to_string() })?;
    Ok(img.to_luma8())
}

/// The image files of `dir`, in name order.
pub fn list(dir: &Path) -> Result<Vec<PathBuf>, FrameError> {
    let entries = std::fs::read_dir(dir).map_err(|e| FrameError::Io(dir.to_path_buf(), e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| EXTENSIONS.contains(&x.to_ascii_lowercase().as_str()))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(FrameError::Empty(dir.to_path_buf()));
    }
    Ok(files)
}

/// Reads every frame of `dir`; all must have the first frame's size.
pub fn read_sequence(dir: &Path) -> Result<Vec<(PathBuf, GrayImage)>, FrameError> {
    let mut out = Vec::new();
    for_each_frame(dir, |path, img| {
        out.push((path.to_path_buf(), img));
        Ok(())
    })?;
    Ok(out)
}

/// Calls `f` on each frame of `dir` in name order, one frame in memory at a time; every
/// frame must have the first frame's size. `f`'s own errors stop the walk.
pub fn for_each_frame<E: From<FrameError>>(
    dir: &Path,
    mut f: impl FnMut(&Path, GrayImage) -> Result<(), E>,
) -> Result<(), E> {
    // Every header first: a bad frame late in the sequence stops the walk before any
    // output is made.
    let files = list(dir)?;
    let mut size = None;
    for path in &files {
        let got = dimensions(path)?;
        let want = *size.get_or_insert(got);
        if got != want {
            return Err(FrameError::WrongSize { path: path.clone(), got, want }.into());
        }
    }
    for path in files {
        let img = read_gray(&path)?;
        let want = *size.get_or_insert(img.dimensions());
        if img.dimensions() != want {
            return Err(FrameError::WrongSize { path, got: img.dimensions(), want }.into());
        }
        f(&path, img)?;
    }
    Ok(())
}
