//! The MAVLink link to the autopilot, over any [`LinkAddress`]: TCP, UDP or a serial port.
//!
//! The companion owns its sockets and uses rust-mavlink only for framing (its connection types answer
//! only the last UDP sender and cannot reconnect). A background thread reads messages and keeps the
//! link up, reconnecting a dropped TCP or serial link.
//!
//! No write may block the control loop: [`LinkWriter::send`] encodes the message and hands it to a
//! writer thread through a bounded queue, never waiting. The writer thread discards what waited too
//! long (a stale setpoint is never sent late), writes with a timeout, and gives a connection up when
//! a write fails or times out or (TCP) the peer stops taking bytes: it shuts the connection down,
//! the reader thread notices and reconnects, and the next connection gets the writes.

use std::collections::VecDeque;
use std::fmt;
use std::io::{self, ErrorKind, Read, Write};
use std::net::{Shutdown, TcpStream, ToSocketAddrs, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use depthnav_contract::link::LinkAddress;
use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, MavlinkVersion};

/// How long to wait between attempts to (re)open a link.
const RECONNECT_DELAY: Duration = Duration::from_millis(500);
/// Serial and UDP reads wake this often to notice a closed link (and serial writes time out after
/// as long: the port has one timeout).
const READ_TIMEOUT: Duration = Duration::from_millis(200);
/// Messages waiting for the writer thread; beyond this the newest is dropped.
const QUEUE_CAPACITY: usize = 64;
/// A message that waited longer than this in the queue is discarded unsent.
const MAX_QUEUE_AGE: Duration = Duration::from_millis(500);
/// A TCP write that cannot finish within this breaks the connection.
const TCP_WRITE_TIMEOUT: Duration = Duration::from_millis(500);
/// The TCP send buffer (Linux doubles it). Small, so that little can pile up in the kernel behind a
/// peer that stopped reading: with the default (hundreds of kB to MB) a stalled peer would take
/// minutes of stale setpoints before a write blocks, and would get them all, late, if it woke up.
const TCP_SEND_BUFFER: usize = 16 * 1024;
/// Bytes written to a TCP connection and not yet acknowledged by the peer for this long mean the
/// peer has stopped reading (its window is closed): the connection is given up. Even a 16 kB buffer
/// takes about a minute to fill at the companion's ~350 B/s, so this, not a blocked write, is what
/// notices a stalled peer within seconds. Well above a healthy link's delayed-ACK time (≤ 0.2 s).
const TCP_STALL_LIMIT: Duration = Duration::from_secs(1);
/// The writer thread wakes at least this often to check a TCP connection for a stall.
const WRITER_TICK: Duration = Duration::from_millis(100);

/// What happened to the messages given to [`LinkWriter::send`] (and to the connections).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Messages written to the link.
    pub sent: u64,
    /// Dropped at once: the writer thread's queue was full.
    pub dropped_queue_full: u64,
    /// Discarded unsent: waited in the queue longer than 0.5 s.
    pub dropped_stale: u64,
    /// Dropped: no connection (TCP/serial down, or no UDP peer yet).
    pub dropped_link_down: u64,
    /// Lost in a write that failed or timed out (or did not encode).
    pub write_failures: u64,
    /// Connections given up by the writer (write failure or timeout, or a TCP peer that stopped
    /// reading); each is reopened by the reader thread.
    pub broken_connections: u64,
}

impl LinkStats {
    /// Messages that were not sent, for any reason.
    pub fn not_sent(&self) -> u64 {
        self.dropped_queue_full + self.dropped_stale + self.dropped_link_down + self.write_failures
    }
}

impl fmt::Display for LinkStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "sent {}, not sent {} (queue full {}, stale {}, link down {}, write failed {}), {} connections broken",
            self.sent,
            self.not_sent(),
            self.dropped_queue_full,
            self.dropped_stale,
            self.dropped_link_down,
            self.write_failures,
            self.broken_connections
        )
    }
}

/// The counters behind [`LinkStats`], shared by the control thread and the writer thread.
#[derive(Debug, Default)]
struct Counters {
    sent: AtomicU64,
    dropped_queue_full: AtomicU64,
    dropped_stale: AtomicU64,
    dropped_link_down: AtomicU64,
    write_failures: AtomicU64,
    broken_connections: AtomicU64,
    /// Messages put in the queue, and those the writer thread has finished with (either way).
    queued: AtomicU64,
    done: AtomicU64,
}

impl Counters {
    fn bump(counter: &AtomicU64) {
        counter.fetch_add(1, Ordering::Relaxed);
    }

