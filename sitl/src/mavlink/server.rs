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

use mavlink::dialects::ardupilotmega::MavSeverity;

use super::depth_out::DepthOut;
use super::faults::Faults;
use super::gcs::{self, Context, Followup};
use super::link_params::LinkParam;
use super::link_table::LinkTable;
use super::links::{self, LinkEvent, LinkHub};
use super::logs::Logs;
use super::mission::Missions;
use super::options::RunConfig;
use super::outbox::{Destination, Origin, Outbox};
use super::params::{Id, Limits, Params, Startup};
use super::raw;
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
    Server::bind(&config)?.run(shutdown);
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
        let local_addrs = endpoints.iter().map(links::Endpoint::local_addr).collect();
        for (i, endpoint) in endpoints.into_iter().enumerate() {
            runtime.spawn(endpoint.run(hub.for_endpoint(i)));
        }

        let sim_config = SimConfig::default();
        let vehicle = Vehicle::new(Arc::new(world), sim_config.clone(), config);
        let params = Params::new(&Startup {
            limits: Limits::of(vehicle.sim.vehicle().gains()),
            noise: sim_config.noise,
            camera_rate_hz: sim_config.camera.rate_hz,
            speedup: config.speedup,
        });
        let camera = &sim_config.camera;
        let depth = DepthOut::new(depth_to, camera.width, camera.height)?;
        let logs = Logs::create(config.log_dir.as_deref(), vehicle.boot_unix_us(), config.seed)?;
        println!("sitl: depth frames to udp {depth_to}");
        let state = VehicleLoop {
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
        };
        Ok(Self { runtime, events, _hub: hub, local_addrs, state })
    }

    /// Each `--mavlink` endpoint's bound address, in order (`None` for tcpout and serial).
    pub fn local_addrs(&self) -> &[Option<SocketAddr>] {
        &self.local_addrs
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

/// The vehicle loop's state, one concern a field.
struct VehicleLoop {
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
}

impl VehicleLoop {
    fn speedup(&self) -> f64 {
        self.params.get(Id::SIM_SPEEDUP) as f64
    }

    fn run(&mut self, events: &std_mpsc::Receiver<LinkEvent>, stop: &AtomicBool) {
        while !stop.load(Ordering::Relaxed) {
            let target = self.pacer.target_s(self.speedup());
            let now = self.vehicle.time_s();
            if now + STEP_S <= target + 1e-9 {
                while let Ok(e) = events.try_recv() {
                    self.on_event(e);
                }
                self.step();
                // More than a quarter second of wall time behind: this machine cannot keep up.
                if target - self.vehicle.time_s() > 0.25 * self.speedup() {
                    self.pacer.reanchor(self.vehicle.time_s());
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

    fn step(&mut self) {
        let settings = self.params.settings();
        if let Some(c) = self.vehicle.step(&settings, self.missions.commands()) {
            self.logs.collision(c.time_s, c.position, self.vehicle.sim.heading());
        }
        let now = self.vehicle.time_s();
        self.depth.step(now, &mut self.vehicle.sim, &self.params, &mut self.faults);
        gcs::report(&mut self.vehicle.autopilot, self.missions.items().len(), &mut self.outbox);
        let wall = self.pacer.wall_s();
        if self.faults.cut_ended(wall)
            && let Ok((index, _)) = self.params.set("SIM_LINK_CUT", 0.0)
            && let Some(value) = gcs::param::value(&self.params, index)
        {
            self.outbox.message(Destination::All, value);
        }
        self.missions.tick(&mut self.outbox, wall);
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
        let Self { vehicle, params, missions, links, faults, logs, pacer, .. } = self;
        let mut snapshot = None;
        let mut build = |id| {
            let s =
                snapshot.get_or_insert_with(|| vehicle.snapshot(params, missions.items().len()));
            telemetry::build(id, s)
        };
        links.stream(now, &mut build, |e| faults.drop_link_frame(e, pacer.wall_s()));
        logs.streams(now, vehicle.unix_us(), build);
    }

    /// Frames every queued reply for its links; directed ones are logged as sent, broadcasts
    /// once.
    fn flush_outbox(&mut self) {
        let Self { vehicle, links, outbox, faults, logs, pacer, .. } = self;
        for reply in outbox.drain() {
            match reply.to {
                Destination::Link(id) => {
                    let wall = pacer.wall_s();
                    let lose = |e| faults.drop_link_frame(e, wall);
                    if let Some(bytes) = links.send(id, &reply.payload, lose) {
                        logs.frame(vehicle.unix_us(), bytes);
                    }
                }
                Destination::All => {
                    links.broadcast(&reply.payload, |e| faults.drop_link_frame(e, pacer.wall_s()));
                    logs.message(vehicle.unix_us(), &reply.payload);
                }
            }
        }
    }

    fn on_event(&mut self, event: LinkEvent) {
        match event {
            LinkEvent::Opened { id, tx, name, endpoint } => self.links.open(id, tx, name, endpoint),
            LinkEvent::Closed { id } => {
                self.links.close(id);
                self.missions.link_closed(id);
            }
            LinkEvent::Frame { id, frame } => {
                let wall = self.pacer.wall_s();
                if self.links.endpoint(id).is_some_and(|e| self.faults.drop_link_frame(e, wall)) {
                    return; // SIM_LINK_LOSS/CUT: lost on the way in
                }
                self.logs.frame(self.vehicle.unix_us(), frame.bytes());
                let from = Origin {
                    link: id,
                    system_id: frame.system_id,
                    component_id: frame.component_id,
                };
                // Decoded once, for the routing and for us (None: read raw, or unknown here).
                let msg = if raw::is_raw(frame.message_id) { None } else { frame.decode() };
                let wall = self.pacer.wall_s();
                let faults = &mut self.faults;
                self.links.route(from, &frame, msg.as_ref(), |e| faults.drop_link_frame(e, wall));
                let mut cx = Context {
                    view: self.vehicle.view(),
                    geo: self.vehicle.geo,
                    autopilot: &mut self.vehicle.autopilot,
                    params: &mut self.params,
                    missions: &mut self.missions,
                    streams: self.links.streams_mut(id),
                    out: &mut self.outbox,
                    wall_s: self.pacer.wall_s(),
                    ignored_input: &mut self.ignored_input,
                };
                let followup = gcs::handle_frame(&mut cx, from, &frame, msg);
                self.follow(from, followup);
                self.flush_outbox();
                self.links.flush();
            }
        }
    }

    /// What a handler left to the loop.
    fn follow(&mut self, from: Origin, followup: Followup) {
        match followup {
            Followup::None => {}
            Followup::Send(id) => {
                let snapshot = self.vehicle.snapshot(&self.params, self.missions.items().len());
                if let Some(msg) = telemetry::build(id, &snapshot) {
                    self.outbox.message(Destination::Link(from.link), msg);
                }
            }
            Followup::ParamSet(index) => {
                self.vehicle.apply(&self.params);
                // A new speedup takes effect from now on.
                self.pacer.reanchor(self.vehicle.time_s());
                // The PARAM_VALUE goes out from the system id it was asked of.
                self.flush_outbox();
                self.apply_link_param(index);
                self.faults.param_set(&self.params, index, self.pacer.wall_s());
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
        self.vehicle.reboot(self.missions.commands());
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
