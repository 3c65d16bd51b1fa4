//! The companion's control loop: depth frames in, decisions out, the safety supervisor in between.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use depthnav_contract::{ACTIONS, CAMERA, FrameClock, FrameStack, ObservationSpec, action::argmax};
use depthnav_policy::{ModelError, QNetwork};
use mavlink::MessageData;
use mavlink::dialects::common::{EXTENDED_SYS_STATE_DATA, LOCAL_POSITION_NED_DATA};

use crate::autopilot::Autopilot;
use crate::clock::{VehicleClock, host_monotonic_us};
use crate::config::{DepthInput, Settings};
use crate::decision_log::{Decision, DecisionLog, expand_start};
use crate::depth_check::{DepthChecks, FrameCheck, Scene};
use crate::link::{self, LinkEvent, LinkStats, LinkWriter};
use crate::messages::{self, BodyVelocity};
use crate::obstacle;
use crate::safety::{Change, Command, Event, Hold, State, Supervisor};
use crate::source::{DepthSource, Recorder, ReplaySource, SourceEvent, SourceStats, UdpSource};

/// Longest the loop blocks on the depth source, so heartbeats and stops stay on time.
const POLL: Duration = Duration::from_millis(20);
const HEARTBEAT_PERIOD: Duration = Duration::from_secs(1);
/// TIMESYNC requests: quickly until the autopilot's clock is known, then to follow it.
const TIMESYNC_PERIOD_UNSYNCED: Duration = Duration::from_millis(200);
const TIMESYNC_PERIOD: Duration = Duration::from_millis(500);
/// How often to (re)ask for the telemetry the companion uses while it is not arriving.
const STREAM_REQUEST_PERIOD: Duration = Duration::from_secs(1);
/// Vertical speed limit and gain of the optional altitude hold.
const ALTITUDE_MAX_MPS: f32 = 0.3;
const ALTITUDE_GAIN_PER_S: f32 = 0.8;

/// Why the companion cannot start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The model is missing, unreadable or has the wrong interface.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The depth source, the link or a log file cannot be opened.
    #[error("{what}: {source}")]
    Io {
        /// What was being opened.
        what: String,
        /// Cause.
        source: std::io::Error,
    },
}

fn io_err(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> StartError {
    let what = what.into();
    move |source| StartError::Io { what, source }
}

/// Counts at the end of a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct Summary {
    /// Decisions taken (setpoints from the policy).
    pub steps: u64,
    /// Stop setpoints sent.
    pub stops: u64,
    /// Depth frames delivered and dropped.
    pub frames: SourceStats,
    /// What became of the messages sent to the autopilot, and of its connections.
    pub link: LinkStats,
}

