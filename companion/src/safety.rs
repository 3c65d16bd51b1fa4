//! The companion's safety supervisor: a small pure state machine that decides, from the autopilot's
//! heartbeat and the depth stream, whether to fly the policy, command a stop, or stay silent.
//!
//! Rules (issue 5):
//! - The policy flies only while the autopilot says armed + GUIDED + in flight, and its heartbeat is
//!   fresh. Otherwise the companion is silent (a lost heartbeat means nobody is listening, and a pilot
//!   who switched mode has taken over).
//! - No depth frame for `frame_timeout_s`, a frame that fails validation, a frame older than the last
//!   one, or an inference error → command zero velocity and say why. Only a fresh valid frame resumes.
//! - A well-formed frame that is unfit to fly on ([`FrameCheck`]: too old, unknown clock, blinded,
//!   frozen) → zero velocity and say why; such a hold ends only after `resume_good_frames` good
//!   frames in a row, so a flickering fault does not let the policy fly between bad frames.
//! - After the step budget is spent the vehicle is held (zero velocity) until the pilot takes over.
//!
//! Time is passed in (seconds on any monotonic clock), so the machine is tested without sleeping.

use mavlink::dialects::common::MavSeverity;

pub use crate::depth_check::FrameCheck;

/// What the autopilot's latest heartbeat says, as the supervisor needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Vehicle {
    /// No heartbeat received yet.
    Unknown,
    /// Heartbeats stopped arriving.
    HeartbeatLost,
    /// Heartbeat fresh, but the vehicle is not armed, not in GUIDED or not in flight.
    NotReady,
    /// Armed, GUIDED, in flight: the companion may command it.
    Ready,
}

/// Why the companion commands a stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// The vehicle just became ready and no depth frame has arrived recently.
    WaitingForFrames,
    /// No depth frame for longer than the frame timeout.
    FramesLost,
    /// A frame failed validation (the wire error's kind).
    BadFrame(&'static str),
    /// A frame's timestamp was not newer than the last one (a replayed or reordered frame).
    StaleFrame,
    /// The network failed or returned unusable Q-values.
    Inference,
    /// The step budget is spent; frames do not resume from this.
    StepsDone,
    /// Too much of the frame, or of a body-wide band of columns, is invalid (covered or dazzled
    /// lens, too near to see).
    Blinded,
    /// The camera repeats the same picture while the vehicle moves.
    Frozen,
    /// Frames were captured longer ago than `max_frame_age_s`.
    OldFrame,
    /// The autopilot's clock is not known yet (no TIMESYNC answer): frame age cannot be told.
    NoClock,
}

/// Why the companion is silent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Idle {
    /// Waiting for the autopilot's first heartbeat.
    NoHeartbeat,
    /// The autopilot's heartbeat was lost.
    HeartbeatLost,
    /// Not armed + GUIDED + in flight.
    NotGuidedFlight,
}

/// The supervisor's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Sending nothing.
    Idle(Idle),
    /// Commanding zero velocity.
    Holding(Hold),
    /// Flying the policy.
    Flying,
}

/// What to send to the autopilot in a state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Nothing.
    Silent,
    /// Zero velocity, zero yaw rate, at the policy rate.
    Stop,
    /// The policy's action for each decision frame.
    Policy,
}

impl Hold {
    /// The hold a failed frame check calls for.
    fn of(check: FrameCheck) -> Option<Hold> {
        match check {
            FrameCheck::Good => None,
            FrameCheck::Old { .. } => Some(Hold::OldFrame),
            FrameCheck::NoClock => Some(Hold::NoClock),
            FrameCheck::Blinded { .. } => Some(Hold::Blinded),
            FrameCheck::Frozen { .. } => Some(Hold::Frozen),
        }
    }

    /// Whether this hold ends only after a run of good frames.
    fn needs_good_run(self) -> bool {
        matches!(self, Hold::OldFrame | Hold::NoClock | Hold::Blinded | Hold::Frozen)
    }
}

/// Inputs to the supervisor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The autopilot's state, re-evaluated (on each heartbeat and each loop turn).
    Vehicle(Vehicle),
    /// A depth frame that passed wire validation, with its timestamp (µs, sender's clock) and what
    /// the depth checks found.
    Frame {
        /// The frame's timestamp, µs.
        timestamp_us: u64,
        /// Age, invalid pixels, frozen picture.
        check: FrameCheck,
    },
    /// Bytes that arrived as a depth frame but failed validation.
    BadFrame(&'static str),
    /// Inference failed on the current observation.
    InferenceFailed,
    /// The step budget is spent.
    StepsDone,
    /// Time passed (checks the frame timeout).
    Tick,
}

