//! The MAVLink connection to the autopilot: connection strings as pymavlink spells them,
//! a reader thread that frames, counts and queues what arrives (the queue is bounded, so a
//! flooding peer costs counted drops, never memory), and sending.

use super::frame::{self, Counts};
use mavlink::ardupilotmega::MavMessage;
use mavlink::{MavConnection, MavHeader, MavlinkVersion};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Messages queued between the reader and the slice loop; beyond this they are dropped
/// and counted (`Counts::overflow`).
pub const QUEUE: usize = 4096;

/// Where the autopilot is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Endpoint {
    /// `udpin:HOST:PORT`: listen there; reply to whoever spoke last.
    UdpIn(SocketAddr),
    /// `udpout:HOST:PORT`: send there, from an ephemeral port.
    UdpOut(SocketAddr),
    /// `tcpout:HOST:PORT` (or `tcp:`): connect there.
    TcpOut(SocketAddr),
    /// `serial:PATH:BAUD`.
    Serial(String, u32),
}

/// Why a connection string was refused or a connection not made.
#[derive(Debug)]
pub enum LinkError {
    /// Not `udpin:`, `udpout:`, `tcpout:` or `serial:`.
    Scheme(String),
    /// The address does not resolve.
    Address(String),
    /// The socket or device could not be opened.
    Open(String, std::io::Error),
}

impl std::fmt::Display for LinkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkError::Scheme(s) => write!(
                f,
                "`{s}` is not a MAVLink connection: expected udpin:HOST:PORT, udpout:HOST:PORT, tcpout:HOST:PORT or serial:PATH:BAUD"
            ),
            LinkError::Address(s) => write!(f, "`{s}`: expected HOST:PORT (e.g. 127.0.0.1:14550)"),
            LinkError::Open(s, e) => write!(f, "cannot open {s}: {e}"),
        }
    }
}

impl std::error::Error for LinkError {}

fn address(s: &str) -> Result<SocketAddr, LinkError> {
    s.to_socket_addrs().ok().and_then(|mut a| a.next()).ok_or_else(|| LinkError::Address(s.to_string()))
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::UdpIn(a) => write!(f, "udpin:{a}"),
            Endpoint::UdpOut(a) => write!(f, "udpout:{a}"),
            Endpoint::TcpOut(a) => write!(f, "tcpout:{a}"),
            Endpoint::Serial(p, b) => write!(f, "serial:{p}:{b}"),
        }
    }
}

impl std::str::FromStr for Endpoint {
    type Err = LinkError;
    fn from_str(s: &str) -> Result<Endpoint, LinkError> {
        let (scheme, rest) = s.split_once(':').ok_or_else(|| LinkError::Scheme(s.to_string()))?;
        match scheme {
            "udpin" => Ok(Endpoint::UdpIn(address(rest)?)),
            "udpout" | "udp" => Ok(Endpoint::UdpOut(address(rest)?)),
            "tcpout" | "tcp" => Ok(Endpoint::TcpOut(address(rest)?)),
            "serial" => {
                let (path, baud) = rest.rsplit_once(':').ok_or_else(|| LinkError::Scheme(s.to_string()))?;
                let baud = baud.parse().map_err(|_| LinkError::Scheme(s.to_string()))?;
                Ok(Endpoint::Serial(path.to_string(), baud))
            }
            _ => Err(LinkError::Scheme(s.to_string())),
        }
    }
}

/// A message as it arrived.
#[derive(Clone, Debug)]
pub struct Received {
    /// When the reader framed it.
    pub at: Instant,
    /// Its sender.
    pub header: MavHeader,
    /// The message.
    pub msg: MavMessage,
}

enum Writer {
    Udp(UdpSocket, Arc<Mutex<Option<SocketAddr>>>),
    Tcp(TcpStream),
    Serial(Arc<mavlink::Connection<MavMessage>>),
}

/// An open connection: what arrived is queued for `recv_until`, sends go out at once.
pub struct Link {
    writer: Writer,
    queue: Receiver<Received>,
    counts: Arc<Mutex<Counts>>,
    header: Mutex<MavHeader>,
}

/// Where a reader thread puts what it frames.
#[derive(Clone)]
struct Sink {
    queue: SyncSender<Received>,
    counts: Arc<Mutex<Counts>>,
}