/// Loads everything, then flies until `shutdown` is set. Start-up failures return at once, before
/// anything is sent.
pub fn run(settings: &Settings, shutdown: &AtomicBool) -> Result<Summary, StartError> {
    let spec = ObservationSpec::DEFAULT;
    let mut network = QNetwork::load(&settings.model, &spec)?;
    let (input, output) = network.io_names();
    tracing::info!(
        "companion: model {} loaded ({input} -> {output}, {} nodes after optimisation)",
        settings.model.display(),
        network.node_count()
    );
    // `{start}` in the output paths: this run's UTC start time.
    let started = std::time::SystemTime::now();
    let mut source: Box<dyn DepthSource> = match &settings.depth {
        DepthInput::Udp(addr) => {
            let mut udp =
                UdpSource::bind(*addr).map_err(io_err(format!("depth source udp {addr}")))?;
            if let Some(template) = &settings.record_depth {
                let path = expand_start(template, started);
                let recorder = Recorder::create(&path)
                    .map_err(io_err(format!("recording {}", path.display())))?
                    .with_max_bytes(settings.record_max_bytes);
                match settings.record_max_bytes {
                    Some(max) => tracing::info!(
                        "companion: recording depth frames to {} (up to {} MB)",
                        recorder.path().display(),
                        max / 1_000_000
                    ),
                    None => tracing::info!(
                        "companion: recording depth frames to {} (no size cap)",
                        recorder.path().display()
                    ),
                }
                udp = udp.record_to(recorder);
            }
            tracing::info!(
                "companion: depth frames on udp {}",
                udp.local_addr().map_err(io_err("depth source"))?
            );
            Box::new(udp)
        }
        DepthInput::Replay { path, speed } => {
            tracing::info!("companion: replaying {} at {speed}x", path.display());
            Box::new(
                ReplaySource::open(path, *speed)
                    .map_err(io_err(format!("replay {}", path.display())))?,
            )
        }
    };
    let mut log = match &settings.decision_log {
        Some(template) => {
            let path = expand_start(template, started);
            let log = DecisionLog::create(&path)
                .map_err(io_err(format!("decision log {}", path.display())))?;
            tracing::info!("companion: decision log {}", log.path().display());
            Some(log)
        }
        None => None,
    };
    let (mut writer, events) = link::open(
        &settings.mavlink,
        settings.system_id,
        settings.component_id,
        settings.signing_key.as_ref(),
    )
    .map_err(io_err(format!("mavlink {}", settings.mavlink)))?;
    tracing::info!(
        "companion: autopilot link {} as {}/{}{}",
        settings.mavlink,
        settings.system_id,
        settings.component_id,
        if settings.signing_key.is_some() { ", signed" } else { "" }
    );

    let start = Instant::now();
    let seconds = |t: Instant| t.duration_since(start).as_secs_f64();
    let frame_timeout_s = settings.frame_timeout.as_secs_f64();
    let mut supervisor = Supervisor::new(frame_timeout_s, settings.resume_good_frames);
    let mut check_config = settings.checks;
    if !source.is_live() && check_config.max_frame_age_s > 0.0 {
        // A recording's timestamps are from its flight: age means nothing on replay.
        tracing::info!("companion: replay: frame age not checked");
        check_config.max_frame_age_s = 0.0;
    }
    let mut checks = DepthChecks::new(check_config);
    let mut vehicle_clock = VehicleClock::new();
    let mut next_timesync = start;
    let mut pacer = crate::pacing::Pacer::new(settings.policy_period_s);
    let mut stack = FrameStack::new(spec);
    let mut observation = vec![0.0f32; spec.observation_len()];
    let mut autopilot = Autopilot::default();
    let mut summary = Summary::default();
    let stop_period = Duration::from_secs_f64(settings.policy_period_s);
    let mut next_heartbeat = start;
    let mut next_stream_request = start;
    let mut next_stop = start;
    let mut next_status = start + settings.status_interval.unwrap_or(Duration::MAX / 4);
    let mut replay_ended = false;
    let mut next_obstacle_distance = start;
    let mut field_of_view_told = false;

    // Announces a state change and, on any change, restarts the stack: after a hold the policy sees
    // fresh frames only, as at an episode start.
    let on_change = |change: Option<Change>,
                     writer: &mut LinkWriter,
                     stack: &mut FrameStack,
                     pacer: &mut crate::pacing::Pacer,
                     next_stop: &mut Instant| {
        let Some(change) = change else { return };
        let (severity, text) = change.announcement(frame_timeout_s);
        // One line, `companion: FROM -> TO: TEXT`, no fields after it: scripts/soak.py parses it.
        // The level follows the STATUSTEXT's severity (MAV_SEVERITY_WARNING and worse: warn).
        if severity <= crate::safety::SEVERITY_WARNING {
            tracing::warn!("companion: {:?} -> {:?}: {text}", change.from, change.to);
        } else {
            tracing::info!("companion: {:?} -> {:?}: {text}", change.from, change.to);
        }
        writer.send(&messages::statustext(severity, &text));
        stack.clear();
        pacer.reset();
        *next_stop = Instant::now();
    };

    while !shutdown.load(Ordering::Relaxed) {
        let now = Instant::now();
        while let Ok(event) = events.try_recv() {
            match event {
                LinkEvent::Message(header, msg) => {
                    if let mavlink::dialects::common::MavMessage::TIMESYNC(t) = &*msg
                        && t.tc1 != 0
                        && autopilot.is_target(&header)
                    {
                        // Our request's send time comes back in ts1 (ns since `start`).
                        let sent_s = t.ts1 as f64 * 1e-9;
                        vehicle_clock.on_round_trip(
                            sent_s,
                            seconds(Instant::now()),
                            t.tc1 as f64 * 1e-9,
                        );
                    }
                    autopilot.on_message(&header, &msg, Instant::now())
                }
                LinkEvent::Up(name) => tracing::info!("companion: link up ({name})"),
                LinkEvent::Down(why) => tracing::warn!("companion: link down ({why}), retrying"),
            }
        }
        if let Some(target) = autopilot.target
            && now >= next_stream_request
        {
            // The landed state tells a finished takeoff from a climb; altitude feeds the hold.
            let stale = |at: Option<Instant>| {
                at.is_none_or(|t| now.duration_since(t) > STREAM_REQUEST_PERIOD)
            };
            if stale(autopilot.landed_state.map(|(t, _)| t)) {
                writer.send(&messages::message_interval(target, EXTENDED_SYS_STATE_DATA::ID, 0.5));
            }
            if settings.hold_altitude_m.is_some() && stale(autopilot.altitude_at) {
                writer.send(&messages::message_interval(target, LOCAL_POSITION_NED_DATA::ID, 0.2));
            }
            next_stream_request = now + STREAM_REQUEST_PERIOD;
        }
        if check_config.max_frame_age_s > 0.0
            && now >= next_timesync
            && let Some(target) = autopilot.target
        {
            let local_ns = now.duration_since(start).as_nanos() as i64;
            writer.send(&messages::timesync_request(local_ns.max(1), target));
            let synced = vehicle_clock.rate().is_some();
            next_timesync = now + if synced { TIMESYNC_PERIOD } else { TIMESYNC_PERIOD_UNSYNCED };
        }
        if now >= next_heartbeat {
            writer.send(&messages::heartbeat(supervisor.command() != Command::Silent));
            next_heartbeat = (next_heartbeat + HEARTBEAT_PERIOD).max(now);
        }
        let vehicle = autopilot.vehicle(now, settings.heartbeat_timeout);
        let out = supervisor.handle(Event::Vehicle(vehicle), seconds(now));
        on_change(out.change, &mut writer, &mut stack, &mut pacer, &mut next_stop);
        let out = supervisor.handle(Event::Tick, seconds(now));
        on_change(out.change, &mut writer, &mut stack, &mut pacer, &mut next_stop);

        if supervisor.command() == Command::Stop
            && now >= next_stop
            && let Some(target) = autopilot.target
        {
            writer.send(&messages::setpoint(&BodyVelocity::STOP, target, millis(start)));
            summary.stops += 1;
            next_stop = now + stop_period;
        }
        if now >= next_status {
            let s = source.stats();
            let l = writer.stats();
            tracing::info!(
                "companion: {:?}; autopilot {}; steps {}, stops {}; frames {} ok {} bad; link sent {}, not sent {}, broken {}",
                supervisor.state(),
                autopilot.describe(),
                summary.steps,
                summary.stops,
                s.frames,
                s.invalid,
                l.sent,
                l.not_sent(),
                l.broken_connections
            );
            next_status = now + settings.status_interval.unwrap_or(Duration::MAX / 4);
        }

        if !source.is_live() && supervisor.command() == Command::Silent {
            std::thread::sleep(POLL);
            continue;
        }
        let event = match source.next_frame(POLL) {
            Ok(e) => e,
            Err(e) => {
                // A source that fails is a stream that stopped: the frame timeout handles it.
                tracing::warn!(error = %e, "companion: depth source error");
                std::thread::sleep(POLL);
                continue;
            }
        };
        match event {
            SourceEvent::Frame(received) => {
                let ts = received.frame.timestamp_us;
                let age_s = frame_age_s(&received.frame, &vehicle_clock, seconds(received.at));
                let scene = match supervisor.state() {
                    State::Flying => Scene::Moving,
                    State::Holding(Hold::Frozen) => Scene::HeldFrozen,
                    _ => Scene::Still,
                };
                let check = checks.check(&received.frame.image, age_s, scene);
                // The camera's field of view: its intrinsics', else the configured one.
                let hfov_deg = received
                    .frame
                    .intrinsics
                    .map_or(settings.camera_hfov_deg, |k| k.hfov_deg(received.frame.image.width));
                if received.frame.intrinsics.is_some() && !field_of_view_told {
                    // The policy sees what a 90° camera sees: a wider or narrower one changes its view.
                    if (hfov_deg - CAMERA.hfov_deg).abs() > 3.0 {
                        tracing::warn!(
                            "companion: the camera is {hfov_deg:.1}° wide (its intrinsics); the model was trained behind {:.0}°",
                            CAMERA.hfov_deg
                        );
                    }
                    field_of_view_told = true;
                }
                // The autopilot's avoidance gets every fit frame, and a blinded one (whose
                // covered sectors read as near): never a stale or frozen picture.
                if let (Some(period), Some(_)) =
                    (settings.obstacle_distance_period, autopilot.target)
                    && matches!(check, FrameCheck::Good | FrameCheck::Blinded { .. })
                    && received.at >= next_obstacle_distance
                {
                    let time_usec = match received.frame.clock {
                        FrameClock::Autopilot => ts,
                        FrameClock::HostMonotonic => 0,
                    };
                    writer.send(&obstacle::obstacle_distance(
                        &received.frame.image,
                        hfov_deg,
                        time_usec,
                    ));
                    next_obstacle_distance = (next_obstacle_distance + period).max(received.at);
                }
                let out = supervisor
                    .handle(Event::Frame { timestamp_us: ts, check }, seconds(received.at));
                on_change(out.change, &mut writer, &mut stack, &mut pacer, &mut next_stop);
                let Some(target) = autopilot.target else { continue };
                if !out.use_frame || !pacer.is_decision(ts) {
                    continue;
                }
                if let Err(e) = stack.push_image(&received.frame.image) {
                    tracing::warn!(
                        frame = received.frame.counter,
                        error = %e,
                        "companion: frame unusable"
                    );
                    let out = supervisor.handle(Event::BadFrame("size"), seconds(Instant::now()));
                    on_change(out.change, &mut writer, &mut stack, &mut pacer, &mut next_stop);
                    continue;
                }
                stack.write_observation(&mut observation);
                let infer_start = Instant::now();
                let result = network.q_values(&observation);
                let inference_us = infer_start.elapsed().as_micros() as u64;
                let choice = match result {
                    Ok(q) if q.iter().all(|v| v.is_finite()) => argmax(&q).map(|a| (a, q)),
                    Ok(_) => None,
                    Err(e) => {
                        tracing::warn!(
                            frame = received.frame.counter,
                            error = %e,
                            "companion: inference failed"
                        );
                        None
                    }
                };
                let Some((action, q)) = choice else {
                    let out = supervisor.handle(Event::InferenceFailed, seconds(Instant::now()));
                    on_change(out.change, &mut writer, &mut stack, &mut pacer, &mut next_stop);
                    continue;
                };
                let down = vertical_speed(settings.hold_altitude_m, autopilot.altitude_m);
                let velocity =
                    BodyVelocity::from_action(&ACTIONS[action], down, settings.accel_feedforward);
                writer.send(&messages::setpoint(&velocity, target, millis(start)));
                let frame_to_setpoint_us = received.at.elapsed().as_micros() as u64;
                let capture_to_setpoint_us =
                    frame_age_s(&received.frame, &vehicle_clock, seconds(Instant::now()))
                        .map(|age| (age.max(0.0) * 1e6) as u64);
                summary.steps += 1;
                if let Some(l) = &mut log {
                    let decision = Decision {
                        wall_s: seconds(Instant::now()),
                        frame_timestamp_us: ts,
                        frame_counter: received.frame.counter,
                        action,
                        q,
                        inference_us,
                        frame_to_setpoint_us,
                        capture_to_setpoint_us,
                    };
                    if let Err(e) = l.write(&decision) {
                        tracing::error!(
                            error = %e,
                            "companion: decision log not written (logging stopped)"
                        );
                        log = None;
                    }
                }
                if settings.max_steps.is_some_and(|n| summary.steps >= n) {
                    let out = supervisor.handle(Event::StepsDone, seconds(Instant::now()));
                    on_change(out.change, &mut writer, &mut stack, &mut pacer, &mut next_stop);
                }
            }
            SourceEvent::Invalid(e) => {
                tracing::warn!(reason = e.kind(), error = %e, "companion: dropped depth frame");
                let out = supervisor.handle(Event::BadFrame(e.kind()), seconds(Instant::now()));
                on_change(out.change, &mut writer, &mut stack, &mut pacer, &mut next_stop);
            }
            SourceEvent::Timeout => {}
            SourceEvent::End => {
                if !replay_ended {
                    tracing::info!("companion: replay finished");
                    replay_ended = true;
                }
            }
        }
    }
    if supervisor.state() != State::Idle(crate::safety::Idle::NoHeartbeat)
        && let Some(target) = autopilot.target
        && supervisor.command() != Command::Silent
    {
        // Leave the vehicle hovering rather than on its last velocity until GUID_TIMEOUT.
        writer.send(&messages::setpoint(&BodyVelocity::STOP, target, millis(start)));
        writer.send(&messages::statustext(4, "Companion: shutting down, stop"));
    }
    // The writer thread sends the last stop before the process exits.
    if !writer.flush(Duration::from_secs(1)) {
        tracing::warn!("companion: link: the last messages were not written within 1 s");
    }
    summary.frames = source.stats();
    summary.link = writer.stats();
    tracing::info!("companion: link: {}", summary.link);
    Ok(summary)
}

