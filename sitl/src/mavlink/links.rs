//! Links: the sockets and serial ports MAVLink travels on, each with its own framing buffer.
//!
//! Every TCP client, every UDP peer and every serial port is one link with its own id, outgoing
//! queue and (in the server) its own stream rates and sequence numbers, so several ground
//! stations and the companion can talk to the vehicle at once. rust-mavlink's own `tcpin` and
//! `udpin` serve a single peer, so the sockets are ours and the crate only frames.
//!
//! Links report to the server through a std channel of [`LinkEvent`]s; the server answers on each
//! link's bounded queue. Both directions are bounded and never block the vehicle loop
//! (docs/sitl-mavlink.md, "Bounded inputs"):
//! - **In:** each link may have [`INBOUND_DEPTH`] frames waiting for the vehicle loop ([`Inbound`]);
//!   a frame beyond that is dropped (the newest, as a full UART drops) and counted, so a flooding
//!   client loses its own frames and nobody else's. The channel therefore holds at most
//!   links × [`INBOUND_DEPTH`] frames.
//! - **Out:** each link's queue holds [`QUEUE_DEPTH`] batches; a client that stopped reading loses
//!   what does not fit.
//! - **Peers:** a `tcpin` endpoint serves at most `--max-clients` clients and a `udpin` endpoint as
//!   many peers; others are refused and logged ([`Refusals`]). A UDP peer counts once it has sent a
//!   checked MAVLink frame: a stray datagram gets nothing back.

use std::collections::HashMap;
use std::io;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc as std_mpsc;
use std::time::Duration;

use depthnav_contract::link::LinkAddress;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream, UdpSocket};
use tokio::sync::mpsc;

use super::framing::{FrameReader, RawFrame};
use super::outbox::LinkId;

/// Batches of encoded frames a link may have queued before more are dropped.
pub const QUEUE_DEPTH: usize = 512;
/// A UDP peer silent this long stops being sent to (it will be re-added when it speaks), s.
pub const UDP_PEER_TIMEOUT_S: u64 = 30;
/// Frames one link may have waiting for the vehicle loop before its newest are dropped.
pub const INBOUND_DEPTH: usize = 256;
/// TCP clients of one `tcpin` endpoint, and peers of one `udpin` endpoint, served at once unless
/// `--max-clients` says otherwise (ArduPilot has 8 MAVLink channels on most boards).
pub const DEFAULT_MAX_CLIENTS: usize = 8;
/// Refusals and drops are logged at most this often per endpoint or link, s.
const REPORT_EVERY_S: u64 = 5;

/// One link's share of the channel to the vehicle loop: how many of its frames wait there, and
/// how many did not fit.
#[derive(Debug, Default)]
pub struct Inbound {
    waiting: AtomicUsize,
    dropped: AtomicU64,
}

impl Inbound {
    /// A place in the share for one more frame, or `None` (counted as dropped) when it is full.
    fn admit(self: &Arc<Self>) -> Option<Slot> {
        if self.waiting.fetch_add(1, Ordering::AcqRel) >= INBOUND_DEPTH {
            self.waiting.fetch_sub(1, Ordering::AcqRel);
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return None;
        }
        Some(Slot(Some(self.clone())))
    }

    /// Frames dropped so far because the share was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// A frame's place in its link's [`Inbound`] share, given back when the event carrying it is
/// dropped: handled, refused or discarded alike.
#[derive(Debug)]
pub struct Slot(Option<Arc<Inbound>>);

impl Slot {
    /// A frame that counts against no share (the fuzz target and tests, which feed the loop
    /// directly).
    pub fn untracked() -> Self {
        Self(None)
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        if let Some(inbound) = &self.0 {
            inbound.waiting.fetch_sub(1, Ordering::AcqRel);
        }
    }
}

/// Counts refusals of one kind and logs them at most every [`REPORT_EVERY_S`]: a connection
/// flood must not become a log flood.
struct Refusals {
    what: String,
    count: u64,
    reported: u64,
    last_report: Option<tokio::time::Instant>,
}

impl Refusals {
    fn new(what: String) -> Self {
        Self { what, count: 0, reported: 0, last_report: None }
    }

