//! The run's logs: the telemetry log (`.tlog`: every frame received, every directed reply,
//! broadcasts once, the default telemetry streams once) and the trajectory CSV (10 Hz while
//! armed, and every collision), both flushed once a wall-clock second and at the end.

use std::io;
use std::path::Path;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::MavMessage;

use super::framing::Sender;
use super::outbox::{Payload, vehicle};
use super::streams::Streams;
use super::tlog::Tlog;
use crate::render::{TrajectoryPoint, TrajectoryWriter};

/// Trajectory CSV rows per simulated second while armed.
pub const TRAJECTORY_HZ: f64 = 10.0;

/// The logs of one run (none with `--no-logs`).
pub struct Logs {
    tlog: Option<Tlog>,
    /// Sequence numbers of the frames only the tlog sees (broadcasts, default streams).
    tlog_sequence: u8,
    /// The streams the tlog records: the defaults, whatever the links asked for.
    tlog_streams: Streams,
    scratch: Vec<u8>,
    /// Who the tlog's own frames are from (SYSID_THISMAV).
    sender: Sender,
    trajectory: Option<TrajectoryWriter>,
    /// The CSV's trial number: 0, one more at each reboot.
    trial: u32,
    next_trajectory_s: f64,
    next_flush: Instant,
}

impl Logs {
    /// `DIR/sitl-<boot unix seconds>-seed<S>.tlog` and `.csv` (printed), or none without a
    /// directory.
    pub fn create(dir: Option<&Path>, boot_unix_us: u64, seed: u64) -> io::Result<Self> {
        let (tlog, trajectory) = match dir {
            None => (None, None),
            Some(dir) => {
                std::fs::create_dir_all(dir)?;
                let stem = format!("sitl-{}-seed{seed}", boot_unix_us / 1_000_000);
                let tlog_path = dir.join(format!("{stem}.tlog"));
                let csv_path = dir.join(format!("{stem}.csv"));
                println!("sitl: logging to {} and {}", tlog_path.display(), csv_path.display());
                (Some(Tlog::create(&tlog_path)?), Some(TrajectoryWriter::create(&csv_path)?))
            }
        };
        Ok(Self {
            tlog,
            tlog_sequence: 0,
            tlog_streams: Streams::default(),
            scratch: Vec::with_capacity(512),
            sender: vehicle(1),
            trajectory,
            trial: 0,
            next_trajectory_s: 0.0,
            next_flush: Instant::now(),
        })
    }

    /// A frame as it went over a link (received, or a directed reply), stamped `unix_us`.
    pub fn frame(&mut self, unix_us: u64, bytes: &[u8]) {
        if let Some(t) = &mut self.tlog {
            let _ = t.write(unix_us, bytes);
        }
    }

    /// The tlog's own frames are from `sender` from now on (SYSID_THISMAV).
    pub fn set_sender(&mut self, sender: Sender) {
        self.sender = sender;
    }

    /// A broadcast, logged once (with the tlog's own sequence numbers).
    pub fn message(&mut self, unix_us: u64, payload: &Payload) {
        let Self { tlog, tlog_sequence, scratch, sender, .. } = self;
        write_once(tlog, tlog_sequence, scratch, *sender, unix_us, payload);
    }

    /// The default streams due at `now_s` (simulated), built by `build`, logged once.
    pub fn streams(
        &mut self,
        now_s: f64,
        unix_us: u64,
        mut build: impl FnMut(u32) -> Option<MavMessage>,
    ) {
        let Self { tlog, tlog_sequence, tlog_streams, scratch, sender, .. } = self;
        tlog_streams.due(now_s, |id| {
            if let Some(msg) = build(id) {
                let payload = Payload::Message(msg);
                write_once(tlog, tlog_sequence, scratch, *sender, unix_us, &payload);
            }
        });
    }

    /// A trajectory row at `now_s` if the vehicle is armed and one is due.
    pub fn trajectory(&mut self, now_s: f64, armed: bool, position: [f32; 3], yaw: f32) {
        if !armed || now_s + 1e-9 < self.next_trajectory_s {
            return;
        }
        self.next_trajectory_s = now_s + 1.0 / TRAJECTORY_HZ;
        let p = self.point(now_s, position, yaw);
        if let Some(t) = &mut self.trajectory {
            let _ = t.write(&p);
        }
    }

    /// A collision row, flushed at once.
    pub fn collision(&mut self, time_s: f64, position: [f32; 3], yaw: f32) {
        let p = self.point(time_s, position, yaw);
        if let Some(t) = &mut self.trajectory {
            let _ = t.write_collision(&p);
            let _ = t.flush();
        }
    }

    fn point(&self, time_s: f64, position: [f32; 3], yaw: f32) -> TrajectoryPoint {
        let [x, y, z] = position;
        TrajectoryPoint { trial: self.trial, time_s, x, y, z, yaw }
    }

    /// Flushes once a wall-clock second.
    pub fn tick(&mut self) {
        if Instant::now() >= self.next_flush {
            self.next_flush = Instant::now() + Duration::from_secs(1);
            self.flush();
        }
    }

    /// A reboot: the next trial, its rows from time 0, the tlog's streams back to the defaults.
    pub fn reboot(&mut self) {
        self.trial += 1;
        self.next_trajectory_s = 0.0;
        self.tlog_streams = Streams::default();
    }

    /// Pushes everything to the files.
    pub fn flush(&mut self) {
        if let Some(t) = &mut self.tlog {
            let _ = t.flush();
        }
        if let Some(t) = &mut self.trajectory {
            let _ = t.flush();
        }
    }
}

fn write_once(
    tlog: &mut Option<Tlog>,
    sequence: &mut u8,
    scratch: &mut Vec<u8>,
    sender: Sender,
    unix_us: u64,
    payload: &Payload,
) {
    let Some(t) = tlog else { return };
    scratch.clear();
    payload.encode(scratch, sender, *sequence);
    *sequence = sequence.wrapping_add(1);
    let _ = t.write(unix_us, scratch);
}
