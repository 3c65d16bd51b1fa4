//! The SITL's MAVLink input: bytes from one link through the frame reader
//! ([`FrameReader`]) and the dispatch ([`gcs::handle_frame`]) into the vehicle, which flies on
//! between reads. The server's vehicle loop without its sockets, depth sender, logs and fault
//! injector (those are private to `sitl::mavlink::server`): what `on_event`, `follow` and `step`
//! there do with a frame, in the same order, with simulated time as the wall clock so that a run
//! is deterministic.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use sitl::map::Map;
use sitl::mavlink::framing::{FrameReader, RawFrame, Sender};
use sitl::mavlink::gcs::{self, Context, Followup, manual::IgnoredInput};
use sitl::mavlink::geo::GeoOrigin;
use sitl::mavlink::mission::Missions;
use sitl::mavlink::options::{HeadingRule, RunConfig};
use sitl::mavlink::outbox::{Destination, LinkId, Origin, Outbox};
use sitl::mavlink::params::{Limits, Params, Startup};
use sitl::mavlink::raw;
use sitl::mavlink::streams::Streams;
use sitl::mavlink::telemetry;
use sitl::mavlink::vehicle::Vehicle;
use sitl::sim::SimConfig;
use sitl::world::World;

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

/// The vehicle loop's state, as the server builds it.
struct Loop {
    vehicle: Vehicle,
    params: Params,
    missions: Missions,
    streams: Streams,
    outbox: Outbox,
    ignored_input: IgnoredInput,
    /// Every reply, framed as the links frame them.
    sent: Vec<u8>,
    sequence: u8,
    replies: usize,
}

impl Loop {
    fn new() -> Self {
        let config = RunConfig {
            map: "maps/map_a.toml".into(),
            speedup: 1.0,
            seed: 0,
            heading: HeadingRule::MapOrEast,
            links: Vec::new(),
            depth_out: String::new(),
            home: GeoOrigin::default(),
            log_dir: None,
        };
        let sim_config = SimConfig::default();
        let vehicle = Vehicle::new(world(), sim_config.clone(), &config);
        let params = Params::new(&Startup {
            limits: Limits::of(vehicle.sim.vehicle().gains()),
            noise: sim_config.noise,
            camera_rate_hz: sim_config.camera.rate_hz,
            speedup: config.speedup,
        });
        Self {
            vehicle,
            params,
            missions: Missions::new(&config.home),
            streams: Streams::default(),
            outbox: Outbox::default(),
            ignored_input: IgnoredInput::default(),
            sent: Vec::new(),
            sequence: 0,
            replies: 0,
        }
    }

    /// The server's `on_event` for a frame, then its `follow`.
    fn on_frame(&mut self, frame: &RawFrame) {
        let from =
            Origin { link: LINK, system_id: frame.system_id, component_id: frame.component_id };
        let msg = if raw::is_raw(frame.message_id) { None } else { frame.decode() };
        let mut cx = Context {
            view: self.vehicle.view(),
            geo: self.vehicle.geo,
            autopilot: &mut self.vehicle.autopilot,
            params: &mut self.params,
            missions: &mut self.missions,
            streams: Some(&mut self.streams),
            out: &mut self.outbox,
            wall_s: self.vehicle.time_s(),
            ignored_input: &mut self.ignored_input,
        };
        match gcs::handle_frame(&mut cx, from, frame, msg) {
            Followup::None => {}
            Followup::Send(id) => {
                let snapshot = self.vehicle.snapshot(&self.params, self.missions.items().len());
                if let Some(msg) = telemetry::build(id, &snapshot) {
                    self.outbox.message(Destination::Link(LINK), msg);
                }
            }
            Followup::ParamSet(_) => self.vehicle.apply(&self.params),
            Followup::Reboot => {
                self.flush();
                self.vehicle.reboot(self.missions.commands());
            }
        }
        self.flush();
    }

    /// The server's `step`, less depth frames, logs and faults.
    fn step(&mut self) {
        let settings = self.params.settings();
        self.vehicle.step(&settings, self.missions.commands());
        gcs::report(&mut self.vehicle.autopilot, self.missions.items().len(), &mut self.outbox);
        self.missions.tick(&mut self.outbox, self.vehicle.time_s());
        self.flush();
        self.check();
    }

    /// Frames every queued reply, as the links do.
    fn flush(&mut self) {
        let sender = Sender { system_id: self.params.system_id(), component_id: 1 };
        for reply in self.outbox.drain() {
            reply.payload.encode(&mut self.sent, sender, self.sequence);
            self.sequence = self.sequence.wrapping_add(1);
            self.replies += 1;
        }
    }

    /// The vehicle state is valid: finite, in the room, within the airframe's limits; every
    /// parameter within its range.
    fn check(&self) {
        let st = self.vehicle.sim.state();
        let view = self.vehicle.view();
        let mut numbers = view.position.iter().chain(&view.velocity).chain(&st.motor_thrust);
        assert!(numbers.all(|v| v.is_finite()), "non-finite state {view:?}");
        assert!(view.yaw.is_finite() && st.attitude.coords.iter().all(|v| v.is_finite()));
        assert!(st.body_rates.iter().all(|v| v.is_finite()));
        let arena = self.vehicle.sim.world().map().arena;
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
        for i in 0..self.params.count() {
            let (def, value) = self.params.at(i).expect("every index below count");
            assert!(
                value.is_finite() && (def.min..=def.max).contains(&value),
                "{} = {value} outside [{}, {}]",
                def.name,
                def.min,
                def.max
            );
        }
        let s = self.params.settings();
        assert!(s.guided_timeout_s.is_finite() && s.land_speed_mps.is_finite());
    }
}

/// Checks: no panic; after every frame and every 10 ms step the vehicle state is valid
/// (`Loop::check`); every reply frames into MAVLink 2 that the SITL's own reader reads back,
/// frame for frame, without skipping a byte.
pub fn mavlink_dispatch(data: &[u8]) {
    let mut state = Loop::new();
    state.check();
    let mut reader = FrameReader::new();
    for chunk in data.chunks(CHUNK) {
        reader.push(chunk);
        while let Some(frame) = reader.next_frame() {
            state.on_frame(&frame);
            state.check();
        }
        for _ in 0..STEPS_PER_CHUNK {
            state.step();
        }
    }
    for _ in 0..STEPS_AFTER {
        state.step();
    }
    let mut back = FrameReader::new();
    back.push(&state.sent);
    let mut frames = 0;
    while back.next_frame().is_some() {
        frames += 1;
    }
    assert_eq!(back.stats().skipped_bytes, 0, "a reply does not frame");
    assert_eq!(frames, state.replies, "replies lost in framing");
}
