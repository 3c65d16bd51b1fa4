//! The geofence, ArduPilot's `AC_Fence` for the fences a parameter defines: a maximum altitude
//! and a circle around home, together a cylinder. [`Fence::check`] finds new breaches from the
//! vehicle's distance to home and altitude; the mode machine acts on them as ArduCopter's
//! `fence_check` does (see [`Autopilot`](super::Autopilot)). No MAVLink here: the front end
//! reports [`FenceStatus`] in SYS_STATUS and FENCE_STATUS.
//!
//! As in ArduPilot, after a breach a backup fence 20 m further out (or up) is set up: crossing it
//! is a new breach, and the action is taken again. A breach clears once the vehicle is back
//! inside; the margin is kept only by the pre-arm check (the fence must be wider than it).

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
    /// FENCE_TYPE bit 0: the maximum altitude fence.
    pub alt_max: bool,
    /// FENCE_TYPE bit 1: the circle around home.
    pub circle: bool,
    /// FENCE_ACTION.
    pub action: FenceAction,
    /// FENCE_ALT_MAX, m above home.
    pub alt_max_m: f32,
    /// FENCE_RADIUS, m from home.
    pub radius_m: f32,
    /// FENCE_MARGIN, m.
    pub margin_m: f32,
}

impl Default for FenceConfig {
    /// ArduCopter's defaults: off; max altitude and circle; RTL; 100 m, 300 m, margin 2 m.
    fn default() -> Self {
        Self {
            enabled: false,
            alt_max: true,
            circle: true,
            action: FenceAction::Rtl,
            alt_max_m: 100.0,
            radius_m: 300.0,
            margin_m: 2.0,
        }
    }
}

impl FenceConfig {
    /// Whether any fence is configured (ArduPilot's `present`: configured, enabled or not).
    pub fn present(&self) -> bool {
        self.alt_max || self.circle
    }
}

/// Which fences: breached, or newly breached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Breaches {
    /// The maximum altitude.
    pub alt_max: bool,
    /// The circle.
    pub circle: bool,
}

impl Breaches {
    /// Whether any is set.
    pub fn any(self) -> bool {
        self.alt_max || self.circle
    }

