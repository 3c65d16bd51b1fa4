//! AUTO's mission executor: flies the stored mission item by item, as ArduCopter's `ModeAuto`
//! does, from items already decoded into [`MissionCommand`]s (the front end reads MAV_CMD and
//! MAV_FRAME once, when a mission is stored).
//!
//! NAV_TAKEOFF climbs; NAV_WAYPOINT flies there facing it and waits its hold time; NAV_LOITER_TIME
//! waits there; NAV_LAND flies there and lands (disarming); NAV_RETURN_TO_LAUNCH flies an RTL;
//! other commands are done at once (most reported as skipped). An item with autocontinue off
//! stops the mission after it; a mission that runs out holds where it is.

use super::rtl::Rtl;
use super::setpoints::{
    HEIGHT_TOLERANCE_M, climb_to, distance, fly_to, hold_at, horizontal_distance, land_at,
};
use super::types::{Core, Event, Settings, Severity, VehicleView};
use crate::vehicle::Setpoint;

/// A point a mission item names: a latitude/longitude (as metres from the origin) and a height
/// above home.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Location {
    /// `[east, north]` of the origin, m; `None`: where the vehicle is when the item starts.
    pub offset: Option<[f32; 2]>,
    /// Height above home, m, or above the origin when `absolute`.
    pub up_m: f32,
    /// `up_m` is measured from the origin (an AMSL or LOCAL_NED altitude), not from home.
    pub absolute: bool,
}

/// What a mission item asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NavItem {
    /// Climb to this height above home (m) where the vehicle is.
    Takeoff {
        /// Height above home, m.
        up_m: f32,
    },
    /// Fly to `at`, then wait `hold_s` seconds.
    Waypoint {
        /// Where.
        at: Location,
        /// Wait there, s (finite, ≥ 0).
        hold_s: f32,
    },
    /// Wait `hold_s` seconds at `at` (`None`: here, at this height).
    LoiterTime {
        /// Where.
        at: Option<Location>,
        /// Wait there, s (finite, ≥ 0).
        hold_s: f32,
    },
    /// Fly to `offset` (`None`: here) at this height and land there.
    Land {
        /// `[east, north]` of home, m.
        offset: Option<[f32; 2]>,
    },
    /// Return home and land.
    Rtl,
    /// A navigation command this vehicle does not fly: skipped, and reported.
    OtherNav(u16),
    /// A DO or CONDITION command: done at once; reported as skipped unless `quiet` (servo,
    /// relay, camera and speed commands, which have nothing to do in a simulator).
    Do {
        /// Its MAV_CMD id, for the report.
        id: u16,
        /// Skipped without a message.
        quiet: bool,
    },
}

impl NavItem {
    /// Whether this is a navigation command (the ones autocontinue applies to).
    pub fn is_nav(&self) -> bool {
        !matches!(self, NavItem::Do { .. })
    }
}

/// One stored mission item, as the executor flies it (ArduPilot's `Mission_Command`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionCommand {
    /// What to do.
    pub item: NavItem,
    /// Go on to the next item when done; `false` stops after this navigation item.
    pub autocontinue: bool,
}

/// Where AUTO is in the current item.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ItemProgress {
    started: bool,
    target: [f32; 3],
    hold_until: Option<f64>,
    rtl: Option<Rtl>,
    landing: bool,
}

enum Progress {
    Flying(Setpoint),
    Done { reached: bool },
}

/// What AUTO does this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Auto {
    /// Fly this.
    Fly(Setpoint),
    /// Hold the mode machine's held position (the mission is not running, or has ended).
    Hold,
    /// A LAND or RTL item has landed: disarm.
    Landed,
}

/// The mission executor's state.
#[derive(Debug, Clone)]
pub(super) struct Executor {
    /// The item AUTO flies next (1-based; 0 is home).
    pub seq: u16,
    /// Whether AUTO is flying the mission now.
    pub running: bool,
    item: ItemProgress,
}

impl Default for Executor {
    fn default() -> Self {
        Self { seq: 1, running: false, item: ItemProgress::default() }
    }
}

/// The first navigation item after home.
pub(super) fn first_nav_item(mission: &[MissionCommand]) -> Option<&MissionCommand> {
    mission.iter().skip(1).find(|c| c.item.is_nav())
}

impl Executor {
    /// Whether the current item is in its final descent.
    pub fn landing(&self) -> bool {
        self.item.landing
    }

    /// Stops; the current item starts over when the mission runs again.
    pub fn stop(&mut self) {
        self.running = false;
        self.item = ItemProgress::default();
    }

    /// AUTO entered: runs the mission (if `armed`) from the current item, or from the first when
    /// `landed` (as ArduCopter restarts it on the floor).
    pub fn start(
        &mut self,
        mission: &[MissionCommand],
        armed: bool,
        landed: bool,
        core: &mut Core,
    ) {
        if self.seq as usize >= mission.len() || self.seq == 0 {
            self.seq = 1;
        }
        if landed {
            self.seq = 1;
        }
        self.running = armed;
        self.item = ItemProgress::default();
        core.events.push(Event::MissionCurrent(self.seq));
    }

    /// MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT.
    pub fn set_current(
        &mut self,
        seq: u16,
        mission: &[MissionCommand],
        core: &mut Core,
    ) -> Result<(), String> {
        if seq == 0 || seq as usize >= mission.len() {
            return Err(format!("no mission item {seq}"));
        }
        self.seq = seq;
        self.item = ItemProgress::default();
        core.events.push(Event::MissionCurrent(seq));
        Ok(())
    }

