//! The mode machine: arming and its checks, mode changes, the land detector's latch,
//! auto-disarm, crashes, and one step of whichever mode flies.

use super::avoid::{self, ProximityScan};
use super::fence::{
    Fence, FenceAction, FenceConfig, FencePosition, FenceStatus, GIVE_UP_DISTANCE_M,
};
use super::fence_zones::FenceZones;
use super::guided::{Guided, GuidedTarget};
use super::mission::{Auto, Executor, MissionCommand, NavItem, first_nav_item};
use super::rtl::Rtl;
use super::setpoints::{ground_idle, hold_at, land_at};
use super::types::{Core, Event, LandedState, Mode, Settings, Severity, VehicleView};
use crate::vehicle::{HorizontalSetpoint, Setpoint, VerticalSetpoint, YawSetpoint};

/// The mode machine.
#[derive(Debug, Clone)]
pub struct Autopilot {
    mode: Mode,
    armed: bool,
    crashed: bool,
    core: Core,
    /// Height held in STABILIZE and ALT_HOLD.
    hold_z: f32,
    land_xy: [f32; 2],
    guided: Guided,
    rtl: Rtl,
    /// RTL was entered; its climb height is set on the next update, where settings are known.
    rtl_pending: bool,
    mission: Executor,
    /// When the vehicle last came to rest on the floor armed (or was armed there), s.
    landed_since: Option<f64>,
    /// DO_CHANGE_SPEED's horizontal speed for this mode's position moves, m/s (`None`:
    /// WPNAV_SPEED); forgotten at the next mode change, as Copter's modes start from WPNAV_SPEED.
    position_speed: Option<f32>,
    /// The geofence's breaches.
    fence: Fence,
    /// The proximity sensor's last scan (OBSTACLE_DISTANCE), for simple avoidance.
    proximity: ProximityScan,
}

impl Autopilot {
    /// Disarmed in STABILIZE on the floor at `home` (world ENU, m), which is also the local origin
    /// for good.
    pub fn new(home: [f32; 3]) -> Self {
        Self {
            mode: Mode::Stabilize,
            armed: false,
            crashed: false,
            core: Core::new(home),
            hold_z: home[2],
            land_xy: [home[0], home[1]],
            guided: Guided::default(),
            rtl: Rtl::Land,
            rtl_pending: false,
            mission: Executor::default(),
            landed_since: None,
            position_speed: None,
            fence: Fence::default(),
            proximity: ProximityScan::default(),
        }
    }

    /// Back to the state of [`Autopilot::new`] (a reboot), keeping the mode as ArduPilot keeps it
    /// only through INITIAL_MODE: STABILIZE. The fence's zones are the front end's to give again
    /// ([`Autopilot::fence_changed`]), as the mission is.
    pub fn reboot(&mut self, home: [f32; 3]) {
        *self = Self::new(home);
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
        self.core.landed
    }

    /// Home, world ENU, m (RTL's destination; heights above home are measured from it).
    pub fn home(&self) -> [f32; 3] {
        self.core.home
    }

    /// The local origin (ArduPilot's EKF origin), world ENU, m: the LOCAL_NED frames and
    /// latitude/longitude are measured from it. Home at boot; it never moves.
    pub fn origin(&self) -> [f32; 3] {
        self.core.origin
    }

    /// DO_SET_HOME: home is now `home` (world ENU, m), and stays there through later arming.
    pub fn set_home(&mut self, home: [f32; 3]) {
        self.core.home = home;
        self.core.home_locked = true;
        self.core.events.push(Event::HomeMoved);
    }

    /// The mission item AUTO flies next (1-based; 0 is home).
    pub fn mission_seq(&self) -> u16 {
        self.mission.seq
    }

    /// Whether AUTO is flying the mission now.
    pub fn mission_running(&self) -> bool {
        self.mission.running
    }

    /// The fence's status under `cfg` (SYS_STATUS, FENCE_STATUS).
    pub fn fence_status(&self, cfg: &FenceConfig) -> FenceStatus {
        self.fence.status(cfg)
    }

