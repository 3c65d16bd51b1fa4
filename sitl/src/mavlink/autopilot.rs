//! The ArduCopter mode machine: arming, modes, takeoff, GUIDED targets, LAND, RTL, AUTO missions,
//! auto-disarm and crashes. Plain structs in ([`VehicleView`], [`Settings`], the mission), a
//! [`Setpoint`] out, [`Event`]s for the MAVLink layer to report; no physics, no sockets.
//!
//! Heights: `z` is the world height of the body centre (m); home is where the vehicle rested when
//! the simulator started, so "altitude" in MAVLink (relative to home) is `z - home[2]`.

use depthnav_contract::frames::wrap_pi;

use super::geo::GeoOrigin;
use super::guided::{GuidedTarget, YawTarget};
use super::raw::{MissionItem, is_global_frame};
use crate::vehicle::{HorizontalSetpoint, Setpoint, VerticalSetpoint, YawSetpoint};

/// ArduCopter flight modes this vehicle flies, with their `custom_mode` numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    /// 0. Without an RC link: holds altitude and levels (like ALT_HOLD with centred sticks).
    Stabilize,
    /// 2. Holds altitude, zero horizontal velocity demand.
    AltHold,
    /// 3. Flies the mission.
    Auto,
    /// 4. Flies MAVLink targets (takeoff, SET_POSITION_TARGET_LOCAL_NED).
    Guided,
    /// 5. Holds position.
    Loiter,
    /// 6. Climbs to RTL_ALT, returns home, lands.
    Rtl,
    /// 9. Descends at LAND_SPEED and disarms on the floor.
    Land,
    /// 16. Holds position (as LOITER without sticks).
    PosHold,
    /// 17. Stops and holds position.
    Brake,
}

impl Mode {
    /// The ArduCopter mode number (`custom_mode`).
    pub fn number(self) -> u32 {
        match self {
            Mode::Stabilize => 0,
            Mode::AltHold => 2,
            Mode::Auto => 3,
            Mode::Guided => 4,
            Mode::Loiter => 5,
            Mode::Rtl => 6,
            Mode::Land => 9,
            Mode::PosHold => 16,
            Mode::Brake => 17,
        }
    }

    /// The mode with ArduCopter number `n`, if this vehicle flies it.
    pub fn from_number(n: u32) -> Option<Mode> {
        Some(match n {
            0 => Mode::Stabilize,
            2 => Mode::AltHold,
            3 => Mode::Auto,
            4 => Mode::Guided,
            5 => Mode::Loiter,
            6 => Mode::Rtl,
            9 => Mode::Land,
            16 => Mode::PosHold,
            17 => Mode::Brake,
            _ => return None,
        })
    }

    /// ArduCopter's name for the mode, as MAVProxy prints it.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Stabilize => "STABILIZE",
            Mode::AltHold => "ALT_HOLD",
            Mode::Auto => "AUTO",
            Mode::Guided => "GUIDED",
            Mode::Loiter => "LOITER",
            Mode::Rtl => "RTL",
            Mode::Land => "LAND",
            Mode::PosHold => "POSHOLD",
            Mode::Brake => "BRAKE",
        }
    }

    /// Whether arming is allowed in this mode (ArduCopter's `allows_arming`, AUTO_OPTIONS = 0).
    pub fn allows_arming(self) -> bool {
        !matches!(self, Mode::Auto | Mode::Rtl | Mode::Land | Mode::Brake)
    }

    /// Whether HEARTBEAT's base_mode carries GUIDED_ENABLED in this mode (as ArduCopter sets it).
    pub fn guided_flag(self) -> bool {
        matches!(
            self,
            Mode::Auto | Mode::Guided | Mode::Loiter | Mode::Rtl | Mode::PosHold | Mode::Brake
        )
    }
}

/// `MAV_SEVERITY` of a status text.
pub mod severity {
    /// Emergency: the vehicle is lost.
    pub const EMERGENCY: u8 = 0;
    /// Critical: crashes.
    pub const CRITICAL: u8 = 2;
    /// Error.
    pub const ERROR: u8 = 3;
    /// Warning: refused commands.
    pub const WARNING: u8 = 4;
    /// Notice.
    pub const NOTICE: u8 = 5;
    /// Information.
    pub const INFO: u8 = 6;
}

/// Something the MAVLink layer should tell the ground stations.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A STATUSTEXT.
    Text {
        /// `MAV_SEVERITY`.
        severity: u8,
        /// The text (cut to 50 bytes on the wire).
        text: String,
    },
    /// MISSION_ITEM_REACHED for this sequence number.
    MissionItemReached(u16),
    /// The current mission item changed (MISSION_CURRENT).
    MissionCurrent(u16),
}

/// The vehicle as the autopilot sees it (world ENU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleView {
    /// Simulated time, s.
    pub time_s: f64,
    /// Body centre, m.
    pub position: [f32; 3],
    /// Velocity, m/s.
    pub velocity: [f32; 3],
    /// Heading, rad, counter-clockwise from east.
    pub yaw: f32,
    /// The land detector's verdict.
    pub landed: bool,
}

/// Parameters the mode machine reads (from the parameter table, SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// GUID_TIMEOUT: a velocity target older than this stops the vehicle, s (3).
    pub guided_timeout_s: f32,
    /// LAND_SPEED: descent rate in LAND and final descents, m/s (0.5).
    pub land_speed_mps: f32,
    /// RTL_ALT: lowest altitude RTL returns at, m above home.
    pub rtl_alt_m: f32,
    /// WPNAV_RADIUS: a waypoint is reached within this distance, m.
    pub wp_radius_m: f32,
    /// DISARM_DELAY: armed on the floor this long without taking off disarms, s (10; 0 = never).
    pub disarm_delay_s: f32,
    /// ARMING_CHECK != 0: run the pre-arm checks.
    pub arming_check: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            guided_timeout_s: 3.0,
            land_speed_mps: 0.5,
            rtl_alt_m: 1.5,
            wp_radius_m: 0.5,
            disarm_delay_s: 10.0,
            arming_check: true,
        }
    }
}