impl Sink {
    fn push(&self, header: MavHeader, msg: MavMessage) -> bool {
        match self.queue.try_send(Received { at: Instant::now(), header, msg }) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => self.counts.lock().map(|mut c| c.overflow += 1).is_ok(),
            Err(TrySendError::Disconnected(_)) => false,
        }
    }

    fn bytes(&self, bytes: &[u8], whole: bool) -> Option<usize> {
        let mut found = Vec::new();
        let cut = {
            let Ok(mut counts) = self.counts.lock() else { return None };
            let cut = frame::frames(bytes, &mut counts, |h, m| found.push((h, m)));
            if whole && cut.is_some() {
                counts.truncated += 1;
            }
            cut
        };
        for (h, m) in found {
            self.push(h, m);
        }
        cut
    }
}

impl Link {
    /// Connects to `endpoint` as `system_id`/`component_id` (our own header's ids).
    pub fn open(endpoint: &Endpoint, system_id: u8, component_id: u8) -> Result<Link, LinkError> {
        let (queue_in, queue) = sync_channel(QUEUE);
        let counts = Arc::new(Mutex::new(Counts::default()));
        let sink = Sink { queue: queue_in, counts: counts.clone() };
        let open_err = |e| LinkError::Open(endpoint.to_string(), e);
        let writer = match endpoint {
            Endpoint::UdpIn(addr) | Endpoint::UdpOut(addr) => {
                let listen = matches!(endpoint, Endpoint::UdpIn(_));
                let bind = if listen { *addr } else { SocketAddr::from(([0, 0, 0, 0], 0)) };
                let socket = UdpSocket::bind(bind).map_err(open_err)?;
                let peer = Arc::new(Mutex::new((!listen).then_some(*addr)));
                let (reader, seen) = (socket.try_clone().map_err(open_err)?, peer.clone());
                std::thread::spawn(move || udp_reader(reader, seen, listen, sink));
                Writer::Udp(socket, peer)
            }
            Endpoint::TcpOut(addr) => {
                let stream = TcpStream::connect(addr).map_err(open_err)?;
                let reader = stream.try_clone().map_err(open_err)?;
                std::thread::spawn(move || stream_reader(reader, sink));
                Writer::Tcp(stream)
            }
            Endpoint::Serial(path, baud) => {
                let url = format!("serial:{path}:{baud}");
                let conn = mavlink::connect::<MavMessage>(&url).map_err(|e| LinkError::Open(url.clone(), e))?;
                let conn = Arc::new(conn);
                let reader = conn.clone();
                std::thread::spawn(move || {
                    while let Ok((h, m)) = reader.recv() {
                        if !sink.push(h, m) {
                            break;
                        }
                    }
                });
                Writer::Serial(conn)
            }
        };
        let header = Mutex::new(MavHeader { system_id, component_id, sequence: 0 });
        Ok(Link { writer, queue, counts, header })
    }

    /// Waits until `deadline` for a message; `None` when none came.
    pub fn recv_until(&self, deadline: Instant) -> Option<Received> {
        let wait = deadline.saturating_duration_since(Instant::now());
        self.queue.recv_timeout(wait).ok()
    }

    /// What the reader has counted.
    pub fn counts(&self) -> Counts {
        self.counts.lock().map(|c| *c).unwrap_or_default()
    }

    /// Sends `msg` as MAVLink 2; `false` when it could not go out (no peer yet, or the
    /// socket refused it).
    pub fn send(&self, msg: &MavMessage) -> bool {
        let header = {
            let Ok(mut h) = self.header.lock() else { return false };
            let now = *h;
            h.sequence = h.sequence.wrapping_add(1);
            now
        };
        match &self.writer {
            Writer::Udp(socket, peer) => {
                let Some(to) = peer.lock().ok().and_then(|p| *p) else { return false };
                socket.send_to(&frame::encode(MavlinkVersion::V2, header, msg), to).is_ok()
            }
            Writer::Tcp(stream) => (&*stream).write_all(&frame::encode(MavlinkVersion::V2, header, msg)).is_ok(),
            Writer::Serial(conn) => conn.send(&header, msg).is_ok(),
        }
    }
}

fn udp_reader(socket: UdpSocket, peer: Arc<Mutex<Option<SocketAddr>>>, listen: bool, sink: Sink) {
    let mut buf = vec![0u8; 65536];
    while let Ok((n, from)) = socket.recv_from(&mut buf) {
        if listen && let Ok(mut p) = peer.lock() {
            *p = Some(from);
        }
        sink.bytes(&buf[..n], true);
    }
}

fn stream_reader(mut stream: TcpStream, sink: Sink) {
    let mut buf: Vec<u8> = Vec::new();
    let mut chunk = vec![0u8; 16384];
    while let Ok(n) = stream.read(&mut chunk) {
        if n == 0 {
            break;
        }
        buf.extend_from_slice(&chunk[..n]);
        match sink.bytes(&buf, false) {
            Some(cut) => {
                buf.drain(..cut);
            }
            None => buf.clear(),
        }
    }
}
