//! The writer thread: a bounded queue of encoded messages, stale ones discarded, each written with a
//! timeout on the current connection, and a TCP peer that stopped reading noticed within a second.

use std::collections::VecDeque;
use std::io::{ErrorKind, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use super::connection::{Connection, Wire};
use super::{Counters, Slot, lock};

/// Messages waiting for the writer thread; beyond this the newest is dropped.
pub(super) const QUEUE_CAPACITY: usize = 64;
/// A message that waited longer than this in the queue is discarded unsent.
const MAX_QUEUE_AGE: Duration = Duration::from_millis(500);
/// Bytes written to a TCP connection and not yet acknowledged by the peer for this long mean the
/// peer has stopped reading (its window is closed): the connection is given up. Even a 16 kB buffer
/// takes about a minute to fill at the companion's ~350 B/s, so this, not a blocked write, is what
/// notices a stalled peer within seconds. Well above a healthy link's delayed-ACK time (≤ 0.2 s).
const TCP_STALL_LIMIT: Duration = Duration::from_secs(1);
/// The writer thread wakes at least this often to check a TCP connection for a stall.
const WRITER_TICK: Duration = Duration::from_millis(100);

/// An encoded message waiting for the writer thread.
pub(super) struct Queued {
    pub(super) bytes: Vec<u8>,
    pub(super) at: Instant,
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
pub(super) fn write_loop(queue: Receiver<Queued>, slot: Slot, counters: Arc<Counters>) {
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

#[cfg(test)]
mod tests {
    use std::io::Read;
    use std::net::{Shutdown, TcpListener};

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
}
