//! A camera's frames from a video: a file (MP4, MKV, ...) or a live stream (`udp://`,
//! `rtsp://`, `tcp://`, ...), decoded by an `ffmpeg` subprocess into 8-bit gray frames at the
//! camera's rate (`-vf fps=RATE`, piped as PGM images, so each frame carries its size). A
//! reader thread parses the pipe into a bounded queue, so a stream that runs ahead waits
//! and memory stays a few frames. Frame `i` is the stream's `i`-th frame at that rate; a
//! slice asks for its frames in order, and frames no slice asked for are skipped. A stream
//! that ends gives missing frames from then on; one that stalls gives missing frames once
//! no frame came for the stall timeout, never a hang.

use super::{FrameProblem, Frames};
use crate::model::CameraId;
use crate::vision::GrayImage;
use crate::vision::tasks::TaskError;
use std::io::{BufRead, BufReader, Read};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::time::Duration;

/// Frames decoded ahead of the loop, at most.
const QUEUE: usize = 16;

/// Why a video cannot be opened.
#[derive(Debug)]
pub enum VideoError {
    /// `ffmpeg` could not be started.
    Spawn(std::io::Error),
}

impl std::fmt::Display for VideoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VideoError::Spawn(e) => {
                write!(f, "cannot run ffmpeg ({e}); install it (Debian: apt-get install ffmpeg)")
            }
        }
    }
}

impl std::error::Error for VideoError {}

/// What the reader thread sends: a frame, or why the stream ended.
enum Item {
    Frame(GrayImage),
    End(String),
}

/// One camera's video.
pub struct Video {
    source: String,
    child: Child,
    frames: Receiver<Item>,
    /// The index of the next frame the queue gives.
    next: u64,
    /// Why the stream ended, once it has.
    ended: Option<String>,
    /// An item received to see whether the stream goes on, not yet taken.
    pending: Option<Item>,
    /// Frames the stream gave.
    delivered: u64,
    /// Its end was reported (`Cameras::newly_ended`).
    announced: bool,
    /// The last frame did not come within the stall timeout: until one comes, a frame the
    /// queue does not hold is missing at once (a dead stream must not cost a timeout a frame).
    stalled: bool,
    stall: Duration,
}

impl Video {
    /// Starts decoding `source` (a path or a URL ffmpeg reads) at `rate` frames a second
    /// (ffmpeg's `fps` filter syntax: `20`, `30000/1001`); a frame that does not come within
    /// `stall` is missing.
    pub fn open(source: &str, rate: &str, stall: Duration) -> Result<Video, VideoError> {
        // A live stream starts within a second: ffmpeg's default probing (5 s of stream)
        // would stall the first slices.
        let live: &[&str] =
            if source.contains("://") { &["-analyzeduration", "1000000", "-probesize", "1000000"] } else { &[] };
        let mut child = Command::new("ffmpeg")
            .args(["-nostdin", "-hide_banner", "-loglevel", "error"])
            .args(live)
            .args(["-i", source])
            .args(["-vf", &format!("fps={rate}"), "-pix_fmt", "gray", "-c:v", "pgm", "-f", "image2pipe", "-"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(VideoError::Spawn)?;
        let (tx, rx) = sync_channel(QUEUE);
        let stdout = child.stdout.take().expect("piped");
        let stderr = child.stderr.take().expect("piped");
        std::thread::spawn(move || read_frames(BufReader::new(stdout), stderr, tx));
        Ok(Video {
            source: source.to_string(),
            child,
            frames: rx,
            next: 0,
            ended: None,
            pending: None,
            delivered: 0,
            announced: false,
            stalled: false,
            stall,
        })
    }

    /// The source, as given.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The item held back by `at_end`, else the queue's next within `wait` (`None`: none
    /// came; a decoder thread that is gone is the end).
    fn receive(&mut self, wait: Duration) -> Option<Item> {
        self.pending.take().or_else(|| match self.frames.recv_timeout(wait) {
            Ok(item) => Some(item),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => Some(Item::End("the decoder stopped".into())),
        })
    }

    /// Whether the stream has no frame left: it ended, or its next item is the end (waits
    /// for that item up to the stall timeout; a stream that is only late goes on).
    pub fn at_end(&mut self) -> bool {
        if self.ended.is_none() {
            self.pending = self.receive(self.stall);
            if let Some(Item::End(why)) = &self.pending {
                self.ended = Some(why.clone());
            }
        }
        self.ended.is_some()
    }

    /// The next frame of the stream, or `None` once it ended or stalled (`ended` says why).
    fn take(&mut self) -> Option<GrayImage> {
        if self.ended.is_some() {
            return None;
        }
        let wait = if self.stalled { Duration::ZERO } else { self.stall };
        let item = self.receive(wait);
        self.next += 1;
        let Some(item) = item else {
            // A stall: this frame is missing, the stream may resume.
            self.stalled = true;
            return None;
        };
        match item {
            Item::Frame(img) => {
                self.stalled = false;
                self.delivered += 1;
                Some(img)
            }
            Item::End(why) => {
                self.ended = Some(why);
                None
            }
        }
    }

    /// Feeds frames `first .. first + count` to `each`, skipping those before `first`.
    fn feed(
        &mut self,
        first: u64,
        count: u32,
        each: &mut dyn FnMut(&GrayImage) -> Result<(), TaskError>,
    ) -> Result<(), FrameProblem> {
        while self.next < first && self.ended.is_none() {
            self.take();
        }
        for i in first..first + u64::from(count) {
            if self.next > i {
                // Already passed (a stall counted it): missing.
                return Err(FrameProblem::Missing { first: i, count: (first + u64::from(count) - i) as u32 });
            }
            match self.take() {
                Some(img) => each(&img).map_err(FrameProblem::Task)?,
                None => {
                    let count = (first + u64::from(count) - i) as u32;
                    return Err(FrameProblem::Missing { first: i, count });
                }
            }
        }
        Ok(())
    }
}

impl Drop for Video {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Parses PGM frames (`P5 W H 255` and W x H bytes) from `pipe` into `tx` until the pipe
/// ends or the receiver is gone; the last item says what went wrong, if anything did
/// (ffmpeg's own message when it printed one; empty at a clean end).
fn read_frames(mut pipe: impl BufRead, stderr: impl Read + Send + 'static, tx: SyncSender<Item>) {
    let complaint = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = BufReader::new(stderr).take(4096).read_to_string(&mut text);
        text
    });
    let why = loop {
        match read_pgm(&mut pipe) {
            Ok(Some(img)) => {
                if tx.send(Item::Frame(img)).is_err() {
                    return;
                }
            }
            Ok(None) => break None,
            Err(e) => break Some(format!("the decoder's output is not a gray frame ({e})")),
        }
    };
    let said = complaint.join().unwrap_or_default();
    let said = said.lines().next().map(|l| format!("ffmpeg: {}", l.trim()));
    let _ = tx.send(Item::End(why.into_iter().chain(said).collect::<Vec<_>>().join("; ")));
}

/// One PGM image, `None` at the end of the pipe.
fn read_pgm(r: &mut impl BufRead) -> std::io::Result<Option<GrayImage>> {
    let bad = |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, what.to_string());
    let mut fields = [0u32; 3];
    let magic = token(r)?;
    if magic.is_empty() {
        return Ok(None);
    }
    if magic != "P5" {
        return Err(bad("no P5 header"));
    }
    for f in &mut fields {
        *f = token(r)?.parse().map_err(|_| bad("a bad PGM header"))?;
    }
    let [w, h, max] = fields;
    if max != 255 || w == 0 || h == 0 || u64::from(w) * u64::from(h) > 1 << 28 {
        return Err(bad("a PGM frame that is not 8-bit or of a usable size"));
    }
    let mut px = vec![0u8; (w * h) as usize];
    r.read_exact(&mut px)?;
    Ok(GrayImage::from_raw(w, h, px))
}