    /// The mission was replaced or cleared: restart from its first item; in AUTO (`auto`) an
    /// empty mission stops.
    pub fn changed(&mut self, mission: &[MissionCommand], auto: bool) {
        self.seq = 1;
        self.item = ItemProgress::default();
        if auto && mission.len() <= 1 {
            self.running = false;
        }
    }

    /// One AUTO step.
    pub fn step(
        &mut self,
        core: &mut Core,
        mission: &[MissionCommand],
        view: &VehicleView,
        settings: &Settings,
    ) -> Auto {
        if !self.running {
            return Auto::Hold;
        }
        // Non-navigation items complete at once; bounded so a mission of nothing but those ends.
        for _ in 0..mission.len().max(1) {
            let Some(command) = mission.get(self.seq as usize).copied() else {
                self.running = false;
                core.text(Severity::Info, "Mission complete");
                core.hold = view.position;
                return Auto::Hold;
            };
            match self.fly(core, &command.item, view, settings) {
                Progress::Flying(sp) => return Auto::Fly(sp),
                Progress::Done { reached } => {
                    if reached {
                        core.events.push(Event::MissionItemReached(self.seq));
                    }
                    if matches!(command.item, NavItem::Land { .. } | NavItem::Rtl) {
                        return Auto::Landed;
                    }
                    if !command.autocontinue && command.item.is_nav() {
                        self.running = false;
                        core.hold = view.position;
                        return Auto::Hold;
                    }
                    self.seq += 1;
                    self.item = ItemProgress::default();
                    core.events.push(Event::MissionCurrent(self.seq));
                }
            }
        }
        Auto::Hold
    }

    fn fly(
        &mut self,
        core: &mut Core,
        item: &NavItem,
        view: &VehicleView,
        settings: &Settings,
    ) -> Progress {
        let first = !self.item.started;
        self.item.started = true;
        match *item {
            NavItem::Takeoff { up_m } => {
                if first {
                    core.landed = false;
                    let z = core.home[2] + up_m;
                    self.item.target =
                        [view.position[0], view.position[1], z.max(view.position[2])];
                }
                if view.position[2] >= self.item.target[2] - HEIGHT_TOLERANCE_M {
                    core.hold = self.item.target;
                    return Progress::Done { reached: true };
                }
                Progress::Flying(climb_to(self.item.target))
            }
            NavItem::Waypoint { at, hold_s } => {
                if first {
                    self.item.target = target(&at, view, core);
                }
                self.arrive_and_wait(core, hold_s, true, view, settings)
            }
            NavItem::LoiterTime { at, hold_s } => {
                if first {
                    self.item.target = at.map_or(view.position, |at| target(&at, view, core));
                }
                self.arrive_and_wait(core, hold_s, false, view, settings)
            }
            NavItem::Land { offset } => {
                if first {
                    let at = Location { offset, up_m: 0.0, absolute: false };
                    let t = target(&at, view, core);
                    self.item.target = [t[0], t[1], view.position[2]];
                }
                let target = self.item.target;
                if !self.item.landing
                    && horizontal_distance(view.position, [target[0], target[1]])
                        < settings.wp_radius_m
                {
                    self.item.landing = true;
                }
                if !self.item.landing {
                    return Progress::Flying(fly_to(target, view));
                }
                if view.landed {
                    return Progress::Done { reached: true };
                }
                Progress::Flying(land_at([target[0], target[1]], settings))
            }
            NavItem::Rtl => {
                if first {
                    core.hold = view.position;
                    self.item.rtl = Some(Rtl::start(view.position[2], core.home, settings));
                }
                let mut rtl = self.item.rtl.unwrap_or(Rtl::Land);
                let (sp, landed) = rtl.step(view, core.home, core.hold, settings);
                self.item.rtl = Some(rtl);
                self.item.landing = rtl == Rtl::Land;
                if landed { Progress::Done { reached: true } } else { Progress::Flying(sp) }
            }
            NavItem::OtherNav(id) | NavItem::Do { id, quiet: false } => {
                if first {
                    core.text(Severity::Info, format!("Mission: skipping command {id}"));
                }
                Progress::Done { reached: false }
            }
            NavItem::Do { quiet: true, .. } => Progress::Done { reached: false },
        }
    }

    /// Flies to the item's target, then waits `hold_s` there. A waypoint (`waypoint`) is reported
    /// reached when it arrives, if it then waits, and again when done; a loiter only when it has
    /// no wait.
    fn arrive_and_wait(
        &mut self,
        core: &mut Core,
        hold_s: f32,
        waypoint: bool,
        view: &VehicleView,
        settings: &Settings,
    ) -> Progress {
        let target = self.item.target;
        if let Some(until) = self.item.hold_until {
            if view.time_s >= until {
                core.hold = target;
                return Progress::Done { reached: waypoint };
            }
            return Progress::Flying(hold_at(target));
        }
        if distance(view.position, target) < settings.wp_radius_m {
            if waypoint && hold_s > 0.0 {
                // ArduCopter reports the waypoint when it arrives, then waits.
                core.events.push(Event::MissionItemReached(self.seq));
            }
            self.item.hold_until = Some(view.time_s + hold_s as f64);
            if hold_s == 0.0 {
                core.hold = target;
                return Progress::Done { reached: true };
            }
            return Progress::Flying(hold_at(target));
        }
        Progress::Flying(fly_to(target, view))
    }
}

/// `at` in world ENU; `None` offsets are the vehicle's position now.
fn target(at: &Location, view: &VehicleView, core: &Core) -> [f32; 3] {
    let xy = match at.offset {
        Some([east, north]) => [core.origin[0] + east, core.origin[1] + north],
        None => [view.position[0], view.position[1]],
    };
    let datum = if at.absolute { core.origin } else { core.home };
    [xy[0], xy[1], datum[2] + at.up_m]
}
