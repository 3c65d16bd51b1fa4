//! The SITL's (or a camera driver's) depth stream: one frame per UDP datagram, or a larger frame in
//! fragments put back together (contract::wire, contract::fragment).

use std::io::{self, ErrorKind};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use depthnav_contract::DepthFrame;
use depthnav_contract::fragment::{self, Assembled, Reassembler};

use super::{DepthSource, InvalidFrame, Received, Recorder, SourceEvent, SourceStats};

/// Largest UDP payload: a datagram is never cut by our buffer, only by the sender or the network.
const MAX_DATAGRAM: usize = 65_535;

/// Receives depth frames on a UDP socket.
pub struct UdpSource {
    socket: UdpSocket,
    buf: Vec<u8>,
    timeout: Option<Duration>,
    stats: SourceStats,
    recorder: Option<Recorder>,
    fragments: Reassembler,
}

impl UdpSource {
    /// Binds `addr` (e.g. 127.0.0.1:14600; port 0 picks one, see [`Self::local_addr`]).
    pub fn bind(addr: SocketAddr) -> io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        let held = widen_receive_buffer(&socket);
        if held < fragment::MAX_FRAME_LEN {
            tracing::info!(
                "companion: the depth socket holds {} kB (net.core.rmem_max): a camera whose frames are larger than that must pace its fragments",
                held / 1024
            );
        }
        Ok(Self {
            socket,
            buf: vec![0; MAX_DATAGRAM],
            timeout: None,
            stats: SourceStats::default(),
            recorder: None,
            fragments: Reassembler::new(),
        })
    }

    /// Also writes every valid frame, as received, to `recorder`. A recording that fails (disk full)
    /// or reaches its cap stops, with one line on stderr; the frames keep coming.
    pub fn record_to(mut self, recorder: Recorder) -> Self {
        self.recorder = Some(recorder);
        self
    }

    /// Whether frames are still being recorded.
    pub fn is_recording(&self) -> bool {
        self.recorder.is_some()
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }
}

impl DepthSource for UdpSource {
    fn next_frame(&mut self, timeout: Duration) -> io::Result<SourceEvent> {
        // A zero read timeout means "block forever" to the OS.
        let timeout = timeout.max(Duration::from_millis(1));
        if self.timeout != Some(timeout) {
            self.socket.set_read_timeout(Some(timeout))?;
            self.timeout = Some(timeout);
        }
        // Fragments of one frame come back to back: keep reading them within this call's time.
        let deadline = Instant::now() + timeout;
        loop {
            let n = match self.socket.recv(&mut self.buf) {
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                    ) =>
                {
                    return Ok(SourceEvent::Timeout);
                }
                // A previous send to us bounced (ICMP port unreachable on some stacks).
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => {
                    return Ok(SourceEvent::Timeout);
                }
                Err(e) => return Err(e),
            };
            let at = Instant::now();
            let event = if fragment::is_fragment(&self.buf[..n]) {
                match self.fragments.push(&self.buf[..n]) {
                    Ok(Assembled::Pending) if at < deadline => continue,
                    Ok(Assembled::Pending) => return Ok(SourceEvent::Timeout),
                    Ok(Assembled::Frame(bytes)) => decoded(&mut self.recorder, &bytes, at),
                    Err(e) => SourceEvent::Invalid(InvalidFrame::Fragment(e)),
                }
            } else {
                decoded(&mut self.recorder, &self.buf[..n], at)
            };
            self.stats.count(&event);
            return Ok(event);
        }
    }

    fn stats(&self) -> SourceStats {
        self.stats
    }
}

impl UdpSource {
    /// Fragmented frames abandoned unfinished (a fragment lost or overtaken by a newer frame).
    pub fn abandoned_fragmented(&self) -> u64 {
        self.fragments.abandoned
    }
}

/// The frame in `bytes` (one datagram, or fragments put together), recorded if valid.
fn decoded(recorder: &mut Option<Recorder>, bytes: &[u8], at: Instant) -> SourceEvent {
    match DepthFrame::decode(bytes) {
        Ok((frame, used)) if used == bytes.len() => {
            record(recorder, bytes);
            SourceEvent::Frame(Received { frame, at })
        }
        Ok((_, used)) => {
            SourceEvent::Invalid(InvalidFrame::TrailingBytes { got: bytes.len(), frame: used })
        }
        Err(e) => SourceEvent::Invalid(e.into()),
    }
}