    /// Counts one refusal of `whom`; logs `why` with the count if the last report is old enough.
    fn refuse(&mut self, whom: &dyn std::fmt::Display, why: &str) {
        self.count += 1;
        let now = tokio::time::Instant::now();
        if self.last_report.is_none_or(|t| now - t >= Duration::from_secs(REPORT_EVERY_S)) {
            let since = self.count - self.reported;
            tracing::warn!(
                "sitl: {}: refused {whom}: {why} ({since} refused since the last report, {} in all)",
                self.what,
                self.count
            );
            self.reported = self.count;
            self.last_report = Some(now);
        }
    }
}

/// What links tell the server.
#[derive(Debug)]
pub enum LinkEvent {
    /// A link opened: send its frames on `tx`.
    Opened {
        /// The new link.
        id: LinkId,
        /// Where to queue bytes for it.
        tx: mpsc::Sender<Vec<u8>>,
        /// For logs: "tcpin:127.0.0.1:5760 from 127.0.0.1:53412".
        name: String,
        /// Which `--mavlink` endpoint it belongs to, 0-based in command-line order
        /// (SIM_LINK_MASK's bit).
        endpoint: usize,
    },
    /// A checked frame arrived.
    Frame {
        /// The link it came on.
        id: LinkId,
        /// The frame.
        frame: Box<RawFrame>,
        /// Its place in the link's share of the channel, given back when the event is dropped.
        slot: Slot,
    },
    /// The link is gone.
    Closed {
        /// The link.
        id: LinkId,
    },
}

/// Hands out link ids and carries events to the server.
#[derive(Clone)]
pub struct LinkHub {
    next_id: Arc<AtomicU64>,
    events: std_mpsc::Sender<LinkEvent>,
    endpoint: usize,
    /// Clients of a `tcpin` endpoint, peers of a `udpin` one, served at once (`--max-clients`).
    max_clients: usize,
}

impl LinkHub {
    /// A hub reporting to `events`, whose server endpoints serve up to `max_clients` each.
    pub fn new(events: std_mpsc::Sender<LinkEvent>, max_clients: usize) -> Self {
        Self { next_id: Arc::new(AtomicU64::new(1)), events, endpoint: 0, max_clients }
    }

    /// The hub for the links of the `index`-th endpoint (they report it in [`LinkEvent::Opened`]).
    pub fn for_endpoint(&self, index: usize) -> Self {
        Self { endpoint: index, ..self.clone() }
    }

    fn open(&self, name: String) -> (InLink, mpsc::Receiver<Vec<u8>>) {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let (tx, rx) = mpsc::channel(QUEUE_DEPTH);
        let _ = self.events.send(LinkEvent::Opened {
            id,
            tx,
            name: name.clone(),
            endpoint: self.endpoint,
        });
        let link =
            InLink { id, inbound: Arc::default(), drops: Refusals::new(name), hub: self.clone() };
        (link, rx)
    }
}

/// A link's way in: its frames go to the vehicle loop within its [`Inbound`] share.
struct InLink {
    id: LinkId,
    inbound: Arc<Inbound>,
    drops: Refusals,
    hub: LinkHub,
}

impl InLink {
    /// Sends every whole frame `reader` holds; those beyond the link's share are dropped.
    fn frames(&mut self, reader: &mut FrameReader) {
        while let Some(frame) = reader.next_frame() {
            self.send(frame);
        }
    }

