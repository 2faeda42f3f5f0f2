//! `--measure TASK=udp:PORT`: a detector of one's own sends its measure as text, one number
//! per line (any number of lines per datagram); the slice takes the last that arrived.

use std::net::UdpSocket;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// Why a measure source could not be opened.
#[derive(Debug)]
pub enum MeasureError {
    /// Not `udp:PORT` or `udp:HOST:PORT`.
    Source(String),
    /// The socket could not be bound.
    Bind(String, std::io::Error),
}

impl std::fmt::Display for MeasureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeasureError::Source(s) => write!(f, "`{s}` is not a measure source: expected udp:PORT or udp:HOST:PORT"),
            MeasureError::Bind(s, e) => write!(f, "cannot listen on {s}: {e}"),
        }
    }
}

impl std::error::Error for MeasureError {}

struct Source {
    task: usize,
    last: Arc<Mutex<Option<f64>>>,
}

/// The open measure sources, by task.
#[derive(Default)]
pub struct Measures {
    sources: Vec<Source>,
    malformed: Arc<AtomicU64>,
}

impl Measures {
    /// Listens for `task`'s measure at `src` (`udp:PORT` binds 127.0.0.1).
    pub fn listen(&mut self, task: usize, src: &str) -> Result<(), MeasureError> {
        let rest = src.strip_prefix("udp:").ok_or_else(|| MeasureError::Source(src.to_string()))?;
        let addr = if rest.parse::<u16>().is_ok() { format!("127.0.0.1:{rest}") } else { rest.to_string() };
        let socket = UdpSocket::bind(&addr).map_err(|e| MeasureError::Bind(addr.clone(), e))?;
        let last = Arc::new(Mutex::new(None));
        let (slot, malformed) = (last.clone(), self.malformed.clone());
        std::thread::spawn(move || {
            let mut buf = vec![0u8; 65536];
            while let Ok(n) = socket.recv(&mut buf) {
                for line in String::from_utf8_lossy(&buf[..n]).lines().filter(|l| !l.trim().is_empty()) {
                    match line.trim().parse::<f64>() {
                        Ok(x) if x.is_finite() => {
                            if let Ok(mut s) = slot.lock() {
                                *s = Some(x);
                            }
                        }
                        _ => {
                            malformed.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                }
            }
        });
        self.sources.push(Source { task, last });
        Ok(())
    }

    /// The last measure of `task` since the last call, if one came.
    pub fn take(&mut self, task: usize) -> Option<f64> {
        let s = self.sources.iter().find(|s| s.task == task)?;
        s.last.lock().ok()?.take()
    }

    /// Lines that were not a finite number.
    pub fn malformed(&self) -> u64 {
        self.malformed.load(Ordering::Relaxed)
    }
}
