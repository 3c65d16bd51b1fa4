//! The parameter table: ArduCopter names and units where ArduCopter has the parameter, `SIM_*`
//! for the simulator's own (as ArduPilot's SITL does). Every parameter here changes behaviour or,
//! for the links' (see [`link_params`](super::link_params)), takes only the values that are true
//! of this SITL; there are no placeholders. The table is [`DEFS`] followed by
//! [`link_params::DEFS`](super::link_params::DEFS), in PARAM_VALUE index order.
//!
//! Values travel as floats (PARAM_VALUE `param_value`, ArduPilot's "PARAM_FLOAT" encoding: an
//! INT16 parameter of 3000 is sent as 3000.0). A PARAM_SET is rounded for integer parameters and
//! clamped to the parameter's range; the PARAM_VALUE sent back carries what was stored.

use mavlink::dialects::ardupilotmega::MavParamType;

use crate::sensors::NoiseConfig;
use crate::vehicle::ControllerGains;

use super::autopilot::{AvoidBehaviour, AvoidConfig, FenceAction, FenceConfig, Settings};
use super::link_params::{self, LinkParam};

/// How a parameter is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    /// 8-bit integer.
    Int8,
    /// 16-bit integer.
    Int16,
    /// 32-bit integer.
    Int32,
    /// 32-bit float.
    Real32,
}

impl ParamType {
    /// Its `MAV_PARAM_TYPE` (PARAM_VALUE's `param_type`).
    pub fn mav_type(self) -> MavParamType {
        match self {
            ParamType::Int8 => MavParamType::MAV_PARAM_TYPE_INT8,
            ParamType::Int16 => MavParamType::MAV_PARAM_TYPE_INT16,
            ParamType::Int32 => MavParamType::MAV_PARAM_TYPE_INT32,
            ParamType::Real32 => MavParamType::MAV_PARAM_TYPE_REAL32,
        }
    }
}

/// One parameter's definition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamDef {
    /// Name, at most 16 ASCII characters.
    pub name: &'static str,
    /// Storage type.
    pub kind: ParamType,
    /// Smallest value stored.
    pub min: f32,
    /// Largest value stored.
    pub max: f32,
    /// Unit and meaning, for docs and `--help`.
    pub doc: &'static str,
}

/// Why a PARAM_SET was not applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter has that name.
    #[error("unknown parameter \"{0}\"")]
    Unknown(String),
    /// NaN or infinite.
    #[error("{name}: value {value} is not a finite number")]
    NotFinite {
        /// Parameter name.
        name: String,
        /// Value sent.
        value: f32,
    },
    /// A value this SITL cannot honour.
    #[error("{name} {value} refused: {reason}")]
    Refused {
        /// Parameter name.
        name: String,
        /// Value sent.
        value: f32,
        /// Why.
        reason: String,
    },
}

macro_rules! params {
    ($($id:ident = $name:literal, $kind:ident, $min:expr, $max:expr, $doc:literal;)*) => {
        /// Index of each parameter in [`DEFS`].
        #[allow(non_camel_case_types, missing_docs)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[repr(usize)]
        pub enum Id { $($id,)* }
        /// Every parameter, in PARAM_VALUE index order.
        pub const DEFS: &[ParamDef] = &[
            $(ParamDef { name: $name, kind: ParamType::$kind, min: $min, max: $max, doc: $doc },)*
        ];
    };
}