    /// Takes the events raised since the last call.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, Event> {
        self.core.events.drain(..)
    }

    /// A proximity sensor's scan arrived (its `received_s` the time now).
    pub fn on_proximity(&mut self, scan: ProximityScan) {
        self.proximity = scan;
    }

    /// What GUIDED flies now (world ENU; see [`Guided::target`]), `None` outside GUIDED.
    pub fn guided_now(&self) -> Option<GuidedTarget> {
        (self.mode == Mode::Guided).then(|| self.guided.target(self.core.hold))
    }

    /// The landed state (EXTENDED_SYS_STATE).
    pub fn landed_state(&self) -> LandedState {
        let descending = matches!(self.mode, Mode::Land)
            || (self.mode == Mode::Rtl && self.rtl == Rtl::Land)
            || (self.mode == Mode::Auto && self.mission.landing());
        if !self.armed || (self.core.landed && !self.guided.taking_off()) {
            LandedState::OnGround
        } else if self.guided.taking_off() {
            LandedState::Takeoff
        } else if descending {
            LandedState::Landing
        } else {
            LandedState::InAir
        }
    }

    /// Arms. `force` skips the checks. `Err` carries the reason, already reported as a
    /// "PreArm: …"/"Arm: …" status text.
    pub fn arm(
        &mut self,
        view: &VehicleView,
        force: bool,
        settings: &Settings,
    ) -> Result<(), String> {
        if self.armed {
            return Ok(());
        }
        self.core.landed = view.landed;
        if !force {
            let refusal = if self.crashed {
                Some("PreArm: Crashed, reboot to reset".to_string())
            } else if settings.arming_check && !view.landed {
                Some("PreArm: Vehicle not landed".to_string())
            } else if !self.mode.allows_arming() {
                Some("Arm: Mode not armable".to_string())
            } else if settings.arming_check
                && settings.avoid.sensor
                && !self.proximity.is_fresh(view.time_s)
            {
                // ArduPilot's AP_Proximity pre-arm check: a configured sensor must be reporting.
                Some("PreArm: PRX1: No Data".to_string())
            } else {
                let fence = self.fence.prearm(&settings.fence).filter(|_| settings.arming_check);
                fence.map(|r| format!("PreArm: {r}"))
            };
            if let Some(reason) = refusal {
                self.core.text(Severity::Critical, reason.clone());
                return Err(reason);
            }
        }
        self.armed = true;
        // ArduCopter's arming moves home to where the vehicle is, unless DO_SET_HOME locked it.
        if !self.core.home_locked && self.core.home != view.position {
            self.core.home = view.position;
            self.core.events.push(Event::HomeMoved);
        }
        self.landed_since = self.core.landed.then_some(view.time_s);
        self.capture_holds(view);
        self.core.text(Severity::Info, "Arming motors");
        Ok(())
    }

    /// Disarms. Refused in flight unless `force`.
    pub fn disarm(&mut self, force: bool) -> Result<(), String> {
        if !self.armed {
            return Ok(());
        }
        if !force && !self.core.landed {
            let reason = "Disarm: not landed".to_string();
            self.core.text(Severity::Warning, reason.clone());
            return Err(reason);
        }
        self.disarm_now("Disarming motors");
        Ok(())
    }

    fn disarm_now(&mut self, why: &str) {
        self.armed = false;
        self.guided.clear();
        self.mission.stop();
        self.landed_since = None;
        self.core.text(Severity::Info, why);
    }

    /// The vehicle hit something: report it, cut the motors, stay crashed until a reboot.
    pub fn crash(&mut self, obstacle: &str) {
        self.crashed = true;
        self.core.text(Severity::Critical, format!("Crash: collision with {obstacle}"));
        if self.armed {
            self.disarm_now("Crash: Disarming");
        }
    }

    fn capture_holds(&mut self, view: &VehicleView) {
        self.core.hold = view.position;
        self.hold_z = view.position[2];
        self.land_xy = [view.position[0], view.position[1]];
    }

    /// Changes mode, as DO_SET_MODE or SET_MODE ask. `Err` gives the reason.
    pub fn set_mode(
        &mut self,
        mode: Mode,
        view: &VehicleView,
        mission: &[MissionCommand],
    ) -> Result<(), String> {
        if mode == Mode::Auto {
            if mission.len() <= 1 {
                let reason = "Auto: no mission".to_string();
                self.core.text(Severity::Warning, reason.clone());
                return Err(reason);
            }
            if self.armed
                && self.core.landed
                && !matches!(first_nav_item(mission), Some(c) if matches!(c.item, NavItem::Takeoff { .. }))
            {
                let reason = "Auto: Missing Takeoff Cmd".to_string();
                self.core.text(Severity::Warning, reason.clone());
                return Err(reason);
            }
        }
        let previous = self.mode;
        self.mode = mode;
        self.capture_holds(view);
        if previous != Mode::Guided || mode != Mode::Guided {
            self.guided.clear();
        }
        if previous != mode {
            self.position_speed = None;
        }
        match mode {
            Mode::Rtl => self.rtl_pending = true,
            Mode::Auto => self.mission.start(mission, self.armed, self.core.landed, &mut self.core),
            _ => {}
        }
        Ok(())
    }

    /// MISSION_START: switch to AUTO and fly the mission from `first` (ArduCopter's behaviour).
    pub fn mission_start(
        &mut self,
        view: &VehicleView,
        mission: &[MissionCommand],
        first: u16,
    ) -> Result<(), String> {
        if first >= 1 && (first as usize) < mission.len() {
            self.mission.seq = first;
        }
        self.set_mode(Mode::Auto, view, mission)
    }

    /// MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT.
    pub fn set_mission_current(
        &mut self,
        seq: u16,
        mission: &[MissionCommand],
    ) -> Result<(), String> {
        self.mission.set_current(seq, mission, &mut self.core)
    }

    /// The mission was replaced or cleared: restart from its first item.
    pub fn mission_changed(&mut self, mission: &[MissionCommand]) {
        self.mission.changed(mission, self.mode == Mode::Auto);
    }

    /// The uploaded fence's zones changed (an empty set: cleared); the next check uses them.
    pub fn fence_changed(&mut self, zones: &FenceZones) {
        self.fence.set_zones(zones.clone());
    }

    /// The fence's zones checked now.
    pub fn fence_zones(&self) -> &FenceZones {
        self.fence.zones()
    }

    /// NAV_TAKEOFF in GUIDED: armed, on the floor, `alt_m` above home.
    pub fn takeoff(&mut self, alt_m: f32, view: &VehicleView) -> Result<(), String> {
        let reason = if self.mode != Mode::Guided {
            Some("Takeoff: not in GUIDED")
        } else if !self.armed {
            Some("Takeoff: not armed")
        } else if !self.core.landed || self.guided.taking_off() {
            Some("Takeoff: already flying")
        } else if !(alt_m.is_finite() && alt_m > 0.0 && alt_m <= 100.0) {
            Some("Takeoff: bad altitude")
        } else {
            None
        };
        if let Some(r) = reason {
            self.core.text(Severity::Warning, r);
            return Err(r.to_string());
        }
        self.guided.start_takeoff([view.position[0], view.position[1], self.core.home[2] + alt_m]);
        self.core.landed = false;
        self.landed_since = None;
        Ok(())
    }

    /// A GUIDED target, already interpreted (`Err` = refused, with the reason). Returns whether
    /// it was used. Ignored outside GUIDED and on the floor; in the takeoff climb it replaces the
    /// takeoff; a refused one stops the vehicle.
    pub fn guided_target(
        &mut self,
        target: Result<GuidedTarget, String>,
        view: &VehicleView,
    ) -> bool {
        if self.mode != Mode::Guided || !self.armed || self.core.landed {
            return false;
        }
        // Once off the floor a new target ends the takeoff climb, as in ArduCopter.
        self.guided.end_takeoff();
        match target {
            Ok(target) => {
                self.guided.set_target(target, view);
                true
            }
            Err(reason) => {
                self.core.text(
                    Severity::Warning,
                    format!("Guided: setpoint refused ({reason}), stopping"),
                );
                self.core.hold = self.guided.stop(view);
                false
            }
        }
    }

    /// CONDITION_YAW in GUIDED: turn to `heading` (rad, ENU) and keep it until a setpoint says
    /// otherwise (ArduCopter's fixed auto-yaw). The turn rate is the controller's.
    pub fn condition_yaw(&mut self, heading: f32, view: &VehicleView) -> Result<(), String> {
        if self.mode != Mode::Guided || !self.armed || self.core.landed || !heading.is_finite() {
            return Err("CONDITION_YAW needs GUIDED in flight".into());
        }
        self.guided.face(heading, view, self.core.hold);
        Ok(())
    }

    /// DO_CHANGE_SPEED: GUIDED's, AUTO's and RTL's position moves fly at up to `mps` (m/s, in
    /// place of WPNAV_SPEED) until the mode changes. Other modes refuse it, as Copter's do
    /// (`set_speed_xy`).
    pub fn set_position_speed(&mut self, mps: f32) -> Result<(), String> {
        if !(mps.is_finite() && mps > 0.0) {
            return Err(format!("speed {mps} m/s is not a positive number"));
        }
        if !Self::takes_speed(self.mode) {
            return Err("Change speed: only in GUIDED, AUTO or RTL".into());
        }
        self.position_speed = Some(mps);
        Ok(())
    }

    /// The horizontal speed limit of position moves now, m/s, when DO_CHANGE_SPEED set one
    /// (`None`: WPNAV_SPEED).
    pub fn position_speed_mps(&self) -> Option<f32> {
        self.position_speed.filter(|_| Self::takes_speed(self.mode))
    }

    /// The modes whose position moves DO_CHANGE_SPEED sets.
    fn takes_speed(mode: Mode) -> bool {
        matches!(mode, Mode::Guided | Mode::Auto | Mode::Rtl)
    }

    /// One autopilot step: what the vehicle should do now (disarming when it is done).
    pub fn update(
        &mut self,
        view: &VehicleView,
        settings: &Settings,
        mission: &[MissionCommand],
    ) -> Setpoint {
        self.fence_check(view, settings, mission);
        if self.rtl_pending {
            self.rtl_pending = false;
            self.rtl = Rtl::start(view.position[2], self.core.home, settings);
        }
        if !self.armed {
            self.core.landed = view.landed;
            return Setpoint::still();
        }
        let auto_running = self.mode == Mode::Auto && self.mission.running;
        let climbing = self.guided.taking_off() || auto_running;
        if self.core.landed && !view.landed && climbing {
            self.core.landed = false;
        } else if !self.core.landed && view.landed {
            self.core.landed = true;
        }
        if self.core.landed && !self.guided.taking_off() && !auto_running {
            return self.on_floor(view, settings);
        }
        self.landed_since = None;
        match self.mode {
            Mode::Stabilize | Mode::AltHold => Setpoint {
                horizontal: HorizontalSetpoint::World { east_mps: 0.0, north_mps: 0.0 },
                vertical: VerticalSetpoint::Altitude { metres: self.hold_z },
                yaw: YawSetpoint::Rate { rps: 0.0 },
            },
            Mode::Loiter | Mode::PosHold | Mode::Brake => hold_at(self.core.hold),
            Mode::Land => land_at(self.land_xy, settings),
            Mode::Guided => {
                let mut sp = self.guided.setpoint(view, settings, &mut self.core.hold);
                // Simple avoidance acts on GUIDED's velocity control only, as in ArduCopter.
                let velocity = match sp.horizontal {
                    HorizontalSetpoint::World { east_mps, north_mps }
                    | HorizontalSetpoint::WorldAccel { east_mps, north_mps, .. } => {
                        Some([east_mps, north_mps])
                    }
                    _ => None,
                };
                if let Some(velocity) = velocity {
                    let limited = avoid::limit_velocity(
                        velocity,
                        view.yaw,
                        &self.proximity,
                        &settings.avoid,
                        view.time_s,
                    );
                    // A limited velocity is flown alone: feeding the turn forward would carry
                    // the vehicle past the limit.
                    if limited != velocity {
                        sp.horizontal = HorizontalSetpoint::World {
                            east_mps: limited[0],
                            north_mps: limited[1],
                        };
                    }
                }
                sp
            }
            Mode::Rtl => {
                let (sp, done) = self.rtl.step(view, self.core.home, self.core.hold, settings);
                if done {
                    self.disarm_now("Landed, disarming");
                }
                sp
            }
            Mode::Auto => match self.mission.step(&mut self.core, mission, view, settings) {
                Auto::Fly(sp) => sp,
                Auto::Hold => hold_at(self.core.hold),
                Auto::Landed => {
                    self.disarm_now("Landed, disarming");
                    Setpoint::still()
                }
            },
        }
    }

    /// ArduCopter's `fence_check`: checks the fence (armed or not, so the pre-arm check sees a
    /// breach; the minimum altitude is off while landing, landed or disarmed); armed, a new breach
    /// is reported in the air and acted on: on the floor it disarms, more than
    /// [`GIVE_UP_DISTANCE_M`] outside it lands, otherwise FENCE_ACTION. Back inside, "Fence breach
    /// cleared".
    fn fence_check(&mut self, view: &VehicleView, settings: &Settings, mission: &[MissionCommand]) {
        let (home, origin) = (self.core.home, self.core.origin);
        let at = FencePosition {
            offset_m: [view.position[0] - home[0], view.position[1] - home[1]],
            from_origin_m: [view.position[0] - origin[0], view.position[1] - origin[1]],
            altitude_m: view.position[2] - home[2],
            landing_or_landed: !self.armed
                || self.core.landed
                || self.landed_state() == LandedState::Landing,
        };
        let was = self.fence.breached().any();
        let checked = self.fence.check(&settings.fence, at, view.time_s);
        if let Some(change) = checked.floor {
            self.core.text(Severity::Notice, change.text());
        }
        let fresh = checked.fresh;
        if !self.armed {
            return;
        }
        if !fresh.any() {
            if was && !self.fence.breached().any() && !self.core.landed {
                self.core.text(Severity::Notice, "Fence breach cleared");
            }
            return;
        }
        if !self.core.landed {
            self.core.text(Severity::Notice, format!("{} breached", fresh.names()));
        }
        let action = settings.fence.action;
        if action == FenceAction::ReportOnly {
            return;
        }
        if self.core.landed {
            self.disarm_now("Disarming motors");
            return;
        }
        let mode = if self.fence.breach_distance(fresh) > GIVE_UP_DISTANCE_M {
            Mode::Land
        } else {
            match action {
                FenceAction::Rtl | FenceAction::SmartRtlOrRtl => Mode::Rtl,
                FenceAction::Brake => Mode::Brake,
                FenceAction::Land | FenceAction::SmartRtlOrLand | FenceAction::ReportOnly => {
                    Mode::Land
                }
            }
        };
        // Entering the mode it is already in changes nothing, as in ArduCopter; these modes
        // cannot refuse, so there is no fall-back to LAND.
        if self.mode != mode {
            let _ = self.set_mode(mode, view, mission);
        }
    }

    /// Armed on the floor: LAND and RTL disarm at once, others after DISARM_DELAY; until then
    /// the spin-idle.
    fn on_floor(&mut self, view: &VehicleView, settings: &Settings) -> Setpoint {
        let since = *self.landed_since.get_or_insert(view.time_s);
        if self.mode == Mode::Land || self.mode == Mode::Rtl {
            self.disarm_now("Landed, disarming");
            return Setpoint::still();
        }
        if settings.disarm_delay_s > 0.0 && view.time_s - since >= settings.disarm_delay_s as f64 {
            self.disarm_now("Auto disarmed: landed");
            return Setpoint::still();
        }
        self.capture_holds(view);
        ground_idle()
    }
}
