//! The vehicle loop: the simulator, the mode machine and the protocol handlers on one thread,
//! links on a tokio runtime around it.
//!
//! Each step (10 ms of simulated time) runs ArduPilot SITL's order: messages in → mode machine →
//! setpoint → physics (`sitl::sim`) → sensors (lidar, depth frames out) → telemetry → logs.
//! Simulated time is paced to `SIM_SPEEDUP` × wall time; when the machine cannot keep up, the
//! simulation runs as fast as it can and the pacing restarts from there (it never bursts).

// SET_MODE, MISSION_REQUEST, MISSION_SET_CURRENT and REQUEST_DATA_STREAM are deprecated in
// MAVLink, but ArduCopter honours them and ground stations still send them.
#![allow(deprecated)]

use std::collections::BTreeMap;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc as std_mpsc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use depthnav_contract::DepthImage;
use depthnav_contract::link::LinkAddress;
use depthnav_contract::wire::DepthFrame;
use mavlink::dialects::ardupilotmega::{
    FILE_TRANSFER_PROTOCOL_DATA, MESSAGE_INTERVAL_DATA, MISSION_ITEM_REACHED_DATA, MavMessage,
    MavModeFlag, MavParamType, MavSeverity, PARAM_VALUE_DATA, STATUSTEXT_DATA, TIMESYNC_DATA,
};
use num_traits::FromPrimitive;
use tokio::sync::mpsc;

use super::autopilot::{Autopilot, Event, Mode, VehicleView};
use super::faults::Faults;
use super::framing::{RawFrame, Sender, encode_message};
use super::geo::GeoOrigin;
use super::guided::{GuidedTarget, LocalTarget, MAV_FRAME_LOCAL_NED, Pose, YawTarget, interpret};
use super::links::{self, LinkEvent, LinkHub};
use super::mission::Missions;
use super::options::HeadingRule;
use super::outbox::{Destination, LinkId, Origin, Outbox, Payload};
use super::params::{Id, Limits, Params, Startup};
use super::raw::{self, CommandRequest, MissionItem, encode_command_ack};
use super::routing::Router;
use super::telemetry::{self, Snapshot, Streams};
use super::tlog::Tlog;
use crate::render::{TrajectoryPoint, TrajectoryWriter};
use crate::sim::{SimConfig, Simulator};
use crate::world::World;

/// Simulated seconds per vehicle-loop step (100 Hz, ArduCopter's fast loop is 400 Hz but the
/// controller inside the simulator runs at the physics rate anyway).
pub const STEP_S: f64 = 0.01;
/// Lidar scans per simulated second (DISTANCE_SENSOR is never sent faster than this changes).
pub const LIDAR_HZ: f64 = 10.0;
/// Trajectory CSV rows per simulated second while armed.
pub const TRAJECTORY_HZ: f64 = 10.0;
/// The vehicle: system 1, component 1 (MAV_COMP_ID_AUTOPILOT1).
pub const VEHICLE: Sender = Sender { system_id: 1, component_id: 1 };

/// How the run mode was asked to run.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Map file.
    pub map: PathBuf,
    /// Simulated seconds per wall second.
    pub speedup: f32,
    /// Seed of the simulator's noise generator.
    pub seed: u64,
    /// How the start heading is chosen.
    pub heading: HeadingRule,
    /// MAVLink links to serve.
    pub links: Vec<LinkAddress>,
    /// Where depth frames go, `host:port` (UDP).
    pub depth_out: String,
    /// Home's geodetic position.
    pub home: GeoOrigin,
    /// Directory for the .tlog and trajectory CSV; `None` writes no logs.
    pub log_dir: Option<PathBuf>,
}

/// Why the run mode could not start.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The map did not load.
    #[error("map {path}: {message}")]
    Map {
        /// Map file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// A link, the depth socket or a log could not be opened.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// A bad option.
    #[error("{0}")]
    Config(String),
}

/// Runs the SITL until SIGINT/SIGTERM. Prints where it listens and what it logs to stdout.
pub fn run(config: RunConfig) -> Result<(), RunError> {
    if !(config.speedup.is_finite() && config.speedup > 0.0) {
        return Err(RunError::Config(format!(
            "--speedup must be a positive number, got {}",
            config.speedup
        )));
    }
    let world = World::load(&config.map)
        .map_err(|e| RunError::Map { path: config.map.clone(), message: e.to_string() })?;
    let depth_addr =
        config.depth_out.to_socket_addrs().ok().and_then(|mut a| a.next()).ok_or_else(|| {
            RunError::Config(format!("--depth-out \"{}\" is not HOST:PORT", config.depth_out))
        })?;

    let runtime =
        tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let (events_tx, events_rx) = std_mpsc::channel();
    let hub = LinkHub::new(events_tx);
    let mut endpoints = Vec::new();
    for address in &config.links {
        let endpoint = runtime.block_on(links::open(address))?;
        match endpoint.local_addr() {
            Some(local) => println!("sitl: mavlink {address} (bound {local})"),
            None => println!("sitl: mavlink {address}"),
        }
        endpoints.push(endpoint);
    }
    for (i, endpoint) in endpoints.into_iter().enumerate() {
        runtime.spawn(endpoint.run(hub.for_endpoint(i)));
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        runtime.spawn(async move {
            wait_for_signal().await;
            stop.store(true, Ordering::Relaxed);
        });
    }

    let mut vehicle = Vehicle::new(&config, Arc::new(world), depth_addr)?;
    println!("sitl: depth frames to udp {depth_addr}");
    println!("sitl: ready");
    vehicle.run(&events_rx, &stop);
    vehicle.finish();
    runtime.shutdown_timeout(Duration::from_millis(200));
    Ok(())
}

