//! The decision log: one CSV row per policy decision, for plotting or replaying a flight.
//!
//! Columns: `wall_s` (seconds since the companion started), `frame_timestamp_us` and `frame_counter`
//! (the decision frame's), `action` (index into the contract's ACTIONS), `forward_mps`, `yaw_rate_rps`
//! (FLU, counter-clockwise positive, as in the contract), `q0`…`q9`, `inference_us` (tract's run),
//! `frame_to_setpoint_us` (frame received → setpoint written to the link) and
//! `capture_to_setpoint_us` (frame captured → setpoint written, on the frame's clock: the latency
//! that matters; `nan` while that clock is unknown).
//!
//! Also the naming of the flight's output files (this log and the depth recording): a `{start}` in a
//! configured path becomes the companion's UTC start time, and a file that exists is never
//! overwritten (a restarted companion must not truncate the last flight's evidence).

use std::ffi::OsString;
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use depthnav_contract::{ACTIONS, NUM_ACTIONS};

/// The placeholder in `decision_log` and `record_depth` paths replaced by the UTC start time.
pub const START_PLACEHOLDER: &str = "{start}";

/// `t` as a UTC timestamp for file names: `YYYYMMDDTHHMMSSZ` (times before 1970 read as 1970).
pub fn utc_stamp(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, of_day) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!("{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z", of_day / 3600, of_day / 60 % 60, of_day % 60)
}

/// Proleptic Gregorian (year, month, day) of a day count since 1970-01-01 (H. Hinnant's algorithm).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// `template` with every `{start}` replaced by [`utc_stamp`]`(start)`. A path that is not UTF-8 is
/// returned as is.
pub fn expand_start(template: &Path, start: SystemTime) -> PathBuf {
    match template.to_str() {
        Some(text) if text.contains(START_PLACEHOLDER) => {
            PathBuf::from(text.replace(START_PLACEHOLDER, &utc_stamp(start)))
        }
        _ => template.to_owned(),
    }
}

/// Creates a new file at `path`, or, if that exists, at `path` with `.1`, `.2`, … before its
/// extension (`decisions.csv` → `decisions.1.csv`); never opens an existing file. Returns the file and
/// the name used.
pub fn create_new(path: &Path) -> io::Result<(File, PathBuf)> {
    const MAX_SUFFIX: u32 = 9999;
    let mut candidate = path.to_owned();
    for n in 1..=MAX_SUFFIX + 1 {
        match OpenOptions::new().write(true).create_new(true).open(&candidate) {
            Ok(file) => return Ok((file, candidate)),
            Err(e) if e.kind() == ErrorKind::AlreadyExists && n <= MAX_SUFFIX => {
                candidate = numbered(path, n);
            }
            Err(e) => return Err(e),
        }
    }
    unreachable!("the last attempt returns")
}

/// `dir/name.ext` → `dir/name.N.ext` (`dir/name` → `dir/name.N`).
fn numbered(path: &Path, n: u32) -> PathBuf {
    let mut name = OsString::from(path.file_stem().unwrap_or_default());
    name.push(format!(".{n}"));
    if let Some(ext) = path.extension() {
        name.push(".");
        name.push(ext);
    }
    path.with_file_name(name)
}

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
    /// Frame capture to setpoint sent, µs on the frame's clock (None: clock unknown).
    pub capture_to_setpoint_us: Option<u64>,
}

/// A CSV decision log.
pub struct DecisionLog {
    out: BufWriter<File>,
    path: PathBuf,
}

impl DecisionLog {
    /// Creates a new file at `path` (never overwriting: see [`create_new`]) and writes the header
    /// row. [`Self::path`] is the name used.
    pub fn create(path: &Path) -> io::Result<Self> {
        let (file, path) = create_new(path)?;
        Self::start(file, path)
    }

    fn start(file: File, path: PathBuf) -> io::Result<Self> {
        let mut log = Self { out: BufWriter::new(file), path };
        log.header().map_err(|e| log.named(e))?;
        Ok(log)
    }

