//! The vehicle loop, ArduPilot SITL's main loop: it only paces the vehicle, moves messages and
//! schedules telemetry. Links run on a tokio runtime around it; the vehicle, its protocol
//! handlers ([`gcs`](super::gcs)) and the logs run on the calling thread.
//!
//! Each step (10 ms of simulated time) runs in SITL's order: messages in → mode machine →
//! setpoint → physics → sensors (lidar, depth frames out) → telemetry → logs. Simulated time is
//! paced to `SIM_SPEEDUP` × wall time; when the machine cannot keep up, the simulation runs as
//! fast as it can and the pacing restarts from there (it never bursts).
//!
//! [`run`] serves until its `shutdown` future completes (mini-redis's `server::run`); a
//! [`Server`] bound first tells where it listens (`tcpin:127.0.0.1:0` binds a free port).

use std::future::Future;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc as std_mpsc;
use std::time::{Duration, Instant};

use mavlink::MessageData;
use mavlink::dialects::ardupilotmega::{MavMessage, MavSeverity, SETUP_SIGNING_DATA};

use super::depth_out::DepthOut;
use super::faults::Faults;
use super::framing::RawFrame;
use super::gcs::{self, Context, Followup};
use super::link_params::{self, LinkParam};
use super::link_table::LinkTable;
use super::links::{self, LinkEvent, LinkHub};
use super::logs::Logs;
use super::mission::Missions;
use super::options::RunConfig;
use super::outbox::{Destination, LinkId, Origin, Outbox, addressed_to_us};
use super::params::{Id, Limits, Params, Startup};
use super::raw;
use super::signing::SigningKey;
use super::streams::StreamGroup;
use super::telemetry;
use super::vehicle::{STEP_S, Vehicle};
use crate::sim::SimConfig;
use crate::world::World;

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

/// Serves `config` until `shutdown` completes. Prints where it listens and what it logs.
pub fn run(
    config: RunConfig,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), RunError> {
    run_signed(config, None, shutdown)
}

/// As [`run`], signing every link with `key` (`--signing-key`) when given.
pub fn run_signed(
    config: RunConfig,
    key: Option<SigningKey>,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), RunError> {
    let mut server = Server::bind(&config)?;
    server.set_signing_key(key.as_ref());
    server.run(shutdown);
    Ok(())
}

/// Completes on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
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

/// A SITL whose links are open and whose vehicle sits on the floor, not yet running.
pub struct Server {
    /// Runs the links (and the shutdown future).
    runtime: tokio::runtime::Runtime,
    /// What the links report. The hub keeps it open while no link exists.
    events: std_mpsc::Receiver<LinkEvent>,
    _hub: LinkHub,
    /// Each `--mavlink` endpoint's bound address, where it has one.
    local_addrs: Vec<Option<SocketAddr>>,
    state: VehicleLoop,
}

impl Server {
    /// Loads the map, binds every link and the depth socket, opens the logs.
    pub fn bind(config: &RunConfig) -> Result<Self, RunError> {
        if !(config.speedup.is_finite() && config.speedup > 0.0) {
            return Err(RunError::Config(format!(
                "--speedup must be a positive number, got {}",
                config.speedup
            )));
        }
        let world = World::load(&config.map)
            .map_err(|e| RunError::Map { path: config.map.clone(), message: e.to_string() })?;
        let depth_to = config
            .depth_out
            .to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next())
            .ok_or_else(|| {
                RunError::Config(format!("--depth-out \"{}\" is not HOST:PORT", config.depth_out))
            })?;

        let runtime =
            tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
        let (events_tx, events) = std_mpsc::channel();
        let hub = LinkHub::new(events_tx, config.max_clients);
        let mut endpoints = Vec::new();
        for address in &config.links {
            let endpoint = runtime.block_on(links::open(address))?;
            match endpoint.local_addr() {
                Some(local) => println!("sitl: mavlink {address} (bound {local})"),
                None => println!("sitl: mavlink {address}"),
            }
            endpoints.push(endpoint);
        }
        let local_addrs = endpoints.iter().map(links::Endpoint::local_addr).collect();
        for (i, endpoint) in endpoints.into_iter().enumerate() {
            runtime.spawn(endpoint.run(hub.for_endpoint(i)));
        }

