//! What the autopilot takes and gives: the vehicle as it sees it, its settings, its modes and the
//! events it raises. Plain values; the MAVLink front end maps them to and from the wire.

use super::avoid::AvoidConfig;
use super::fence::FenceConfig;

/// ArduCopter flight modes this vehicle flies (the front end maps them to `custom_mode` numbers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    /// Without an RC link: holds altitude and levels (like ALT_HOLD with centred sticks).
    Stabilize,
    /// Holds altitude, zero horizontal velocity demand.
    AltHold,
    /// Flies the mission.
    Auto,
    /// Flies MAVLink targets (takeoff, SET_POSITION_TARGET_LOCAL_NED).
    Guided,
    /// Holds position.
    Loiter,
    /// Climbs to RTL_ALT, returns home, lands.
    Rtl,
    /// Descends at LAND_SPEED and disarms on the floor.
    Land,
    /// Holds position (as LOITER without sticks).
    PosHold,
    /// Stops and holds position.
    Brake,
}

impl Mode {
    /// Whether arming is allowed in this mode (ArduCopter's `allows_arming`, AUTO_OPTIONS = 0).
    pub fn allows_arming(self) -> bool {
        !matches!(self, Mode::Auto | Mode::Rtl | Mode::Land | Mode::Brake)
    }
}

/// How serious a status text is (the front end sends it as `MAV_SEVERITY`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// Crashes and refused arming.
    Critical,
    /// Refused commands and setpoints.
    Warning,
    /// Fence breaches (ArduPilot sends them as NOTICE).
    Notice,
    /// Arming, disarming, mission progress.
    Info,
}

/// Something the MAVLink layer should tell the ground stations.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A STATUSTEXT.
    Text {
        /// How serious.
        severity: Severity,
        /// The text (cut to 50 bytes on the wire).
        text: String,
    },
    /// MISSION_ITEM_REACHED for this sequence number.
    MissionItemReached(u16),
    /// The current mission item changed (MISSION_CURRENT).
    MissionCurrent(u16),
    /// Home moved (DO_SET_HOME, or arming elsewhere): mission item 0 follows it.
    HomeMoved,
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
    /// FENCE_*: the geofence.
    pub fence: FenceConfig,
    /// PRX1_TYPE, AVOID_*: simple avoidance.
    pub avoid: AvoidConfig,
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
            fence: FenceConfig::default(),
            avoid: AvoidConfig::default(),
        }
    }
}

/// Where the vehicle is between floor and flight (EXTENDED_SYS_STATE's landed state).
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

/// State every mode reads and writes: the origin and home, what is held, the land detector's
/// latch, and the events raised since they were last taken.
#[derive(Debug, Clone)]
pub(super) struct Core {
    /// The local origin (ArduPilot's EKF origin): the spawn on the floor, world ENU, m. The
    /// LOCAL_NED frames and latitude/longitude are measured from it; it never moves.
    pub origin: [f32; 3],
    /// Home, world ENU, m: where RTL returns, what heights "above home" and the circle fence are
    /// measured from. The origin at boot; arming moves it to where the vehicle arms unless
    /// DO_SET_HOME has locked it, as in ArduCopter.
    pub home: [f32; 3],
    /// DO_SET_HOME set home: arming leaves it where it is.
    pub home_locked: bool,
    /// Position (and height) held in LOITER, BRAKE, POSHOLD, GUIDED without a target, and where
    /// a mission stopped.
    pub hold: [f32; 3],
    /// ArduCopter's `land_complete`: set by the land detector, cleared only by a takeoff, so the
    /// spin-up on arming cannot make the vehicle look airborne.
    pub landed: bool,
    /// Raised, not yet taken.
    pub events: Vec<Event>,
}

impl Core {
    /// On the floor at `origin`, which is also home, nothing raised.
    pub fn new(origin: [f32; 3]) -> Self {
        Self {
            origin,
            home: origin,
            home_locked: false,
            hold: origin,
            landed: true,
            events: Vec::new(),
        }
    }

    /// Raises a status text.
    pub fn text(&mut self, severity: Severity, text: impl Into<String>) {
        self.events.push(Event::Text { severity, text: text.into() });
    }
}