async fn wait_for_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        if let Ok(mut term) = signal(SignalKind::terminate()) {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
    }
    let _ = tokio::signal::ctrl_c().await;
}

/// One link's state in the vehicle loop.
struct Link {
    tx: mpsc::Sender<Vec<u8>>,
    sequence: u8,
    streams: Streams,
    /// Frames encoded this step, sent as one batch.
    pending: Vec<u8>,
    name: String,
    /// Index of its `--mavlink` endpoint (SIM_LINK_MASK).
    endpoint: usize,
}

/// Depth frames out, one UDP datagram each.
struct DepthOut {
    socket: UdpSocket,
    to: SocketAddr,
    frame: DepthFrame,
    bytes: Vec<u8>,
    next_s: f64,
}

/// The vehicle loop's state.
struct Vehicle {
    sim: Simulator,
    autopilot: Autopilot,
    params: Params,
    missions: Missions,
    links: BTreeMap<LinkId, Link>,
    outbox: Outbox,
    spawn: ([f32; 2], f32),
    seed: u64,
    boot_unix_us: u64,
    lidar_min_m: f32,
    next_lidar_s: f64,
    depth: DepthOut,
    faults: Faults,
    tlog: Option<Tlog>,
    tlog_sequence: u8,
    /// The streams the tlog records (the defaults).
    tlog_streams: Streams,
    trajectory: Option<TrajectoryWriter>,
    trial: u32,
    next_trajectory_s: f64,
    /// Pacing: the simulated time `anchor_sim_s` was reached at wall instant `anchor_wall`.
    anchor_wall: Instant,
    anchor_sim_s: f64,
    wall_start: Instant,
    next_flush: Instant,
    scratch: Vec<u8>,
    router: Router,
    forward_to: Vec<LinkId>,
}

fn unix_now_us() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_micros() as u64)
}