/// `MAV_LANDED_STATE` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LandedState {
    /// On the floor.
    OnGround,
    /// Climbing away after a takeoff command.
    Takeoff,
    /// Flying.
    InAir,
    /// Descending to land.
    Landing,
}

/// How close to a target height counts as there, m.
const HEIGHT_TOLERANCE_M: f32 = 0.1;

#[derive(Debug, Clone, Copy, PartialEq)]
struct GuidedCommand {
    target: GuidedTarget,
    received_s: f64,
    /// Height held while the target's climb rate is zero.
    hold_z: f32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum RtlPhase {
    Climb { z: f32 },
    Return { z: f32 },
    Land,
}

/// Where AUTO is in the current item.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ItemProgress {
    started: bool,
    target: [f32; 3],
    hold_until: Option<f64>,
    rtl: Option<RtlPhase>,
    landing: bool,
}

/// The mode machine.
#[derive(Debug, Clone)]
pub struct Autopilot {
    mode: Mode,
    armed: bool,
    crashed: bool,
    /// ArduCopter's `land_complete`: set by the land detector, cleared only by a takeoff, so the
    /// spin-up on arming cannot make the vehicle look airborne.
    landed: bool,
    home: [f32; 3],
    geo: GeoOrigin,
    /// Position (and height) held in LOITER, BRAKE, POSHOLD, and GUIDED without a target.
    hold: [f32; 3],
    /// Height held in STABILIZE and ALT_HOLD.
    hold_z: f32,
    takeoff: Option<[f32; 3]>,
    guided: Option<GuidedCommand>,
    land_xy: [f32; 2],
    rtl: RtlPhase,
    /// RTL was entered; its climb height is set on the next update, where settings are known.
    rtl_pending: bool,
    mission_seq: u16,
    mission_running: bool,
    item: ItemProgress,
    /// When the vehicle last came to rest on the floor armed (or was armed there), s.
    landed_since: Option<f64>,
    events: Vec<Event>,
}

impl Autopilot {
    /// Disarmed in STABILIZE on the floor at `home` (world ENU, m), which is also the local origin.
    pub fn new(home: [f32; 3], geo: GeoOrigin) -> Self {
        Self {
            mode: Mode::Stabilize,
            armed: false,
            crashed: false,
            landed: true,
            home,
            geo,
            hold: home,
            hold_z: home[2],
            takeoff: None,
            guided: None,
            land_xy: [home[0], home[1]],
            rtl: RtlPhase::Land,
            rtl_pending: false,
            mission_seq: 1,
            mission_running: false,
            item: ItemProgress::default(),
            landed_since: None,
            events: Vec::new(),
        }
    }

    /// Back to the state of [`Autopilot::new`] (a reboot), keeping the mode as ArduPilot keeps it
    /// only through INITIAL_MODE: STABILIZE.
    pub fn reboot(&mut self, home: [f32; 3]) {
        *self = Self::new(home, self.geo);
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether the motors are armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// Whether the vehicle has crashed since the last reboot.
    pub fn crashed(&self) -> bool {
        self.crashed
    }

    /// ArduCopter's `land_complete`: on the floor, armed or not (a takeoff clears it, the land
    /// detector sets it).
    pub fn landed(&self) -> bool {
        self.landed
    }

    /// Home and local origin, world ENU, m.
    pub fn home(&self) -> [f32; 3] {
        self.home
    }

    /// The home's geodetic position.
    pub fn geo(&self) -> &GeoOrigin {
        &self.geo
    }

    /// The mission item AUTO flies next (1-based; 0 is home).
    pub fn mission_seq(&self) -> u16 {
        self.mission_seq
    }

    /// Whether AUTO is flying the mission now.
    pub fn mission_running(&self) -> bool {
        self.mission_running
    }

    /// Takes the events raised since the last call.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, Event> {
        self.events.drain(..)
    }

    fn text(&mut self, severity: u8, text: impl Into<String>) {
        self.events.push(Event::Text { severity, text: text.into() });
    }

    /// `MAV_LANDED_STATE` for EXTENDED_SYS_STATE.
    pub fn landed_state(&self) -> LandedState {
        let descending = matches!(self.mode, Mode::Land)
            || (self.mode == Mode::Rtl && self.rtl == RtlPhase::Land)
            || (self.mode == Mode::Auto && self.item.landing);
        if !self.armed || (self.landed && self.takeoff.is_none()) {
            LandedState::OnGround
        } else if self.takeoff.is_some() {
            LandedState::Takeoff
        } else if descending {
            LandedState::Landing
        } else {
            LandedState::InAir
        }
    }

    /// Arms. `force` (param2 2989) skips the checks. `Err` carries the reason, already reported
    /// as a "PreArm: …"/"Arm: …" STATUSTEXT.
    pub fn arm(
        &mut self,
        view: &VehicleView,
        force: bool,
        settings: &Settings,
    ) -> Result<(), String> {
        if self.armed {
            return Ok(());
        }
        self.landed = view.landed;
        if !force {
            let refusal = if self.crashed {
                Some("PreArm: Crashed, reboot to reset".to_string())
            } else if settings.arming_check && !view.landed {
                Some("PreArm: Vehicle not landed".to_string())
            } else if !self.mode.allows_arming() {
                Some("Arm: Mode not armable".to_string())
            } else {
                None
            };
            if let Some(reason) = refusal {
                self.text(severity::CRITICAL, reason.clone());
                return Err(reason);
            }
        }
        self.armed = true;
        self.landed_since = self.landed.then_some(view.time_s);
        self.capture_holds(view);
        self.text(severity::INFO, "Arming motors");
        Ok(())
    }