    fn snapshot(&self) -> LinkStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        LinkStats {
            sent: get(&self.sent),
            dropped_queue_full: get(&self.dropped_queue_full),
            dropped_stale: get(&self.dropped_stale),
            dropped_link_down: get(&self.dropped_link_down),
            write_failures: get(&self.write_failures),
            broken_connections: get(&self.broken_connections),
        }
    }
}

/// An encoded message waiting for the writer thread.
struct Queued {
    bytes: Vec<u8>,
    at: Instant,
}

/// Sends MAVLink 2 messages on the link, as one system/component, without ever blocking.
pub struct LinkWriter {
    queue: SyncSender<Queued>,
    header: MavHeader,
    counters: Arc<Counters>,
}

impl LinkWriter {
    /// Queues `msg` for the writer thread; returns `false` (and counts it) if the queue is full.
    /// Never blocks. Whether it is then sent shows in [`Self::stats`].
    pub fn send(&mut self, msg: &MavMessage) -> bool {
        let mut bytes = Vec::with_capacity(280);
        if mavlink::write_versioned_msg(&mut bytes, MavlinkVersion::V2, self.header, msg).is_err() {
            Counters::bump(&self.counters.write_failures);
            return false;
        }
        self.header.sequence = self.header.sequence.wrapping_add(1);
        match self.queue.try_send(Queued { bytes, at: Instant::now() }) {
            Ok(()) => {
                Counters::bump(&self.counters.queued);
                true
            }
            Err(TrySendError::Full(_)) => {
                Counters::bump(&self.counters.dropped_queue_full);
                false
            }
            Err(TrySendError::Disconnected(_)) => {
                Counters::bump(&self.counters.dropped_link_down);
                false
            }
        }
    }

    /// What became of the messages so far.
    pub fn stats(&self) -> LinkStats {
        self.counters.snapshot()
    }

    /// Waits up to `timeout` for the writer thread to finish with every queued message (sent or
    /// dropped); returns whether it did. For the last stop setpoint at shutdown.
    pub fn flush(&self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            let queued = self.counters.queued.load(Ordering::Acquire);
            if self.counters.done.load(Ordering::Acquire) >= queued {
                return true;
            }
            if Instant::now() >= deadline {
                return false;
            }
            thread::sleep(Duration::from_millis(2));
        }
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

/// Opens the link described by `address` from background threads, as `system_id`/`component_id`.
///
/// Returns at once: the link comes up when it can (a TCP server that is not there yet is retried),
/// and each state change and message arrives on the receiver.
pub fn open(
    address: &LinkAddress,
    system_id: u8,
    component_id: u8,
) -> io::Result<(LinkWriter, Receiver<LinkEvent>)> {
    let slot: Slot = Arc::new(Mutex::new(None));
    let (tx, rx) = mpsc::channel();
    let (queue, queued) = mpsc::sync_channel(QUEUE_CAPACITY);
    let counters = Arc::new(Counters::default());
    let opener = Opener::new(address)?;
    let reader_slot = Arc::clone(&slot);
    thread::Builder::new()
        .name("mavlink-rx".into())
        .spawn(move || read_loop(opener, reader_slot, tx))?;
    let writer_counters = Arc::clone(&counters);
    thread::Builder::new()
        .name("mavlink-tx".into())
        .spawn(move || write_loop(queued, slot, writer_counters))?;
    let header = MavHeader { system_id: system_id.into(), component_id, sequence: 0 };
    Ok((LinkWriter { queue, header, counters }, rx))
}

/// The current connection, installed by the reader thread, written by the writer thread.
type Slot = Arc<Mutex<Option<Arc<Connection>>>>;

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The write side of one opened link.
enum Wire {
    /// Writes time out after [`TCP_WRITE_TIMEOUT`].
    Tcp(TcpStream),
    /// Writes time out after the port's timeout.
    Serial(Box<dyn serialport::SerialPort>),
    Udp(UdpWriter),
}

/// One opened link: the reader thread reads it, the writer thread writes it and may give it up.
struct Connection {
    /// None once given up.
    wire: Mutex<Option<Wire>>,
    /// Set by the writer thread when it gives the connection up, with why.
    broken: AtomicBool,
    why: Mutex<String>,
}

impl Connection {
    fn new(wire: Wire) -> Self {
        Self { wire: Mutex::new(Some(wire)), broken: AtomicBool::new(false), why: Mutex::default() }
    }

    fn is_broken(&self) -> bool {
        self.broken.load(Ordering::Acquire)
    }