        let state = VehicleLoop::new(config, Arc::new(world), depth_to, Clock::Wall)?;
        println!("sitl: depth frames to udp {depth_to}");
        Ok(Self { runtime, events, _hub: hub, local_addrs, state })
    }

    /// Each `--mavlink` endpoint's bound address, in order (`None` for tcpout and serial).
    pub fn local_addrs(&self) -> &[Option<SocketAddr>] {
        &self.local_addrs
    }

    /// Signs and checks every link with `key` (None: signing off, as without `--signing-key`).
    pub fn set_signing_key(&mut self, key: Option<&SigningKey>) {
        self.state.set_signing_key(key);
    }

    /// Runs the vehicle loop until `shutdown` completes; then flushes the logs.
    pub fn run(self, shutdown: impl Future<Output = ()> + Send + 'static) {
        let Self { runtime, events, _hub, mut state, .. } = self;
        let stop = Arc::new(AtomicBool::new(false));
        {
            let stop = stop.clone();
            runtime.spawn(async move {
                shutdown.await;
                stop.store(true, Ordering::Relaxed);
            });
        }
        println!("sitl: ready");
        state.pacer = Pacer::new(state.vehicle.time_s());
        state.run(&events, &stop);
        if state.links.signing_on() || state.links.refused().total() > 0 {
            println!("sitl: signing: {}", state.links.refused());
        }
        let (refused, not_forwarded) = state.links.rate_limited();
        if refused + not_forwarded > 0 {
            println!(
                "sitl: per-link rate limits: {refused} requests refused, {not_forwarded} frames \
                 not forwarded"
            );
        }
        state.logs.flush();
        runtime.shutdown_timeout(Duration::from_millis(200));
    }
}

/// Simulated time against wall time.
struct Pacer {
    /// The simulated time `anchor_sim_s` was reached at wall instant `anchor_wall`.
    anchor_wall: Instant,
    anchor_sim_s: f64,
    /// When the loop started (the wall clock of SIM_LINK_CUT and mission timeouts).
    start: Instant,
}

impl Pacer {
    fn new(sim_s: f64) -> Self {
        let now = Instant::now();
        Self { anchor_wall: now, anchor_sim_s: sim_s, start: now }
    }

    /// Where simulated time should be now at `speedup`, s.
    fn target_s(&self, speedup: f64) -> f64 {
        self.anchor_sim_s + self.anchor_wall.elapsed().as_secs_f64() * speedup
    }

    /// Paces from simulated time `sim_s`, now.
    fn reanchor(&mut self, sim_s: f64) {
        self.anchor_wall = Instant::now();
        self.anchor_sim_s = sim_s;
    }

    /// Wall-clock seconds since the loop started.
    fn wall_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

/// Which clock the loop's wall-time rules (mission upload timeouts, SIM_LINK_CUT, rate-limited
/// warnings) read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// Wall time since the loop started, as the SITL runs.
    Wall,
    /// The vehicle's simulated time: a run of the same inputs is the same run (the fuzz target).
    Simulated,
}

/// The vehicle loop's state, one concern a field: everything the SITL does between its sockets.
/// [`Server`] feeds it the links' events and paces its steps; the fuzz target
/// (`fuzz-harness/src/mavlink.rs`) drives the same loop with bytes and steps of its own.
pub struct VehicleLoop {
    vehicle: Vehicle,
    params: Params,
    missions: Missions,
    links: LinkTable,
    /// Replies on their way to the links.
    outbox: Outbox,
    faults: Faults,
    depth: DepthOut,
    logs: Logs,
    pacer: Pacer,
    /// When each link was last told its RC input is ignored.
    ignored_input: gcs::manual::IgnoredInput,
    clock: Clock,
}

