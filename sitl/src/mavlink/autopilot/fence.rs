//! The geofence, ArduPilot's `AC_Fence`: a maximum altitude and a circle around home (together a
//! cylinder), the uploaded fence's inclusion and exclusion zones ([`FenceZones`], the polygon
//! fence) and a minimum altitude. [`Fence::check`] finds new breaches from the vehicle's position
//! relative to home; the mode machine acts on them as ArduCopter's `fence_check` does (see
//! [`Autopilot`](super::Autopilot)). No MAVLink here: the front end reports [`FenceStatus`] in
//! SYS_STATUS and FENCE_STATUS.
//!
//! As in ArduPilot, after a breach of an altitude or the circle a backup fence 20 m further out
//! (or up, or down) is set up: crossing it is a new breach, and the action is taken again (the
//! polygon fence has none). A breach clears once the vehicle is back inside; the margin is kept
//! only by the pre-arm checks and the minimum altitude's auto-enable.
//!
//! The minimum altitude (FENCE_TYPE bit 8) is off until the vehicle first climbs FENCE_MARGIN
//! above FENCE_ALT_MIN ("Min Alt fence enabled (auto enable)"), and goes off again while landing,
//! landed or disarmed ("Min Alt fence auto-disabled"), as ArduCopter with FENCE_AUTOENABLE 0.

use super::fence_zones::FenceZones;

/// A fence breached this far outside gives up on RTL and lands (ArduPilot's
/// `AC_FENCE_GIVE_UP_DISTANCE`), m.
pub const GIVE_UP_DISTANCE_M: f32 = 100.0;
/// How far beyond the vehicle the backup fence is put after a breach, m.
pub const BACKUP_DISTANCE_M: f32 = 20.0;

/// What the vehicle does on a new breach (FENCE_ACTION, ArduCopter's values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FenceAction {
    /// 0: report only.
    ReportOnly,
    /// 1: RTL (or LAND if RTL cannot be entered; here it always can).
    Rtl,
    /// 2: always LAND.
    Land,
    /// 3: SmartRTL, else RTL, else LAND: there is no SmartRTL here, so RTL.
    SmartRtlOrRtl,
    /// 4: BRAKE, else LAND.
    Brake,
    /// 5: SmartRTL, else LAND: there is no SmartRTL here, so LAND.
    SmartRtlOrLand,
}

/// The fence's parameters (FENCE_*), SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceConfig {
    /// FENCE_ENABLE.
    pub enabled: bool,
    /// FENCE_TYPE bit 0 (1): the maximum altitude fence.
    pub alt_max: bool,
    /// FENCE_TYPE bit 1 (2): the circle around home.
    pub circle: bool,
    /// FENCE_TYPE bit 2 (4): the uploaded fence's zones.
    pub polygon: bool,
    /// FENCE_TYPE bit 3 (8): the minimum altitude fence.
    pub alt_min: bool,
    /// FENCE_ACTION.
    pub action: FenceAction,
    /// FENCE_ALT_MAX, m above home.
    pub alt_max_m: f32,
    /// FENCE_ALT_MIN, m above home.
    pub alt_min_m: f32,
    /// FENCE_RADIUS, m from home.
    pub radius_m: f32,
    /// FENCE_MARGIN, m.
    pub margin_m: f32,
}

impl Default for FenceConfig {
    /// ArduCopter's defaults: off; max altitude, circle and polygon; RTL; 100 m, -10 m, 300 m,
    /// margin 2 m.
    fn default() -> Self {
        Self {
            enabled: false,
            alt_max: true,
            circle: true,
            polygon: true,
            alt_min: false,
            action: FenceAction::Rtl,
            alt_max_m: 100.0,
            alt_min_m: -10.0,
            radius_m: 300.0,
            margin_m: 2.0,
        }
    }
}

/// A set of the four fences: those breached, or newly breached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Breaches {
    /// The maximum altitude.
    pub alt_max: bool,
    /// The circle.
    pub circle: bool,
    /// The polygon fence (the uploaded zones).
    pub polygon: bool,
    /// The minimum altitude.
    pub alt_min: bool,
}

impl Breaches {
    /// None of them.
    pub const NONE: Self = Self { alt_max: false, circle: false, polygon: false, alt_min: false };