impl Vehicle {
    fn new(config: &RunConfig, world: Arc<World>, depth_to: SocketAddr) -> Result<Self, RunError> {
        let sim_config = SimConfig::default();
        let spawn = world.map().spawn;
        let (yaw, source) = config.heading.heading(spawn.yaw);
        // Scripts read the heading from this line (docs/sitl-mavlink.md).
        println!(
            "sitl: spawn at x {:.2} y {:.2}, yaw_deg {:.3} ({source})",
            spawn.position[0],
            spawn.position[1],
            yaw.to_degrees()
        );
        let spawn = (spawn.position, yaw);
        let mut sim = Simulator::new(world, sim_config.clone(), config.seed);
        sim.reset_on_ground(spawn.0, spawn.1, config.seed);
        let home = position(&sim);
        let params = Params::new(&Startup {
            limits: Limits::of(sim.vehicle().gains()),
            noise: sim_config.noise,
            camera_rate_hz: sim_config.camera.rate_hz,
            speedup: config.speedup,
        });
        let blank = DepthImage {
            width: sim_config.camera.width,
            height: sim_config.camera.height,
            data: vec![0.0; sim_config.camera.width * sim_config.camera.height],
        };
        let datagram = DepthFrame::encoded_len(blank.width, blank.height);
        if datagram > 65_507 {
            return Err(RunError::Config(format!(
                "a {}x{} depth frame is {datagram} bytes, more than one UDP datagram holds",
                blank.width, blank.height
            )));
        }
        let socket = UdpSocket::bind(if depth_to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" })?;
        socket.set_nonblocking(true)?;
        let boot_unix_us = unix_now_us();
        let (tlog, trajectory) = match &config.log_dir {
            None => (None, None),
            Some(dir) => {
                std::fs::create_dir_all(dir)?;
                let stem = format!("sitl-{}-seed{}", boot_unix_us / 1_000_000, config.seed);
                let tlog_path = dir.join(format!("{stem}.tlog"));
                let csv_path = dir.join(format!("{stem}.csv"));
                println!("sitl: logging to {} and {}", tlog_path.display(), csv_path.display());
                (Some(Tlog::create(&tlog_path)?), Some(TrajectoryWriter::create(&csv_path)?))
            }
        };
        let now = Instant::now();
        Ok(Self {
            autopilot: Autopilot::new(home, config.home),
            missions: Missions::new(&config.home),
            faults: Faults::new(config.seed, &params),
            params,
            links: BTreeMap::new(),
            outbox: Outbox::default(),
            spawn,
            seed: config.seed,
            boot_unix_us,
            lidar_min_m: sim.lidar_min_m(),
            next_lidar_s: 0.0,
            depth: DepthOut {
                socket,
                to: depth_to,
                frame: DepthFrame {
                    counter: 0,
                    timestamp_us: 0,
                    clock: Default::default(),
                    image: blank,
                },
                bytes: Vec::with_capacity(datagram),
                next_s: 0.0,
            },
            tlog,
            tlog_sequence: 0,
            tlog_streams: Streams::default(),
            trajectory,
            trial: 0,
            next_trajectory_s: 0.0,
            anchor_wall: now,
            anchor_sim_s: sim.time_s(),
            wall_start: now,
            next_flush: now,
            scratch: Vec::with_capacity(512),
            router: Router::new(VEHICLE.system_id, VEHICLE.component_id),
            forward_to: Vec::new(),
            sim,
        })
    }

    fn speedup(&self) -> f64 {
        self.params.get(Id::SIM_SPEEDUP) as f64
    }

    fn reanchor(&mut self) {
        self.anchor_wall = Instant::now();
        self.anchor_sim_s = self.sim.time_s();
    }

    fn run(&mut self, events: &std_mpsc::Receiver<LinkEvent>, stop: &AtomicBool) {
        while !stop.load(Ordering::Relaxed) {
            let target =
                self.anchor_sim_s + self.anchor_wall.elapsed().as_secs_f64() * self.speedup();
            let now = self.sim.time_s();
            if now + STEP_S <= target + 1e-9 {
                while let Ok(e) = events.try_recv() {
                    self.on_event(e);
                }
                self.step();
                // More than a quarter second of wall time behind: this machine cannot keep up.
                if target - self.sim.time_s() > 0.25 * self.speedup() {
                    self.reanchor();
                }
            } else {
                let wait_s = ((now + STEP_S - target) / self.speedup()).clamp(0.0, 0.05);
                match events.recv_timeout(Duration::from_secs_f64(wait_s)) {
                    Ok(e) => self.on_event(e),
                    Err(std_mpsc::RecvTimeoutError::Timeout) => {}
                    Err(std_mpsc::RecvTimeoutError::Disconnected) => break,
                }
            }
        }
    }

    fn finish(&mut self) {
        if let Some(t) = &mut self.tlog {
            let _ = t.flush();
        }
        if let Some(t) = &mut self.trajectory {
            let _ = t.flush();
        }
    }

    fn unix_us(&self) -> u64 {
        self.boot_unix_us + (self.sim.time_s() * 1e6) as u64
    }

    fn wall_s(&self) -> f64 {
        self.wall_start.elapsed().as_secs_f64()
    }

    fn view(&self) -> VehicleView {
        let st = self.sim.state();
        VehicleView {
            time_s: self.sim.time_s(),
            position: [st.position.x, st.position.y, st.position.z],
            velocity: [st.velocity.x, st.velocity.y, st.velocity.z],
            yaw: self.sim.heading(),
            landed: self.sim.vehicle().is_landed(),
        }
    }

    fn snapshot(&self) -> Snapshot {
        let st = self.sim.state();
        let (attitude_ned, rates_frd) = telemetry::attitude_ned(
            &st.attitude,
            [st.body_rates.x, st.body_rates.y, st.body_rates.z],
        );
        let frame = self.sim.vehicle().params();
        let full = 4.0 * frame.max_thrust_per_motor_n;
        let thrust: f32 = st.motor_thrust.iter().sum();
        let lidar = self.sim.config().lidar;
        let view = self.view();
        Snapshot {
            time_s: self.sim.time_s(),
            boot_unix_us: self.boot_unix_us,
            position: view.position,
            velocity: view.velocity,
            attitude_ned,
            rates_frd,
            home: self.autopilot.home(),
            geo: *self.autopilot.geo(),
            armed: self.autopilot.armed(),
            mode: self.autopilot.mode(),
            critical: self.autopilot.crashed(),
            landed: self.autopilot.landed(),
            landed_state: self.autopilot.landed_state(),
            throttle_pct: ((thrust / full).clamp(0.0, 1.0) * 100.0).round() as u16,
            lidar_min_m: (!self.params.lidar_failed()).then_some(self.lidar_min_m),
            lidar_range_m: [lidar.min_range_m, lidar.max_range_m],
            depth_healthy: !self.params.depth_failed(),
            prearm_ok: !self.autopilot.crashed() && view.landed,
            mission_seq: self.autopilot.mission_seq(),
            mission_count: self.missions.items().len() as u16,
            mission_running: self.autopilot.mission_running(),
        }
    }

    // ---- the step ---------------------------------------------------------------------------

    fn step(&mut self) {
        let view = self.view();
        let settings = self.params.settings();
        let setpoint = self.autopilot.update(&view, &settings, self.missions.items());
        if self.autopilot.armed() != self.sim.vehicle().armed() {
            self.sim.vehicle_mut().set_armed(self.autopilot.armed());
        }
        self.sim.set_setpoint(setpoint);
        if let Some(collision) = self.sim.step(STEP_S as f32) {
            self.autopilot.crash(&collision.obstacle);
            if let Some(t) = &mut self.trajectory {
                let p = TrajectoryPoint {
                    trial: self.trial,
                    time_s: collision.time_s,
                    x: collision.position[0],
                    y: collision.position[1],
                    z: collision.position[2],
                    yaw: self.sim.heading(),
                };
                let _ = t.write_collision(&p);
                let _ = t.flush();
            }
        }
        let now = self.sim.time_s();
        if now + 1e-9 >= self.next_lidar_s {
            self.next_lidar_s = now + 1.0 / LIDAR_HZ;
            self.lidar_min_m = self.sim.lidar_min_m();
        }
        self.send_depth(now);
        self.forward_events();
        let wall = self.wall_s();
        if self.faults.cut_ended(wall)
            && let Ok((index, _)) = self.params.set("SIM_LINK_CUT", 0.0)
        {
            self.param_value(Destination::All, index);
        }
        self.missions.tick(&mut self.outbox, wall);
        self.stream_telemetry(now);
        self.flush_outbox();
        self.send_pending();
        self.log_trajectory(now);
        if Instant::now() >= self.next_flush {
            self.next_flush = Instant::now() + Duration::from_secs(1);
            if let Some(t) = &mut self.tlog {
                let _ = t.flush();
            }
            if let Some(t) = &mut self.trajectory {
                let _ = t.flush();
            }
        }
    }

    fn send_depth(&mut self, now: f64) {
        let rate = self.params.get(Id::SIM_CAM_RATE) as f64;
        let out = &mut self.depth;
        let take = rate > 0.0 && !self.params.depth_failed() && now + 1e-9 >= out.next_s;
        if take {
            out.next_s = (out.next_s + 1.0 / rate).max(now);
            let image = self.sim.depth_frame();
            if out.frame.image.data.len() == image.data.len() {
                self.faults.depth_pixels(&image.data, &mut out.frame.image.data);
            }
            // Stamped when taken (earlier than now with SIM_DEPTH_LAT), not when sent.
            out.frame.timestamp_us = (self.sim.depth_frame_time_s() * 1e6).round() as u64;
            out.frame.encode_into(&mut out.bytes);
            out.frame.counter = out.frame.counter.wrapping_add(1);
        }
        // Lost, delayed or sent (SIM_DEPTH_LOSS/DELAY). Nobody listening (ECONNREFUSED) or a full
        // buffer: the frame is dropped, as a camera's are.
        let (socket, to) = (&out.socket, out.to);
        self.faults.depth_out(now, take.then_some(&out.bytes[..]), |bytes| {
            let _ = socket.send_to(bytes, to);
        });
    }

    fn log_trajectory(&mut self, now: f64) {
        if !self.autopilot.armed() || now + 1e-9 < self.next_trajectory_s {
            return;
        }
        self.next_trajectory_s = now + 1.0 / TRAJECTORY_HZ;
        let p = self.sim.state().position;
        if let Some(t) = &mut self.trajectory {
            let _ = t.write(&TrajectoryPoint {
                trial: self.trial,
                time_s: now,
                x: p.x,
                y: p.y,
                z: p.z,
                yaw: self.sim.heading(),
            });
        }
    }

    fn forward_events(&mut self) {
        let events: Vec<Event> = self.autopilot.drain_events().collect();
        for e in events {
            match e {
                Event::Text { severity, text } => self.status_text(severity, &text),
                Event::MissionItemReached(seq) => self.outbox.message(
                    Destination::All,
                    MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq }),
                ),
                Event::MissionCurrent(_) => {
                    let s = self.snapshot();
                    self.outbox.message(Destination::All, telemetry::mission_current(&s));
                }
            }
        }
    }

    fn status_text(&mut self, severity: u8, text: &str) {
        println!("sitl: {text}");
        let severity = num_severity(severity);
        self.outbox.message(
            Destination::All,
            MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity,
                text: text.into(),
                id: 0,
                chunk_seq: 0,
            }),
        );
    }

    fn stream_telemetry(&mut self, now: f64) {
        let snapshot = self.snapshot();
        let mut due = Vec::new();
        for (id, link) in self.links.iter_mut() {
            link.streams.due(now, |m| due.push((*id, m)));
        }
        for (id, m) in due {
            if let Some(msg) = telemetry::build(m, &snapshot) {
                self.send_to(id, &Payload::Message(msg), false);
            }
        }
        // The log gets the default streams once, whatever the links asked for.
        let mut logged = Vec::new();
        self.tlog_streams.due(now, |m| logged.push(m));
        for m in logged {
            if let Some(msg) = telemetry::build(m, &snapshot) {
                self.log_only(&Payload::Message(msg));
            }
        }
    }

    fn flush_outbox(&mut self) {
        let replies: Vec<_> = self.outbox.drain().collect();
        for r in replies {
            match r.to {
                Destination::Link(id) => self.send_to(id, &r.payload, true),
                Destination::All => {
                    let ids: Vec<LinkId> = self.links.keys().copied().collect();
                    for id in ids {
                        self.send_to(id, &r.payload, false);
                    }
                    self.log_only(&r.payload);
                }
            }
        }
    }

    fn encode(out: &mut Vec<u8>, sequence: u8, payload: &Payload) {
        match payload {
            Payload::Message(m) => encode_message(out, VEHICLE, sequence, m),
            Payload::CommandAck { command, result, target_system, target_component } => {
                encode_command_ack(
                    out,
                    VEHICLE,
                    sequence,
                    *command,
                    *result,
                    *target_system,
                    *target_component,
                )
            }
            Payload::MissionItem { item, float, target } => {
                item.encode(out, VEHICLE, sequence, *float, *target)
            }
        }
    }

    /// Frames `payload` for link `id` (with its own sequence number); `log` also writes it to the
    /// tlog (directed replies; broadcasts and streams are logged once, by [`Self::log_only`]).
    fn send_to(&mut self, id: LinkId, payload: &Payload, log: bool) {
        let wall = self.wall_s();
        let Some(link) = self.links.get_mut(&id) else { return };
        let start = link.pending.len();
        Self::encode(&mut link.pending, link.sequence, payload);
        link.sequence = link.sequence.wrapping_add(1);
        if self.faults.drop_link_frame(link.endpoint, wall) {
            link.pending.truncate(start); // SIM_LINK_LOSS/CUT: lost, its sequence number skipped
        } else if log {
            let stamp = self.boot_unix_us + (self.sim.time_s() * 1e6) as u64;
            if let Some(t) = &mut self.tlog {
                let _ = t.write(stamp, &link.pending[start..]);
            }
        }
    }

    fn log_only(&mut self, payload: &Payload) {
        if self.tlog.is_none() {
            return;
        }
        self.scratch.clear();
        Self::encode(&mut self.scratch, self.tlog_sequence, payload);
        self.tlog_sequence = self.tlog_sequence.wrapping_add(1);
        let stamp = self.unix_us();
        if let Some(t) = &mut self.tlog {
            let _ = t.write(stamp, &self.scratch);
        }
    }

    fn send_pending(&mut self) {
        for link in self.links.values_mut() {
            if link.pending.is_empty() {
                continue;
            }
            let batch = std::mem::replace(&mut link.pending, Vec::with_capacity(1024));
            // A full queue (a client that stopped reading) drops this step's frames.
            let _ = link.tx.try_send(batch);
        }
    }

    // ---- messages in ------------------------------------------------------------------------

    fn on_event(&mut self, event: LinkEvent) {
        match event {
            LinkEvent::Opened { id, tx, name, endpoint } => {
                println!("sitl: link {id} open: {name}");
                let streams = Streams::default();
                let pending = Vec::with_capacity(1024);
                self.links.insert(id, Link { tx, sequence: 0, streams, pending, name, endpoint });
            }
            LinkEvent::Closed { id } => {
                if let Some(l) = self.links.remove(&id) {
                    println!("sitl: link {id} closed: {}", l.name);
                }
                self.missions.link_closed(id);
                self.router.link_closed(id);
            }
            LinkEvent::Frame { id, frame } => {
                let (endpoint, wall) = (self.links.get(&id).map(|l| l.endpoint), self.wall_s());
                if endpoint.is_some_and(|e| self.faults.drop_link_frame(e, wall)) {
                    return; // SIM_LINK_LOSS/CUT: lost on the way in
                }
                let stamp = self.unix_us();
                if let Some(t) = &mut self.tlog {
                    let _ = t.write(stamp, frame.bytes());
                }
                let from = Origin {
                    link: id,
                    system_id: frame.system_id,
                    component_id: frame.component_id,
                };
                // Decoded once, for the routing and for us (None: a message this build lacks).
                let msg = match frame.message_id {
                    raw::COMMAND_LONG
                    | raw::COMMAND_INT
                    | raw::MISSION_ITEM
                    | raw::MISSION_ITEM_INT => None,
                    _ => frame.decode(),
                };
                self.route(from, &frame, msg.as_ref());
                self.on_frame(from, &frame, msg);
                self.flush_outbox();
                self.send_pending();
            }
        }
    }

    /// Passes the frame on to the other links that should see it (a companion's STATUSTEXT and
    /// HEARTBEAT reach the ground stations), as ArduPilot does.
    fn route(&mut self, from: Origin, frame: &RawFrame, msg: Option<&MavMessage>) {
        self.router.learn(from.link, from.system_id, from.component_id);
        self.router.forward(
            from.link,
            (from.system_id, from.component_id),
            frame.message_id == HEARTBEAT_ID,
            frame_target(frame, msg),
            self.links.keys().copied(),
            &mut self.forward_to,
        );
        let wall = self.wall_s();
        for id in &self.forward_to {
            if let Some(link) = self.links.get_mut(id)
                && !self.faults.drop_link_frame(link.endpoint, wall)
            {
                link.pending.extend_from_slice(frame.bytes());
            }
        }
    }

    fn on_frame(&mut self, from: Origin, frame: &RawFrame, msg: Option<MavMessage>) {
        match frame.message_id {
            raw::COMMAND_LONG | raw::COMMAND_INT => {
                if let Some(cmd) = CommandRequest::from_frame(frame)
                    && addressed_to_us(cmd.target_system, cmd.target_component)
                {
                    let result = self.on_command(from, &cmd);
                    self.ack(from, cmd.command, result);
                    self.after_command(from, &cmd, result);
                }
                return;
            }
            raw::MISSION_ITEM | raw::MISSION_ITEM_INT => {
                if let Some(item) = MissionItem::from_frame(frame)
                    && addressed_to_us(item.target_system, item.target_component)
                {
                    if (item.current == 2 || item.current == 3) && !self.missions.uploading() {
                        self.guided_mission_item(from, &item);
                        return;
                    }
                    let now = self.wall_s();
                    if self.missions.on_item(&mut self.outbox, from, &item, now) {
                        self.autopilot.mission_changed(self.missions.items());
                    }
                }
                return;
            }
            _ => {}
        }
        let Some(msg) = msg else { return };
        if let (Some(s), c) =
            (mavlink::Message::target_system_id(&msg), mavlink::Message::target_component_id(&msg))
            && !addressed_to_us(s, c.unwrap_or(0))
        {
            return;
        }
        self.on_message(from, msg);
    }

    /// A mission item with `current` 2 (fly there in GUIDED) or 3 (change altitude), as MAVProxy's
    /// `guided` command and map clicks send them; answered with MISSION_ACK as ArduPilot does.
    fn guided_mission_item(&mut self, from: Origin, item: &MissionItem) {
        use mavlink::dialects::ardupilotmega::{
            MISSION_ACK_DATA, MavMissionResult, MavMissionType,
        };
        let view = self.view();
        let home = self.autopilot.home();
        let geo = *self.autopilot.geo();
        let z = match item.frame {
            0 | 5 => home[2] + item.z - geo.alt_amsl_m as f32,
            _ => home[2] + item.z,
        };
        let position = if item.current == 3 || !raw::is_global_frame(item.frame) {
            [view.position[0], view.position[1], z]
        } else {
            let [e, n] = geo.to_local(item.x, item.y);
            [home[0] + e, home[1] + n, z]
        };
        let target = if z.is_finite() {
            Ok(GuidedTarget::Position { position, yaw: YawTarget::Hold })
        } else {
            Err(format!("altitude {} is not a number", item.z))
        };
        let used = self.autopilot.guided_target(target, &view);
        self.forward_events();
        let result = if used {
            MavMissionResult::MAV_MISSION_ACCEPTED
        } else {
            MavMissionResult::MAV_MISSION_ERROR
        };
        self.outbox.message(
            Destination::Link(from.link),
            MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: from.system_id,
                target_component: from.component_id,
                mavtype: result,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                opaque_id: 0,
            }),
        );
    }

    fn ack(&mut self, from: Origin, command: u16, result: u8) {
        self.outbox.push(
            Destination::Link(from.link),
            Payload::CommandAck {
                command,
                result,
                target_system: from.system_id,
                target_component: from.component_id,
            },
        );
    }

    fn on_message(&mut self, from: Origin, msg: MavMessage) {
        let to = Destination::Link(from.link);
        let now = self.sim.time_s();
        match msg {
            MavMessage::SET_MODE(m) => {
                let result = if m.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
                {
                    self.change_mode(m.custom_mode)
                } else {
                    MAV_RESULT_FAILED
                };
                // ArduPilot acknowledges SET_MODE as DO_SET_MODE.
                self.ack(from, CMD_DO_SET_MODE, result);
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => {
                let target = LocalTarget {
                    frame: m.coordinate_frame as u8,
                    type_mask: m.type_mask.bits(),
                    position: [m.x, m.y, m.z],
                    velocity: [m.vx, m.vy, m.vz],
                    acceleration: [m.afx, m.afy, m.afz],
                    yaw: m.yaw,
                    yaw_rate: m.yaw_rate,
                };
                self.set_guided_target(&target);
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) => {
                // Global targets are local ones relative to home: lat/lon to metres, altitude to z.
                let frame = m.coordinate_frame as u8;
                let geo = *self.autopilot.geo();
                let [east, north] = geo.to_local(m.lat_int, m.lon_int);
                let up = match frame {
                    0 | 5 => m.alt - geo.alt_amsl_m as f32,
                    _ => m.alt,
                };
                let target = LocalTarget {
                    // Any supported global frame becomes LOCAL_NED; others stay unsupported.
                    frame: if matches!(frame, 0 | 3 | 5 | 6 | 10 | 11) {
                        MAV_FRAME_LOCAL_NED
                    } else {
                        frame
                    },
                    type_mask: m.type_mask.bits(),
                    position: [north, east, -up],
                    velocity: [m.vx, m.vy, m.vz],
                    acceleration: [m.afx, m.afy, m.afz],
                    yaw: m.yaw,
                    yaw_rate: m.yaw_rate,
                };
                self.set_guided_target(&target);
            }
            MavMessage::PARAM_REQUEST_LIST(_) => {
                for i in 0..self.params.count() {
                    self.param_value(to, i);
                }
            }
            MavMessage::PARAM_REQUEST_READ(m) => {
                let index = if m.param_index >= 0 {
                    Some(m.param_index as usize).filter(|i| *i < self.params.count())
                } else {
                    m.param_id.to_str().ok().and_then(|n| self.params.index_of(n))
                };
                if let Some(i) = index {
                    self.param_value(to, i);
                }
            }
            MavMessage::PARAM_SET(m) => {
                let name = m.param_id.to_str().unwrap_or("").to_string();
                match self.params.set(&name, m.param_value) {
                    Ok((index, _)) => {
                        self.apply_params();
                        // ArduPilot tells every link about a change (before the SIM_LINK_CUT the
                        // change may start: the sender sees it accepted).
                        self.param_value(Destination::All, index);
                        self.flush_outbox();
                        let wall = self.wall_s();
                        self.faults.param_set(&self.params, index, wall);
                    }
                    Err(e) => self
                        .status_text(super::autopilot::severity::WARNING, &format!("Param: {e}")),
                }
            }
            MavMessage::MISSION_COUNT(m) => {
                let now = self.wall_s();
                if self.missions.on_count(&mut self.outbox, from, &m, now) {
                    self.autopilot.mission_changed(self.missions.items());
                }
            }
            MavMessage::MISSION_REQUEST_LIST(m) => {
                self.missions.on_request_list(&mut self.outbox, from, m.mission_type)
            }
            MavMessage::MISSION_REQUEST_INT(m) => self.missions.on_request(
                &mut self.outbox,
                from,
                m.seq,
                m.mission_type,
                false,
                self.autopilot.mission_seq(),
            ),
            MavMessage::MISSION_REQUEST(m) => self.missions.on_request(
                &mut self.outbox,
                from,
                m.seq,
                m.mission_type,
                true,
                self.autopilot.mission_seq(),
            ),
            MavMessage::MISSION_CLEAR_ALL(m) => {
                let changed = self.missions.on_clear(&mut self.outbox, from, m.mission_type);
                if changed {
                    self.autopilot.mission_changed(self.missions.items());
                }
            }
            MavMessage::MISSION_SET_CURRENT(m) => {
                let _ = self.autopilot.set_mission_current(m.seq, self.missions.items());
                self.forward_events();
            }
            MavMessage::REQUEST_DATA_STREAM(m) => {
                if let Some(link) = self.links.get_mut(&from.link) {
                    link.streams.request_data_stream(
                        m.req_stream_id,
                        m.req_message_rate,
                        m.start_stop != 0,
                        now,
                    );
                }
            }
            MavMessage::TIMESYNC(m) if m.tc1 == 0 => {
                self.outbox.message(
                    to,
                    MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: (now * 1e9) as i64,
                        ts1: m.ts1,
                        target_system: from.system_id,
                        target_component: from.component_id,
                    }),
                );
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(m) => {
                self.outbox.message(to, ftp_nak(&m, from));
            }
            _ => {}
        }
    }

    /// A SET_POSITION_TARGET_* message, in the local form, for the GUIDED controller.
    fn set_guided_target(&mut self, target: &LocalTarget) {
        let view = self.view();
        let pose = Pose { position: view.position, yaw: view.yaw };
        let interpreted = interpret(target, pose, self.autopilot.home());
        self.autopilot.guided_target(interpreted, &view);
        self.forward_events();
    }

    fn param_value(&mut self, to: Destination, index: usize) {
        let Some((def, value)) = self.params.at(index) else { return };
        let param_type = match def.kind.mav_type() {
            2 => MavParamType::MAV_PARAM_TYPE_INT8,
            4 => MavParamType::MAV_PARAM_TYPE_INT16,
            6 => MavParamType::MAV_PARAM_TYPE_INT32,
            _ => MavParamType::MAV_PARAM_TYPE_REAL32,
        };
        self.outbox.message(
            to,
            MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                param_value: value,
                param_count: self.params.count() as u16,
                param_index: index as u16,
                param_id: def.name.into(),
                param_type,
            }),
        );
    }

    fn apply_params(&mut self) {
        self.params.apply_gains(self.sim.vehicle_mut().gains_mut());
        self.params.apply_noise(self.sim.noise_mut());
        // A new speedup takes effect from now on.
        self.reanchor();
    }

    fn change_mode(&mut self, custom_mode: u32) -> u8 {
        let Some(mode) = Mode::from_number(custom_mode) else {
            self.status_text(
                super::autopilot::severity::WARNING,
                &format!("Mode change to {custom_mode} failed"),
            );
            return MAV_RESULT_FAILED;
        };
        let view = self.view();
        let result = self.autopilot.set_mode(mode, &view, self.missions.items());
        self.forward_events();
        if result.is_ok() { MAV_RESULT_ACCEPTED } else { MAV_RESULT_FAILED }
    }

    /// Handles a COMMAND_LONG/COMMAND_INT; returns the `MAV_RESULT`.
    fn on_command(&mut self, from: Origin, cmd: &CommandRequest) -> u8 {
        let view = self.view();
        let settings = self.params.settings();
        let ok =
            |r: Result<(), String>| if r.is_ok() { MAV_RESULT_ACCEPTED } else { MAV_RESULT_FAILED };
        let result = match cmd.command {
            CMD_COMPONENT_ARM_DISARM => {
                let p2 = cmd.param(2);
                if cmd.param(1) == 1.0 {
                    ok(self.autopilot.arm(&view, p2 == 2989.0, &settings))
                } else if cmd.param(1) == 0.0 {
                    ok(self.autopilot.disarm(p2 == 21196.0 || p2 == 2989.0))
                } else {
                    MAV_RESULT_DENIED
                }
            }
            CMD_NAV_TAKEOFF => ok(self.autopilot.takeoff(cmd.param(7), &view)),
            CMD_CONDITION_YAW => {
                // param1 angle (deg), param3 direction (−1 CCW, 1 CW, 0 shortest), param4 1 = relative.
                let (angle, direction, relative) =
                    (cmd.param(1), cmd.param(3), cmd.param(4) != 0.0);
                if !(0.0..=360.0).contains(&angle) {
                    MAV_RESULT_FAILED
                } else {
                    let heading_ned = if relative {
                        let sign = if direction < 0.0 { -1.0 } else { 1.0 };
                        depthnav_contract::frames::enu_yaw_to_ned(view.yaw)
                            + sign * angle.to_radians()
                    } else {
                        angle.to_radians()
                    };
                    let heading = depthnav_contract::frames::ned_yaw_to_enu(heading_ned);
                    ok(self.autopilot.condition_yaw(heading, &view))
                }
            }
            CMD_NAV_LAND => ok(self.autopilot.set_mode(Mode::Land, &view, self.missions.items())),
            CMD_NAV_RETURN_TO_LAUNCH => {
                ok(self.autopilot.set_mode(Mode::Rtl, &view, self.missions.items()))
            }
            CMD_DO_SET_MODE => {
                if (cmd.param(1) as u32) & 1 != 0 {
                    self.change_mode(cmd.param(2) as u32)
                } else {
                    MAV_RESULT_FAILED
                }
            }
            CMD_MISSION_START => {
                let first = cmd.param(1).max(0.0) as u16;
                ok(self.autopilot.mission_start(&view, self.missions.items(), first))
            }
            CMD_DO_SET_MISSION_CURRENT => ok(self
                .autopilot
                .set_mission_current(cmd.param(1).max(0.0) as u16, self.missions.items())),
            CMD_SET_MESSAGE_INTERVAL => {
                let now = self.sim.time_s();
                let (id, interval) = (cmd.param(1), cmd.param(2));
                let set = match self.links.get_mut(&from.link) {
                    Some(link) if id >= 0.0 => link.streams.set_interval(id as u32, interval, now),
                    _ => false,
                };
                if set { MAV_RESULT_ACCEPTED } else { MAV_RESULT_DENIED }
            }
            CMD_GET_MESSAGE_INTERVAL => MAV_RESULT_ACCEPTED,
            CMD_REQUEST_MESSAGE | CMD_REQUEST_AUTOPILOT_CAPABILITIES | CMD_GET_HOME_POSITION => {
                let id = match cmd.command {
                    CMD_REQUEST_MESSAGE => cmd.param(1).max(0.0) as u32,
                    CMD_REQUEST_AUTOPILOT_CAPABILITIES => telemetry::AUTOPILOT_VERSION,
                    _ => telemetry::HOME_POSITION,
                };
                if Streams::streamable(id) || id == telemetry::AUTOPILOT_VERSION {
                    MAV_RESULT_ACCEPTED
                } else {
                    MAV_RESULT_FAILED
                }
            }
            CMD_PREFLIGHT_REBOOT_SHUTDOWN => {
                if cmd.param(1) != 1.0 {
                    MAV_RESULT_UNSUPPORTED
                } else if self.autopilot.armed() {
                    self.status_text(super::autopilot::severity::WARNING, "Reboot: disarm first");
                    MAV_RESULT_FAILED
                } else {
                    MAV_RESULT_ACCEPTED
                }
            }
            _ => MAV_RESULT_UNSUPPORTED,
        };
        self.forward_events();
        result
    }

    /// What follows a command's ACK: requested messages, a reboot.
    fn after_command(&mut self, from: Origin, cmd: &CommandRequest, result: u8) {
        if result != MAV_RESULT_ACCEPTED {
            return;
        }
        match cmd.command {
            CMD_REQUEST_MESSAGE | CMD_REQUEST_AUTOPILOT_CAPABILITIES | CMD_GET_HOME_POSITION => {
                let id = match cmd.command {
                    CMD_REQUEST_MESSAGE => cmd.param(1).max(0.0) as u32,
                    CMD_REQUEST_AUTOPILOT_CAPABILITIES => telemetry::AUTOPILOT_VERSION,
                    _ => telemetry::HOME_POSITION,
                };
                if let Some(msg) = telemetry::build(id, &self.snapshot()) {
                    self.outbox.message(Destination::Link(from.link), msg);
                }
            }
            CMD_GET_MESSAGE_INTERVAL => {
                let id = cmd.param(1).max(0.0) as u32;
                let interval_us =
                    self.links.get(&from.link).map_or(0, |l| l.streams.interval_us(id));
                self.outbox.message(
                    Destination::Link(from.link),
                    MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                        interval_us,
                        message_id: id as u16,
                    }),
                );
            }
            CMD_PREFLIGHT_REBOOT_SHUTDOWN => {
                self.flush_outbox();
                self.send_pending();
                self.reboot();
            }
            _ => {}
        }
    }

    /// A reboot: the vehicle back on the floor at the spawn, disarmed, time from zero.
    fn reboot(&mut self) {
        self.boot_unix_us = self.unix_us();
        self.seed = self.seed.wrapping_add(1);
        self.sim.reset_on_ground(self.spawn.0, self.spawn.1, self.seed);
        let home = position(&self.sim);
        self.autopilot.reboot(home);
        self.autopilot.mission_changed(self.missions.items());
        self.trial += 1;
        self.next_lidar_s = 0.0;
        self.next_trajectory_s = 0.0;
        self.depth.next_s = 0.0;
        self.faults.reboot();
        for link in self.links.values_mut() {
            link.streams = Streams::default();
        }
        self.tlog_streams = Streams::default();
        self.reanchor();
        self.status_text(super::autopilot::severity::INFO, "Rebooted");
    }
}