    /// Gives the connection up: a TCP stream is reset (queued bytes discarded: they are stale) and
    /// shut down, which fails the reader thread's read; a serial port's writer is closed and the
    /// reader thread reopens the port at its next read timeout.
    fn give_up(&self, why: String) {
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

/// Per-connection bookkeeping of the writer thread, to notice a TCP peer that stopped reading.
#[derive(Default)]
struct Unacked {
    written: u64,
    /// (bytes written up to the end of a message, when it was written), oldest first.
    marks: VecDeque<(u64, Instant)>,
}

impl Unacked {
    const MAX_MARKS: usize = 256;

    fn wrote(&mut self, len: usize, at: Instant) {
        self.written += len as u64;
        // Past the cap the oldest marks are what matter for the age; later ones are not kept.
        if self.marks.len() < Self::MAX_MARKS {
            self.marks.push_back((self.written, at));
        }
    }

    /// How long the oldest message the peer has not acknowledged has waited, given the bytes still
    /// in the socket's send queue.
    fn oldest_age(&mut self, in_send_queue: u64, now: Instant) -> Option<(Duration, u64)> {
        let acked = self.written.saturating_sub(in_send_queue);
        while self.marks.front().is_some_and(|&(end, _)| end <= acked) {
            self.marks.pop_front();
        }
        self.marks.front().map(|&(_, at)| (now.saturating_duration_since(at), in_send_queue))
    }
}

/// Bytes written to `stream` that the peer has not acknowledged (Linux SIOCOUTQ); None elsewhere.
#[cfg(target_os = "linux")]
fn unacknowledged_bytes(stream: &TcpStream) -> Option<u64> {
    use std::os::fd::AsRawFd;
    let mut n: libc::c_int = 0;
    // SAFETY: TIOCOUTQ (= SIOCOUTQ) writes one int to the pointer given; the fd is open (borrowed).
    let rc = unsafe { libc::ioctl(stream.as_raw_fd(), libc::TIOCOUTQ, &mut n) };
    (rc == 0).then_some(n.max(0) as u64)
}

#[cfg(not(target_os = "linux"))]
fn unacknowledged_bytes(_stream: &TcpStream) -> Option<u64> {
    None
}

/// The writer thread: takes messages off the queue and writes them on the current connection.
fn write_loop(queue: Receiver<Queued>, slot: Slot, counters: Arc<Counters>) {
    let mut current: Option<Arc<Connection>> = None;
    let mut unacked = Unacked::default();
    loop {
        let item = match queue.recv_timeout(WRITER_TICK) {
            Ok(item) => Some(item),
            Err(RecvTimeoutError::Timeout) => None,
            // The LinkWriter is gone and the queue is empty.
            Err(RecvTimeoutError::Disconnected) => return,
        };
        let installed = lock(&slot).clone();
        if !same(&current, &installed) {
            current = installed;
            unacked = Unacked::default();
        }
        let conn = current.as_ref().filter(|c| !c.is_broken());
        if let Some(conn) = conn {
            check_stall(conn, &mut unacked, &counters);
        }
        let Some(item) = item else { continue };
        write_one(conn.filter(|c| !c.is_broken()), &item, &mut unacked, &counters);
        counters.done.fetch_add(1, Ordering::Release);
    }
}

fn same(a: &Option<Arc<Connection>>, b: &Option<Arc<Connection>>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => Arc::ptr_eq(a, b),
        (None, None) => true,
        _ => false,
    }
}

/// Gives up a TCP connection whose oldest unacknowledged bytes are older than [`TCP_STALL_LIMIT`].
fn check_stall(conn: &Connection, unacked: &mut Unacked, counters: &Counters) {
    let in_queue = match &*lock(&conn.wire) {
        Some(Wire::Tcp(stream)) => unacknowledged_bytes(stream),
        _ => None,
    };
    let Some(in_queue) = in_queue else { return };
    if let Some((age, bytes)) = unacked.oldest_age(in_queue, Instant::now())
        && age > TCP_STALL_LIMIT
    {
        Counters::bump(&counters.broken_connections);
        conn.give_up(format!(
            "peer stopped reading ({bytes} bytes unacknowledged for {:.1} s)",
            age.as_secs_f64()
        ));
    }
}

fn write_one(
    conn: Option<&Arc<Connection>>,
    item: &Queued,
    unacked: &mut Unacked,
    counters: &Counters,
) {
    if item.at.elapsed() > MAX_QUEUE_AGE {
        Counters::bump(&counters.dropped_stale);
        return;
    }
    let Some(conn) = conn else {
        Counters::bump(&counters.dropped_link_down);
        return;
    };
    let mut wire = lock(&conn.wire);
    // One write per message: on UDP that is one datagram.
    let result = match wire.as_mut() {
        None => {
            Counters::bump(&counters.dropped_link_down);
            return;
        }
        Some(Wire::Udp(w)) => match w.write_all(&item.bytes) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == ErrorKind::NotConnected => {
                Counters::bump(&counters.dropped_link_down);
                return;
            }
            // UDP has no connection to give up: a refused or full send loses the datagram only.
            Err(_) => {
                Counters::bump(&counters.write_failures);
                return;
            }
        },
        Some(Wire::Tcp(stream)) => stream.write_all(&item.bytes).and_then(|()| stream.flush()),
        Some(Wire::Serial(port)) => port.write_all(&item.bytes).and_then(|()| port.flush()),
    };
    drop(wire);
    match result {
        Ok(()) => {
            Counters::bump(&counters.sent);
            unacked.wrote(item.bytes.len(), Instant::now());
        }
        Err(e) => {
            // A timed-out write may have sent part of the message: the stream is no longer framed.
            Counters::bump(&counters.write_failures);
            Counters::bump(&counters.broken_connections);
            let what = if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) {
                "write timed out".to_owned()
            } else {
                format!("write failed: {e}")
            };
            conn.give_up(what);
        }
    }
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
                let port = serialport::new(path.as_str(), *baud)
                    .timeout(READ_TIMEOUT)
                    .open()
                    .map_err(|e| io::Error::other(format!("{path}: {e}")))?;
                let writer =
                    port.try_clone().map_err(|e| io::Error::other(format!("{path}: {e}")))?;
                Ok((
                    Box::new(SerialReader(port)),
                    Wire::Serial(writer),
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
                Ok((Box::new(reader), Wire::Udp(writer), name))
            }
        }
    }
}

