//! Depth frames out: one UDP datagram per frame in the `contract::wire` format, at SIM_CAM_RATE
//! per simulated second, through the depth faults (blank, freeze, loss, delay), as a depth camera
//! driver on the onboard computer would deliver them.

use std::io;
use std::net::{SocketAddr, UdpSocket};

use depthnav_contract::DepthImage;
use depthnav_contract::wire::DepthFrame;

use super::faults::Faults;
use super::params::{Id, Params};
use crate::sim::Simulator;

/// The largest UDP datagram payload, bytes.
const MAX_DATAGRAM: usize = 65_507;

/// The depth frame sender.
pub struct DepthOut {
    socket: UdpSocket,
    to: SocketAddr,
    /// The frame sent last (its pixels are what a freeze repeats).
    frame: DepthFrame,
    bytes: Vec<u8>,
    /// When the next frame is taken, simulated s.
    next_s: f64,
}

impl DepthOut {
    /// A sender of `width`×`height` frames to `to`; refused when a frame would not fit a datagram.
    pub fn new(to: SocketAddr, width: usize, height: usize) -> io::Result<Self> {
        let datagram = DepthFrame::encoded_len(width, height);
        if datagram > MAX_DATAGRAM {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "a {width}x{height} depth frame is {datagram} bytes, more than one UDP datagram holds"
                ),
            ));
        }
        let socket = UdpSocket::bind(if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" })?;
        socket.set_nonblocking(true)?;
        let image = DepthImage { width, height, data: vec![0.0; width * height] };
        Ok(Self {
            socket,
            to,
            frame: DepthFrame { counter: 0, timestamp_us: 0, clock: Default::default(), image },
            bytes: Vec::with_capacity(datagram),
            next_s: 0.0,
        })
    }

    /// At simulated time `now_s`: takes a frame if one is due (and the camera has not failed),
    /// and sends what the faults let through now. Nobody listening (ECONNREFUSED) or a full
    /// buffer drops the frame, as a camera's are.
    pub fn step(&mut self, now_s: f64, sim: &mut Simulator, params: &Params, faults: &mut Faults) {
        let rate = params.get(Id::SIM_CAM_RATE) as f64;
        let take = rate > 0.0 && !params.depth_failed() && now_s + 1e-9 >= self.next_s;
        if take {
            self.next_s = (self.next_s + 1.0 / rate).max(now_s);
            let image = sim.depth_frame();
            if self.frame.image.data.len() == image.data.len() {
                faults.depth_pixels(&image.data, &mut self.frame.image.data);
            }
            // Stamped when taken (earlier than now with SIM_DEPTH_LAT), not when sent.
            self.frame.timestamp_us = (sim.depth_frame_time_s() * 1e6).round() as u64;
            self.frame.encode_into(&mut self.bytes);
            self.frame.counter = self.frame.counter.wrapping_add(1);
        }
        let (socket, to) = (&self.socket, self.to);
        faults.depth_out(now_s, take.then_some(&self.bytes[..]), |bytes| {
            let _ = socket.send_to(bytes, to);
        });
    }

    /// A reboot: the next frame is taken at once.
    pub fn reboot(&mut self) {
        self.next_s = 0.0;
    }
}
