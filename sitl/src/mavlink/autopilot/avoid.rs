//! Simple avoidance, as ArduCopter's `AC_Avoid` does it with a proximity sensor: in GUIDED velocity
//! control, the velocity toward each obstacle a MAVLink proximity sensor reports (OBSTACLE_DISTANCE,
//! ArduPilot's `AP_Proximity_MAV`) is limited to what can still stop AVOID_MARGIN short of it at
//! AVOID_ACCEL_MAX. Off unless PRX1_TYPE is 2 (MAVLink) and AVOID_ENABLE has bit 2 (proximity).
//! No MAVLink here: the front end turns the message into a [`ProximityScan`].
//!
//! Differences from ArduPilot, kept on purpose: every reported sector is a point obstacle (ArduPilot
//! first folds them into eight 45° sectors, so it is more cautious at the sides); there is no
//! back-away (AVOID_BACKUP_SPD) and no Loiter or AltHold (this vehicle has no sticks).

/// Readings older than this are no data, as ArduPilot's `PROXIMITY_MAV_TIMEOUT_MS`, s.
pub const PROXIMITY_TIMEOUT_S: f64 = 0.5;
/// The horizontal position controller's P gain ArduCopter's `get_max_speed` uses (PSC_POSXY_P), 1/s.
const POSITION_P: f32 = 1.0;

/// AVOID_BEHAVE: what a limit does to the rest of the velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AvoidBehaviour {
    /// 0: only the part toward the obstacle is cut; the vehicle slides along it.
    Slide,
    /// 1: the whole velocity is scaled down; the vehicle stops.
    Stop,
}

/// The avoidance parameters (PRX1_TYPE, AVOID_*), SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvoidConfig {
    /// PRX1_TYPE == 2: a MAVLink proximity sensor is configured (and must report to arm).
    pub sensor: bool,
    /// The sensor, and AVOID_ENABLE bit 2.
    pub enabled: bool,
    /// AVOID_MARGIN, m.
    pub margin_m: f32,
    /// AVOID_BEHAVE.
    pub behaviour: AvoidBehaviour,
    /// AVOID_ACCEL_MAX, m/s².
    pub accel_max_mps2: f32,
}

impl Default for AvoidConfig {
    /// ArduCopter's defaults, with no proximity sensor configured: off, 2 m, slide, 3 m/s².
    fn default() -> Self {
        Self {
            sensor: false,
            enabled: false,
            margin_m: 2.0,
            behaviour: AvoidBehaviour::Slide,
            accel_max_mps2: 3.0,
        }
    }
}

/// One obstacle a proximity sensor reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Bearing from the vehicle's nose, rad, clockwise positive (FRD).
    pub bearing_rad: f32,
    /// Horizontal distance, m.
    pub distance_m: f32,
}

/// The obstacles of one OBSTACLE_DISTANCE, and when it came (simulated time, s).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProximityScan {
    /// Sectors with an obstacle in range.
    pub obstacles: Vec<Obstacle>,
    /// When it arrived, s.
    pub received_s: f64,
}

impl ProximityScan {
    /// Whether the scan is recent enough to fly by at `now_s` (ArduPilot's status Good).
    pub fn is_fresh(&self, now_s: f64) -> bool {
        self.received_s > 0.0 && now_s - self.received_s <= PROXIMITY_TIMEOUT_S
    }
}

/// Largest speed toward an obstacle `distance_m` away that still stops in time (ArduPilot's
/// `get_max_speed`: the square-root controller's output for that position error).
fn max_speed(distance_m: f32, accel: f32) -> f32 {
    if distance_m <= 0.0 {
        return 0.0;
    }
    let linear = accel / (POSITION_P * POSITION_P);
    if distance_m > linear {
        (2.0 * accel * (distance_m - linear / 2.0)).sqrt()
    } else {
        POSITION_P * distance_m
    }
}

