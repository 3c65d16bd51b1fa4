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
//!
//! With a signing key ([`signing`]) every message is signed (MAVLink 2 signing, by the crate) as
//! it is encoded, and every frame read must be signed with the same key: unsigned, badly signed
//! and replayed frames are dropped and counted ([`LinkStats::refused_signature`]).
//!
//! This file holds the public side (the writer handle, events, counters, [`open`]); `writer.rs` the
//! writer thread and its queue; `connection.rs` opening, reading and reopening the link.

mod classic_serial;
mod connection;
pub mod signing;
mod writer;

use std::fmt;
use std::io;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use depthnav_contract::link::LinkAddress;
use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, MavlinkVersion, SigningData};

use connection::{Connection, Opener, read_loop};
pub use signing::SigningKey;
use writer::{QUEUE_CAPACITY, Queued, write_loop};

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
    /// Frames read and dropped with a signing key: unsigned, badly signed or replayed.
    pub refused_signature: u64,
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
            "sent {}, not sent {} (queue full {}, stale {}, link down {}, write failed {}), {} connections broken, {} frames in refused (signature)",
            self.sent,
            self.not_sent(),
            self.dropped_queue_full,
            self.dropped_stale,
            self.dropped_link_down,
            self.write_failures,
            self.broken_connections,
            self.refused_signature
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
    /// Shared with the reader thread.
    refused_signature: Arc<AtomicU64>,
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
            refused_signature: get(&self.refused_signature),
        }
    }
}

/// Sends MAVLink 2 messages on the link, as one system/component, without ever blocking.
pub struct LinkWriter {
    queue: SyncSender<Queued>,
    header: MavHeader,
    counters: Arc<Counters>,
    /// Signs every message while set (the crate's signing state: key, link id, timestamp).
    signing: Option<SigningData>,
}

impl LinkWriter {
    /// Queues `msg` for the writer thread; returns `false` (and counts it) if the queue is full.
    /// Never blocks. Whether it is then sent shows in [`Self::stats`].
    pub fn send(&mut self, msg: &MavMessage) -> bool {
        let mut bytes = Vec::with_capacity(280);
        let signing = self.signing.as_ref();
        let written = mavlink::write_versioned_msg_signed(
            &mut bytes,
            MavlinkVersion::V2,
            self.header,
            msg,
            signing,
        );
        if written.is_err() {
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

/// Opens the link described by `address` from background threads, as `system_id`/`component_id`,
/// signing every message with `signing` when given, and then reading only frames signed with it.
///
/// Returns at once: the link comes up when it can (a TCP server that is not there yet is retried),
/// and each state change and message arrives on the receiver.
pub fn open(
    address: &LinkAddress,
    system_id: u8,
    component_id: u8,
    signing: Option<&SigningKey>,
) -> io::Result<(LinkWriter, Receiver<LinkEvent>)> {
    let slot: Slot = Arc::new(Mutex::new(None));
    let (tx, rx) = mpsc::channel();
    let (queue, queued) = mpsc::sync_channel(QUEUE_CAPACITY);
    let counters = Arc::new(Counters::default());
    let opener = Opener::new(address)?;
    let reader_slot = Arc::clone(&slot);
    let (verifier, refused) = (signing.map(signing::verifier), counters.refused_signature.clone());
    thread::Builder::new()
        .name("mavlink-rx".into())
        .spawn(move || read_loop(opener, reader_slot, tx, verifier, refused))?;
    let writer_counters = Arc::clone(&counters);
    thread::Builder::new()
        .name("mavlink-tx".into())
        .spawn(move || write_loop(queued, slot, writer_counters))?;
    let header = MavHeader { system_id: system_id.into(), component_id, sequence: 0 };
    let signing = signing.map(signing::signer);
    Ok((LinkWriter { queue, header, counters, signing }, rx))
}

/// The current connection, installed by the reader thread, written by the writer thread.
type Slot = Arc<Mutex<Option<Arc<Connection>>>>;

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

#[cfg(test)]
mod tests {
    use std::net::TcpListener;

    use super::*;

    #[test]
    fn send_never_waits_for_the_link() {
        // Nobody listens on a port just freed: the link stays down, sends return at once.
        let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let (mut writer, _events) =
            open(&LinkAddress::TcpOut(format!("127.0.0.1:{port}")), 1, 191, None).unwrap();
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