    /// The fences with ArduPilot's names, in its order (its FENCE_TYPE bit order).
    fn named(self) -> [(bool, &'static str); 4] {
        [
            (self.alt_max, "Max Alt"),
            (self.circle, "Circle"),
            (self.polygon, "Polygon"),
            (self.alt_min, "Min Alt"),
        ]
    }

    /// Whether any is set.
    pub fn any(self) -> bool {
        self.count() > 0
    }

    /// How many are set.
    pub fn count(self) -> u16 {
        self.named().iter().filter(|(set, _)| *set).count() as u16
    }

    /// ArduPilot's `get_fence_names`: "Circle fence", "Max Alt and Circle fences", "Max Alt,
    /// Circle and Polygon fences".
    pub fn names(self) -> String {
        let names: Vec<&str> =
            self.named().into_iter().filter(|(set, _)| *set).map(|(_, name)| name).collect();
        match names.as_slice() {
            [] => String::new(),
            [one] => format!("{one} fence"),
            [rest @ .., last] => format!("{} and {last} fences", rest.join(", ")),
        }
    }
}

/// What the front end reports of the fence.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FenceStatus {
    /// A fence is configured (SYS_STATUS present).
    pub present: bool,
    /// FENCE_ENABLE, with an action other than report-only (SYS_STATUS enabled, as ArduPilot).
    pub enabled: bool,
    /// FENCE_ENABLE alone (FENCE_STATUS is sent only then).
    pub on: bool,
    /// Breached now.
    pub breached: Breaches,
    /// Breaches since boot.
    pub count: u16,
    /// When the last breach began, s since boot (0: never).
    pub breach_time_s: f64,
}

/// Where the vehicle is, as the fence checks it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FencePosition {
    /// m east and north of home (the circle).
    pub offset_m: [f32; 2],
    /// m east and north of the origin (the uploaded zones, whose corners are latitudes and
    /// longitudes).
    pub from_origin_m: [f32; 2],
    /// m above home.
    pub altitude_m: f32,
    /// Landing, landed or disarmed (ArduCopter's `is_landing_or_landed`): the minimum altitude
    /// fence is off then.
    pub landing_or_landed: bool,
}

/// The minimum altitude fence switched itself on or off.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FloorChange {
    /// Climbed FENCE_MARGIN above FENCE_ALT_MIN.
    AutoEnabled,
    /// Landing, landed or disarmed.
    AutoDisabled,
}

impl FloorChange {
    /// ArduPilot's notice.
    pub fn text(self) -> &'static str {
        match self {
            FloorChange::AutoEnabled => "Min Alt fence enabled (auto enable)",
            FloorChange::AutoDisabled => "Min Alt fence auto-disabled",
        }
    }
}

/// What one [`Fence::check`] found.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FenceCheck {
    /// The fences newly breached (or whose backup fence was crossed).
    pub fresh: Breaches,
    /// The minimum altitude fence switched itself on or off.
    pub floor: Option<FloorChange>,
}

/// One fence with a backup: how far outside it the vehicle is, and the backup after a breach.
#[derive(Debug, Clone, Copy, Default)]
struct LimitState {
    /// How far outside (negative: inside), m.
    outside_m: f32,
    /// The backup fence after a breach, on the same scale as the value checked.
    backup: Option<f32>,
}

/// The fence's state: the zones, what is breached, the backup fences, the count.
#[derive(Debug, Clone, Default)]
pub struct Fence {
    zones: FenceZones,
    breached: Breaches,
    alt_max: LimitState,
    circle: LimitState,
    alt_min: LimitState,
    /// How far outside the zones the vehicle is (negative: inside), m.
    polygon_outside_m: f32,
    /// The minimum altitude fence has enabled itself (ArduPilot's floor enabled).
    floor_enabled: bool,
    count: u16,
    breach_time_s: f64,
}

/// One fence's check: `value` (altitude or distance) against its `limit` (at or beyond it:
/// breached) when it is `on`. Returns whether this is a new breach (or a breach of its backup),
/// updating `breached` and `state`; a fence off is clear.
fn check_one(
    on: bool,
    breached: &mut bool,
    state: &mut LimitState,
    value: f32,
    limit: f32,
) -> bool {
    state.outside_m = value - limit;
    if !on || value < limit {
        *breached = false;
        state.backup = None;
        return false;
    }
    let fresh = !*breached || state.backup.is_some_and(|b| value >= b);
    if fresh {
        *breached = true;
        state.backup = Some(value + BACKUP_DISTANCE_M);
    }
    fresh
}

