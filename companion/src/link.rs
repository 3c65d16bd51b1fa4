//! The MAVLink link to the autopilot, over any [`LinkAddress`]: TCP, UDP or a serial port.
//!
//! The companion owns its sockets and uses rust-mavlink only for framing (its connection types answer
//! only the last UDP sender and cannot reconnect). A background thread reads messages and keeps the
//! link up, reconnecting a dropped TCP or serial link; the control loop sends through [`LinkWriter`].

use std::io::{self, ErrorKind, Read, Write};
use std::net::{TcpStream, ToSocketAddrs, UdpSocket};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::Duration;

use depthnav_contract::link::LinkAddress;
use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, MavlinkVersion};

/// How long to wait between attempts to (re)open a link.
const RECONNECT_DELAY: Duration = Duration::from_millis(500);
/// Serial and UDP reads wake this often to notice a closed link.
const READ_TIMEOUT: Duration = Duration::from_millis(200);

type BoxWriter = Box<dyn Write + Send>;

/// Sends MAVLink 2 messages on the link, as one system/component.
pub struct LinkWriter {
    sink: Arc<Mutex<Option<BoxWriter>>>,
    header: MavHeader,
    buf: Vec<u8>,
    /// Messages dropped because the link was down.
    pub dropped: u64,
}

impl LinkWriter {
    /// Sends `msg`; returns `false` (and counts it) if the link is down right now.
    pub fn send(&mut self, msg: &MavMessage) -> bool {
        self.buf.clear();
        if mavlink::write_versioned_msg(&mut self.buf, MavlinkVersion::V2, self.header, msg)
            .is_err()
        {
            self.dropped += 1;
            return false;
        }
        self.header.sequence = self.header.sequence.wrapping_add(1);
        let mut sink = self.sink.lock().unwrap_or_else(|p| p.into_inner());
        // One write per message: on UDP that is one datagram.
        let ok =
            sink.as_mut().is_some_and(|w| w.write_all(&self.buf).and_then(|_| w.flush()).is_ok());
        if !ok {
            self.dropped += 1;
        }
        ok
    }

    /// Whether the link is up (TCP connected, serial port open, UDP peer known).
    pub fn is_up(&self) -> bool {
        self.sink.lock().unwrap_or_else(|p| p.into_inner()).is_some()
    }
}

/// What the reader thread reports.
#[derive(Debug, Clone)]
pub enum LinkEvent {
    /// A message from the other side.
    Message(MavHeader, Box<MavMessage>),
    /// The link came up (first connection or a reconnection).
    Up(String),
    /// The link went down; the thread keeps trying to reopen it.
    Down(String),
}

/// Opens the link described by `address` from a background thread, as `system_id`/`component_id`.
///
/// Returns at once: the link comes up when it can (a TCP server that is not there yet is retried),
/// and each state change and message arrives on the receiver.
pub fn open(
    address: &LinkAddress,
    system_id: u8,
    component_id: u8,
) -> io::Result<(LinkWriter, Receiver<LinkEvent>)> {
    let sink: Arc<Mutex<Option<BoxWriter>>> = Arc::new(Mutex::new(None));
    let (tx, rx) = mpsc::channel();
    let opener = Opener::new(address)?;
    let thread_sink = Arc::clone(&sink);
    thread::Builder::new()
        .name("mavlink-rx".into())
        .spawn(move || read_loop(opener, thread_sink, tx))?;
    let header = MavHeader { system_id: system_id.into(), component_id, sequence: 0 };
    Ok((LinkWriter { sink, header, buf: Vec::with_capacity(300), dropped: 0 }, rx))
}

/// How to (re)open one kind of link. UDP listening sockets are bound once, up front, so that a bad
/// address fails at start-up.
enum Opener {
    Tcp(String),
    Serial { path: String, baud: u32 },
    Udp(Arc<UdpSocket>, UdpPeer),
}

#[derive(Clone)]
enum UdpPeer {
    /// udpin: answer whoever sent last.
    LastSender(Arc<Mutex<Option<std::net::SocketAddr>>>),
    /// udpout: always this peer.
    Fixed(std::net::SocketAddr),
}

impl Opener {
    fn new(address: &LinkAddress) -> io::Result<Self> {
        Ok(match address {
            LinkAddress::TcpOut(host) => Self::Tcp(host.clone()),
            LinkAddress::Serial { path, baud } => Self::Serial { path: path.clone(), baud: *baud },
            LinkAddress::UdpIn(addr) => {
                let socket = UdpSocket::bind(addr)?;
                socket.set_read_timeout(Some(READ_TIMEOUT))?;
                Self::Udp(Arc::new(socket), UdpPeer::LastSender(Arc::new(Mutex::new(None))))
            }
            LinkAddress::UdpOut(host) => {
                let peer = host.to_socket_addrs()?.next().ok_or_else(|| {
                    io::Error::new(ErrorKind::NotFound, format!("{host}: no address"))
                })?;
                let bind = if peer.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
                let socket = UdpSocket::bind(bind)?;
                socket.set_read_timeout(Some(READ_TIMEOUT))?;
                Self::Udp(Arc::new(socket), UdpPeer::Fixed(peer))
            }
            LinkAddress::TcpIn(addr) => {
                return Err(io::Error::new(
                    ErrorKind::Unsupported,
                    format!(
                        "tcpin:{addr}: the companion connects to the autopilot; use tcpout:HOST:PORT (the SITL serves 127.0.0.1:5762)"
                    ),
                ));
            }
        })
    }

