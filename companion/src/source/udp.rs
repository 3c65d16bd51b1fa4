//! The SITL's depth stream: one frame per UDP datagram (contract::wire).

use std::io::{self, ErrorKind};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use depthnav_contract::DepthFrame;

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
}

impl UdpSource {
    /// Binds `addr` (e.g. 127.0.0.1:14600; port 0 picks one, see [`Self::local_addr`]).
    pub fn bind(addr: SocketAddr) -> io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        Ok(Self {
            socket,
            buf: vec![0; MAX_DATAGRAM],
            timeout: None,
            stats: SourceStats::default(),
            recorder: None,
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
            // A previous send to us bounced (ICMP port unreachable on some stacks): not our problem.
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => return Ok(SourceEvent::Timeout),
            Err(e) => return Err(e),
        };
        let at = Instant::now();
        let event = match DepthFrame::decode(&self.buf[..n]) {
            Ok((frame, used)) if used == n => {
                record(&mut self.recorder, &self.buf[..n]);
                SourceEvent::Frame(Received { frame, at })
            }
            Ok((_, used)) => {
                SourceEvent::Invalid(InvalidFrame::TrailingBytes { got: n, frame: used })
            }
            Err(e) => SourceEvent::Invalid(e.into()),
        };
        self.stats.count(&event);
        Ok(event)
    }

    fn stats(&self) -> SourceStats {
        self.stats
    }
}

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
        let frame = DepthFrame {
            counter,
            timestamp_us: 1_000_000 + u64::from(counter) * 66_667,
            clock: Default::default(),
            image,
        };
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
}