    fn header(&mut self) -> io::Result<()> {
        let out = &mut self.out;
        write!(out, "wall_s,frame_timestamp_us,frame_counter,action,forward_mps,yaw_rate_rps")?;
        for i in 0..NUM_ACTIONS {
            write!(out, ",q{i}")?;
        }
        writeln!(out, ",inference_us,frame_to_setpoint_us,capture_to_setpoint_us")?;
        out.flush()
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// An error that names the file.
    fn named(&self, e: io::Error) -> io::Error {
        io::Error::new(e.kind(), format!("{}: {e}", self.path.display()))
    }

    /// Appends one row and flushes it, so a live reader (the pilot script) sees each step. An error
    /// (disk full) names the file; the caller stops logging, the flight goes on.
    pub fn write(&mut self, d: &Decision) -> io::Result<()> {
        self.row(d).map_err(|e| self.named(e))
    }

    fn row(&mut self, d: &Decision) -> io::Result<()> {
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
        write!(self.out, ",{},{}", d.inference_us, d.frame_to_setpoint_us)?;
        match d.capture_to_setpoint_us {
            Some(us) => writeln!(self.out, ",{us}")?,
            None => writeln!(self.out, ",nan")?,
        }
        self.out.flush()
    }
}

/// An empty scratch directory for a unit test that writes files.
#[cfg(test)]
pub(crate) fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("companion-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    fn decision() -> Decision {
        Decision {
            wall_s: 1.5,
            frame_timestamp_us: 200_000,
            frame_counter: 3,
            action: 4,
            q: [0.5; NUM_ACTIONS],
            inference_us: 120,
            frame_to_setpoint_us: 300,
            capture_to_setpoint_us: Some(70_300),
        }
    }

    #[test]
    fn rows_have_the_header_width() {
        let dir = scratch_dir("decision-rows");
        let mut log = DecisionLog::create(&dir.join("decisions.csv")).unwrap();
        log.write(&decision()).unwrap();
        let path = log.path().to_owned();
        drop(log);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        let header = lines[0].split(',').count();
        assert_eq!(header, 6 + NUM_ACTIONS + 3);
        assert_eq!(lines[1].split(',').count(), header);
        assert!(lines[1].starts_with("1.500,200000,3,4,0.8,-0.5,"), "{}", lines[1]);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn utc_stamps_are_civil_dates() {
        let at = |s: u64| utc_stamp(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "19700101T000000Z");
        assert_eq!(at(951_825_599), "20000229T115959Z"); // a leap day in a century year
        assert_eq!(at(1_700_000_000), "20231114T221320Z");
        assert_eq!(at(4_107_542_400), "21000301T000000Z"); // 2100 is not a leap year
        assert_eq!(utc_stamp(UNIX_EPOCH - Duration::from_secs(5)), "19700101T000000Z");
    }

    #[test]
    fn start_placeholder_expands_everywhere_in_the_path() {
        let start = UNIX_EPOCH + Duration::from_secs(1_700_000_000);
        assert_eq!(
            expand_start(Path::new("/var/lib/depthnav/{start}/decisions-{start}.csv"), start),
            PathBuf::from("/var/lib/depthnav/20231114T221320Z/decisions-20231114T221320Z.csv")
        );
        assert_eq!(expand_start(Path::new("runs/d.csv"), start), PathBuf::from("runs/d.csv"));
    }

    #[test]
    fn existing_files_are_never_overwritten() {
        let dir = scratch_dir("never-overwrite");
        let first = dir.join("decisions.csv");
        std::fs::write(&first, "last flight").unwrap();
        let (_, second) = create_new(&first).unwrap();
        assert_eq!(second, dir.join("decisions.1.csv"));
        let (_, third) = create_new(&first).unwrap();
        assert_eq!(third, dir.join("decisions.2.csv"));
        assert_eq!(std::fs::read_to_string(&first).unwrap(), "last flight");
        let (_, bare) = create_new(&dir.join("depth")).unwrap();
        let (_, bare_again) = create_new(&dir.join("depth")).unwrap();
        assert_eq!((bare, bare_again), (dir.join("depth"), dir.join("depth.1")));

        let log = DecisionLog::create(&first).unwrap();
        assert_eq!(log.path(), dir.join("decisions.3.csv"));
        drop(log);
        assert_eq!(std::fs::read_to_string(&first).unwrap(), "last flight");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_full_disk_is_an_error_naming_the_file() {
        let full = OpenOptions::new().write(true).open("/dev/full").unwrap();
        let e = DecisionLog::start(full, PathBuf::from("/dev/full")).err().expect("ENOSPC");
        assert_eq!(e.kind(), ErrorKind::StorageFull);
        assert!(e.to_string().starts_with("/dev/full: "), "{e}");
    }
}