    /// Opens the link once: a reader for the thread and a writer for the sink.
    fn open(&self) -> io::Result<(Box<dyn Read + Send>, BoxWriter, String)> {
        match self {
            Self::Tcp(host) => {
                let stream = TcpStream::connect(host.as_str())?;
                stream.set_nodelay(true)?;
                Ok((Box::new(stream.try_clone()?), Box::new(stream), format!("tcp {host}")))
            }
            Self::Serial { path, baud } => {
                let port = serialport::new(path.as_str(), *baud)
                    .timeout(READ_TIMEOUT)
                    .open()
                    .map_err(|e| io::Error::other(format!("{path}: {e}")))?;
                let writer =
                    port.try_clone().map_err(|e| io::Error::other(format!("{path}: {e}")))?;
                Ok((
                    Box::new(SerialReader(port)),
                    Box::new(writer),
                    format!("serial {path} at {baud} baud"),
                ))
            }
            Self::Udp(socket, peer) => {
                let reader = UdpReader {
                    socket: Arc::clone(socket),
                    peer: peer.clone(),
                    buf: vec![0; 65_535],
                    len: 0,
                    pos: 0,
                };
                let writer = UdpWriter { socket: Arc::clone(socket), peer: peer.clone() };
                let name = match peer {
                    UdpPeer::Fixed(p) => format!("udp to {p}"),
                    UdpPeer::LastSender(_) => format!("udp on {}", socket.local_addr()?),
                };
                Ok((Box::new(reader), Box::new(writer), name))
            }
        }
    }
}

fn read_loop(opener: Opener, sink: Arc<Mutex<Option<BoxWriter>>>, tx: Sender<LinkEvent>) {
    let set_sink = |w: Option<BoxWriter>| *sink.lock().unwrap_or_else(|p| p.into_inner()) = w;
    let mut last_error = String::new();
    loop {
        let (reader, writer, name) = match opener.open() {
            Ok(parts) => parts,
            Err(e) => {
                // Report each distinct failure once, not every retry.
                let text = e.to_string();
                if text != last_error {
                    if tx.send(LinkEvent::Down(text.clone())).is_err() {
                        return;
                    }
                    last_error = text;
                }
                thread::sleep(RECONNECT_DELAY);
                continue;
            }
        };
        last_error.clear();
        set_sink(Some(writer));
        if tx.send(LinkEvent::Up(name.clone())).is_err() {
            return;
        }
        let mut mav = mavlink::MavlinkReader::new(reader);
        let why = loop {
            match mav.read_any_message::<MavMessage>() {
                Ok((header, msg)) => {
                    if tx.send(LinkEvent::Message(header, Box::new(msg))).is_err() {
                        return;
                    }
                }
                Err(mavlink::error::MessageReadError::Io(e))
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) => {}
                Err(mavlink::error::MessageReadError::Io(e)) => break e.to_string(),
                // A frame that passed its CRC but does not decode: skip it.
                Err(mavlink::error::MessageReadError::Parse(_)) => {}
            }
        };
        set_sink(None);
        if tx.send(LinkEvent::Down(format!("{name}: {why}"))).is_err() {
            return;
        }
        thread::sleep(RECONNECT_DELAY);
    }
}

/// serialport reports a read timeout as an error; an empty pty read (other end not open yet) is not
/// the end of the link either.
struct SerialReader(Box<dyn serialport::SerialPort>);

impl Read for SerialReader {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self.0.read(buf) {
            Ok(0) => Err(io::Error::new(ErrorKind::TimedOut, "no bytes")),
            other => other,
        }
    }
}

/// Presents datagrams as a byte stream, whole datagrams at a time, remembering the sender.
struct UdpReader {
    socket: Arc<UdpSocket>,
    peer: UdpPeer,
    buf: Vec<u8>,
    len: usize,
    pos: usize,
}

impl Read for UdpReader {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        if self.pos == self.len {
            let (n, from) = self.socket.recv_from(&mut self.buf)?;
            if let UdpPeer::LastSender(last) = &self.peer {
                *last.lock().unwrap_or_else(|p| p.into_inner()) = Some(from);
            }
            (self.len, self.pos) = (n, 0);
        }
        let n = out.len().min(self.len - self.pos);
        out[..n].copy_from_slice(&self.buf[self.pos..self.pos + n]);
        self.pos += n;
        Ok(n)
    }
}

struct UdpWriter {
    socket: Arc<UdpSocket>,
    peer: UdpPeer,
}

impl Write for UdpWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let peer = match &self.peer {
            UdpPeer::Fixed(p) => Some(*p),
            UdpPeer::LastSender(last) => *last.lock().unwrap_or_else(|p| p.into_inner()),
        };
        match peer {
            Some(p) => self.socket.send_to(buf, p),
            None => Err(io::Error::new(ErrorKind::NotConnected, "no UDP peer has sent yet")),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}