params! {
    ANGLE_MAX = "ANGLE_MAX", Int16, 1000.0, 8000.0, "largest tilt, centidegrees";
    ARMING_CHECK = "ARMING_CHECK", Int32, 0.0, 1.0, "pre-arm checks: 1 on, 0 off";
    ATC_RATE_Y_MAX = "ATC_RATE_Y_MAX", Real32, 1.0, 1080.0, "largest yaw rate, deg/s";
    DISARM_DELAY = "DISARM_DELAY", Int8, 0.0, 127.0, "armed on the floor this long disarms, s (0 = never)";
    GUID_TIMEOUT = "GUID_TIMEOUT", Real32, 0.1, 5.0, "GUIDED velocity target lifetime, s";
    LAND_SPEED = "LAND_SPEED", Int16, 30.0, 200.0, "final descent rate, cm/s";
    RTL_ALT = "RTL_ALT", Int32, 30.0, 300_000.0, "lowest RTL return altitude, cm above home";
    WPNAV_RADIUS = "WPNAV_RADIUS", Real32, 5.0, 1000.0, "waypoint reached within, cm";
    WPNAV_SPEED = "WPNAV_SPEED", Real32, 10.0, 2000.0, "largest horizontal speed, cm/s";
    WPNAV_SPEED_DN = "WPNAV_SPEED_DN", Real32, 10.0, 500.0, "largest descent rate, cm/s";
    WPNAV_SPEED_UP = "WPNAV_SPEED_UP", Real32, 10.0, 1000.0, "largest climb rate, cm/s";
    SIM_SPEEDUP = "SIM_SPEEDUP", Real32, 0.01, 1000.0, "simulated seconds per wall second";
    SIM_CAM_RATE = "SIM_CAM_RATE", Real32, 0.0, 100.0, "depth frames per simulated second (0 = off)";
    SIM_DEPTH_STD = "SIM_DEPTH_STD", Real32, 0.0, 1.0, "depth noise std dev at 1 m, m";
    SIM_DEPTH_DROP = "SIM_DEPTH_DROP", Real32, 0.0, 1.0, "probability a depth pixel has no data (sent as 0, invalid)";
    SIM_DEPTH_LAT = "SIM_DEPTH_LAT", Int8, 0.0, 10.0, "depth latency, frames (up to the startup value)";
    SIM_DEPTH_FAIL = "SIM_DEPTH_FAIL", Int8, 0.0, 1.0, "1 = depth camera failed: no frames, unhealthy";
    SIM_LIDAR_STD = "SIM_LIDAR_STD", Real32, 0.0, 1.0, "lidar range noise std dev, m";
    SIM_LIDAR_FAIL = "SIM_LIDAR_FAIL", Int8, 0.0, 1.0, "1 = lidar failed: no DISTANCE_SENSOR, unhealthy";
    SIM_DEPTH_BLANK = "SIM_DEPTH_BLANK", Int8, 0.0, 1.0, "1 = every depth pixel sent is 0.0 (no data: a covered lens)";
    SIM_DEPTH_FREEZE = "SIM_DEPTH_FREEZE", Int8, 0.0, 1.0, "1 = depth frames repeat the pixels of the last one before (new counters, times)";
    SIM_DEPTH_LOSS = "SIM_DEPTH_LOSS", Real32, 0.0, 1.0, "share of depth frames lost at random (the counter still advances)";
    SIM_DEPTH_DELAY = "SIM_DEPTH_DELAY", Int16, 0.0, 2000.0, "depth frames delivered this late, ms of simulated time (stamped when taken)";
    SIM_LINK_LOSS = "SIM_LINK_LOSS", Real32, 0.0, 1.0, "share of MAVLink frames lost, both ways, on the SIM_LINK_MASK links";
    SIM_LINK_CUT = "SIM_LINK_CUT", Real32, 0.0, 600.0, "SIM_LINK_MASK links carry nothing for this long from now, wall-clock s; then 0";
    SIM_LINK_MASK = "SIM_LINK_MASK", Int32, 0.0, 65535.0, "links the SIM_LINK_* faults hit: bit i = the i-th --mavlink endpoint";
    SYSID_THISMAV = "SYSID_THISMAV", Int16, 1.0, 255.0, "this vehicle's MAVLink system id (at once; ArduCopter: after a reboot)";
    FENCE_ENABLE = "FENCE_ENABLE", Int8, 0.0, 1.0, "1 = the fence is on";
    FENCE_TYPE = "FENCE_TYPE", Int8, 0.0, 15.0, "fences: 1 max altitude, 2 circle around home, 4 polygon (the uploaded fence's zones), 8 min altitude";
    FENCE_ACTION = "FENCE_ACTION", Int8, 0.0, 5.0, "on a breach: 0 report, 1 RTL or land, 2 land, 3 SmartRTL (= RTL here) or land, 4 brake or land, 5 SmartRTL (= land here)";
    FENCE_ALT_MAX = "FENCE_ALT_MAX", Real32, 0.5, 1000.0, "max altitude fence, m above home";
    FENCE_ALT_MIN = "FENCE_ALT_MIN", Real32, -100.0, 100.0, "min altitude fence, m above home (on once FENCE_MARGIN above it, off when landing)";
    FENCE_RADIUS = "FENCE_RADIUS", Real32, 1.0, 10_000.0, "circle fence radius around home, m";
    FENCE_MARGIN = "FENCE_MARGIN", Real32, 0.0, 10.0, "distance to keep from the fence, m (pre-arm: not over FENCE_RADIUS or an inclusion circle's radius; the min altitude fence enables this far above FENCE_ALT_MIN)";
    PRX1_TYPE = "PRX1_TYPE", Int8, 0.0, 2.0, "proximity sensor: 0 none, 2 MAVLink (OBSTACLE_DISTANCE, as the companion sends); 1 refused";
    AVOID_ENABLE = "AVOID_ENABLE", Int8, 0.0, 7.0, "avoidance sources: 2 = proximity (1 fence, 4 beacon: not simulated)";
    AVOID_MARGIN = "AVOID_MARGIN", Real32, 0.0, 10.0, "distance to keep from proximity obstacles, m";
    AVOID_BEHAVE = "AVOID_BEHAVE", Int8, 0.0, 1.0, "0 slide along obstacles, 1 stop";
    AVOID_ACCEL_MAX = "AVOID_ACCEL_MAX", Real32, 0.1, 9.0, "deceleration avoidance plans for, m/s/s";
}

