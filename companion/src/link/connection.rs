//! Opening the link (TCP, serial port, UDP socket), the connection the reader and writer threads
//! share, and the reader thread, which reads messages and reopens a connection that went down.

use std::io::{self, ErrorKind, Read, Write};
use std::net::{Shutdown, TcpStream, ToSocketAddrs, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::Duration;

use depthnav_contract::link::LinkAddress;
use mavlink::dialects::common::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{MavHeader, Message, SigningData};

use super::{LinkEvent, Slot, classic_serial, lock};

/// How long to wait between attempts to (re)open a link.
const RECONNECT_DELAY: Duration = Duration::from_millis(500);
/// Serial and UDP reads wake this often to notice a closed link (and serial writes time out after
/// as long: the port has one timeout).
const READ_TIMEOUT: Duration = Duration::from_millis(200);
/// A TCP write that cannot finish within this breaks the connection.
const TCP_WRITE_TIMEOUT: Duration = Duration::from_millis(500);
/// The TCP send buffer (Linux doubles it). Small, so that little can pile up in the kernel behind a
/// peer that stopped reading: with the default (hundreds of kB to MB) a stalled peer would take
/// minutes of stale setpoints before a write blocks, and would get them all, late, if it woke up.
const TCP_SEND_BUFFER: usize = 16 * 1024;

/// The write side of one opened link.
pub(super) enum Wire {
    /// Writes time out after [`TCP_WRITE_TIMEOUT`].
    Tcp(TcpStream),
    /// Writes time out after the port's timeout.
    Serial(Box<dyn Write + Send>),
    Udp(UdpWriter),
}

/// One opened link: the reader thread reads it, the writer thread writes it and may give it up.
pub(super) struct Connection {
    /// None once given up.
    pub(super) wire: Mutex<Option<Wire>>,
    /// Set by the writer thread when it gives the connection up, with why.
    broken: AtomicBool,
    pub(super) why: Mutex<String>,
}

impl Connection {
    pub(super) fn new(wire: Wire) -> Self {
        Self { wire: Mutex::new(Some(wire)), broken: AtomicBool::new(false), why: Mutex::default() }
    }

    pub(super) fn is_broken(&self) -> bool {
        self.broken.load(Ordering::Acquire)
    }

    /// Gives the connection up: a TCP stream is reset (queued bytes discarded: they are stale) and
    /// shut down, which fails the reader thread's read; a serial port's writer is closed and the
    /// reader thread reopens the port at its next read timeout.
    pub(super) fn give_up(&self, why: String) {
        // Marked broken first: the shutdown below wakes the reader thread, which must see why.
        *lock(&self.why) = why;
        self.broken.store(true, Ordering::Release);
        if let Some(Wire::Tcp(stream)) = lock(&self.wire).take() {
            // Linger 0: the last close sends a reset rather than delivering stale setpoints late.
            let _ = socket2::SockRef::from(&stream).set_linger(Some(Duration::ZERO));
            let _ = stream.shutdown(Shutdown::Both);
        }
    }
}

/// How to (re)open one kind of link. UDP listening sockets are bound once, up front, so that a bad
/// address fails at start-up.
pub(super) enum Opener {
    Tcp(String),
    Serial { path: String, baud: u32 },
    Udp(Arc<UdpSocket>, UdpPeer),
}

#[derive(Clone)]
pub(super) enum UdpPeer {
    /// udpin: answer whoever sent last.
    LastSender(Arc<Mutex<Option<std::net::SocketAddr>>>),
    /// udpout: always this peer.
    Fixed(std::net::SocketAddr),
}

impl Opener {
    pub(super) fn new(address: &LinkAddress) -> io::Result<Self> {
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

    /// Opens the link once: a reader for the reader thread and the write side.
    fn open(&self) -> io::Result<(Box<dyn Read + Send>, Wire, String)> {
        match self {
            Self::Tcp(host) => {
                let stream = TcpStream::connect(host.as_str())?;
                stream.set_nodelay(true)?;
                stream.set_write_timeout(Some(TCP_WRITE_TIMEOUT))?;
                // See TCP_SEND_BUFFER: little may wait in the kernel behind a stalled peer.
                socket2::SockRef::from(&stream).set_send_buffer_size(TCP_SEND_BUFFER)?;
                Ok((Box::new(stream.try_clone()?), Wire::Tcp(stream), format!("tcp {host}")))
            }
            Self::Serial { path, baud } => {
                let name = format!("serial {path} at {baud} baud");
                let port = match serialport::new(path.as_str(), *baud).timeout(READ_TIMEOUT).open()
                {
                    Ok(port) => port,
                    // No termios2 here (qemu-user, a filtering sandbox): the classic calls.
                    Err(e) if classic_serial::is_missing_termios2(&e) => {
                        let (reader, writer) = classic_serial::open(path, *baud, READ_TIMEOUT)
                            .map_err(|e| io::Error::other(format!("{path}: {e}")))?;
                        let name = format!("{name} (classic termios: no termios2 here)");
                        return Ok((Box::new(reader), Wire::Serial(Box::new(writer)), name));
                    }
                    Err(e) => return Err(io::Error::other(format!("{path}: {e}"))),
                };
                let writer =
                    port.try_clone().map_err(|e| io::Error::other(format!("{path}: {e}")))?;
                Ok((Box::new(SerialReader(port)), Wire::Serial(Box::new(writer)), name))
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
                Ok((Box::new(reader), Wire::Udp(writer), name))
            }
        }
    }
}

/// Reads the link, reopening it when it goes down. With `verifier` (a signing key) only frames
/// whose signature it accepts are handed on; the others are counted in `refused`.
pub(super) fn read_loop(
    opener: Opener,
    slot: Slot,
    tx: Sender<LinkEvent>,
    verifier: Option<SigningData>,
    refused: Arc<AtomicU64>,
) {
    let mut last_error = String::new();
    loop {
        let (reader, wire, name) = match opener.open() {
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
        let conn = Arc::new(Connection::new(wire));
        *lock(&slot) = Some(Arc::clone(&conn));
        if tx.send(LinkEvent::Up(name.clone())).is_err() {
            return;
        }
        let mut mav = mavlink::MavlinkReader::new(reader);
        let why = loop {
            // The writer gave the connection up (a TCP read then fails too; a serial one only
            // times out, so this is where a serial port is reopened).
            if conn.is_broken() {
                break lock(&conn.why).clone();
            }
            match read_checked(&mut mav, verifier.as_ref(), &refused) {
                Ok(Some((header, msg))) => {
                    if tx.send(LinkEvent::Message(header, Box::new(msg))).is_err() {
                        return;
                    }
                }
                Ok(None) => {}
                Err(mavlink::error::MessageReadError::Io(e))
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) => {}
                Err(mavlink::error::MessageReadError::Io(_)) if conn.is_broken() => {}
                Err(mavlink::error::MessageReadError::Io(e)) => break e.to_string(),
                // A frame that passed its CRC but does not decode: skip it.
                Err(mavlink::error::MessageReadError::Parse(_)) => {}
            }
        };
        *lock(&slot) = None;
        drop((mav, conn));
        if tx.send(LinkEvent::Down(format!("{name}: {why}"))).is_err() {
            return;
        }
        thread::sleep(RECONNECT_DELAY);
    }
}

/// The next message; `Ok(None)` when a frame was refused by `verifier` (counted in `refused`).
fn read_checked<R: Read>(
    mav: &mut mavlink::MavlinkReader<R>,
    verifier: Option<&SigningData>,
    refused: &AtomicU64,
) -> Result<Option<(MavHeader, MavMessage)>, MessageReadError> {
    let Some(verifier) = verifier else {
        return mav.read_any_message::<MavMessage>().map(Some);
    };
    let raw = mav.read_any_raw_message::<MavMessage>()?;
    if !super::signing::accepts(verifier, &raw) {
        let n = refused.fetch_add(1, Ordering::Relaxed) + 1;
        if n == 1 || n.is_multiple_of(1000) {
            tracing::warn!(
                "companion: {n} frames from the link refused: unsigned, not signed with \
                 signing_key_file's key, or replayed"
            );
        }
        return Ok(None);
    }
    let header = MavHeader {
        system_id: raw.system_id(),
        component_id: raw.component_id(),
        sequence: raw.sequence(),
    };
    let msg = MavMessage::parse(raw.version(), raw.message_id(), raw.payload())?;
    Ok(Some((header, msg)))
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

pub(super) struct UdpWriter {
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