/// A state change, to be announced to the operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Change {
    /// State before.
    pub from: State,
    /// State after.
    pub to: State,
    /// The frame check that caused it (`Good` when no frame's content did).
    pub check: FrameCheck,
}

/// MAV_SEVERITY values used for announcements (lower is more severe).
pub const SEVERITY_WARNING: u8 = MavSeverity::MAV_SEVERITY_WARNING as u8;
const SEVERITY_NOTICE: u8 = MavSeverity::MAV_SEVERITY_NOTICE as u8;
const SEVERITY_INFO: u8 = MavSeverity::MAV_SEVERITY_INFO as u8;

impl Change {
    /// The STATUSTEXT for this change: (MAV_SEVERITY, text of at most 50 characters).
    pub fn announcement(&self, frame_timeout_s: f64) -> (u8, String) {
        let warn = |text: String| (SEVERITY_WARNING, text);
        match (self.to, self.check) {
            (State::Holding(Hold::Blinded), FrameCheck::Blinded { frame_pct, band_pct }) => {
                return warn(format!("Companion: stop, depth blind {frame_pct}% band {band_pct}%"));
            }
            (State::Holding(Hold::Frozen), FrameCheck::Frozen { repeats }) => {
                return warn(format!("Companion: stop, depth frozen ({repeats} repeats)"));
            }
            (State::Holding(Hold::OldFrame), FrameCheck::Old { age_ms }) => {
                return warn(format!("Companion: stop, depth frame {age_ms} ms old"));
            }
            _ => {}
        }
        match self.to {
            State::Flying => (SEVERITY_NOTICE, "Companion: flying policy".into()),
            State::Holding(Hold::WaitingForFrames) => {
                (SEVERITY_WARNING, "Companion: stop, waiting for depth frames".into())
            }
            State::Holding(Hold::FramesLost) => {
                (SEVERITY_WARNING, format!("Companion: stop, no depth frame {frame_timeout_s:.1}s"))
            }
            State::Holding(Hold::BadFrame(kind)) => {
                (SEVERITY_WARNING, format!("Companion: stop, bad depth frame ({kind})"))
            }
            State::Holding(Hold::StaleFrame) => {
                (SEVERITY_WARNING, "Companion: stop, stale depth frame".into())
            }
            State::Holding(Hold::Inference) => {
                (SEVERITY_WARNING, "Companion: stop, inference error".into())
            }
            State::Holding(Hold::StepsDone) => {
                (SEVERITY_NOTICE, "Companion: steps done, holding".into())
            }
            State::Holding(Hold::Blinded) => warn("Companion: stop, depth blind".into()),
            State::Holding(Hold::Frozen) => warn("Companion: stop, depth frozen".into()),
            State::Holding(Hold::OldFrame) => warn("Companion: stop, depth frames too old".into()),
            State::Holding(Hold::NoClock) => warn("Companion: stop, no autopilot time sync".into()),
            State::Idle(Idle::NoHeartbeat) => {
                (SEVERITY_INFO, "Companion: waiting for autopilot".into())
            }
            State::Idle(Idle::HeartbeatLost) => {
                (SEVERITY_WARNING, "Companion: autopilot heartbeat lost".into())
            }
            State::Idle(Idle::NotGuidedFlight) => {
                (SEVERITY_INFO, "Companion: idle, not in GUIDED flight".into())
            }
        }
    }
}

/// What handling an event decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Outcome {
    /// The state changed (announce it; on leaving `Flying` the frame stack must be cleared).
    pub change: Option<Change>,
    /// The event was a frame that may be used for a decision now.
    pub use_frame: bool,
}

/// The safety state machine.
#[derive(Debug, Clone)]
pub struct Supervisor {
    state: State,
    vehicle: Vehicle,
    frame_timeout_s: f64,
    last_frame_at_s: Option<f64>,
    last_timestamp_us: Option<u64>,
    steps_done: bool,
    resume_good_frames: u32,
    /// Good frames in a row since the last failed check.
    good_run: u32,
    /// The hold the last failed check called for, until a run of good frames clears it.
    unfit: Option<(Hold, FrameCheck)>,
}