/// The definition at `index` of the whole table ([`DEFS`], then the links').
fn def(index: usize) -> Option<&'static ParamDef> {
    DEFS.get(index).or_else(|| link_params::DEFS.get(index.checked_sub(DEFS.len())?))
}

/// Whether `value` can be honoured by the parameter at `index`; `Err` says why not.
fn check(index: usize, value: f32) -> Result<(), String> {
    if index == Id::PRX1_TYPE as usize && value == 1.0 {
        return Err("only the MAVLink proximity sensor (2) is simulated".into());
    }
    match index.checked_sub(DEFS.len()) {
        Some(i) => link_params::check(i, value),
        None => Ok(()),
    }
}

/// Start values that come from the simulator's configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Startup {
    /// The vehicle's controller limits (only the limits are read).
    pub limits: Limits,
    /// Sensor noise.
    pub noise: NoiseConfig,
    /// Depth frames per simulated second.
    pub camera_rate_hz: f32,
    /// `--speedup`.
    pub speedup: f32,
}

/// The parameter values.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    values: Vec<f32>,
}

/// The controller limits the parameters expose, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest horizontal speed, m/s.
    pub max_speed_mps: f32,
    /// Largest climb rate, m/s.
    pub max_climb_mps: f32,
    /// Largest descent rate, m/s.
    pub max_descent_mps: f32,
    /// Largest tilt, rad.
    pub max_tilt_rad: f32,
    /// Largest yaw rate, rad/s.
    pub max_yaw_rate_rps: f32,
}

impl Limits {
    /// The limits of a controller's gains.
    pub fn of(g: &ControllerGains) -> Self {
        Self {
            max_speed_mps: g.max_speed_mps,
            max_climb_mps: g.max_climb_mps,
            max_descent_mps: g.max_descent_mps,
            max_tilt_rad: g.max_tilt_rad,
            max_yaw_rate_rps: g.max_yaw_rate_rps,
        }
    }
}