/// Asks for a receive buffer of [`RECEIVE_BUFFER`] bytes, so a large frame's burst of fragments
/// waits whole while the loop decides; the kernel caps the request at net.core.rmem_max unless the
/// process may force it (CAP_NET_ADMIN). Returns what it holds.
fn widen_receive_buffer(socket: &UdpSocket) -> usize {
    let sock = socket2::SockRef::from(socket);
    let _ = sock.set_recv_buffer_size(RECEIVE_BUFFER);
    if sock.recv_buffer_size().unwrap_or(0) < RECEIVE_BUFFER {
        let size = RECEIVE_BUFFER as libc::c_int;
        // SAFETY: a valid socket and a c_int option value of the given length.
        unsafe {
            libc::setsockopt(
                std::os::fd::AsRawFd::as_raw_fd(socket),
                libc::SOL_SOCKET,
                libc::SO_RCVBUFFORCE,
                (&size as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            );
        }
    }
    sock.recv_buffer_size().unwrap_or(0)
}

/// Receive buffer asked for: a few of the largest frames (the kernel counts its overhead in it).
const RECEIVE_BUFFER: usize = 8 << 20;

/// Records `datagram`; on a failure says so once and stops recording. Never an error to the caller:
/// a recording must not ground the flight.
fn record(recorder: &mut Option<Recorder>, datagram: &[u8]) {
    let Some(r) = recorder else { return };
    if let Err(e) = r.write(datagram) {
        tracing::error!(
            path = %r.path().display(),
            bytes = r.bytes_written(),
            error = %e,
            "companion: recording stopped, the flight goes on"
        );
        *recorder = None;
    }
}

#[cfg(test)]
mod tests {
    use std::fs::OpenOptions;

    use depthnav_contract::{CAMERA, DepthImage};

    use super::*;

    fn encoded(counter: u32) -> Vec<u8> {
        let image = DepthImage::filled(CAMERA.width, CAMERA.height, 2.0);
        let timestamp_us = 1_000_000 + u64::from(counter) * 66_667;
        let frame = DepthFrame::new(counter, timestamp_us, Default::default(), image);
        let mut buf = Vec::new();
        frame.encode_into(&mut buf);
        buf
    }

    fn next(source: &mut UdpSource) -> SourceEvent {
        source.next_frame(Duration::from_secs(2)).expect("never an error")
    }

    #[test]
    fn a_failing_recording_stops_and_the_frames_keep_coming() {
        let full = OpenOptions::new().write(true).open("/dev/full").unwrap();
        let mut source = UdpSource::bind("127.0.0.1:0".parse().unwrap())
            .unwrap()
            .record_to(Recorder::new(full, "/dev/full"));
        let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = source.local_addr().unwrap();
        for counter in 0..3 {
            sender.send_to(&encoded(counter), addr).unwrap();
            assert!(
                matches!(next(&mut source), SourceEvent::Frame(r) if r.frame.counter == counter)
            );
            assert!(!source.is_recording(), "the first failed write ends the recording");
        }
        assert_eq!(source.stats().frames, 3);
    }

    #[test]
    fn the_size_cap_stops_recording_and_the_frames_keep_coming() {
        let dir = std::env::temp_dir().join(format!("companion-{}-udp-cap", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let frame_len = encoded(0).len() as u64;
        let recorder = Recorder::create(&dir.join("depth.dndf"))
            .unwrap()
            .with_max_bytes(Some(2 * frame_len + frame_len / 2));
        let path = recorder.path().to_owned();
        let mut source =
            UdpSource::bind("127.0.0.1:0".parse().unwrap()).unwrap().record_to(recorder);
        let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = source.local_addr().unwrap();
        for counter in 0..4 {
            sender.send_to(&encoded(counter), addr).unwrap();
            assert!(
                matches!(next(&mut source), SourceEvent::Frame(r) if r.frame.counter == counter)
            );
            assert_eq!(source.is_recording(), counter < 2, "frame {counter}");
        }
        assert_eq!(std::fs::metadata(&path).unwrap().len(), 2 * frame_len);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_frame_larger_than_a_datagram_comes_in_fragments_and_a_lost_one_costs_that_frame() {
        use depthnav_contract::{Encoding, Intrinsics};
        let mut source = UdpSource::bind("127.0.0.1:0".parse().unwrap()).unwrap();
        let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = source.local_addr().unwrap();
        // A RealSense-sized frame in millimetres: 614 kB, ten fragments.
        let mut image = DepthImage::filled(640, 480, 1.5);
        image.data[0] = 0.0;
        let mut frame = DepthFrame::new(5, 1_000, Default::default(), image);
        frame.encoding = Encoding::U16Millimetres;
        frame.intrinsics = Some(Intrinsics { fx: 382.0, fy: 382.0, cx: 320.0, cy: 240.0 });
        let mut bytes = Vec::new();
        frame.encode_into(&mut bytes);
        let mut datagrams = fragment::datagrams(&bytes, frame.counter, fragment::MAX_DATAGRAM);
        assert_eq!(datagrams.len(), 10);
        datagrams.remove(0); // the first fragment lost
        let next_frame = DepthFrame { counter: 6, ..frame.clone() };
        next_frame.encode_into(&mut bytes);
        datagrams.extend(fragment::datagrams(&bytes, next_frame.counter, fragment::MAX_DATAGRAM));
        // Sent while the source reads, as a camera does: loopback's receive buffer holds only a few.
        let sending = std::thread::spawn(move || {
            for d in datagrams {
                sender.send_to(&d, addr).unwrap();
                std::thread::sleep(Duration::from_millis(2));
            }
        });
        match next(&mut source) {
            SourceEvent::Frame(r) => assert_eq!(r.frame, next_frame),
            other => panic!("{other:?}"),
        }
        sending.join().unwrap();
        assert_eq!(source.abandoned_fragmented(), 1);
        assert_eq!(source.stats().frames, 1);
    }
}
