//! The SITL's MAVLink input: bytes from one link through the frame reader
//! ([`FrameReader`]) into the server's own vehicle loop ([`VehicleLoop`]: routing, dispatch,
//! follow-ups, physics, telemetry), which flies on between reads. Only the sockets are missing:
//! the bytes arrive as the link task would hand them over, and what the loop sends is read back
//! from the link's queue. The loop runs on simulated time ([`Clock::Simulated`]), so a run of the
//! same bytes is the same run.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use sitl::map::Map;
use sitl::mavlink::framing::{FrameReader, RawFrame};
use sitl::mavlink::geo::GeoOrigin;
use sitl::mavlink::links::{DEFAULT_MAX_CLIENTS, LinkEvent, Slot};
use sitl::mavlink::options::{HeadingRule, RunConfig};
use sitl::mavlink::outbox::LinkId;
use sitl::mavlink::server::{Clock, VehicleLoop};
use sitl::mavlink::signing::{Signer, SigningKey};
use sitl::world::World;
use tokio::sync::mpsc;

/// Bytes read from the link at a time.
const CHUNK: usize = 32;
/// Vehicle steps (of 10 ms) between two reads, and after the last.
const STEPS_PER_CHUNK: usize = 20;
const STEPS_AFTER: usize = 100;
/// The link the bytes come in on.
const LINK: LinkId = 0;

/// The vehicle's world: map a (a 10×10 m room with obstacles), built once.
fn world() -> Arc<World> {
    static WORLD: OnceLock<Arc<World>> = OnceLock::new();
    WORLD
        .get_or_init(|| {
            let text = include_str!("../../maps/map_a.toml");
            let map = Map::parse(text, Path::new("maps/map_a.toml")).expect("map a parses");
            Arc::new(World::from_map(map))
        })
        .clone()
}

/// The server's vehicle loop with one link open, and what it sent on that link.
struct Harness {
    state: VehicleLoop,
    link: mpsc::Receiver<Vec<u8>>,
    /// Every byte sent to the link so far.
    sent: Vec<u8>,
}

impl Harness {
    fn new(key: Option<&SigningKey>) -> Self {
        let config = RunConfig {
            map: "maps/map_a.toml".into(),
            speedup: 1.0,
            seed: 0,
            heading: HeadingRule::MapOrEast,
            links: Vec::new(),
            depth_out: String::new(),
            home: GeoOrigin::default(),
            log_dir: None,
            max_clients: DEFAULT_MAX_CLIENTS,
        };
        // Depth frames go to the discard port of loopback: nothing listens, they are dropped.
        let depth_to = "127.0.0.1:9".parse().expect("an address");
        let mut state =
            VehicleLoop::new(&config, world(), depth_to, Clock::Simulated).expect("the loop opens");
        state.set_signing_key(key);
        let (tx, link) = mpsc::channel(1024);
        state.handle_event(LinkEvent::Opened { id: LINK, tx, name: "fuzz".into(), endpoint: 0 });
        Self { state, link, sent: Vec::new() }
    }

    fn frame(&mut self, frame: RawFrame) {
        self.state.handle_event(LinkEvent::Frame {
            id: LINK,
            frame: Box::new(frame),
            slot: Slot::untracked(),
        });
        self.drain();
    }

    fn step(&mut self) {
        self.state.step();
        self.drain();
    }

    /// What the loop queued for the link.
    fn drain(&mut self) {
        while let Ok(batch) = self.link.try_recv() {
            self.sent.extend_from_slice(&batch);
        }
    }

    /// The vehicle state is valid: finite, in the room, within the airframe's limits; every
    /// parameter within its range.
    fn check(&self) {
        let st = self.state.vehicle().sim.state();
        let view = self.state.vehicle().view();
        let mut numbers = view.position.iter().chain(&view.velocity).chain(&st.motor_thrust);
        assert!(numbers.all(|v| v.is_finite()), "non-finite state {view:?}");
        assert!(view.yaw.is_finite() && st.attitude.coords.iter().all(|v| v.is_finite()));
        assert!(st.body_rates.iter().all(|v| v.is_finite()));
        let arena = self.state.vehicle().sim.world().map().arena;
        let [x, y, z] = view.position;
        assert!(
            x.abs() <= arena.size_x / 2.0 + 1.0
                && y.abs() <= arena.size_y / 2.0 + 1.0
                && (-1.0..=arena.ceiling + 2.0).contains(&z),
            "the vehicle left the room: {view:?}"
        );
        let speed = view.velocity.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!(speed < 30.0, "{speed} m/s: {view:?}");
        assert!(st.motor_thrust.iter().all(|t| *t >= 0.0));
        for i in 0..self.state.params().count() {
            let (def, value) = self.state.params().at(i).expect("every index below count");
            assert!(
                value.is_finite() && (def.min..=def.max).contains(&value),
                "{} = {value} outside [{}, {}]",
                def.name,
                def.min,
                def.max
            );
        }
        let s = self.state.params().settings();
        assert!(s.guided_timeout_s.is_finite() && s.land_speed_mps.is_finite());
    }
}

