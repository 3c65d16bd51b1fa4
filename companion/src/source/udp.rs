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

    /// Also writes every valid frame, as received, to `recorder`.
    pub fn record_to(mut self, recorder: Recorder) -> Self {
        self.recorder = Some(recorder);
        self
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
        let datagram = &self.buf[..n];
        let event = match DepthFrame::decode(datagram) {
            Ok((frame, used)) if used == n => {
                if let Some(r) = &mut self.recorder {
                    r.write(datagram)?;
                }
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