/// The world velocity `[east, north]` (m/s) limited by `scan` for a vehicle heading `yaw` (rad,
/// ENU, counter-clockwise from east). A stale scan or avoidance off changes nothing.
pub fn limit_velocity(
    velocity: [f32; 2],
    yaw: f32,
    scan: &ProximityScan,
    config: &AvoidConfig,
    now_s: f64,
) -> [f32; 2] {
    if !config.enabled || !scan.is_fresh(now_s) {
        return velocity;
    }
    let mut v = velocity;
    for o in &scan.obstacles {
        // A clockwise bearing turns the nose's direction toward negative (ENU) angles.
        let heading = yaw - o.bearing_rad;
        let toward = [heading.cos(), heading.sin()];
        let speed = v[0] * toward[0] + v[1] * toward[1];
        let limit = max_speed(o.distance_m - config.margin_m, config.accel_max_mps2);
        if speed <= limit {
            continue;
        }
        match config.behaviour {
            AvoidBehaviour::Slide => {
                v[0] -= toward[0] * (speed - limit);
                v[1] -= toward[1] * (speed - limit);
            }
            AvoidBehaviour::Stop => {
                let scale = limit / speed;
                v = [v[0] * scale, v[1] * scale];
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on(behaviour: AvoidBehaviour) -> AvoidConfig {
        AvoidConfig {
            sensor: true,
            enabled: true,
            margin_m: 1.0,
            behaviour,
            ..AvoidConfig::default()
        }
    }

    fn scan(bearing_deg: f32, distance_m: f32) -> ProximityScan {
        ProximityScan {
            obstacles: vec![Obstacle { bearing_rad: bearing_deg.to_radians(), distance_m }],
            received_s: 10.0,
        }
    }

    #[test]
    fn flying_at_a_wall_slows_to_what_stops_at_the_margin() {
        // Heading north (yaw 90°), a wall 1.5 m ahead, margin 1 m: 0.5 m left, 0.5 m/s allowed.
        let north = std::f32::consts::FRAC_PI_2;
        let v = limit_velocity([0.0, 0.8], north, &scan(0.0, 1.5), &on(AvoidBehaviour::Stop), 10.1);
        assert!(v[0].abs() < 1e-6 && (v[1] - 0.5).abs() < 1e-5, "{v:?}");
        let v = limit_velocity([0.0, 0.8], north, &scan(0.0, 0.9), &on(AvoidBehaviour::Stop), 10.1);
        assert!(v[1].abs() < 1e-6, "inside the margin: stopped, {v:?}");
        let far =
            limit_velocity([0.0, 0.8], north, &scan(0.0, 8.0), &on(AvoidBehaviour::Stop), 10.1);
        assert_eq!(far, [0.0, 0.8]);
    }

    #[test]
    fn slide_keeps_the_part_along_the_obstacle_and_stop_does_not() {
        // Heading east, flying north-east; an obstacle 45° left of the nose (due north-east).
        let v = [0.6, 0.6];
        let s = scan(-45.0, 1.2);
        let slid = limit_velocity(v, 0.0, &s, &on(AvoidBehaviour::Slide), 10.1);
        let stopped = limit_velocity(v, 0.0, &s, &on(AvoidBehaviour::Stop), 10.1);
        let toward = |w: [f32; 2]| (w[0] + w[1]) / 2f32.sqrt();
        assert!((toward(slid) - 0.2).abs() < 1e-5 && (toward(stopped) - 0.2).abs() < 1e-5);
        assert!((slid[0] - slid[1]).abs() < 1e-5, "nothing across it to keep here: {slid:?}");
        let across = limit_velocity([0.9, 0.3], 0.0, &s, &on(AvoidBehaviour::Slide), 10.1);
        assert!((across[0] - across[1] - 0.6).abs() < 1e-5, "the part along it stays: {across:?}");
    }

    #[test]
    fn an_obstacle_behind_the_direction_of_travel_or_a_stale_scan_changes_nothing() {
        let v = [0.8, 0.0];
        assert_eq!(limit_velocity(v, 0.0, &scan(180.0, 0.5), &on(AvoidBehaviour::Stop), 10.1), v);
        assert_eq!(limit_velocity(v, 0.0, &scan(0.0, 0.5), &on(AvoidBehaviour::Stop), 10.6), v);
        assert_eq!(limit_velocity(v, 0.0, &scan(0.0, 0.5), &AvoidConfig::default(), 10.1), v);
    }
}