/// How long ago `frame` was captured, seconds on its own clock, seen at local time `at_s`; `None`
/// while the autopilot's clock is unknown.
fn frame_age_s(
    frame: &depthnav_contract::DepthFrame,
    vehicle_clock: &VehicleClock,
    at_s: f64,
) -> Option<f64> {
    let captured_s = frame.timestamp_us as f64 * 1e-6;
    match frame.clock {
        FrameClock::Autopilot => vehicle_clock.remote_now(at_s).map(|now| now - captured_s),
        FrameClock::HostMonotonic => Some(host_monotonic_us() as f64 * 1e-6 - captured_s),
    }
}

/// Milliseconds since `start`, for time_boot_ms.
fn millis(start: Instant) -> u32 {
    start.elapsed().as_millis() as u32
}

/// Down speed (m/s) toward `target_m` from `altitude_m`, or 0 (the autopilot holds) without both.
fn vertical_speed(target_m: Option<f32>, altitude_m: Option<f32>) -> f32 {
    match (target_m, altitude_m) {
        (Some(target), Some(alt)) => {
            (ALTITUDE_GAIN_PER_S * (alt - target)).clamp(-ALTITUDE_MAX_MPS, ALTITUDE_MAX_MPS)
        }
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn altitude_hold_climbs_when_low_and_is_bounded() {
        assert_eq!(vertical_speed(None, Some(1.0)), 0.0);
        assert_eq!(vertical_speed(Some(1.5), None), 0.0);
        assert!(vertical_speed(Some(1.5), Some(1.4)) < 0.0, "below target: negative down speed");
        assert_eq!(vertical_speed(Some(1.5), Some(0.0)), -ALTITUDE_MAX_MPS);
        assert_eq!(vertical_speed(Some(1.5), Some(9.0)), ALTITUDE_MAX_MPS);
    }
}