impl VehicleLoop {
    /// The vehicle on the floor at the map's spawn, no link open; depth frames go to `depth_to`
    /// (UDP), logs where `config` says.
    pub fn new(
        config: &RunConfig,
        world: Arc<World>,
        depth_to: SocketAddr,
        clock: Clock,
    ) -> Result<Self, RunError> {
        let sim_config = SimConfig::default();
        let vehicle = Vehicle::new(world, sim_config.clone(), config);
        let params = Params::new(&Startup {
            limits: Limits::of(vehicle.sim.vehicle().gains()),
            noise: sim_config.noise,
            camera_rate_hz: sim_config.camera.rate_hz,
            speedup: config.speedup,
        });
        let camera = &sim_config.camera;
        let depth = DepthOut::new(depth_to, camera.width, camera.height, camera.hfov_deg)?;
        let logs = Logs::create(config.log_dir.as_deref(), vehicle.boot_unix_us(), config.seed)?;
        Ok(Self {
            faults: Faults::new(config.seed, &params),
            missions: Missions::new(&config.home),
            links: LinkTable::default(),
            outbox: Outbox::default(),
            pacer: Pacer::new(vehicle.time_s()),
            vehicle,
            params,
            depth,
            logs,
            ignored_input: Default::default(),
            clock,
        })
    }

    /// The vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The parameter table.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Signs and checks every link with `key` from now on (None or the all-zero key: off).
    pub fn set_signing_key(&mut self, key: Option<&SigningKey>) {
        self.links.set_signing_key(key);
        if self.links.signing_on() {
            println!("sitl: signing on: every frame in must be signed, every frame out is");
        }
    }

    /// Seconds on the loop's [`Clock`].
    fn wall_s(&self) -> f64 {
        match self.clock {
            Clock::Wall => self.pacer.wall_s(),
            Clock::Simulated => self.vehicle.time_s(),
        }
    }

    fn speedup(&self) -> f64 {
        self.params.get(Id::SIM_SPEEDUP) as f64
    }

    fn run(&mut self, events: &std_mpsc::Receiver<LinkEvent>, stop: &AtomicBool) {
        while !stop.load(Ordering::Relaxed) {
            let target = self.pacer.target_s(self.speedup());
            let now = self.vehicle.time_s();
            if now + STEP_S <= target + 1e-9 {
                while let Ok(e) = events.try_recv() {
                    self.handle_event(e);
                }
                self.step();
                // More than a quarter second of wall time behind: this machine cannot keep up.
                if target - self.vehicle.time_s() > 0.25 * self.speedup() {
                    self.pacer.reanchor(self.vehicle.time_s());
                }
            } else {
                let wait_s = ((now + STEP_S - target) / self.speedup()).clamp(0.0, 0.05);
                match events.recv_timeout(Duration::from_secs_f64(wait_s)) {
                    Ok(e) => self.handle_event(e),
                    Err(std_mpsc::RecvTimeoutError::Timeout) => {}
                    Err(std_mpsc::RecvTimeoutError::Disconnected) => break,
                }
            }
        }
    }

    /// One 10 ms step: mode machine, setpoint, physics, sensors, depth out, telemetry, logs.
    pub fn step(&mut self) {
        let settings = self.params.settings();
        if let Some(c) = self.vehicle.step(&settings, self.missions.commands()) {
            self.logs.collision(c.time_s, c.position, self.vehicle.sim.heading());
        }
        let now = self.vehicle.time_s();
        self.depth.step(now, &mut self.vehicle.sim, &self.params, &mut self.faults);
        gcs::report(&mut self.vehicle.autopilot, &mut self.missions, &mut self.outbox);
        let wall = self.wall_s();
        if self.faults.cut_ended(wall)
            && let Ok((index, _)) = self.params.set("SIM_LINK_CUT", 0.0)
            && let Some(value) = gcs::param::value(&self.params, index)
        {
            self.outbox.message(Destination::All, value);
        }
        self.missions.tick(&mut self.outbox, wall);
        if let Some(text) = self.links.refusal_report(wall) {
            gcs::status_text(&mut self.outbox, MavSeverity::MAV_SEVERITY_WARNING, &text);
        }
        self.stream_telemetry(now);
        self.flush_outbox();
        self.links.flush();
        let position = self.vehicle.view().position;
        let (armed, yaw) = (self.vehicle.autopilot.armed(), self.vehicle.sim.heading());
        self.logs.trajectory(now, armed, position, yaw);
        self.logs.tick();
    }