fn position(sim: &Simulator) -> [f32; 3] {
    let p = sim.state().position;
    [p.x, p.y, p.z]
}

/// HEARTBEAT's message id.
const HEARTBEAT_ID: u32 = 0;

/// The frame's target system and component, `None` for a message without target fields (or one
/// this build cannot decode, which ArduPilot also treats as a broadcast). `msg` is the frame
/// decoded (the messages that carry a `MAV_CMD` are read from the raw frame instead).
fn frame_target(frame: &RawFrame, msg: Option<&MavMessage>) -> Option<(u8, u8)> {
    match frame.message_id {
        raw::COMMAND_LONG | raw::COMMAND_INT => {
            CommandRequest::from_frame(frame).map(|c| (c.target_system, c.target_component))
        }
        raw::MISSION_ITEM | raw::MISSION_ITEM_INT => {
            MissionItem::from_frame(frame).map(|i| (i.target_system, i.target_component))
        }
        _ => {
            let msg = msg?;
            let system = mavlink::Message::target_system_id(msg)?;
            Some((system, mavlink::Message::target_component_id(msg).unwrap_or(0)))
        }
    }
}

/// Target ids that mean this vehicle: our own, or 0 (broadcast).
fn addressed_to_us(system: u8, component: u8) -> bool {
    (system == 0 || system == VEHICLE.system_id)
        && (component == 0 || component == VEHICLE.component_id)
}

