//! Depth frames out: one UDP datagram per frame in the `contract::wire` format (fragments,
//! `contract::fragment`, for a camera too large for one), at SIM_CAM_RATE per simulated second, through the depth faults (blank, freeze, loss, delay), as a depth camera
//! driver on the onboard computer would deliver them.

use std::io;
use std::net::{SocketAddr, UdpSocket};

use depthnav_contract::wire::{DepthFrame, Intrinsics};
use depthnav_contract::{DepthImage, fragment};

use super::faults::Faults;
use super::params::{Id, Params};
use crate::sim::Simulator;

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
    /// A sender of `width`×`height` frames from a camera `hfov_deg` wide to `to`.
    pub fn new(to: SocketAddr, width: usize, height: usize, hfov_deg: f32) -> io::Result<Self> {
        let socket = UdpSocket::bind(if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" })?;
        socket.set_nonblocking(true)?;
        let image = DepthImage { width, height, data: vec![0.0; width * height] };
        let mut frame = DepthFrame::new(0, 0, Default::default(), image);
        frame.intrinsics = Some(Intrinsics::ideal(width, height, hfov_deg));
        Ok(Self {
            socket,
            to,
            frame,
            bytes: Vec::with_capacity(DepthFrame::encoded_len(width, height)),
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
            // The frame's counter (wire offset 12) groups its fragments, if it needs any.
            let counter = u32::from_le_bytes(bytes[12..16].try_into().expect("a whole frame"));
            fragment::for_each_datagram(bytes, counter, fragment::MAX_DATAGRAM, |datagram| {
                let _ = socket.send_to(datagram, to);
            });
        });
    }

    /// A reboot: the next frame is taken at once.
    pub fn reboot(&mut self) {
        self.next_s = 0.0;
    }
}