impl Fence {
    /// The uploaded fence's zones, replacing any before (an empty set clears them).
    pub fn set_zones(&mut self, zones: FenceZones) {
        self.zones = zones;
    }

    /// The zones checked.
    pub fn zones(&self) -> &FenceZones {
        &self.zones
    }

    /// Whether any fence is configured (ArduPilot's `present`: configured, enabled or not; the
    /// polygon fence only once zones are uploaded).
    pub fn present(&self, cfg: &FenceConfig) -> bool {
        cfg.alt_max || cfg.circle || cfg.alt_min || (cfg.polygon && self.zones.count() > 0)
    }

    /// Checks the vehicle at `at` and `time_s`, in ArduPilot's order (max altitude, min altitude
    /// and its auto-enable, circle, polygon); returns the fences newly breached. A fence off (or
    /// not configured) is never breached.
    pub fn check(&mut self, cfg: &FenceConfig, at: FencePosition, time_s: f64) -> FenceCheck {
        let was = self.breached;
        let mut result = FenceCheck::default();
        let floor_configured = cfg.enabled && cfg.alt_min;
        if !floor_configured {
            self.floor_enabled = false;
        } else if self.floor_enabled && at.landing_or_landed {
            self.floor_enabled = false;
            result.floor = Some(FloorChange::AutoDisabled);
        }
        let fresh = &mut result.fresh;
        let altitude = at.altitude_m;
        let alt_max_on = cfg.enabled && cfg.alt_max;
        let breached = &mut self.breached.alt_max;
        fresh.alt_max = check_one(alt_max_on, breached, &mut self.alt_max, altitude, cfg.alt_max_m);
        // Below is "beyond" for the floor: checked as the negated altitude against the negated
        // limit, so its backup fence is 20 m further down.
        let breached = &mut self.breached.alt_min;
        let (floor_on, below) = (self.floor_enabled, -altitude);
        fresh.alt_min = check_one(floor_on, breached, &mut self.alt_min, below, -cfg.alt_min_m);
        if floor_configured
            && !self.floor_enabled
            && !at.landing_or_landed
            && altitude >= cfg.alt_min_m + cfg.margin_m
        {
            self.floor_enabled = true;
            result.floor = Some(FloorChange::AutoEnabled);
        }
        let distance = at.offset_m[0].hypot(at.offset_m[1]);
        let circle_on = cfg.enabled && cfg.circle;
        let breached = &mut self.breached.circle;
        fresh.circle = check_one(circle_on, breached, &mut self.circle, distance, cfg.radius_m);
        fresh.polygon = self.check_polygon(cfg, at.from_origin_m);
        if fresh.any() {
            if !was.any() {
                self.breach_time_s = time_s;
            }
            // ArduPilot counts each fence's breach.
            self.count = self.count.saturating_add(fresh.count());
        }
        result
    }

    /// The polygon fence's check: a breach is new only when it was clear (no backup fence).
    fn check_polygon(&mut self, cfg: &FenceConfig, offset_m: [f32; 2]) -> bool {
        let on = cfg.enabled && cfg.polygon && self.zones.count() > 0;
        let was = self.breached.polygon;
        let zone = on.then(|| self.zones.check(offset_m));
        self.polygon_outside_m = zone.map_or(0.0, |z| z.outside_m);
        self.breached.polygon = zone.is_some_and(|z| z.breached);
        self.breached.polygon && !was
    }

    /// What is breached now.
    pub fn breached(&self) -> Breaches {
        self.breached
    }

    /// How far outside the furthest of `which` the vehicle is, m.
    pub fn breach_distance(&self, which: Breaches) -> f32 {
        [
            (which.alt_max, self.alt_max.outside_m),
            (which.circle, self.circle.outside_m),
            (which.polygon, self.polygon_outside_m),
            (which.alt_min, self.alt_min.outside_m),
        ]
        .into_iter()
        .filter(|(set, _)| *set)
        .map(|(_, outside_m)| outside_m)
        .fold(f32::MIN, f32::max)
    }