    fn send(&mut self, frame: RawFrame) {
        match self.inbound.admit() {
            Some(slot) => {
                let event = LinkEvent::Frame { id: self.id, frame: Box::new(frame), slot };
                let _ = self.hub.events.send(event);
            }
            None => {
                let why = format!("{INBOUND_DEPTH} frames already wait for the vehicle loop");
                self.drops.refuse(&format_args!("a frame (msg id {})", frame.message_id), &why);
            }
        }
    }
}

impl Drop for InLink {
    fn drop(&mut self) {
        let _ = self.hub.events.send(LinkEvent::Closed { id: self.id });
        let dropped = self.inbound.dropped();
        if dropped > 0 {
            tracing::warn!(
                "sitl: {}: closed, {dropped} frames in dropped (queue full)",
                self.drops.what
            );
        }
    }
}

/// A bound listening socket or a link that will connect, ready to run.
pub enum Endpoint {
    /// Listening TCP socket.
    TcpIn(TcpListener, LinkAddress),
    /// TCP client to this address (reconnects while the program runs).
    TcpOut(String),
    /// Bound UDP socket answering every peer.
    UdpIn(UdpSocket, LinkAddress),
    /// UDP socket sending to a fixed peer.
    UdpOut(UdpSocket, String),
    /// Open serial port.
    Serial(Box<dyn serialport::SerialPort>, String),
}

/// Binds or opens `address` now, so a port in use or a missing device is an error at startup.
pub async fn open(address: &LinkAddress) -> io::Result<Endpoint> {
    let context = |e: io::Error| io::Error::new(e.kind(), format!("{address}: {e}"));
    Ok(match address {
        LinkAddress::TcpIn(a) => {
            Endpoint::TcpIn(TcpListener::bind(a).await.map_err(context)?, address.clone())
        }
        LinkAddress::TcpOut(a) => Endpoint::TcpOut(a.clone()),
        LinkAddress::UdpIn(a) => {
            Endpoint::UdpIn(UdpSocket::bind(a).await.map_err(context)?, address.clone())
        }
        LinkAddress::UdpOut(a) => {
            let socket = UdpSocket::bind("0.0.0.0:0").await.map_err(context)?;
            socket.connect(a).await.map_err(context)?;
            Endpoint::UdpOut(socket, a.clone())
        }
        LinkAddress::Serial { path, baud } => {
            let port = serialport::new(path, *baud)
                .timeout(Duration::from_millis(50))
                .open()
                .map_err(|e| io::Error::other(format!("{address}: {e}")))?;
            Endpoint::Serial(port, address.to_string())
        }
    })
}

impl Endpoint {
    /// The local address of a listening or UDP socket (the real port when bound to port 0).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        match self {
            Endpoint::TcpIn(l, _) => l.local_addr().ok(),
            Endpoint::UdpIn(s, _) | Endpoint::UdpOut(s, _) => s.local_addr().ok(),
            _ => None,
        }
    }

    /// Runs the endpoint until the program ends.
    pub async fn run(self, hub: LinkHub) {
        match self {
            Endpoint::TcpIn(listener, address) => {
                let clients = Arc::new(AtomicUsize::new(0));
                let mut refusals = Refusals::new(address.to_string());
                loop {
                    match listener.accept().await {
                        Ok((stream, peer)) => {
                            if clients.load(Ordering::Acquire) >= hub.max_clients {
                                // Dropping the stream closes it: the client sees the refusal.
                                let why = format!(
                                    "{} clients already connected (--max-clients)",
                                    hub.max_clients
                                );
                                refusals.refuse(&peer, &why);
                                continue;
                            }
                            clients.fetch_add(1, Ordering::AcqRel);
                            let _ = stream.set_nodelay(true);
                            let (name, hub, clients) =
                                (format!("{address} from {peer}"), hub.clone(), clients.clone());
                            tokio::spawn(async move {
                                run_stream(stream, name, hub).await;
                                clients.fetch_sub(1, Ordering::AcqRel);
                            });
                        }
                        Err(e) => {
                            tracing::warn!(%address, error = %e, "sitl: accept failed");
                            tokio::time::sleep(Duration::from_millis(100)).await;
                        }
                    }
                }
            }
            Endpoint::TcpOut(address) => loop {
                match TcpStream::connect(&address).await {
                    Ok(stream) => {
                        let _ = stream.set_nodelay(true);
                        run_stream(stream, format!("tcpout:{address}"), hub.clone()).await;
                    }
                    Err(_) => tokio::time::sleep(Duration::from_secs(1)).await,
                }
            },
            Endpoint::UdpIn(socket, address) => run_udp_in(socket, address, hub).await,
            Endpoint::UdpOut(socket, address) => run_udp_out(socket, address, hub).await,
            Endpoint::Serial(port, name) => {
                // Serial I/O blocks: two threads, bridged to the async queue.
                let _ = tokio::task::spawn_blocking(move || run_serial(port, name, hub)).await;
            }
        }
    }
}

async fn run_stream(stream: TcpStream, name: String, hub: LinkHub) {
    let (mut read, mut write) = stream.into_split();
    let (mut link, mut rx) = hub.open(name);
    let writer = tokio::spawn(async move {
        while let Some(bytes) = rx.recv().await {
            if write.write_all(&bytes).await.is_err() {
                break;
            }
        }
    });
    let mut reader = FrameReader::new();
    let mut buf = vec![0u8; 4096];
    loop {
        match read.read(&mut buf).await {
            Ok(0) | Err(_) => break,
            Ok(n) => {
                reader.push(&buf[..n]);
                link.frames(&mut reader);
            }
        }
    }
    writer.abort();
}

struct UdpPeer {
    link: InLink,
    last_heard: tokio::time::Instant,
    writer: tokio::task::JoinHandle<()>,
}