/// The key of [`mavlink_dispatch_signed`]'s vehicle and ground station.
fn fuzz_key() -> SigningKey {
    SigningKey::from_passphrase(b"fuzz")
}

/// Checks: no panic; after every frame and every 10 ms step the vehicle state is valid
/// (`Harness::check`); everything sent to the link is MAVLink 2 that the SITL's own reader reads
/// back without skipping a byte.
pub fn mavlink_dispatch(data: &[u8]) {
    dispatch(data, None);
}

/// [`mavlink_dispatch`] with signing on, as a ground station with the key sends: every MAVLink 2
/// frame read is signed before the vehicle sees it (so the fuzzer reaches the handlers through the
/// signature check), signed and MAVLink 1 frames go as they are (refused, unless the fuzzer forged
/// a signature). Checks as [`mavlink_dispatch`], and every frame the vehicle sent is signed.
pub fn mavlink_dispatch_signed(data: &[u8]) {
    dispatch(data, Some(&fuzz_key()));
}

fn dispatch(data: &[u8], key: Option<&SigningKey>) {
    let mut h = Harness::new(key);
    let ground_station = key.map(|k| Signer::new(k, 1));
    h.check();
    let mut reader = FrameReader::new();
    for chunk in data.chunks(CHUNK) {
        reader.push(chunk);
        while let Some(frame) = reader.next_frame() {
            h.frame(match &ground_station {
                Some(signer) => signed(signer, frame),
                None => frame,
            });
            h.check();
        }
        for _ in 0..STEPS_PER_CHUNK {
            h.step();
            h.check();
        }
    }
    for _ in 0..STEPS_AFTER {
        h.step();
    }
    h.check();
    let mut back = FrameReader::new();
    back.push(&h.sent);
    let (mut frames, mut framed_bytes) = (0, 0);
    while let Some(frame) = back.next_frame() {
        frames += 1;
        framed_bytes += frame.bytes().len();
        if key.is_some() {
            assert!(frame.signed_v2().is_some(), "an unsigned reply with signing on: {frame:?}");
        }
    }
    assert_eq!(framed_bytes, h.sent.len(), "a reply does not frame");
    assert!(frames > 0, "the vehicle sent nothing (not even a heartbeat)");
}

/// `frame` signed by `signer` if it is an unsigned MAVLink 2 frame; otherwise as it is.
fn signed(signer: &Signer, frame: RawFrame) -> RawFrame {
    let mut bytes = frame.bytes().to_vec();
    signer.sign_tail(&mut bytes, 0);
    let mut reader = FrameReader::new();
    reader.push(&bytes);
    reader.next_frame().unwrap_or(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{COMMAND_LONG_DATA, MavCmd, MavMessage};
    use sitl::mavlink::autopilot::Mode;
    use sitl::mavlink::framing::{Sender, encode_message};

    /// DO_SET_MODE GUIDED from a ground station, unsigned.
    fn guided() -> Vec<u8> {
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            param1: 1.0,
            param2: 4.0,
            target_system: 1,
            target_component: 1,
            ..COMMAND_LONG_DATA::DEFAULT
        });
        let mut out = Vec::new();
        encode_message(&mut out, Sender { system_id: 255, component_id: 190 }, 0, &msg);
        out
    }

    fn mode_after(key: Option<&SigningKey>, sign: bool) -> Mode {
        let mut h = Harness::new(key);
        let mut reader = FrameReader::new();
        reader.push(&guided());
        let frame = reader.next_frame().expect("a frame");
        h.frame(if sign { signed(&Signer::new(&fuzz_key(), 1), frame) } else { frame });
        h.state.vehicle().autopilot.mode()
    }

    #[test]
    fn the_signed_variant_reaches_the_handlers_and_unsigned_frames_do_not() {
        let key = fuzz_key();
        assert_eq!(mode_after(None, false), Mode::Guided, "no key: taken");
        assert_eq!(
            mode_after(Some(&key), true),
            Mode::Guided,
            "signed as the harness signs: taken"
        );
        assert_eq!(mode_after(Some(&key), false), Mode::Stabilize, "unsigned with a key: refused");
    }
}