fn read_loop(opener: Opener, slot: Slot, tx: Sender<LinkEvent>) {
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

#[cfg(test)]
mod tests {
    use std::net::TcpListener;

    use super::*;

    fn queued(age: Duration) -> Queued {
        Queued { bytes: vec![0xFD; 20], at: Instant::now() - age }
    }

    #[test]
    fn stale_and_unconnected_messages_are_dropped_and_counted() {
        let counters = Counters::default();
        let mut unacked = Unacked::default();
        write_one(None, &queued(Duration::from_secs(1)), &mut unacked, &counters);
        write_one(None, &queued(Duration::ZERO), &mut unacked, &counters);
        let s = counters.snapshot();
        assert_eq!((s.dropped_stale, s.dropped_link_down, s.sent, s.not_sent()), (1, 1, 0, 2));
    }

    #[test]
    fn unacknowledged_age_is_that_of_the_oldest_message_not_acknowledged() {
        let t0 = Instant::now();
        let mut u = Unacked::default();
        u.wrote(10, t0);
        u.wrote(10, t0 + Duration::from_secs(1));
        u.wrote(10, t0 + Duration::from_secs(2));
        let at = t0 + Duration::from_secs(3);
        assert_eq!(u.oldest_age(30, at), Some((Duration::from_secs(3), 30)));
        // 15 bytes acknowledged: the first message is through, the second half.
        assert_eq!(u.oldest_age(15, at), Some((Duration::from_secs(2), 15)));
        assert_eq!(u.oldest_age(0, at), None);
    }

    #[test]
    fn a_write_failure_gives_the_tcp_connection_up() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let stream = TcpStream::connect(listener.local_addr().unwrap()).unwrap();
        let (mut peer, _) = listener.accept().unwrap();
        stream.shutdown(Shutdown::Write).unwrap(); // our writes now fail (EPIPE)
        let conn = Arc::new(Connection::new(Wire::Tcp(stream)));
        let counters = Counters::default();
        write_one(Some(&conn), &queued(Duration::ZERO), &mut Unacked::default(), &counters);
        assert!(conn.is_broken());
        assert!(lock(&conn.why).starts_with("write failed"), "{}", lock(&conn.why));
        let s = counters.snapshot();
        assert_eq!((s.write_failures, s.broken_connections), (1, 1));
        // The peer sees the end of the stream (a reset: nothing stale is delivered late).
        let mut buf = [0u8; 64];
        assert!(peer.read(&mut buf).map_or(true, |n| n == 0));
        write_one(Some(&conn), &queued(Duration::ZERO), &mut Unacked::default(), &counters);
        assert_eq!(counters.snapshot().dropped_link_down, 1);
    }

    #[test]
    fn send_never_waits_for_the_link() {
        // Nobody listens on a port just freed: the link stays down, sends return at once.
        let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let (mut writer, _events) =
            open(&LinkAddress::TcpOut(format!("127.0.0.1:{port}")), 1, 191).unwrap();
        let start = Instant::now();
        for _ in 0..1000 {
            writer.send(&crate::messages::heartbeat(true));
        }
        assert!(start.elapsed() < Duration::from_millis(200), "{:?}", start.elapsed());
        assert!(writer.flush(Duration::from_secs(2)));
        let s = writer.stats();
        assert_eq!(s.sent, 0);
        assert_eq!(s.not_sent(), 1000, "{s}");
    }
}