/// The checked frames of one datagram (frames do not span datagrams).
fn datagram_frames(datagram: &[u8]) -> Vec<RawFrame> {
    let mut reader = FrameReader::new();
    reader.push(datagram);
    std::iter::from_fn(|| reader.next_frame()).collect()
}

async fn run_udp_in(socket: UdpSocket, address: LinkAddress, hub: LinkHub) {
    let socket = Arc::new(socket);
    let mut peers: HashMap<SocketAddr, UdpPeer> = HashMap::new();
    let mut refusals = Refusals::new(address.to_string());
    let mut buf = vec![0u8; 65_536];
    loop {
        let (n, from) = match socket.recv_from(&mut buf).await {
            Ok(x) => x,
            // ICMP port-unreachable from a peer that went away shows up here on some systems;
            // the pause keeps a persistent error from spinning.
            Err(_) => {
                tokio::time::sleep(Duration::from_millis(10)).await;
                continue;
            }
        };
        let now = tokio::time::Instant::now();
        peers.retain(|_, p| {
            let alive = now.duration_since(p.last_heard) < Duration::from_secs(UDP_PEER_TIMEOUT_S);
            if !alive {
                p.writer.abort();
            }
            alive
        });
        let frames = datagram_frames(&buf[..n]);
        if frames.is_empty() {
            continue; // not MAVLink: no peer, no telemetry for it
        }
        if !peers.contains_key(&from) && peers.len() >= hub.max_clients {
            let why = format!("{} peers already served (--max-clients)", hub.max_clients);
            refusals.refuse(&from, &why);
            continue;
        }
        let peer = peers.entry(from).or_insert_with(|| {
            let (link, mut rx) = hub.open(format!("{address} from {from}"));
            let socket = socket.clone();
            let writer = tokio::spawn(async move {
                while let Some(bytes) = rx.recv().await {
                    let _ = socket.send_to(&bytes, from).await;
                }
            });
            UdpPeer { link, last_heard: now, writer }
        });
        peer.last_heard = now;
        for frame in frames {
            peer.link.send(frame);
        }
    }
}

async fn run_udp_out(socket: UdpSocket, address: String, hub: LinkHub) {
    let socket = Arc::new(socket);
    let (mut link, mut rx) = hub.open(format!("udpout:{address}"));
    let out = socket.clone();
    tokio::spawn(async move {
        while let Some(bytes) = rx.recv().await {
            // Nobody listening yet is normal for udpout (the GCS starts later).
            let _ = out.send(&bytes).await;
        }
    });
    let mut buf = vec![0u8; 65_536];
    loop {
        match socket.recv(&mut buf).await {
            Ok(n) => {
                for frame in datagram_frames(&buf[..n]) {
                    link.send(frame);
                }
            }
            Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
        }
    }
}

fn run_serial(port: Box<dyn serialport::SerialPort>, name: String, hub: LinkHub) {
    use std::io::{Read, Write};
    let (mut link, mut rx) = hub.open(name.clone());
    let mut write_port = match port.try_clone() {
        Ok(p) => p,
        Err(e) => {
            tracing::error!(link = %name, error = %e, "sitl: serial port not opened for writing");
            return;
        }
    };
    std::thread::spawn(move || {
        while let Some(bytes) = rx.blocking_recv() {
            if write_port.write_all(&bytes).is_err() {
                break;
            }
        }
    });
    let mut port = port;
    let mut reader = FrameReader::new();
    let mut buf = vec![0u8; 4096];
    loop {
        match port.read(&mut buf) {
            Ok(0) => std::thread::sleep(Duration::from_millis(5)),
            Ok(n) => {
                reader.push(&buf[..n]);
                link.frames(&mut reader);
            }
            Err(e)
                if e.kind() == io::ErrorKind::TimedOut
                    || e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => {
                tracing::warn!(link = %name, error = %e, "sitl: serial read failed");
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_link_share_holds_inbound_depth_frames_and_frees_a_place_per_event_dropped() {
        let inbound = Arc::new(Inbound::default());
        let mut slots: Vec<Slot> =
            (0..INBOUND_DEPTH).map(|_| inbound.admit().expect("room")).collect();
        assert!(inbound.admit().is_none(), "full: the newest is dropped");
        assert!(inbound.admit().is_none());
        assert_eq!(inbound.dropped(), 2);
        slots.pop();
        slots.push(inbound.admit().expect("the place given back"));
        assert!(inbound.admit().is_none());
        assert_eq!(inbound.dropped(), 3);
        drop(slots);
        assert!(inbound.admit().is_some(), "empty again");
    }
}