    /// Disarms. Refused in flight unless `force` (param2 21196 or 2989).
    pub fn disarm(&mut self, force: bool) -> Result<(), String> {
        if !self.armed {
            return Ok(());
        }
        if !force && !self.landed {
            let reason = "Disarm: not landed".to_string();
            self.text(severity::WARNING, reason.clone());
            return Err(reason);
        }
        self.disarm_now("Disarming motors");
        Ok(())
    }

    fn disarm_now(&mut self, why: &str) {
        self.armed = false;
        self.takeoff = None;
        self.guided = None;
        self.mission_running = false;
        self.item = ItemProgress::default();
        self.landed_since = None;
        self.text(severity::INFO, why);
    }

    /// The vehicle hit something: report it, cut the motors, stay crashed until a reboot.
    pub fn crash(&mut self, obstacle: &str) {
        self.crashed = true;
        self.text(severity::CRITICAL, format!("Crash: collision with {obstacle}"));
        if self.armed {
            self.disarm_now("Crash: Disarming");
        }
    }

    fn capture_holds(&mut self, view: &VehicleView) {
        self.hold = view.position;
        self.hold_z = view.position[2];
        self.land_xy = [view.position[0], view.position[1]];
    }

    /// Changes mode, as DO_SET_MODE or SET_MODE ask. `Err` gives the reason.
    pub fn set_mode(
        &mut self,
        mode: Mode,
        view: &VehicleView,
        mission: &[MissionItem],
    ) -> Result<(), String> {
        if mode == Mode::Auto {
            if mission.len() <= 1 {
                let reason = "Auto: no mission".to_string();
                self.text(severity::WARNING, reason.clone());
                return Err(reason);
            }
            if self.armed && self.landed {
                let first = self.first_nav_item(mission);
                if first.map(|i| i.command) != Some(CMD_NAV_TAKEOFF) {
                    let reason = "Auto: Missing Takeoff Cmd".to_string();
                    self.text(severity::WARNING, reason.clone());
                    return Err(reason);
                }
            }
        }
        let previous = self.mode;
        self.mode = mode;
        self.capture_holds(view);
        if previous != Mode::Guided || mode != Mode::Guided {
            self.takeoff = None;
            self.guided = None;
        }
        match mode {
            Mode::Rtl => self.rtl_pending = true,
            Mode::Auto => self.start_mission(mission),
            _ => {}
        }
        Ok(())
    }

    fn start_mission(&mut self, mission: &[MissionItem]) {
        if self.mission_seq as usize >= mission.len() || self.mission_seq == 0 {
            self.mission_seq = 1;
        }
        // On the floor a mission starts from its first item, as ArduCopter restarts it.
        if self.landed {
            self.mission_seq = 1;
        }
        self.mission_running = self.armed;
        self.item = ItemProgress::default();
        self.events.push(Event::MissionCurrent(self.mission_seq));
    }