/// The next whitespace-separated header token (the single whitespace byte after the last
/// one, before the pixels, is consumed too); empty at the end of the pipe.
fn token(r: &mut impl BufRead) -> std::io::Result<String> {
    let mut t = String::new();
    let mut byte = [0u8; 1];
    loop {
        if r.read(&mut byte)? == 0 {
            return Ok(t);
        }
        let c = byte[0];
        if c.is_ascii_whitespace() {
            if t.is_empty() {
                continue;
            }
            return Ok(t);
        }
        if t.len() > 16 {
            return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, "a PGM header token too long"));
        }
        t.push(c as char);
    }
}

/// A camera's frames: a directory of numbered images, or a video.
pub enum Source {
    /// `flight::frames::FrameDir`.
    Dir(super::frames::FrameDir),
    /// A file or stream ffmpeg decodes.
    Video(Video),
}

/// Every camera's source (`None`: the camera was not given, so its tasks see nothing).
pub struct Cameras(pub Vec<Option<Source>>);

impl Cameras {
    /// The videos that ended since the last call: (camera index, frames it gave, what went
    /// wrong or empty), each once, so the caller can say why a camera's frames stopped.
    pub fn newly_ended(&mut self) -> Vec<(usize, u64, String)> {
        let mut out = Vec::new();
        for (c, s) in self.0.iter_mut().enumerate() {
            if let Some(Source::Video(v)) = s
                && !v.announced
                && let Some(why) = v.ended.clone()
            {
                v.announced = true;
                out.push((c, v.delivered, why));
            }
        }
        out
    }

    /// Whether some camera is a video and every video has no frame left (a flight without
    /// another length flies until then).
    pub fn all_ended(&mut self) -> bool {
        let mut videos = 0;
        for s in self.0.iter_mut().flatten() {
            if let Source::Video(v) = s {
                if !v.at_end() {
                    return false;
                }
                videos += 1;
            }
        }
        videos > 0
    }
}

impl Frames for Cameras {
    fn frames(
        &mut self,
        camera: CameraId,
        first: u64,
        count: u32,
        each: &mut dyn FnMut(&GrayImage) -> Result<(), TaskError>,
    ) -> Result<(), FrameProblem> {
        match self.0.get_mut(camera.0) {
            Some(Some(Source::Video(v))) => v.feed(first, count, each),
            Some(Some(Source::Dir(d))) => d.read(first, count, each),
            _ => Err(FrameProblem::Missing { first, count }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::read_pgm;

    #[test]
    fn pgm_frames_parse_back_to_back_and_the_pipe_ends_cleanly() {
        let mut bytes = b"P5\n2 1\n255\n\x01\x02".to_vec();
        bytes.extend(b"P5\n1 2\n255\n\x03\x04");
        let mut r = std::io::Cursor::new(bytes);
        assert_eq!(read_pgm(&mut r).unwrap().unwrap().into_raw(), vec![1, 2]);
        let second = read_pgm(&mut r).unwrap().unwrap();
        assert_eq!((second.width(), second.height()), (1, 2));
        assert!(read_pgm(&mut r).unwrap().is_none());
        let mut truncated = std::io::Cursor::new(b"P5\n4 4\n255\n\x01".to_vec());
        assert!(read_pgm(&mut truncated).is_err());
        let mut other = std::io::Cursor::new(b"P6\n1 1\n255\n\x01\x02\x03".to_vec());
        assert!(read_pgm(&mut other).is_err());
    }
}