impl Params {
    /// The table at its start values.
    pub fn new(start: &Startup) -> Self {
        let g = &start.limits;
        let n = &start.noise;
        let mut values = vec![0.0; DEFS.len()];
        let mut put = |id: Id, v: f32| values[id as usize] = v;
        put(Id::ANGLE_MAX, (g.max_tilt_rad.to_degrees() * 100.0).round());
        put(Id::ARMING_CHECK, 1.0);
        put(Id::ATC_RATE_Y_MAX, g.max_yaw_rate_rps.to_degrees());
        put(Id::DISARM_DELAY, 10.0);
        put(Id::GUID_TIMEOUT, 3.0);
        put(Id::LAND_SPEED, 50.0);
        put(Id::RTL_ALT, 150.0);
        put(Id::WPNAV_RADIUS, 50.0);
        put(Id::WPNAV_SPEED, g.max_speed_mps * 100.0);
        put(Id::WPNAV_SPEED_DN, g.max_descent_mps * 100.0);
        put(Id::WPNAV_SPEED_UP, g.max_climb_mps * 100.0);
        put(Id::SIM_SPEEDUP, start.speedup);
        put(Id::SIM_CAM_RATE, start.camera_rate_hz);
        put(Id::SIM_DEPTH_STD, n.depth_std_m);
        put(Id::SIM_DEPTH_DROP, n.depth_dropout);
        put(Id::SIM_DEPTH_LAT, n.depth_latency_frames as f32);
        put(Id::SIM_DEPTH_FAIL, 0.0);
        put(Id::SIM_LIDAR_STD, n.lidar_std_m);
        put(Id::SIM_LIDAR_FAIL, 0.0);
        // Faults off; the link faults hit the companion's port (the second default endpoint).
        put(Id::SIM_LINK_MASK, 2.0);
        put(Id::SYSID_THISMAV, 1.0);
        // ArduCopter's fence defaults: off; max altitude, circle and polygon; RTL or land.
        put(Id::FENCE_TYPE, 7.0);
        put(Id::FENCE_ACTION, 1.0);
        put(Id::FENCE_ALT_MAX, 100.0);
        put(Id::FENCE_ALT_MIN, -10.0);
        put(Id::FENCE_RADIUS, 300.0);
        put(Id::FENCE_MARGIN, 2.0);
        // ArduCopter's: no proximity sensor; avoidance by fence and proximity, 2 m, slide, 3 m/s².
        put(Id::AVOID_ENABLE, 3.0);
        put(Id::AVOID_MARGIN, 2.0);
        put(Id::AVOID_ACCEL_MAX, 3.0);
        values.extend(link_params::start_values());
        Self { values }
    }

    /// Number of parameters (PARAM_VALUE `param_count`).
    pub fn count(&self) -> usize {
        self.values.len()
    }

    /// Value of a parameter.
    pub fn get(&self, id: Id) -> f32 {
        self.values[id as usize]
    }