    fn first_nav_item<'a>(&self, mission: &'a [MissionItem]) -> Option<&'a MissionItem> {
        mission.iter().skip(1).find(|i| is_nav_command(i.command))
    }

    /// MISSION_START: switch to AUTO and fly the mission from `first` (ArduCopter's behaviour).
    pub fn mission_start(
        &mut self,
        view: &VehicleView,
        mission: &[MissionItem],
        first: u16,
    ) -> Result<(), String> {
        if first >= 1 && (first as usize) < mission.len() {
            self.mission_seq = first;
        }
        self.set_mode(Mode::Auto, view, mission)
    }

    /// MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT.
    pub fn set_mission_current(&mut self, seq: u16, mission: &[MissionItem]) -> Result<(), String> {
        if seq == 0 || seq as usize >= mission.len() {
            return Err(format!("no mission item {seq}"));
        }
        self.mission_seq = seq;
        self.item = ItemProgress::default();
        self.events.push(Event::MissionCurrent(seq));
        Ok(())
    }

    /// The mission was replaced or cleared: restart from its first item.
    pub fn mission_changed(&mut self, mission: &[MissionItem]) {
        self.mission_seq = 1;
        self.item = ItemProgress::default();
        if self.mode == Mode::Auto && mission.len() <= 1 {
            self.mission_running = false;
        }
    }

    /// NAV_TAKEOFF in GUIDED: armed, on the floor, `alt_m` above home.
    pub fn takeoff(&mut self, alt_m: f32, view: &VehicleView) -> Result<(), String> {
        let reason = if self.mode != Mode::Guided {
            Some("Takeoff: not in GUIDED")
        } else if !self.armed {
            Some("Takeoff: not armed")
        } else if !self.landed || self.takeoff.is_some() {
            Some("Takeoff: already flying")
        } else if !(alt_m.is_finite() && alt_m > 0.0 && alt_m <= 100.0) {
            Some("Takeoff: bad altitude")
        } else {
            None
        };
        if let Some(r) = reason {
            self.text(severity::WARNING, r);
            return Err(r.to_string());
        }
        self.takeoff = Some([view.position[0], view.position[1], self.home[2] + alt_m]);
        self.landed = false;
        self.guided = None;
        self.landed_since = None;
        Ok(())
    }

    /// A SET_POSITION_TARGET_LOCAL_NED for GUIDED, already interpreted (`Err` = refused, with the
    /// reason). Returns whether it was used. Ignored outside GUIDED and on the floor; in the takeoff
    /// climb it replaces the takeoff; a refused one stops the vehicle.
    pub fn guided_target(
        &mut self,
        target: Result<GuidedTarget, String>,
        view: &VehicleView,
    ) -> bool {
        if self.mode != Mode::Guided || !self.armed || self.landed {
            return false;
        }
        // Once off the floor a new target ends the takeoff climb, as in ArduCopter.
        self.takeoff = None;
        match target {
            Ok(target) => {
                let keep_height = match (self.guided, target) {
                    (Some(prev), GuidedTarget::Velocity { velocity, .. })
                        if velocity[2].abs() < CLIMB_DEADBAND_MPS
                            && matches!(prev.target, GuidedTarget::Velocity { velocity: p, .. } if p[2].abs() < CLIMB_DEADBAND_MPS) =>
                    {
                        prev.hold_z
                    }
                    _ => view.position[2],
                };
                self.guided =
                    Some(GuidedCommand { target, received_s: view.time_s, hold_z: keep_height });
                true
            }
            Err(reason) => {
                self.text(
                    severity::WARNING,
                    format!("Guided: setpoint refused ({reason}), stopping"),
                );
                self.stop(view);
                false
            }
        }
    }

    /// CONDITION_YAW in GUIDED: turn to `heading` (rad, ENU) and keep it until a setpoint says
    /// otherwise (ArduCopter's fixed auto-yaw). The turn rate is the controller's.
    pub fn condition_yaw(&mut self, heading: f32, view: &VehicleView) -> Result<(), String> {
        if self.mode != Mode::Guided || !self.armed || self.landed || !heading.is_finite() {
            return Err("CONDITION_YAW needs GUIDED in flight".into());
        }
        let target = match self.guided {
            Some(GuidedCommand { target: GuidedTarget::Velocity { velocity, .. }, .. }) => {
                GuidedTarget::Velocity { velocity, yaw: YawTarget::Heading(heading) }
            }
            Some(GuidedCommand { target: GuidedTarget::Position { position, .. }, .. }) => {
                GuidedTarget::Position { position, yaw: YawTarget::Heading(heading) }
            }
            None => {
                let position = self.takeoff.unwrap_or(self.hold);
                GuidedTarget::Position { position, yaw: YawTarget::Heading(heading) }
            }
        };
        let (received_s, hold_z) =
            self.guided.map_or((view.time_s, view.position[2]), |g| (g.received_s, g.hold_z));
        self.guided = Some(GuidedCommand { target, received_s, hold_z });
        Ok(())
    }

    fn stop(&mut self, view: &VehicleView) {
        self.hold = view.position;
        if let Some(GuidedCommand {
            target: GuidedTarget::Velocity { velocity, .. }, hold_z, ..
        }) = self.guided
            && velocity[2].abs() < CLIMB_DEADBAND_MPS
        {
            self.hold[2] = hold_z;
        }
        self.guided = None;
    }

    /// One autopilot step: what the vehicle should do now, and whether it should stay armed.
    pub fn update(
        &mut self,
        view: &VehicleView,
        settings: &Settings,
        mission: &[MissionItem],
    ) -> Setpoint {
        if self.rtl_pending {
            self.rtl_pending = false;
            self.rtl =
                RtlPhase::Climb { z: view.position[2].max(self.home[2] + settings.rtl_alt_m) };
        }
        if !self.armed {
            self.landed = view.landed;
            return Setpoint::still();
        }
        let climbing = self.takeoff.is_some() || (self.mode == Mode::Auto && self.mission_running);
        if self.landed && !view.landed && climbing {
            self.landed = false;
        } else if !self.landed && view.landed {
            self.landed = true;
        }
        let on_floor = self.landed
            && self.takeoff.is_none()
            && !(self.mode == Mode::Auto && self.mission_running);
        if on_floor {
            let since = *self.landed_since.get_or_insert(view.time_s);
            let landing_mode = self.mode == Mode::Land || self.mode == Mode::Rtl;
            if landing_mode {
                self.disarm_now("Landed, disarming");
                return Setpoint::still();
            }
            if settings.disarm_delay_s > 0.0
                && view.time_s - since >= settings.disarm_delay_s as f64
            {
                self.disarm_now("Auto disarmed: landed");
                return Setpoint::still();
            }
            self.capture_holds(view);
            return ground_idle();
        }
        self.landed_since = None;
        match self.mode {
            Mode::Stabilize | Mode::AltHold => Setpoint {
                horizontal: HorizontalSetpoint::World { east_mps: 0.0, north_mps: 0.0 },
                vertical: VerticalSetpoint::Altitude { metres: self.hold_z },
                yaw: YawSetpoint::Rate { rps: 0.0 },
            },
            Mode::Loiter | Mode::PosHold | Mode::Brake => hold_at(self.hold),
            Mode::Land => land_at(self.land_xy, settings),
            Mode::Guided => self.guided_setpoint(view, settings),
            Mode::Rtl => {
                let (sp, done) = self.rtl_step(view, settings);
                if done {
                    self.disarm_now("Landed, disarming");
                }
                sp
            }
            Mode::Auto => self.auto_step(view, settings, mission),
        }
    }

    fn guided_setpoint(&mut self, view: &VehicleView, settings: &Settings) -> Setpoint {
        if let Some(t) = self.takeoff {
            if view.position[2] >= t[2] - HEIGHT_TOLERANCE_M {
                self.takeoff = None;
                self.hold = t;
            } else {
                return climb_to(t);
            }
        }
        let Some(cmd) = self.guided else {
            return hold_at(self.hold);
        };
        match cmd.target {
            GuidedTarget::Velocity { velocity, yaw } => {
                if view.time_s - cmd.received_s > settings.guided_timeout_s as f64 {
                    // ArduCopter stops (velocity zero) and holds where it is.
                    self.guided = None;
                    self.hold = [view.position[0], view.position[1], cmd.hold_z];
                    if velocity[2].abs() >= CLIMB_DEADBAND_MPS {
                        self.hold[2] = view.position[2];
                    }
                    return hold_at(self.hold);
                }
                let vertical = if velocity[2].abs() < CLIMB_DEADBAND_MPS {
                    VerticalSetpoint::Altitude { metres: cmd.hold_z }
                } else {
                    VerticalSetpoint::ClimbRate { mps: velocity[2] }
                };
                Setpoint {
                    horizontal: HorizontalSetpoint::World {
                        east_mps: velocity[0],
                        north_mps: velocity[1],
                    },
                    vertical,
                    yaw: yaw_setpoint(yaw),
                }
            }
            GuidedTarget::Position { position, yaw } => Setpoint {
                horizontal: HorizontalSetpoint::Position {
                    east_m: position[0],
                    north_m: position[1],
                },
                vertical: VerticalSetpoint::Altitude { metres: position[2] },
                yaw: yaw_setpoint(yaw),
            },
        }
    }

    /// One RTL step; `true` once landed at home.
    fn rtl_step(&mut self, view: &VehicleView, settings: &Settings) -> (Setpoint, bool) {
        let home_xy = [self.home[0], self.home[1]];
        match self.rtl {
            RtlPhase::Climb { z } => {
                if view.position[2] >= z - HEIGHT_TOLERANCE_M {
                    self.rtl = RtlPhase::Return { z };
                }
                (climb_to([self.hold[0], self.hold[1], z]), false)
            }
            RtlPhase::Return { z } => {
                let d = horizontal_distance(view.position, home_xy);
                if d < settings.wp_radius_m {
                    self.rtl = RtlPhase::Land;
                }
                (fly_to([home_xy[0], home_xy[1], z], view), false)
            }
            RtlPhase::Land => (land_at(home_xy, settings), view.landed),
        }
    }

    fn auto_step(
        &mut self,
        view: &VehicleView,
        settings: &Settings,
        mission: &[MissionItem],
    ) -> Setpoint {
        if !self.mission_running {
            return hold_at(self.hold);
        }
        // Non-navigation items complete at once; bounded so a mission of nothing but those ends.
        for _ in 0..mission.len().max(1) {
            let Some(item) = mission.get(self.mission_seq as usize).copied() else {
                self.mission_running = false;
                self.text(severity::INFO, "Mission complete");
                self.hold = view.position;
                return hold_at(self.hold);
            };
            match self.fly_item(&item, view, settings) {
                Progress::Flying(sp) => return sp,
                Progress::Done { reached } => {
                    if reached {
                        self.events.push(Event::MissionItemReached(item.seq));
                    }
                    if item.command == CMD_NAV_LAND || item.command == CMD_NAV_RETURN_TO_LAUNCH {
                        self.disarm_now("Landed, disarming");
                        self.mission_running = false;
                        return Setpoint::still();
                    }
                    if item.autocontinue == 0 && is_nav_command(item.command) {
                        self.mission_running = false;
                        self.hold = view.position;
                        return hold_at(self.hold);
                    }
                    self.mission_seq += 1;
                    self.item = ItemProgress::default();
                    self.events.push(Event::MissionCurrent(self.mission_seq));
                }
            }
        }
        hold_at(self.hold)
    }

    /// The item's target in world ENU; `None` for x = y = 0 in a global frame ("here").
    fn item_target(&self, item: &MissionItem, view: &VehicleView) -> [f32; 3] {
        let z = match item.frame {
            0 | 5 => self.home[2] + (item.z - self.geo.alt_amsl_m as f32),
            1 => self.home[2] - item.z,
            _ => self.home[2] + item.z,
        };
        let xy = if is_global_frame(item.frame) {
            if item.x == 0 && item.y == 0 {
                [view.position[0], view.position[1]]
            } else {
                let [e, n] = self.geo.to_local(item.x, item.y);
                [self.home[0] + e, self.home[1] + n]
            }
        } else if item.frame == 1 {
            [self.home[0] + item.y as f32 * 1e-4, self.home[1] + item.x as f32 * 1e-4]
        } else {
            [view.position[0], view.position[1]]
        };
        [xy[0], xy[1], z]
    }

    fn fly_item(
        &mut self,
        item: &MissionItem,
        view: &VehicleView,
        settings: &Settings,
    ) -> Progress {
        let first = !self.item.started;
        self.item.started = true;
        match item.command {
            CMD_NAV_TAKEOFF => {
                if first {
                    self.landed = false;
                    let z = self.item_target(item, view)[2];
                    self.item.target =
                        [view.position[0], view.position[1], z.max(view.position[2])];
                }
                if view.position[2] >= self.item.target[2] - HEIGHT_TOLERANCE_M {
                    self.hold = self.item.target;
                    return Progress::Done { reached: true };
                }
                Progress::Flying(climb_to(self.item.target))
            }
            CMD_NAV_WAYPOINT | CMD_NAV_LOITER_TIME => {
                if first {
                    self.item.target =
                        if item.command == CMD_NAV_LOITER_TIME && item.x == 0 && item.y == 0 {
                            view.position
                        } else {
                            self.item_target(item, view)
                        };
                }
                let target = self.item.target;
                if let Some(until) = self.item.hold_until {
                    if view.time_s >= until {
                        self.hold = target;
                        return Progress::Done { reached: item.command == CMD_NAV_WAYPOINT };
                    }
                    return Progress::Flying(hold_at(target));
                }
                if distance(view.position, target) < settings.wp_radius_m {
                    let hold_s = item.params[0].max(0.0);
                    let hold_s = if hold_s.is_finite() { hold_s } else { 0.0 };
                    if item.command == CMD_NAV_WAYPOINT && hold_s > 0.0 {
                        // ArduCopter reports the waypoint when it arrives, then waits.
                        self.events.push(Event::MissionItemReached(item.seq));
                    }
                    self.item.hold_until = Some(view.time_s + hold_s as f64);
                    if hold_s == 0.0 {
                        self.hold = target;
                        return Progress::Done { reached: true };
                    }
                    return Progress::Flying(hold_at(target));
                }
                Progress::Flying(fly_to(target, view))
            }
            CMD_NAV_LAND => {
                if first {
                    let t = self.item_target(item, view);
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
            CMD_NAV_RETURN_TO_LAUNCH => {
                if first {
                    self.hold = view.position;
                    self.item.rtl = Some(RtlPhase::Climb {
                        z: view.position[2].max(self.home[2] + settings.rtl_alt_m),
                    });
                }
                let saved = self.rtl;
                self.rtl = self.item.rtl.unwrap_or(RtlPhase::Land);
                let (sp, landed) = self.rtl_step(view, settings);
                self.item.rtl = Some(self.rtl);
                self.item.landing = self.rtl == RtlPhase::Land;
                self.rtl = saved;
                if landed { Progress::Done { reached: true } } else { Progress::Flying(sp) }
            }
            other => {
                if first && !is_ignored_do_command(other) {
                    self.text(severity::INFO, format!("Mission: skipping command {other}"));
                }
                Progress::Done { reached: false }
            }
        }
    }
}

enum Progress {
    Flying(Setpoint),
    Done { reached: bool },
}

/// Climb rates under this are "hold the altitude", m/s.
const CLIMB_DEADBAND_MPS: f32 = 1e-3;

/// MAV_CMD_NAV_WAYPOINT.
pub const CMD_NAV_WAYPOINT: u16 = 16;
/// MAV_CMD_NAV_LOITER_TIME.
pub const CMD_NAV_LOITER_TIME: u16 = 19;
/// MAV_CMD_NAV_RETURN_TO_LAUNCH.
pub const CMD_NAV_RETURN_TO_LAUNCH: u16 = 20;
/// MAV_CMD_NAV_LAND.
pub const CMD_NAV_LAND: u16 = 21;
/// MAV_CMD_NAV_TAKEOFF.
pub const CMD_NAV_TAKEOFF: u16 = 22;

fn is_nav_command(command: u16) -> bool {
    // MAV_CMD ids below 95 (MAV_CMD_NAV_LAST) are navigation commands.
    command < 95
}

/// DO commands with nothing to do in the simulator (servo, relay, camera, speed changes), skipped
/// without a message.
fn is_ignored_do_command(command: u16) -> bool {
    matches!(command, 178 | 181..=184 | 200..=206)
}

fn yaw_setpoint(yaw: YawTarget) -> YawSetpoint {
    match yaw {
        YawTarget::Hold => YawSetpoint::Rate { rps: 0.0 },
        YawTarget::Heading(rad) => YawSetpoint::Heading { rad },
        YawTarget::Rate(rps) => YawSetpoint::Rate { rps },
    }
}

/// Armed on the floor: ArduCopter's spin-idle. Demanding a descent keeps the thrust low, so the vehicle
/// neither hops nor looks airborne to the land detector.
fn ground_idle() -> Setpoint {
    Setpoint {
        horizontal: HorizontalSetpoint::World { east_mps: 0.0, north_mps: 0.0 },
        vertical: VerticalSetpoint::ClimbRate { mps: -1.0 },
        yaw: YawSetpoint::Rate { rps: 0.0 },
    }
}

fn hold_at(p: [f32; 3]) -> Setpoint {
    Setpoint {
        horizontal: HorizontalSetpoint::Position { east_m: p[0], north_m: p[1] },
        vertical: VerticalSetpoint::Altitude { metres: p[2] },
        yaw: YawSetpoint::Rate { rps: 0.0 },
    }
}

fn climb_to(p: [f32; 3]) -> Setpoint {
    hold_at(p)
}

fn land_at(xy: [f32; 2], settings: &Settings) -> Setpoint {
    Setpoint {
        horizontal: HorizontalSetpoint::Position { east_m: xy[0], north_m: xy[1] },
        vertical: VerticalSetpoint::ClimbRate { mps: -settings.land_speed_mps.abs() },
        yaw: YawSetpoint::Rate { rps: 0.0 },
    }
}

/// Flies to `target` facing it while farther than a metre (ArduCopter's WP_YAW_BEHAVIOR 2).
fn fly_to(target: [f32; 3], view: &VehicleView) -> Setpoint {
    let (de, dn) = (target[0] - view.position[0], target[1] - view.position[1]);
    let yaw = if (de * de + dn * dn).sqrt() > 1.0 {
        YawSetpoint::Heading { rad: wrap_pi(dn.atan2(de)) }
    } else {
        YawSetpoint::Rate { rps: 0.0 }
    };
    Setpoint {
        horizontal: HorizontalSetpoint::Position { east_m: target[0], north_m: target[1] },
        vertical: VerticalSetpoint::Altitude { metres: target[2] },
        yaw,
    }
}

fn horizontal_distance(p: [f32; 3], xy: [f32; 2]) -> f32 {
    ((p[0] - xy[0]).powi(2) + (p[1] - xy[1]).powi(2)).sqrt()
}

fn distance(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    //! The mode machine against a point-mass "vehicle" that goes where the setpoint says: no physics,
    //! just the decisions.
    use super::*;

    const HOME: [f32; 3] = [-5.0, -5.0, 0.1];
    const DT: f64 = 0.01;

    struct PointMass {
        view: VehicleView,
    }

    impl PointMass {
        fn new() -> Self {
            Self {
                view: VehicleView {
                    time_s: 0.0,
                    position: HOME,
                    velocity: [0.0; 3],
                    yaw: 0.0,
                    landed: true,
                },
            }
        }

        /// Follows the setpoint at 1 m/s at most in each axis; "landed" on the floor.
        fn step(&mut self, sp: &Setpoint, armed: bool) {
            let v = &mut self.view;
            v.time_s += DT;
            let p = v.position;
            let (mut ve, mut vn) = match sp.horizontal {
                HorizontalSetpoint::World { east_mps, north_mps } => (east_mps, north_mps),
                HorizontalSetpoint::Body { forward_mps, left_mps } => {
                    let (s, c) = v.yaw.sin_cos();
                    (c * forward_mps - s * left_mps, s * forward_mps + c * left_mps)
                }
                HorizontalSetpoint::Position { east_m, north_m } => (east_m - p[0], north_m - p[1]),
            };
            let mut vu = match sp.vertical {
                VerticalSetpoint::Altitude { metres } => metres - p[2],
                VerticalSetpoint::ClimbRate { mps } => mps,
            };
            if !armed {
                (ve, vn, vu) = (0.0, 0.0, -1.0);
            }
            let clamp = |x: f32| x.clamp(-1.0, 1.0);
            v.velocity = [clamp(ve), clamp(vn), clamp(vu)];
            for i in 0..3 {
                v.position[i] += v.velocity[i] * DT as f32;
            }
            v.position[2] = v.position[2].max(HOME[2]);
            if let YawSetpoint::Rate { rps } = sp.yaw {
                v.yaw = wrap_pi(v.yaw + rps * DT as f32);
            }
            v.landed = v.position[2] <= HOME[2] + 1e-3 && vu <= 0.0;
        }
    }

    fn run(ap: &mut Autopilot, pm: &mut PointMass, seconds: f64, mission: &[MissionItem]) {
        let settings = Settings::default();
        for _ in 0..(seconds / DT).round() as usize {
            let sp = ap.update(&pm.view, &settings, mission);
            pm.step(&sp, ap.armed());
        }
    }

    fn texts(ap: &mut Autopilot) -> Vec<String> {
        ap.drain_events()
            .filter_map(|e| match e {
                Event::Text { text, .. } => Some(text),
                _ => None,
            })
            .collect()
    }

    fn airborne() -> (Autopilot, PointMass) {
        let mut ap = Autopilot::new(HOME, GeoOrigin::default());
        let mut pm = PointMass::new();
        ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
        ap.arm(&pm.view, false, &Settings::default()).unwrap();
        ap.takeoff(1.5, &pm.view).unwrap();
        run(&mut ap, &mut pm, 3.0, &[]);
        assert!((pm.view.position[2] - 1.6).abs() < 0.1, "{:?}", pm.view.position);
        assert!(!pm.view.landed && ap.armed());
        (ap, pm)
    }

    #[test]
    fn arming_rules() {
        let mut ap = Autopilot::new(HOME, GeoOrigin::default());
        let pm = PointMass::new();
        let s = Settings::default();
        ap.set_mode(Mode::Land, &pm.view, &[]).unwrap();
        assert!(ap.arm(&pm.view, false, &s).is_err());
        assert!(texts(&mut ap).iter().any(|t| t == "Arm: Mode not armable"));
        ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
        ap.crash("pillar-1");
        assert!(ap.arm(&pm.view, false, &s).unwrap_err().starts_with("PreArm:"));
        assert!(ap.arm(&pm.view, true, &s).is_ok(), "2989 forces");
    }

    #[test]
    fn auto_disarm_when_it_never_takes_off() {
        let mut ap = Autopilot::new(HOME, GeoOrigin::default());
        let mut pm = PointMass::new();
        ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
        ap.arm(&pm.view, false, &Settings::default()).unwrap();
        run(&mut ap, &mut pm, 9.9, &[]);
        assert!(ap.armed());
        run(&mut ap, &mut pm, 0.2, &[]);
        assert!(!ap.armed());
    }

    #[test]
    fn guided_velocity_then_timeout_holds() {
        let (mut ap, mut pm) = airborne();
        let target =
            GuidedTarget::Velocity { velocity: [0.5, 0.0, 0.0], yaw: YawTarget::Rate(0.2) };
        assert!(ap.guided_target(Ok(target), &pm.view));
        run(&mut ap, &mut pm, 2.0, &[]);
        assert!(pm.view.velocity[0] > 0.4 && pm.view.yaw > 0.3);
        let z = pm.view.position[2];
        run(&mut ap, &mut pm, 1.5, &[]); // past GUID_TIMEOUT (3 s)
        let stopped_at = pm.view.position;
        run(&mut ap, &mut pm, 2.0, &[]);
        assert!((pm.view.position[0] - stopped_at[0]).abs() < 0.05, "holds after the timeout");
        assert!((pm.view.position[2] - z).abs() < 0.05, "zero climb holds the altitude");
    }

    #[test]
    fn refused_setpoint_stops_and_says_why() {
        let (mut ap, mut pm) = airborne();
        ap.guided_target(
            Ok(GuidedTarget::Velocity { velocity: [1.0, 0.0, 0.0], yaw: YawTarget::Hold }),
            &pm.view,
        );
        run(&mut ap, &mut pm, 1.0, &[]);
        texts(&mut ap);
        assert!(!ap.guided_target(Err("velocity x is NaN".into()), &pm.view));
        assert!(texts(&mut ap).iter().any(|t| t.contains("refused") && t.contains("NaN")));
        let x = pm.view.position[0];
        run(&mut ap, &mut pm, 2.0, &[]);
        assert!((pm.view.position[0] - x).abs() < 0.05);
    }

    #[test]
    fn setpoints_are_ignored_on_the_floor_and_outside_guided() {
        let mut ap = Autopilot::new(HOME, GeoOrigin::default());
        let pm = PointMass::new();
        ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
        ap.arm(&pm.view, false, &Settings::default()).unwrap();
        let t = GuidedTarget::Velocity { velocity: [1.0, 0.0, 0.0], yaw: YawTarget::Hold };
        assert!(!ap.guided_target(Ok(t), &pm.view), "on the floor");
        let (mut ap, pm) = airborne();
        ap.set_mode(Mode::Loiter, &pm.view, &[]).unwrap();
        assert!(!ap.guided_target(Ok(t), &pm.view), "in LOITER");
    }

    #[test]
    fn land_and_rtl_end_disarmed_on_the_floor() {
        let (mut ap, mut pm) = airborne();
        ap.set_mode(Mode::Land, &pm.view, &[]).unwrap();
        run(&mut ap, &mut pm, 6.0, &[]);
        assert!(!ap.armed() && pm.view.landed);

        let (mut ap, mut pm) = airborne();
        ap.guided_target(
            Ok(GuidedTarget::Position { position: [-2.0, -3.0, 1.6], yaw: YawTarget::Hold }),
            &pm.view,
        );
        run(&mut ap, &mut pm, 5.0, &[]);
        ap.set_mode(Mode::Rtl, &pm.view, &[]).unwrap();
        run(&mut ap, &mut pm, 15.0, &[]);
        assert!(!ap.armed());
        assert!(
            (pm.view.position[0] - HOME[0]).abs() < 0.5
                && (pm.view.position[1] - HOME[1]).abs() < 0.5
        );
    }

    fn item(seq: u16, command: u16, x: i32, y: i32, z: f32) -> MissionItem {
        MissionItem {
            seq,
            command,
            frame: 3,
            params: [0.0; 4],
            x,
            y,
            z,
            current: 0,
            autocontinue: 1,
            mission_type: 0,
            target_system: 0,
            target_component: 0,
        }
    }

    #[test]
    fn auto_flies_takeoff_waypoint_land() {
        let geo = GeoOrigin::default();
        let (lat, lon) = geo.to_global([2.0, 1.0]);
        let mission = [
            super::super::mission::home_item(&geo),
            item(1, CMD_NAV_TAKEOFF, 0, 0, 1.5),
            item(2, CMD_NAV_WAYPOINT, lat, lon, 1.0),
            item(3, 183, 0, 0, 0.0), // DO_SET_SERVO: done at once
            item(4, CMD_NAV_LAND, 0, 0, 0.0),
        ];
        let mut ap = Autopilot::new(HOME, geo);
        let mut pm = PointMass::new();
        assert!(ap.set_mode(Mode::Auto, &pm.view, &mission[..1]).is_err(), "no mission");
        ap.set_mode(Mode::Guided, &pm.view, &mission).unwrap();
        ap.arm(&pm.view, false, &Settings::default()).unwrap();
        ap.set_mode(Mode::Auto, &pm.view, &mission).unwrap();
        run(&mut ap, &mut pm, 20.0, &mission);
        let reached: Vec<u16> = ap
            .drain_events()
            .filter_map(|e| if let Event::MissionItemReached(s) = e { Some(s) } else { None })
            .collect();
        assert_eq!(reached, vec![1, 2, 4]);
        assert!(!ap.armed(), "the LAND item disarms");
        assert!((pm.view.position[0] - (HOME[0] + 2.0)).abs() < 0.5, "{:?}", pm.view.position);
        assert!((pm.view.position[1] - (HOME[1] + 1.0)).abs() < 0.5);
    }

    #[test]
    fn auto_on_the_floor_needs_a_takeoff_first() {
        let geo = GeoOrigin::default();
        let mission =
            [super::super::mission::home_item(&geo), item(1, CMD_NAV_WAYPOINT, 0, 0, 1.0)];
        let mut ap = Autopilot::new(HOME, geo);
        let pm = PointMass::new();
        ap.set_mode(Mode::Guided, &pm.view, &mission).unwrap();
        ap.arm(&pm.view, false, &Settings::default()).unwrap();
        assert_eq!(
            ap.set_mode(Mode::Auto, &pm.view, &mission).unwrap_err(),
            "Auto: Missing Takeoff Cmd"
        );
    }

    #[test]
    fn crash_disarms_and_reports_the_obstacle() {
        let (mut ap, _pm) = airborne();
        texts(&mut ap);
        ap.crash("north wall");
        assert!(!ap.armed() && ap.crashed());
        assert!(texts(&mut ap).iter().any(|t| t.contains("collision with north wall")));
    }

    #[test]
    fn condition_yaw_turns_and_holds_position() {
        let (mut ap, mut pm) = airborne();
        let start = pm.view.position;
        ap.condition_yaw(1.0, &pm.view).unwrap();
        let settings = Settings::default();
        for _ in 0..300 {
            let sp = ap.update(&pm.view, &settings, &[]);
            assert_eq!(sp.yaw, YawSetpoint::Heading { rad: 1.0 });
            pm.step(&sp, ap.armed());
        }
        assert!((pm.view.position[0] - start[0]).abs() < 0.05);
        ap.set_mode(Mode::Loiter, &pm.view, &[]).unwrap();
        assert!(ap.condition_yaw(1.0, &pm.view).is_err());
    }

    #[test]
    fn mode_numbers_round_trip() {
        for n in 0..30 {
            if let Some(m) = Mode::from_number(n) {
                assert_eq!(m.number(), n);
            }
        }
        assert_eq!(Mode::from_number(4), Some(Mode::Guided));
        assert_eq!(Mode::from_number(1), None);
    }
}