    /// Each link's telemetry due now, then the tlog's; the snapshot is taken once, when first
    /// needed.
    fn stream_telemetry(&mut self, now: f64) {
        let wall = self.wall_s();
        let Self { vehicle, params, missions, links, faults, logs, .. } = self;
        let mut snapshot = None;
        let mut build = |id| {
            let s =
                snapshot.get_or_insert_with(|| vehicle.snapshot(params, missions.items().len()));
            telemetry::build(id, s)
        };
        links.stream(now, &mut build, |e| faults.drop_link_frame(e, wall));
        logs.streams(now, vehicle.unix_us(), build);
    }

    /// Frames every queued reply for its links; directed ones are logged as sent, broadcasts
    /// once.
    fn flush_outbox(&mut self) {
        let wall = self.wall_s();
        let Self { vehicle, links, outbox, faults, logs, .. } = self;
        for reply in outbox.drain() {
            match reply.to {
                Destination::Link(id) => {
                    let lose = |e| faults.drop_link_frame(e, wall);
                    if let Some(bytes) = links.send(id, &reply.payload, lose) {
                        logs.frame(vehicle.unix_us(), bytes);
                    }
                }
                Destination::All => {
                    links.broadcast(&reply.payload, |e| faults.drop_link_frame(e, wall));
                    logs.message(vehicle.unix_us(), &reply.payload);
                }
            }
        }
    }

    /// What a link reported: opened, closed, or a frame, which is routed, handled and answered.
    pub fn handle_event(&mut self, event: LinkEvent) {
        match event {
            LinkEvent::Opened { id, tx, name, endpoint } => self.links.open(id, tx, name, endpoint),
            LinkEvent::Closed { id } => {
                self.links.close(id);
                self.missions.link_closed(id);
            }
            LinkEvent::Frame { id, frame, .. } => {
                let wall = self.wall_s();
                if self.links.endpoint(id).is_some_and(|e| self.faults.drop_link_frame(e, wall)) {
                    return; // SIM_LINK_LOSS/CUT: lost on the way in
                }
                if let Err(refusal) = self.links.verify(&frame) {
                    // Counted and reported (rate-limited) from `step`.
                    tracing::debug!(
                        link = id,
                        ?refusal,
                        msg_id = frame.message_id,
                        "sitl: refused"
                    );
                    return;
                }
                if frame.message_id == SETUP_SIGNING_DATA::ID {
                    // It carries the key: never logged, routed or handed on.
                    self.setup_signing(id, &frame);
                    return;
                }
                self.logs.frame(self.vehicle.unix_us(), frame.bytes());
                if !self.links.allow_request(id, frame.message_id, wall) {
                    // Counted; printed when the SITL exits.
                    tracing::debug!(link = id, msg_id = frame.message_id, "sitl: rate-limited");
                    return;
                }
                let from = Origin {
                    link: id,
                    system_id: frame.system_id,
                    component_id: frame.component_id,
                };
                // Decoded once, for the routing and for us (None: read raw, or unknown here).
                let msg = if raw::is_raw(frame.message_id) { None } else { frame.decode() };
                let faults = &mut self.faults;
                self.links
                    .route(from, &frame, msg.as_ref(), wall, |e| faults.drop_link_frame(e, wall));
                let mut cx = Context {
                    view: self.vehicle.view(),
                    geo: self.vehicle.geo,
                    autopilot: &mut self.vehicle.autopilot,
                    params: &mut self.params,
                    missions: &mut self.missions,
                    streams: self.links.streams_mut(id),
                    out: &mut self.outbox,
                    wall_s: wall,
                    ignored_input: &mut self.ignored_input,
                };
                let followup = gcs::handle_frame(&mut cx, from, &frame, msg);
                self.follow(from, followup);
                self.flush_outbox();
                self.links.flush();
            }
        }
    }