fn num_severity(s: u8) -> MavSeverity {
    // Out-of-range severities read as the least severe, DEBUG.
    MavSeverity::from_u8(s).unwrap_or(MavSeverity::MAV_SEVERITY_DEBUG)
}

/// MAVFTP: every request is refused (NAK, "file not found" for opens), so MAVProxy falls back to
/// the parameter protocol at once instead of timing out.
fn ftp_nak(request: &FILE_TRANSFER_PROTOCOL_DATA, from: Origin) -> MavMessage {
    const NAK: u8 = 129;
    const ERR_FAIL: u8 = 1;
    const ERR_FILE_NOT_FOUND: u8 = 10;
    let p = &request.payload;
    let seq = u16::from_le_bytes([p[0], p[1]]).wrapping_add(1);
    let opcode = p[3];
    let mut payload = [0u8; 251];
    payload[0..2].copy_from_slice(&seq.to_le_bytes());
    payload[2] = p[2]; // session
    payload[3] = NAK;
    payload[4] = 1; // size
    payload[5] = opcode;
    // OpenFileRO (4), OpenFileWO (11), CreateFile (6), ListDirectory (3).
    payload[12] = if matches!(opcode, 3 | 4 | 6 | 11) { ERR_FILE_NOT_FOUND } else { ERR_FAIL };
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: from.system_id,
        target_component: from.component_id,
        payload,
    })
}