    /// Index of the parameter called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        (0..self.count()).find(|i| def(*i).is_some_and(|d| d.name == name))
    }

    /// Definition and value at `index`.
    pub fn at(&self, index: usize) -> Option<(&'static ParamDef, f32)> {
        def(index).map(|d| (d, self.values[index]))
    }

    /// The link parameter at `index` and its value, if it is one.
    pub fn link_param(&self, index: usize) -> Option<(LinkParam, f32)> {
        let p = link_params::param(index.checked_sub(DEFS.len())?)?;
        Some((p, self.values[index]))
    }

    /// Every `SRn_*` parameter, with its value.
    pub fn stream_rates(&self) -> impl Iterator<Item = (LinkParam, f32)> + '_ {
        (DEFS.len()..self.count()).filter_map(|i| self.link_param(i))
    }

    /// This vehicle's MAVLink system id (SYSID_THISMAV).
    pub fn system_id(&self) -> u8 {
        self.get(Id::SYSID_THISMAV) as u8
    }

    /// Sets `name` to `value` (rounded for integers, clamped to the range); returns the index and
    /// the value stored.
    pub fn set(&mut self, name: &str, value: f32) -> Result<(usize, f32), ParamError> {
        let index = self.index_of(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        if !value.is_finite() {
            return Err(ParamError::NotFinite { name: name.to_string(), value });
        }
        let def = def(index).expect("index_of found it");
        let v = if def.kind == ParamType::Real32 { value } else { value.round() };
        let v = v.clamp(def.min, def.max);
        check(index, v).map_err(|reason| ParamError::Refused {
            name: name.to_string(),
            value,
            reason,
        })?;
        self.values[index] = v;
        Ok((index, v))
    }

    /// The mode machine's settings, SI units.
    pub fn settings(&self) -> Settings {
        Settings {
            guided_timeout_s: self.get(Id::GUID_TIMEOUT),
            land_speed_mps: self.get(Id::LAND_SPEED) / 100.0,
            rtl_alt_m: self.get(Id::RTL_ALT) / 100.0,
            wp_radius_m: self.get(Id::WPNAV_RADIUS) / 100.0,
            disarm_delay_s: self.get(Id::DISARM_DELAY),
            arming_check: self.get(Id::ARMING_CHECK) != 0.0,
            fence: self.fence(),
            avoid: self.avoid(),
        }
    }

    /// Simple avoidance's configuration (PRX1_TYPE, AVOID_*), SI units.
    pub fn avoid(&self) -> AvoidConfig {
        let sensor = self.get(Id::PRX1_TYPE) == 2.0;
        AvoidConfig {
            sensor,
            enabled: sensor && (self.get(Id::AVOID_ENABLE) as u32) & 2 != 0,
            margin_m: self.get(Id::AVOID_MARGIN),
            behaviour: if self.get(Id::AVOID_BEHAVE) == 1.0 {
                AvoidBehaviour::Stop
            } else {
                AvoidBehaviour::Slide
            },
            accel_max_mps2: self.get(Id::AVOID_ACCEL_MAX),
        }
    }

    /// The fence's configuration (FENCE_*), SI units.
    pub fn fence(&self) -> FenceConfig {
        let types = self.get(Id::FENCE_TYPE) as u32;
        FenceConfig {
            enabled: self.get(Id::FENCE_ENABLE) != 0.0,
            alt_max: types & 1 != 0,
            circle: types & 2 != 0,
            polygon: types & 4 != 0,
            alt_min: types & 8 != 0,
            action: match self.get(Id::FENCE_ACTION) as u32 {
                0 => FenceAction::ReportOnly,
                2 => FenceAction::Land,
                3 => FenceAction::SmartRtlOrRtl,
                4 => FenceAction::Brake,
                5 => FenceAction::SmartRtlOrLand,
                _ => FenceAction::Rtl,
            },
            alt_max_m: self.get(Id::FENCE_ALT_MAX),
            alt_min_m: self.get(Id::FENCE_ALT_MIN),
            radius_m: self.get(Id::FENCE_RADIUS),
            margin_m: self.get(Id::FENCE_MARGIN),
        }
    }

    /// Writes the limits into the vehicle's controller gains.
    pub fn apply_gains(&self, gains: &mut ControllerGains) {
        gains.max_tilt_rad = (self.get(Id::ANGLE_MAX) / 100.0).to_radians();
        gains.max_yaw_rate_rps = self.get(Id::ATC_RATE_Y_MAX).to_radians();
        gains.max_speed_mps = self.get(Id::WPNAV_SPEED) / 100.0;
        gains.max_climb_mps = self.get(Id::WPNAV_SPEED_UP) / 100.0;
        gains.max_descent_mps = self.get(Id::WPNAV_SPEED_DN) / 100.0;
    }

    /// Writes the noise settings into the simulator's noise model.
    pub fn apply_noise(&self, noise: &mut NoiseConfig) {
        noise.depth_std_m = self.get(Id::SIM_DEPTH_STD);
        noise.depth_dropout = self.get(Id::SIM_DEPTH_DROP);
        noise.depth_latency_frames = self.get(Id::SIM_DEPTH_LAT) as usize;
        noise.lidar_std_m = self.get(Id::SIM_LIDAR_STD);
    }

    /// Whether the depth camera is failed (SIM_DEPTH_FAIL).
    pub fn depth_failed(&self) -> bool {
        self.get(Id::SIM_DEPTH_FAIL) != 0.0
    }

    /// Whether the lidar is failed (SIM_LIDAR_FAIL).
    pub fn lidar_failed(&self) -> bool {
        self.get(Id::SIM_LIDAR_FAIL) != 0.0
    }
}