    /// The status reported under `cfg`.
    pub fn status(&self, cfg: &FenceConfig) -> FenceStatus {
        let present = self.present(cfg);
        FenceStatus {
            present,
            enabled: cfg.enabled && present && cfg.action != FenceAction::ReportOnly,
            on: cfg.enabled,
            breached: self.breached,
            count: self.count,
            breach_time_s: self.breach_time_s,
        }
    }

    /// ArduPilot's fence pre-arm checks, in its order; `Some` is the reason (without "PreArm: ").
    pub fn prearm(&self, cfg: &FenceConfig) -> Option<String> {
        if !cfg.enabled {
            return None;
        }
        let reason = if !self.present(cfg) {
            "Fences enabled, but none selected".to_string()
        } else if cfg.polygon && !self.zones.inclusion_circles_fit(cfg.margin_m) {
            "Polygon fence margin is greater than inclusion circle radius".to_string()
        } else if cfg.circle && cfg.radius_m < cfg.margin_m {
            "Circle FENCE_MARGIN is greater than FENCE_RADIUS".to_string()
        } else if self.breached.any() {
            format!("Vehicle breaching {}", self.breached.names())
        } else if cfg.alt_max_m < cfg.alt_min_m {
            "FENCE_ALT_MAX < FENCE_ALT_MIN".to_string()
        } else if cfg.alt_max_m - cfg.alt_min_m <= 2.0 * cfg.margin_m {
            "FENCE_MARGIN too big".to_string()
        } else {
            return None;
        };
        Some(reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::autopilot::fence_zones::Circle;

    fn on() -> FenceConfig {
        FenceConfig {
            enabled: true,
            polygon: false,
            radius_m: 5.0,
            alt_max_m: 3.0,
            ..FenceConfig::default()
        }
    }

    /// In the air `distance_m` east of home, `altitude_m` up.
    fn at(distance_m: f32, altitude_m: f32) -> FencePosition {
        let offset_m = [distance_m, 0.0];
        FencePosition { offset_m, from_origin_m: offset_m, altitude_m, landing_or_landed: false }
    }

    fn fresh(
        f: &mut Fence,
        cfg: &FenceConfig,
        distance_m: f32,
        altitude_m: f32,
        t: f64,
    ) -> Breaches {
        f.check(cfg, at(distance_m, altitude_m), t).fresh
    }

    const CIRCLE: Breaches = Breaches { circle: true, ..Breaches::NONE };
    const ALT_MAX: Breaches = Breaches { alt_max: true, ..Breaches::NONE };
    const POLYGON: Breaches = Breaches { polygon: true, ..Breaches::NONE };
    const ALT_MIN: Breaches = Breaches { alt_min: true, ..Breaches::NONE };

    #[test]
    fn a_breach_is_new_once_until_cleared_or_the_backup_is_crossed() {
        let mut f = Fence::default();
        let cfg = on();
        assert!(!fresh(&mut f, &cfg, 4.9, 1.0, 1.0).any());
        let b = fresh(&mut f, &cfg, 5.0, 1.0, 2.0);
        assert_eq!(b, CIRCLE);
        assert_eq!(b.names(), "Circle fence");
        assert!(!fresh(&mut f, &cfg, 6.0, 1.0, 3.0).any(), "the same breach");
        assert!(fresh(&mut f, &cfg, 25.0, 1.0, 4.0).circle, "20 m beyond it: the backup fence");
        assert!((f.breach_distance(b) - 20.0).abs() < 1e-5);
        let s = f.status(&cfg);
        assert_eq!((s.count, s.breach_time_s, s.breached.circle), (2, 2.0, true));
        assert!(!fresh(&mut f, &cfg, 4.0, 1.0, 5.0).any());
        assert!(!f.breached().any(), "back inside: cleared");
        assert!(fresh(&mut f, &cfg, 5.5, 1.0, 6.0).circle, "a new breach after clearing");
        assert_eq!(f.status(&cfg).breach_time_s, 6.0);
    }

    #[test]
    fn the_altitude_fence_and_both_at_once() {
        let mut f = Fence::default();
        let b = fresh(&mut f, &on(), 9.0, 3.5, 1.0);
        assert_eq!(b, Breaches { alt_max: true, ..CIRCLE });
        assert_eq!(b.names(), "Max Alt and Circle fences");
        assert_eq!(f.status(&on()).count, 2, "each fence's breach counts, as in ArduPilot");
        assert_eq!(ALT_MAX.names(), "Max Alt fence");
        assert!((f.breach_distance(ALT_MAX) - 0.5).abs() < 1e-5);
        let three = Breaches { alt_max: true, circle: true, polygon: true, alt_min: false };
        assert_eq!(three.names(), "Max Alt, Circle and Polygon fences");
        assert_eq!(Breaches { alt_min: true, ..POLYGON }.names(), "Polygon and Min Alt fences");
    }

    #[test]
    fn off_or_unconfigured_fences_never_breach() {
        let mut f = Fence::default();
        let off = FenceConfig { radius_m: 1.0, ..FenceConfig::default() };
        assert!(!fresh(&mut f, &off, 50.0, 0.0, 1.0).any());
        let circle_only = FenceConfig { alt_max: false, ..on() };
        assert_eq!(fresh(&mut f, &circle_only, 1.0, 50.0, 1.0), Breaches::default());
        fresh(&mut f, &on(), 6.0, 0.0, 2.0);
        assert!(f.breached().any());
        fresh(&mut f, &FenceConfig { enabled: false, ..on() }, 6.0, 0.0, 3.0);
        assert!(!f.breached().any(), "disabling clears the breach");
    }

    fn square_zone() -> FenceZones {
        let square = vec![[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]];
        FenceZones { inclusion_polygons: vec![square], ..FenceZones::default() }
    }

    #[test]
    fn the_polygon_fence_breaches_outside_its_zones_once_uploaded() {
        let cfg = FenceConfig { polygon: true, alt_max: false, circle: false, ..on() };
        let mut f = Fence::default();
        assert!(!f.present(&cfg), "polygon configured but nothing uploaded");
        assert!(!fresh(&mut f, &cfg, 10.0, 1.0, 1.0).any());
        f.set_zones(square_zone());
        assert!(f.present(&cfg));
        assert!(!fresh(&mut f, &cfg, 1.5, 1.0, 2.0).any());
        assert_eq!(fresh(&mut f, &cfg, 2.5, 1.0, 3.0), POLYGON);
        assert_eq!(POLYGON.names(), "Polygon fence");
        assert!((f.breach_distance(POLYGON) - 0.5).abs() < 1e-5);
        assert!(!fresh(&mut f, &cfg, 30.0, 1.0, 4.0).any(), "no backup fence for polygons");
        assert!(!fresh(&mut f, &cfg, 1.0, 1.0, 5.0).any() && !f.breached().any(), "cleared");
        assert_eq!(fresh(&mut f, &cfg, 3.0, 1.0, 6.0), POLYGON);
        f.set_zones(FenceZones::default());
        assert!(!fresh(&mut f, &cfg, 3.0, 1.0, 7.0).any() && !f.breached().any(), "zones cleared");
        let exclusion = FenceZones {
            exclusion_circles: vec![Circle { centre_m: [3.0, 0.0], radius_m: 1.0 }],
            ..FenceZones::default()
        };
        f.set_zones(exclusion);
        assert_eq!(fresh(&mut f, &cfg, 2.5, 1.0, 8.0), POLYGON, "inside the exclusion circle");
        assert_eq!(f.status(&cfg).count, 3);
    }

    #[test]
    fn the_min_altitude_fence_enables_itself_above_its_margin_and_off_when_landing() {
        let cfg = FenceConfig { alt_min: true, alt_min_m: 1.0, margin_m: 0.5, ..on() };
        let mut f = Fence::default();
        let climb = |f: &mut Fence, altitude_m: f32, landing_or_landed: bool| {
            f.check(&cfg, FencePosition { altitude_m, landing_or_landed, ..at(0.0, 0.0) }, 1.0)
        };
        assert_eq!(climb(&mut f, 0.0, true), FenceCheck::default(), "on the floor: off");
        assert_eq!(climb(&mut f, 0.5, false), FenceCheck::default(), "below it: not yet on");
        assert_eq!(climb(&mut f, 1.4, false).floor, None, "not FENCE_MARGIN above yet");
        assert_eq!(climb(&mut f, 1.5, false).floor, Some(FloorChange::AutoEnabled));
        assert_eq!(climb(&mut f, 1.2, false), FenceCheck::default(), "above it");
        assert_eq!(climb(&mut f, 1.0, false).fresh, ALT_MIN, "at it: breached");
        assert_eq!(ALT_MIN.names(), "Min Alt fence");
        assert!((f.breach_distance(ALT_MIN) - 0.0).abs() < 1e-5);
        assert!(!climb(&mut f, 0.5, false).fresh.any(), "the same breach");
        assert!(f.prearm(&cfg).unwrap().contains("Vehicle breaching Min Alt fence"));
        assert!(!climb(&mut f, 1.1, false).fresh.any() && !f.breached().any(), "cleared");
        let landing = climb(&mut f, 0.5, true);
        assert_eq!(
            landing,
            FenceCheck { fresh: Breaches::NONE, floor: Some(FloorChange::AutoDisabled) }
        );
        assert!(!f.breached().any());
        assert_eq!(FloorChange::AutoDisabled.text(), "Min Alt fence auto-disabled");
        // The backup fence 20 m under a breach (a floor high enough to fall 20 m below).
        let high = FenceConfig { alt_min_m: 30.0, alt_max_m: 100.0, ..cfg };
        let mut f = Fence::default();
        let at_alt = |altitude_m| FencePosition { altitude_m, ..at(0.0, 0.0) };
        f.check(&high, at_alt(31.0), 1.0);
        assert_eq!(f.check(&high, at_alt(29.0), 2.0).fresh, ALT_MIN);
        assert!(!f.check(&high, at_alt(10.0), 3.0).fresh.any());
        assert_eq!(f.check(&high, at_alt(9.0), 4.0).fresh, ALT_MIN, "20 m further down");
        // Off with FENCE_ENABLE 0 or without the type: never enables.
        let mut f = Fence::default();
        for c in [FenceConfig { enabled: false, ..cfg }, FenceConfig { alt_min: false, ..cfg }] {
            assert_eq!(f.check(&c, at(0.0, 2.5), 1.0), FenceCheck::default());
            assert_eq!(f.check(&c, at(0.0, 0.2), 2.0), FenceCheck::default());
        }
    }

    #[test]
    fn status_and_prearm_follow_ardupilot() {
        let mut f = Fence::default();
        let off = FenceConfig::default();
        let s = f.status(&off);
        assert!(s.present && !s.enabled && !s.on, "configured types are present even when off");
        assert!(f.prearm(&off).is_none());
        let report = FenceConfig { action: FenceAction::ReportOnly, ..on() };
        assert!(!f.status(&report).enabled && f.status(&report).on);
        let none = FenceConfig { alt_max: false, circle: false, polygon: true, ..on() };
        assert_eq!(f.prearm(&none).unwrap(), "Fences enabled, but none selected");
        let tight = FenceConfig { radius_m: 1.0, margin_m: 2.0, ..on() };
        assert!(f.prearm(&tight).unwrap().contains("FENCE_MARGIN"));
        let inverted = FenceConfig { alt_min_m: 5.0, ..on() };
        assert_eq!(f.prearm(&inverted).unwrap(), "FENCE_ALT_MAX < FENCE_ALT_MIN");
        let squeezed = FenceConfig { alt_min_m: 0.0, alt_max_m: 3.0, margin_m: 1.5, ..on() };
        assert_eq!(f.prearm(&squeezed).unwrap(), "FENCE_MARGIN too big");
        let narrow = FenceZones {
            inclusion_circles: vec![Circle { centre_m: [0.0, 0.0], radius_m: 1.0 }],
            ..FenceZones::default()
        };
        f.set_zones(narrow);
        let polygon = FenceConfig { polygon: true, ..on() };
        assert!(f.prearm(&polygon).unwrap().starts_with("Polygon fence margin is greater"));
        f.set_zones(square_zone());
        f.check(&polygon, at(6.0, 0.0), 1.0);
        assert_eq!(f.prearm(&polygon).unwrap(), "Vehicle breaching Circle and Polygon fences");
    }
}
