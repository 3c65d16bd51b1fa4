//! The trajectory CSV: flown paths, logged during flight and drawn by [`super::render_map`].
//!
//! One row per sample, any number of trials in one file (rows of different trials may interleave):
//! ```text
//! trial,time_s,x,y,z,yaw,collided
//! 0,0,0,0,1.5,1.5707964,0
//! 0,0.2,0,0.08,1.5,1.5707964,0
//! 0,12.4,3.1,4.7,1.5,0.7,1
//! ```
//! `trial` is a `u32`; `time_s` seconds since the trial started; `x`, `y`, `z` the world (ENU)
//! position in metres; `yaw` radians counter-clockwise from east; `collided` is `1` on the sample
//! where the trial ended in a collision and `0` elsewhere. [`TrajectoryWriter`] writes it and
//! [`read_trajectories`] reads it back.

use std::collections::HashMap;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use super::RenderError;

/// The CSV header [`TrajectoryWriter`] writes and [`read_trajectories`] expects.
pub const TRAJECTORY_HEADER: &str = "trial,time_s,x,y,z,yaw,collided";

/// One sample of a flown trajectory, a row of the trajectory CSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryPoint {
    /// Trial (episode) number.
    pub trial: u32,
    /// Time since the trial started, s.
    pub time_s: f64,
    /// East, m (world frame).
    pub x: f32,
    /// North, m (world frame).
    pub y: f32,
    /// Height above the floor, m.
    pub z: f32,
    /// Heading, rad, counter-clockwise from east.
    pub yaw: f32,
}

/// One trial's path seen from above, as read back for drawing.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Trial number.
    pub trial: u32,
    /// Positions `[x, y]`, m, in file order.
    pub points: Vec<[f32; 2]>,
    /// Whether the trial ended in a collision (at its last point).
    pub collided: bool,
}

/// Writes the trajectory CSV. Rows go through a buffer: call [`TrajectoryWriter::flush`] (or drop
/// the writer) when a trial ends.
pub struct TrajectoryWriter<W: Write = BufWriter<File>> {
    out: W,
}

impl TrajectoryWriter<BufWriter<File>> {
    /// Creates (or truncates) `path` and writes the header.
    pub fn create(path: &Path) -> io::Result<Self> {
        TrajectoryWriter::new(BufWriter::new(File::create(path)?))
    }
}

impl<W: Write> TrajectoryWriter<W> {
    /// Writes the header to `out` and returns a writer for the rows.
    pub fn new(mut out: W) -> io::Result<Self> {
        writeln!(out, "{TRAJECTORY_HEADER}")?;
        Ok(TrajectoryWriter { out })
    }

    /// Writes one sample of a trial in flight.
    pub fn write(&mut self, point: &TrajectoryPoint) -> io::Result<()> {
        self.row(point, false)
    }

    /// Writes the sample at which a trial ended in a collision (drawn as a red ✕).
    pub fn write_collision(&mut self, point: &TrajectoryPoint) -> io::Result<()> {
        self.row(point, true)
    }

    fn row(&mut self, p: &TrajectoryPoint, collided: bool) -> io::Result<()> {
        // `{}` prints the shortest text that reads back to the same float: the CSV round-trips.
        writeln!(
            self.out,
            "{},{},{},{},{},{},{}",
            p.trial, p.time_s, p.x, p.y, p.z, p.yaw, collided as u8
        )
    }

    /// Pushes buffered rows to the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Reads a trajectory CSV: one [`Trajectory`] per trial, in order of first appearance.
pub fn read_trajectories(path: &Path) -> Result<Vec<Trajectory>, RenderError> {
    let bytes = std::fs::read(path)
        .map_err(|source| RenderError::Read { file: path.to_path_buf(), source })?;
    let text = String::from_utf8_lossy(&bytes);
    parse_trajectories(&text, path)
}

/// Parses trajectory CSV text; `file` names it in errors.
pub fn parse_trajectories(text: &str, file: &Path) -> Result<Vec<Trajectory>, RenderError> {
    let err =
        |line: usize, message: String| RenderError::Csv { file: file.to_path_buf(), line, message };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    match lines.find(|(_, l)| !l.is_empty()) {
        Some((_, header)) if header == TRAJECTORY_HEADER => {}
        Some((n, header)) => {
            return Err(err(n, format!("header is {header:?}, expected {TRAJECTORY_HEADER:?}")));
        }
        None => {
            return Err(err(1, format!("empty file, expected the header {TRAJECTORY_HEADER:?}")));
        }
    }
    let mut trajectories: Vec<Trajectory> = Vec::new();
    let mut index_of: HashMap<u32, usize> = HashMap::new();
    for (n, line) in lines.filter(|(_, l)| !l.is_empty()) {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 7 {
            return Err(err(
                n,
                format!("{} fields, expected 7 ({TRAJECTORY_HEADER})", fields.len()),
            ));
        }
        let trial: u32 = fields[0]
            .parse()
            .map_err(|_| err(n, format!("trial {:?} is not a whole number", fields[0])))?;
        let number = |column: usize| -> Result<f64, RenderError> {
            let name = TRAJECTORY_HEADER.split(',').nth(column).unwrap_or("?");
            match fields[column].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(err(n, format!("{name} {:?} is not a finite number", fields[column]))),
            }
        };
        let _time_s = number(1)?;
        let (x, y) = (number(2)? as f32, number(3)? as f32);
        number(4)?;
        number(5)?;
        let collided = match fields[6] {
            "0" => false,
            "1" => true,
            other => return Err(err(n, format!("collided {other:?} must be 0 or 1"))),
        };
        let index = *index_of.entry(trial).or_insert_with(|| {
            trajectories.push(Trajectory { trial, points: Vec::new(), collided: false });
            trajectories.len() - 1
        });
        let trajectory = &mut trajectories[index];
        trajectory.points.push([x, y]);
        trajectory.collided |= collided;
    }
    Ok(trajectories)
}
