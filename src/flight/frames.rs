//! A camera's frames on disk: a directory of numbered image files (`frame000123.png`), the
//! number being the frame's index in the camera's sequence. Frame `i` is opened by name
//! when the loop needs it, so an hour of video costs one frame of memory, and a missing
//! number is a missing frame (its slice is reported, not shifted onto the next frames).

use super::{FrameProblem, Frames};
use crate::model::CameraId;
use crate::vision::frames::read_gray;
use crate::vision::tasks::TaskError;
use std::path::{Path, PathBuf};

const EXTENSIONS: [&str; 5] = ["png", "pgm", "ppm", "jpg", "jpeg"];

/// Why a frame directory cannot be used.
#[derive(Debug)]
pub enum DirError {
    /// It cannot be listed.
    Io(PathBuf, std::io::Error),
    /// It holds no numbered image file.
    Empty(PathBuf),
    /// Two naming schemes (prefix, digits, extension) in one directory.
    Mixed {
        /// The directory.
        dir: PathBuf,
        /// A file of the first scheme.
        first: String,
        /// A file of another.
        other: String,
    },
}

impl std::fmt::Display for DirError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DirError::Io(dir, e) => write!(f, "{}: {e}", dir.display()),
            DirError::Empty(dir) => {
                write!(f, "{}: no numbered frames (expected files such as frame000000.png)", dir.display())
            }
            DirError::Mixed { dir, first, other } => write!(
                f,
                "{}: `{first}` and `{other}` are numbered differently; one camera's frames share a prefix, digit count and extension",
                dir.display()
            ),
        }
    }
}

impl std::error::Error for DirError {}

/// How a directory's frames are named: `{prefix}{index:0digits}.{ext}`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameDir {
    dir: PathBuf,
    prefix: String,
    digits: usize,
    ext: String,
    /// The highest index present.
    pub last: u64,
    /// How many numbered frames the folder holds.
    pub count: u64,
}

/// `(prefix, digits, index, extension)` of a numbered frame's file name.
fn scheme(name: &str) -> Option<(&str, usize, u64, &str)> {
    let (stem, ext) = name.rsplit_once('.')?;
    if !EXTENSIONS.contains(&ext.to_ascii_lowercase().as_str()) {
        return None;
    }
    let digits = stem.len() - stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    if digits == 0 || digits > 18 {
        return None;
    }
    let index = stem[stem.len() - digits..].parse().ok()?;
    Some((&stem[..stem.len() - digits], digits, index, ext))
}

impl FrameDir {
    /// Scans `dir` once for its naming scheme and highest index (nothing is kept per file).
    pub fn open(dir: &Path) -> Result<FrameDir, DirError> {
        let entries = std::fs::read_dir(dir).map_err(|e| DirError::Io(dir.to_path_buf(), e))?;
        let mut found: Option<(FrameDir, String)> = None;
        for e in entries {
            let e = e.map_err(|e| DirError::Io(dir.to_path_buf(), e))?;
            let name = e.file_name().to_string_lossy().into_owned();
            let Some((prefix, digits, index, ext)) = scheme(&name) else { continue };
            match &mut found {
                None => {
                    let d = FrameDir {
                        dir: dir.to_path_buf(),
                        prefix: prefix.into(),
                        digits,
                        ext: ext.into(),
                        last: index,
                        count: 1,
                    };
                    found = Some((d, name));
                }
                Some((d, first)) => {
                    if d.prefix != prefix || d.digits != digits || d.ext != ext {
                        return Err(DirError::Mixed { dir: dir.to_path_buf(), first: first.clone(), other: name });
                    }
                    d.last = d.last.max(index);
                    d.count += 1;
                }
            }
        }
        found.map(|(d, _)| d).ok_or_else(|| DirError::Empty(dir.to_path_buf()))
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file of frame `index`.
    pub fn path(&self, index: u64) -> PathBuf {
        self.dir.join(format!("{}{index:0width$}.{}", self.prefix, self.ext, width = self.digits))
    }
}

/// Every camera's directory (`None`: the camera was not given, so its tasks see nothing).
pub struct Directories(pub Vec<Option<FrameDir>>);

impl FrameDir {
    /// Feeds frames `first .. first + count` to `each`.
    pub fn read(
        &self,
        first: u64,
        count: u32,
        each: &mut dyn FnMut(&crate::vision::GrayImage) -> Result<(), TaskError>,
    ) -> Result<(), FrameProblem> {
        // Every file of the slice must exist before any is decoded: a gap is reported whole.
        let absent: Vec<u64> = (first..first + count as u64).filter(|&i| !self.path(i).is_file()).collect();
        if let Some(&a) = absent.first() {
            return Err(FrameProblem::Missing { first: a, count: absent.len() as u32 });
        }
        for i in first..first + count as u64 {
            let img = read_gray(&self.path(i)).map_err(|e| FrameProblem::Unreadable(e.to_string()))?;
            each(&img).map_err(FrameProblem::Task)?;
        }
        Ok(())
    }
}

impl Frames for Directories {
    fn frames(
        &mut self,
        camera: CameraId,
        first: u64,
        count: u32,
        each: &mut dyn FnMut(&crate::vision::GrayImage) -> Result<(), TaskError>,
    ) -> Result<(), FrameProblem> {
        match self.0.get(camera.0) {
            Some(Some(dir)) => dir.read(first, count, each),
            _ => Err(FrameProblem::Missing { first, count }),
        }
    }
}