/// MAV_RESULT_ACCEPTED.
pub const MAV_RESULT_ACCEPTED: u8 = 0;
/// MAV_RESULT_DENIED.
pub const MAV_RESULT_DENIED: u8 = 2;
/// MAV_RESULT_UNSUPPORTED.
pub const MAV_RESULT_UNSUPPORTED: u8 = 3;
/// MAV_RESULT_FAILED.
pub const MAV_RESULT_FAILED: u8 = 4;

const CMD_NAV_RETURN_TO_LAUNCH: u16 = 20;
const CMD_NAV_LAND: u16 = 21;
const CMD_NAV_TAKEOFF: u16 = 22;
const CMD_CONDITION_YAW: u16 = 115;
const CMD_DO_SET_MODE: u16 = 176;
const CMD_DO_SET_MISSION_CURRENT: u16 = 224;
const CMD_PREFLIGHT_REBOOT_SHUTDOWN: u16 = 246;
const CMD_MISSION_START: u16 = 300;
const CMD_COMPONENT_ARM_DISARM: u16 = 400;
const CMD_GET_HOME_POSITION: u16 = 410;
const CMD_GET_MESSAGE_INTERVAL: u16 = 510;
const CMD_SET_MESSAGE_INTERVAL: u16 = 511;
const CMD_REQUEST_MESSAGE: u16 = 512;
const CMD_REQUEST_AUTOPILOT_CAPABILITIES: u16 = 520;