/// The table as a SITL with default settings starts, for unit tests of the modules that read it.
#[cfg(test)]
pub(crate) fn default_params() -> Params {
    Params::new(&Startup {
        limits: Limits::of(&ControllerGains::default()),
        noise: NoiseConfig::default(),
        camera_rate_hz: 15.0,
        speedup: 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Params {
        default_params()
    }

    impl Params {
        fn get_named(&self, name: &str) -> f32 {
            self.values[self.index_of(name).unwrap()]
        }
    }

    #[test]
    fn names_fit_and_are_unique() {
        for (i, d) in DEFS.iter().enumerate() {
            assert!(d.name.len() <= 16 && d.name.is_ascii(), "{}", d.name);
            assert_eq!(params().index_of(d.name), Some(i));
            assert!(d.min <= d.max);
        }
    }

    #[test]
    fn start_values_are_in_range_and_round_trip_into_gains() {
        let p = params();
        for (i, d) in DEFS.iter().enumerate() {
            let v = p.at(i).unwrap().1;
            assert!((d.min..=d.max).contains(&v), "{} = {v}", d.name);
        }
        let mut g = ControllerGains::default();
        p.apply_gains(&mut g);
        let d = ControllerGains::default();
        assert!((g.max_speed_mps - d.max_speed_mps).abs() < 1e-5);
        assert!((g.max_tilt_rad - d.max_tilt_rad).abs() < 1e-3);
        assert!((g.max_yaw_rate_rps - d.max_yaw_rate_rps).abs() < 1e-5);
    }

    #[test]
    fn the_links_follow_the_core_table() {
        let mut p = params();
        assert_eq!(p.count(), DEFS.len() + link_params::DEFS.len());
        let i = p.index_of("SR2_POSITION").unwrap();
        assert_eq!(p.at(i).unwrap(), (&link_params::DEFS[i - DEFS.len()], 4.0));
        assert_eq!(p.set("SR2_POSITION", 9.4).unwrap(), (i, 9.0));
        assert!(
            matches!(p.link_param(i), Some((LinkParam::StreamRate { endpoint: 2, .. }, v)) if v == 9.0)
        );
        assert_eq!(p.link_param(Id::RTL_ALT as usize), None);
        assert!(matches!(p.set("SERIAL2_PROTOCOL", 1.0), Err(ParamError::Refused { .. })));
        assert_eq!(p.get_named("SERIAL2_PROTOCOL"), 2.0, "unchanged");
        assert_eq!(p.stream_rates().count(), link_params::DEFS.len());
    }

    #[test]
    fn sysid_and_fence_decode() {
        let mut p = params();
        assert_eq!(p.system_id(), 1);
        p.set("SYSID_THISMAV", 300.0).unwrap();
        assert_eq!(p.system_id(), 255);
        let f = p.settings().fence;
        assert!(!f.enabled && f.alt_max && f.circle && f.polygon && !f.alt_min);
        assert_eq!(f.action, FenceAction::Rtl);
        assert_eq!((f.alt_max_m, f.alt_min_m, f.radius_m, f.margin_m), (100.0, -10.0, 300.0, 2.0));
        assert_eq!(f, FenceConfig::default(), "ArduCopter's defaults");
        p.set("FENCE_TYPE", 2.0).unwrap();
        p.set("FENCE_ACTION", 2.0).unwrap();
        let f = p.fence();
        assert!(f.circle && !f.alt_max && !f.polygon && f.action == FenceAction::Land);
        assert_eq!(p.set("FENCE_TYPE", 12.0).unwrap().1, 12.0, "polygon and min altitude");
        p.set("FENCE_ALT_MIN", -500.0).unwrap();
        let f = p.fence();
        assert!(f.polygon && f.alt_min && !f.circle && f.alt_min_m == -100.0);
    }

    #[test]
    fn set_rounds_clamps_and_refuses() {
        let mut p = params();
        assert_eq!(p.set("LAND_SPEED", 44.6).unwrap().1, 45.0);
        assert_eq!(p.set("GUID_TIMEOUT", 99.0).unwrap().1, 5.0);
        assert_eq!(p.settings().guided_timeout_s, 5.0);
        assert!(matches!(p.set("NOPE", 1.0), Err(ParamError::Unknown(_))));
        assert!(matches!(p.set("GUID_TIMEOUT", f32::NAN), Err(ParamError::NotFinite { .. })));
        assert_eq!(p.get(Id::GUID_TIMEOUT), 5.0);
        p.set("WPNAV_SPEED", 100.0).unwrap();
        let mut g = ControllerGains::default();
        p.apply_gains(&mut g);
        assert_eq!(g.max_speed_mps, 1.0);
    }
}