impl Supervisor {
    /// A supervisor that has heard nothing yet; `frame_timeout_s` is the longest gap between depth
    /// frames that still counts as a live stream (0.5 s in the issue); a hold for an unfit frame
    /// ends after `resume_good_frames` good frames in a row.
    pub fn new(frame_timeout_s: f64, resume_good_frames: u32) -> Self {
        Self {
            state: State::Idle(Idle::NoHeartbeat),
            vehicle: Vehicle::Unknown,
            frame_timeout_s,
            last_frame_at_s: None,
            last_timestamp_us: None,
            steps_done: false,
            resume_good_frames: resume_good_frames.max(1),
            good_run: 0,
            unfit: None,
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// What to send now.
    pub fn command(&self) -> Command {
        match self.state {
            State::Idle(_) => Command::Silent,
            State::Holding(_) => Command::Stop,
            State::Flying => Command::Policy,
        }
    }

    fn frames_live(&self, now_s: f64) -> bool {
        self.last_frame_at_s.is_some_and(|t| now_s - t <= self.frame_timeout_s)
    }

    /// The state the vehicle's readiness and the stream's health call for, ignoring one-off faults.
    fn settled_state(&self, now_s: f64) -> State {
        match self.vehicle {
            Vehicle::Unknown => State::Idle(Idle::NoHeartbeat),
            Vehicle::HeartbeatLost => State::Idle(Idle::HeartbeatLost),
            Vehicle::NotReady => State::Idle(Idle::NotGuidedFlight),
            Vehicle::Ready if self.steps_done => State::Holding(Hold::StepsDone),
            Vehicle::Ready => match self.state {
                // Entering readiness: fly only on a live stream of fit frames.
                State::Idle(_) if self.frames_live(now_s) => match self.unfit {
                    Some((hold, _)) => State::Holding(hold),
                    None => State::Flying,
                },
                State::Idle(_) => State::Holding(Hold::WaitingForFrames),
                State::Flying if !self.frames_live(now_s) => State::Holding(Hold::FramesLost),
                other => other,
            },
        }
    }

    fn go(&mut self, to: State) -> Option<Change> {
        let from = self.state;
        self.state = to;
        let check = self.unfit.map_or(FrameCheck::Good, |(_, c)| c);
        (from != to).then_some(Change { from, to, check })
    }

    /// Feeds one event at time `now_s` (seconds, monotonic).
    pub fn handle(&mut self, event: Event, now_s: f64) -> Outcome {
        let mut use_frame = false;
        let change = match event {
            Event::Vehicle(v) => {
                self.vehicle = v;
                self.go(self.settled_state(now_s))
            }
            Event::Tick => self.go(self.settled_state(now_s)),
            Event::StepsDone => {
                self.steps_done = true;
                self.go(self.settled_state(now_s))
            }
            Event::Frame { timestamp_us, check } => {
                let stale = self.last_timestamp_us.is_some_and(|last| timestamp_us <= last);
                self.last_timestamp_us = Some(timestamp_us);
                if stale {
                    self.fault(Hold::StaleFrame)
                } else if let Some(hold) = Hold::of(check) {
                    // The stream is alive; the picture is not fit to fly on.
                    self.last_frame_at_s = Some(now_s);
                    self.good_run = 0;
                    self.unfit = Some((hold, check));
                    self.fault(hold)
                } else {
                    self.last_frame_at_s = Some(now_s);
                    self.good_run = self.good_run.saturating_add(1);
                    if self.good_run >= self.resume_good_frames {
                        self.unfit = None;
                    }
                    let to = match self.state {
                        State::Holding(Hold::StepsDone) | State::Idle(_) => self.state,
                        State::Holding(h) if h.needs_good_run() && self.unfit.is_some() => {
                            self.state
                        }
                        State::Holding(_) | State::Flying => match self.unfit {
                            Some((hold, _)) => State::Holding(hold),
                            None => State::Flying,
                        },
                    };
                    let change = self.go(to);
                    use_frame = self.state == State::Flying;
                    change
                }
            }
            Event::BadFrame(kind) => self.fault(Hold::BadFrame(kind)),
            Event::InferenceFailed => self.fault(Hold::Inference),
        };
        Outcome { change, use_frame }
    }

    fn fault(&mut self, why: Hold) -> Option<Change> {
        match self.state {
            State::Flying | State::Holding(_) if !self.steps_done => self.go(State::Holding(why)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TIMEOUT: f64 = 0.5;
    const RESUME: u32 = 3;

    /// A good frame at `timestamp_us`.
    fn frame(timestamp_us: u64) -> Event {
        Event::Frame { timestamp_us, check: FrameCheck::Good }
    }

    /// A supervisor with a live stream and a ready vehicle, flying.
    fn flying() -> Supervisor {
        let mut s = Supervisor::new(TIMEOUT, RESUME);
        s.handle(frame(1_000), 0.0);
        s.handle(Event::Vehicle(Vehicle::Ready), 0.1);
        assert_eq!(s.state(), State::Flying);
        s
    }

    #[test]
    fn silent_until_the_vehicle_is_ready() {
        let mut s = Supervisor::new(TIMEOUT, RESUME);
        assert_eq!(s.command(), Command::Silent);
        let out = s.handle(frame(1), 0.0);
        assert!(!out.use_frame, "no decisions before the autopilot is ready");
        s.handle(Event::Vehicle(Vehicle::NotReady), 0.1);
        assert_eq!(s.state(), State::Idle(Idle::NotGuidedFlight));
        assert_eq!(s.command(), Command::Silent);
    }

    #[test]
    fn ready_without_frames_holds_then_flies_on_the_first_frame() {
        let mut s = Supervisor::new(TIMEOUT, RESUME);
        s.handle(Event::Vehicle(Vehicle::Ready), 0.0);
        assert_eq!(s.state(), State::Holding(Hold::WaitingForFrames));
        assert_eq!(s.command(), Command::Stop);
        let out = s.handle(frame(10), 0.2);
        assert!(out.use_frame);
        assert_eq!(out.change.map(|c| c.to), Some(State::Flying));
    }

    #[test]
    fn frame_gap_stops_and_a_fresh_frame_resumes() {
        let mut s = flying();
        s.handle(frame(2_000), 0.3);
        assert_eq!(s.handle(Event::Tick, 0.79).change, None, "0.49 s gap is still live");
        let out = s.handle(Event::Tick, 0.81);
        assert_eq!(out.change.map(|c| c.to), Some(State::Holding(Hold::FramesLost)));
        assert_eq!(s.command(), Command::Stop);
        // Still holding while nothing arrives.
        assert_eq!(s.handle(Event::Tick, 5.0).change, None);
        let out = s.handle(frame(3_000), 5.1);
        assert!(out.use_frame);
        assert_eq!(s.state(), State::Flying);
    }

    #[test]
    fn bad_frame_stops_until_a_good_one() {
        let mut s = flying();
        let out = s.handle(Event::BadFrame("checksum"), 0.2);
        assert_eq!(out.change.map(|c| c.to), Some(State::Holding(Hold::BadFrame("checksum"))));
        assert_eq!(s.command(), Command::Stop);
        assert!(s.handle(frame(5_000), 0.3).use_frame);
        assert_eq!(s.command(), Command::Policy);
    }

    #[test]
    fn stale_or_repeated_frame_is_a_fault_and_does_not_resume() {
        let mut s = flying();
        let out = s.handle(frame(1_000), 0.2);
        assert!(!out.use_frame);
        assert_eq!(s.state(), State::Holding(Hold::StaleFrame));
        assert!(!s.handle(frame(900), 0.3).use_frame);
        assert_eq!(s.command(), Command::Stop);
        assert!(s.handle(frame(1_001), 0.4).use_frame);
    }

    #[test]
    fn inference_error_stops() {
        let mut s = flying();
        s.handle(Event::InferenceFailed, 0.2);
        assert_eq!(s.state(), State::Holding(Hold::Inference));
        assert_eq!(s.command(), Command::Stop);
    }

    #[test]
    fn heartbeat_lost_goes_silent_even_while_holding() {
        let mut s = flying();
        s.handle(Event::BadFrame("magic"), 0.2);
        let out = s.handle(Event::Vehicle(Vehicle::HeartbeatLost), 0.3);
        assert_eq!(out.change.map(|c| c.to), Some(State::Idle(Idle::HeartbeatLost)));
        assert_eq!(s.command(), Command::Silent);
        // Frames keep coming but do not make it command anything.
        assert!(!s.handle(frame(9_000), 0.4).use_frame);
        assert_eq!(s.command(), Command::Silent);
        // Heartbeat back with a live stream: fly again.
        s.handle(Event::Vehicle(Vehicle::Ready), 0.5);
        assert_eq!(s.state(), State::Flying);
    }

    #[test]
    fn pilot_mode_change_silences_it() {
        let mut s = flying();
        s.handle(Event::Vehicle(Vehicle::NotReady), 0.2);
        assert_eq!(s.command(), Command::Silent);
    }

    #[test]
    fn steps_done_holds_for_good() {
        let mut s = flying();
        s.handle(Event::StepsDone, 0.2);
        assert_eq!(s.state(), State::Holding(Hold::StepsDone));
        assert!(!s.handle(frame(9_000), 0.3).use_frame);
        s.handle(Event::BadFrame("magic"), 0.35);
        assert_eq!(s.state(), State::Holding(Hold::StepsDone));
        s.handle(Event::Vehicle(Vehicle::NotReady), 0.4);
        assert_eq!(s.command(), Command::Silent);
        s.handle(Event::Vehicle(Vehicle::Ready), 0.5);
        assert_eq!(s.state(), State::Holding(Hold::StepsDone));
    }

    #[test]
    fn announcements_fit_a_statustext() {
        let states = [
            State::Flying,
            State::Holding(Hold::WaitingForFrames),
            State::Holding(Hold::FramesLost),
            State::Holding(Hold::BadFrame("unsupported")),
            State::Holding(Hold::StaleFrame),
            State::Holding(Hold::Inference),
            State::Holding(Hold::StepsDone),
            State::Holding(Hold::Blinded),
            State::Holding(Hold::Frozen),
            State::Holding(Hold::OldFrame),
            State::Holding(Hold::NoClock),
            State::Idle(Idle::NoHeartbeat),
            State::Idle(Idle::HeartbeatLost),
            State::Idle(Idle::NotGuidedFlight),
        ];
        for to in states {
            let (_, text) =
                Change { from: State::Flying, to, check: FrameCheck::Good }.announcement(TIMEOUT);
            assert!(text.len() <= 50, "{text:?} is {} bytes", text.len());
        }
        let worst = [
            (Hold::Blinded, FrameCheck::Blinded { frame_pct: 100, band_pct: 100 }),
            (Hold::Frozen, FrameCheck::Frozen { repeats: u32::MAX }),
            (Hold::OldFrame, FrameCheck::Old { age_ms: u32::MAX }),
        ];
        for (hold, check) in worst {
            let change = Change { from: State::Flying, to: State::Holding(hold), check };
            let (severity, text) = change.announcement(TIMEOUT);
            assert_eq!(severity, SEVERITY_WARNING);
            assert!(text.len() <= 50, "{text:?} is {} bytes", text.len());
        }
    }

    #[test]
    fn an_unfit_frame_holds_until_a_run_of_good_frames() {
        let mut s = flying();
        let blind = FrameCheck::Blinded { frame_pct: 90, band_pct: 100 };
        let out = s.handle(Event::Frame { timestamp_us: 2_000, check: blind }, 0.1);
        assert!(!out.use_frame);
        let change = out.change.expect("holds");
        assert_eq!(change.to, State::Holding(Hold::Blinded));
        assert!(change.announcement(TIMEOUT).1.contains("90%"));
        assert!(!s.handle(frame(3_000), 0.2).use_frame, "one good frame is not enough");
        assert!(!s.handle(frame(4_000), 0.3).use_frame);
        // A bad frame in the run starts it again.
        s.handle(
            Event::Frame { timestamp_us: 5_000, check: FrameCheck::Frozen { repeats: 3 } },
            0.4,
        );
        assert_eq!(s.state(), State::Holding(Hold::Frozen));
        for (i, t) in [6_000, 7_000].into_iter().enumerate() {
            assert!(!s.handle(frame(t), 0.5 + i as f64 * 0.1).use_frame);
        }
        let out = s.handle(frame(8_000), 0.8);
        assert!(out.use_frame, "the third good frame in a row resumes");
        assert_eq!(s.state(), State::Flying);
    }

    #[test]
    fn frames_that_are_too_old_or_unclocked_hold_and_are_not_flown_on_entry() {
        let mut s = Supervisor::new(TIMEOUT, RESUME);
        s.handle(Event::Frame { timestamp_us: 1_000, check: FrameCheck::NoClock }, 0.0);
        s.handle(Event::Vehicle(Vehicle::Ready), 0.05);
        assert_eq!(s.state(), State::Holding(Hold::NoClock), "ready, but the frames are unfit");
        let old = FrameCheck::Old { age_ms: 600 };
        s.handle(Event::Frame { timestamp_us: 2_000, check: old }, 0.1);
        assert_eq!(s.state(), State::Holding(Hold::OldFrame));
        assert_eq!(s.command(), Command::Stop);
        for t in 0..3u64 {
            s.handle(frame(3_000 + t), 0.2 + t as f64 * 0.05);
        }
        assert_eq!(s.state(), State::Flying);
    }
}