    /// ArduPilot's names: "Max Alt fence", "Circle fence", "Max Alt and Circle fences".
    pub fn names(self) -> String {
        match (self.alt_max, self.circle) {
            (true, true) => "Max Alt and Circle fences".into(),
            (true, false) => "Max Alt fence".into(),
            (false, true) => "Circle fence".into(),
            (false, false) => String::new(),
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

/// The fence's state: what is breached, the backup fences, the count.
#[derive(Debug, Clone, Default)]
pub struct Fence {
    breached: Breaches,
    /// The backup fences after a breach: altitude (m above home) and distance (m from home).
    alt_backup_m: Option<f32>,
    circle_backup_m: Option<f32>,
    /// How far outside each fence the vehicle is (negative: inside), m.
    alt_outside_m: f32,
    circle_outside_m: f32,
    count: u16,
    breach_time_s: f64,
}

/// One fence's check: `value` (altitude or distance) against its `limit` (at or beyond it:
/// breached) when it is `on`. Returns whether this is a new breach (or a breach of its backup),
/// updating `breached` and `backup`; a fence off is clear.
fn check_one(
    on: bool,
    breached: &mut bool,
    backup: &mut Option<f32>,
    value: f32,
    limit: f32,
) -> bool {
    if !on || value < limit {
        *breached = false;
        *backup = None;
        return false;
    }
    let fresh = !*breached || backup.is_some_and(|b| value >= b);
    if fresh {
        *breached = true;
        *backup = Some(value + BACKUP_DISTANCE_M);
    }
    fresh
}

impl Fence {
    /// Checks the vehicle `distance_m` from home (horizontally) and `altitude_m` above it at
    /// `time_s`; returns the fences newly breached. A fence off (or not configured) is never
    /// breached.
    pub fn check(
        &mut self,
        cfg: &FenceConfig,
        distance_m: f32,
        altitude_m: f32,
        time_s: f64,
    ) -> Breaches {
        let was = self.breached;
        let mut fresh = Breaches::default();
        self.alt_outside_m = altitude_m - cfg.alt_max_m;
        self.circle_outside_m = distance_m - cfg.radius_m;
        let alt_on = cfg.enabled && cfg.alt_max;
        let (breached, backup) = (&mut self.breached.alt_max, &mut self.alt_backup_m);
        fresh.alt_max = check_one(alt_on, breached, backup, altitude_m, cfg.alt_max_m);
        let circle_on = cfg.enabled && cfg.circle;
        let (breached, backup) = (&mut self.breached.circle, &mut self.circle_backup_m);
        fresh.circle = check_one(circle_on, breached, backup, distance_m, cfg.radius_m);
        if fresh.any() {
            if !was.any() {
                self.breach_time_s = time_s;
            }
            self.count = self.count.saturating_add(1);
        }
        fresh
    }

    /// What is breached now.
    pub fn breached(&self) -> Breaches {
        self.breached
    }

    /// How far outside the furthest of `which` the vehicle is, m.
    pub fn breach_distance(&self, which: Breaches) -> f32 {
        let alt = if which.alt_max { self.alt_outside_m } else { f32::MIN };
        let circle = if which.circle { self.circle_outside_m } else { f32::MIN };
        alt.max(circle)
    }

    /// The status reported under `cfg`.
    pub fn status(&self, cfg: &FenceConfig) -> FenceStatus {
        FenceStatus {
            present: cfg.present(),
            enabled: cfg.enabled && cfg.present() && cfg.action != FenceAction::ReportOnly,
            on: cfg.enabled,
            breached: self.breached,
            count: self.count,
            breach_time_s: self.breach_time_s,
        }
    }

    /// ArduPilot's fence pre-arm checks; `Some` is the reason (without "PreArm: ").
    pub fn prearm(&self, cfg: &FenceConfig) -> Option<String> {
        if !cfg.enabled {
            return None;
        }
        if !cfg.present() {
            Some("Fences enabled, but none selected".into())
        } else if cfg.circle && cfg.radius_m < cfg.margin_m {
            Some("Circle FENCE_MARGIN is greater than FENCE_RADIUS".into())
        } else if self.breached.any() {
            Some(format!("Vehicle breaching {}", self.breached.names()))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on() -> FenceConfig {
        FenceConfig { enabled: true, radius_m: 5.0, alt_max_m: 3.0, ..FenceConfig::default() }
    }

    #[test]
    fn a_breach_is_new_once_until_cleared_or_the_backup_is_crossed() {
        let mut f = Fence::default();
        let cfg = on();
        assert!(!f.check(&cfg, 4.9, 1.0, 1.0).any());
        let b = f.check(&cfg, 5.0, 1.0, 2.0);
        assert_eq!(b, Breaches { alt_max: false, circle: true });
        assert_eq!(b.names(), "Circle fence");
        assert!(!f.check(&cfg, 6.0, 1.0, 3.0).any(), "the same breach");
        assert!(f.check(&cfg, 25.0, 1.0, 4.0).circle, "20 m beyond it: the backup fence");
        assert!((f.breach_distance(b) - 20.0).abs() < 1e-5);
        let s = f.status(&cfg);
        assert_eq!((s.count, s.breach_time_s, s.breached.circle), (2, 2.0, true));
        assert!(!f.check(&cfg, 4.0, 1.0, 5.0).any());
        assert!(!f.breached().any(), "back inside: cleared");
        assert!(f.check(&cfg, 5.5, 1.0, 6.0).circle, "a new breach after clearing");
        assert_eq!(f.status(&cfg).breach_time_s, 6.0);
    }

    #[test]
    fn the_altitude_fence_and_both_at_once() {
        let mut f = Fence::default();
        let b = f.check(&on(), 9.0, 3.5, 1.0);
        assert_eq!(b, Breaches { alt_max: true, circle: true });
        assert_eq!(b.names(), "Max Alt and Circle fences");
        assert_eq!(Breaches { alt_max: true, circle: false }.names(), "Max Alt fence");
        assert!((f.breach_distance(Breaches { alt_max: true, circle: false }) - 0.5).abs() < 1e-5);
    }

    #[test]
    fn off_or_unconfigured_fences_never_breach() {
        let mut f = Fence::default();
        assert!(
            !f.check(&FenceConfig { radius_m: 1.0, ..FenceConfig::default() }, 50.0, 0.0, 1.0)
                .any()
        );
        let circle_only = FenceConfig { alt_max: false, ..on() };
        assert_eq!(f.check(&circle_only, 1.0, 50.0, 1.0), Breaches::default());
        f.check(&on(), 6.0, 0.0, 2.0);
        assert!(f.breached().any());
        f.check(&FenceConfig { enabled: false, ..on() }, 6.0, 0.0, 3.0);
        assert!(!f.breached().any(), "disabling clears the breach");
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
        let none = FenceConfig { alt_max: false, circle: false, ..on() };
        assert_eq!(f.prearm(&none).unwrap(), "Fences enabled, but none selected");
        let tight = FenceConfig { radius_m: 1.0, margin_m: 2.0, ..on() };
        assert!(f.prearm(&tight).unwrap().contains("FENCE_MARGIN"));
        f.check(&on(), 6.0, 0.0, 1.0);
        assert_eq!(f.prearm(&on()).unwrap(), "Vehicle breaching Circle fence");
    }
}
