//! The decision log: one CSV row per policy decision, for plotting or replaying a flight.
//!
//! Columns: `wall_s` (seconds since the companion started), `frame_timestamp_us` and `frame_counter`
//! (the decision frame's), `action` (index into the contract's ACTIONS), `forward_mps`, `yaw_rate_rps`
//! (FLU, counter-clockwise positive, as in the contract), `q0`…`q9`, `inference_us` (tract's run) and
//! `frame_to_setpoint_us` (frame received → setpoint written to the link).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use depthnav_contract::{ACTIONS, NUM_ACTIONS};

/// One decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Seconds since start, wall clock.
    pub wall_s: f64,
    /// Decision frame's timestamp, µs (camera clock).
    pub frame_timestamp_us: u64,
    /// Decision frame's counter.
    pub frame_counter: u32,
    /// Index of the chosen action in the contract's table.
    pub action: usize,
    /// The network's Q-values.
    pub q: [f32; NUM_ACTIONS],
    /// Inference time, µs.
    pub inference_us: u64,
    /// Frame arrival to setpoint sent, µs.
    pub frame_to_setpoint_us: u64,
}

/// A CSV decision log.
pub struct DecisionLog {
    out: BufWriter<File>,
}

impl DecisionLog {
    /// Creates `path` and writes the header row.
    pub fn create(path: &Path) -> io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        write!(out, "wall_s,frame_timestamp_us,frame_counter,action,forward_mps,yaw_rate_rps")?;
        for i in 0..NUM_ACTIONS {
            write!(out, ",q{i}")?;
        }
        writeln!(out, ",inference_us,frame_to_setpoint_us")?;
        out.flush()?;
        Ok(Self { out })
    }

    /// Appends one row and flushes it, so a live reader (the pilot script) sees each step.
    pub fn write(&mut self, d: &Decision) -> io::Result<()> {
        let a = ACTIONS[d.action];
        write!(
            self.out,
            "{:.3},{},{},{},{},{}",
            d.wall_s,
            d.frame_timestamp_us,
            d.frame_counter,
            d.action,
            a.forward_mps,
            a.yaw_rate_rps
        )?;
        for q in d.q {
            write!(self.out, ",{q}")?;
        }
        writeln!(self.out, ",{},{}", d.inference_us, d.frame_to_setpoint_us)?;
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_have_the_header_width() {
        let path = std::env::temp_dir().join(format!("decisions-{}.csv", std::process::id()));
        let mut log = DecisionLog::create(&path).unwrap();
        let d = Decision {
            wall_s: 1.5,
            frame_timestamp_us: 200_000,
            frame_counter: 3,
            action: 4,
            q: [0.5; NUM_ACTIONS],
            inference_us: 120,
            frame_to_setpoint_us: 300,
        };
        log.write(&d).unwrap();
        drop(log);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        let header = lines[0].split(',').count();
        assert_eq!(header, 6 + NUM_ACTIONS + 2);
        assert_eq!(lines[1].split(',').count(), header);
        assert!(lines[1].starts_with("1.500,200000,3,4,0.8,-0.5,"), "{}", lines[1]);
        std::fs::remove_file(path).unwrap();
    }
}