    /// SETUP_SIGNING that passed the check (any link while signing is off, as ArduPilot):
    /// its key signs and checks every link from now on; the all-zero key turns signing off.
    /// Its initial timestamp is not needed: ours is the wall clock, which only moves on.
    fn setup_signing(&mut self, link: LinkId, frame: &RawFrame) {
        let Some(MavMessage::SETUP_SIGNING(setup)) = frame.decode() else { return };
        if !addressed_to_us(self.params.system_id(), setup.target_system, setup.target_component) {
            return;
        }
        self.links.set_signing_key(Some(&SigningKey::from_bytes(setup.secret_key)));
        let text = if self.links.signing_on() {
            format!("Signing: key set by link {link}")
        } else {
            format!("Signing: off (zero key from link {link})")
        };
        gcs::status_text(&mut self.outbox, MavSeverity::MAV_SEVERITY_NOTICE, &text);
        self.flush_outbox();
        self.links.flush();
    }

    /// What a handler left to the loop.
    fn follow(&mut self, from: Origin, followup: Followup) {
        match followup {
            Followup::None => {}
            Followup::Send(id) | Followup::Broadcast(id) => {
                let snapshot = self.vehicle.snapshot(&self.params, self.missions.items().len());
                let to = match followup {
                    Followup::Broadcast(_) => Destination::All,
                    _ => Destination::Link(from.link),
                };
                if let Some(msg) = telemetry::build(id, &snapshot) {
                    self.outbox.message(to, msg);
                }
            }
            Followup::StreamRates { groups, hz } => {
                let Some(endpoint) = self.links.endpoint(from.link) else { return };
                for &group in groups {
                    // ArduPilot's MAV_DATA_STREAM_ALL leaves the parameter stream's rate alone.
                    if groups.len() > 1 && group == StreamGroup::Params {
                        continue;
                    }
                    let Some(i) = link_params::stream_rate_index(endpoint, group) else { continue };
                    if let Ok((_, stored)) =
                        self.params.set(link_params::DEFS[i].name, f32::from(hz))
                    {
                        self.links.set_stream_rate(endpoint, group, stored, self.vehicle.time_s());
                    }
                }
            }
            Followup::ParamSet(index) => {
                self.vehicle.apply(&self.params);
                // A new speedup takes effect from now on.
                self.pacer.reanchor(self.vehicle.time_s());
                // The PARAM_VALUE goes out from the system id it was asked of.
                self.flush_outbox();
                self.apply_link_param(index);
                self.faults.param_set(&self.params, index, self.wall_s());
            }
            Followup::Reboot => {
                self.flush_outbox();
                self.links.flush();
                self.reboot();
            }
        }
    }

    /// SYSID_THISMAV and `SRn_*` take effect on the links at once.
    fn apply_link_param(&mut self, index: usize) {
        if index == Id::SYSID_THISMAV as usize {
            self.links.set_system_id(self.params.system_id());
            self.logs.set_sender(self.links.sender());
        }
        if let Some((LinkParam::StreamRate { endpoint, group }, hz)) = self.params.link_param(index)
        {
            self.links.set_stream_rate(endpoint, group, hz, self.vehicle.time_s());
        }
    }

    /// A reboot: the vehicle back on the floor at the spawn, disarmed, time from zero; logs go on
    /// with the next trial.
    fn reboot(&mut self) {
        self.vehicle.reboot(self.missions.commands(), self.missions.fence_zones());
        self.logs.reboot();
        self.depth.reboot();
        self.faults.reboot();
        self.links.reset_streams();
        self.pacer.reanchor(self.vehicle.time_s());
        gcs::status_text(&mut self.outbox, MavSeverity::MAV_SEVERITY_INFO, "Rebooted");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pacer_runs_simulated_time_at_speedup() {
        let mut p = Pacer::new(5.0);
        assert!((p.target_s(1.0) - 5.0).abs() < 0.05);
        std::thread::sleep(Duration::from_millis(20));
        assert!(p.target_s(10.0) >= 5.2, "10× for 20 ms");
        p.reanchor(1.0);
        assert!(p.target_s(10.0) < 1.2);
        assert!(p.wall_s() >= 0.02);
    }
}
