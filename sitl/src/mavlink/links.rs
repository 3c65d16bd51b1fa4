//! Links: the sockets and serial ports MAVLink travels on, each with its own framing buffer.
//!
//! Every TCP client, every UDP peer and every serial port is one link with its own id, outgoing
//! queue and (in the server) its own stream rates and sequence numbers, so several ground
//! stations and the companion can talk to the vehicle at once. rust-mavlink's own `tcpin` and
//! `udpin` serve a single peer, so the sockets are ours and the crate only frames.
//!
//! Links report to the server through a std channel of [`LinkEvent`]s; the server answers on each
//! link's bounded queue. A queue that is full (a client that stopped reading) drops what does not
//! fit, as a UART does, rather than stalling the simulation.

use std::collections::HashMap;
use std::io;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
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
}

impl LinkHub {
    /// A hub reporting to `events`.
    pub fn new(events: std_mpsc::Sender<LinkEvent>) -> Self {
        Self { next_id: Arc::new(AtomicU64::new(1)), events, endpoint: 0 }
    }

    /// The hub for the links of the `index`-th endpoint (they report it in [`LinkEvent::Opened`]).
    pub fn for_endpoint(&self, index: usize) -> Self {
        Self { endpoint: index, ..self.clone() }
    }

    fn open(&self, name: String) -> (LinkId, mpsc::Receiver<Vec<u8>>) {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let (tx, rx) = mpsc::channel(QUEUE_DEPTH);
        let _ = self.events.send(LinkEvent::Opened { id, tx, name, endpoint: self.endpoint });
        (id, rx)
    }

    fn frames(&self, id: LinkId, reader: &mut FrameReader) {
        while let Some(frame) = reader.next_frame() {
            let _ = self.events.send(LinkEvent::Frame { id, frame: Box::new(frame) });
        }
    }

    fn close(&self, id: LinkId) {
        let _ = self.events.send(LinkEvent::Closed { id });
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
            Endpoint::TcpIn(listener, address) => loop {
                match listener.accept().await {
                    Ok((stream, peer)) => {
                        let _ = stream.set_nodelay(true);
                        tokio::spawn(run_stream(
                            stream,
                            format!("{address} from {peer}"),
                            hub.clone(),
                        ));
                    }
                    Err(e) => {
                        tracing::warn!(%address, error = %e, "sitl: accept failed");
                        tokio::time::sleep(Duration::from_millis(100)).await;
                    }
                }
            },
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
    let (id, mut rx) = hub.open(name);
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
                hub.frames(id, &mut reader);
            }
        }
    }
    writer.abort();
    hub.close(id);
}

struct UdpPeer {
    id: LinkId,
    reader: FrameReader,
    last_heard: tokio::time::Instant,
    writer: tokio::task::JoinHandle<()>,
}

async fn run_udp_in(socket: UdpSocket, address: LinkAddress, hub: LinkHub) {
    let socket = Arc::new(socket);
    let mut peers: HashMap<SocketAddr, UdpPeer> = HashMap::new();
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
                hub.close(p.id);
            }
            alive
        });
        let peer = peers.entry(from).or_insert_with(|| {
            let (id, mut rx) = hub.open(format!("{address} from {from}"));
            let socket = socket.clone();
            let writer = tokio::spawn(async move {
                while let Some(bytes) = rx.recv().await {
                    let _ = socket.send_to(&bytes, from).await;
                }
            });
            UdpPeer { id, reader: FrameReader::new(), last_heard: now, writer }
        });
        peer.last_heard = now;
        peer.reader.push(&buf[..n]);
        hub.frames(peer.id, &mut peer.reader);
        peer.reader.discard_partial();
    }
}

async fn run_udp_out(socket: UdpSocket, address: String, hub: LinkHub) {
    let socket = Arc::new(socket);
    let (id, mut rx) = hub.open(format!("udpout:{address}"));
    let out = socket.clone();
    tokio::spawn(async move {
        while let Some(bytes) = rx.recv().await {
            // Nobody listening yet is normal for udpout (the GCS starts later).
            let _ = out.send(&bytes).await;
        }
    });
    let mut reader = FrameReader::new();
    let mut buf = vec![0u8; 65_536];
    loop {
        match socket.recv(&mut buf).await {
            Ok(n) => {
                reader.push(&buf[..n]);
                hub.frames(id, &mut reader);
                reader.discard_partial();
            }
            Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
        }
    }
}

fn run_serial(port: Box<dyn serialport::SerialPort>, name: String, hub: LinkHub) {
    use std::io::{Read, Write};
    let (id, mut rx) = hub.open(name.clone());
    let mut write_port = match port.try_clone() {
        Ok(p) => p,
        Err(e) => {
            tracing::error!(link = %name, error = %e, "sitl: serial port not opened for writing");
            hub.close(id);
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
                hub.frames(id, &mut reader);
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
    hub.close(id);
}
