//! Return to launch, as ArduCopter flies it: climb to at least RTL_ALT above home where the mode
//! was entered, fly home at that height, land there.

use super::setpoints::{HEIGHT_TOLERANCE_M, climb_to, fly_to, horizontal_distance, land_at};
use super::types::{Settings, VehicleView};
use crate::vehicle::Setpoint;

/// Where an RTL is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rtl {
    /// Climbing over the held position to this height, m (world).
    Climb {
        /// Return height, m.
        z: f32,
    },
    /// Flying home at this height, m.
    Return {
        /// Return height, m.
        z: f32,
    },
    /// Descending over home.
    Land,
}

impl Rtl {
    /// An RTL starting at height `z_now` (m, world): its return height is the higher of that and
    /// RTL_ALT above home.
    pub fn start(z_now: f32, home: [f32; 3], settings: &Settings) -> Self {
        Rtl::Climb { z: z_now.max(home[2] + settings.rtl_alt_m) }
    }

    /// One step: the setpoint, and `true` once landed at home. The climb is over `hold`'s
    /// horizontal position.
    pub fn step(
        &mut self,
        view: &VehicleView,
        home: [f32; 3],
        hold: [f32; 3],
        settings: &Settings,
    ) -> (Setpoint, bool) {
        let home_xy = [home[0], home[1]];
        match *self {
            Rtl::Climb { z } => {
                if view.position[2] >= z - HEIGHT_TOLERANCE_M {
                    *self = Rtl::Return { z };
                }
                (climb_to([hold[0], hold[1], z]), false)
            }
            Rtl::Return { z } => {
                let d = horizontal_distance(view.position, home_xy);
                if d < settings.wp_radius_m {
                    *self = Rtl::Land;
                }
                (fly_to([home_xy[0], home_xy[1], z], view), false)
            }
            Rtl::Land => (land_at(home_xy, settings), view.landed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(position: [f32; 3], landed: bool) -> VehicleView {
        VehicleView { time_s: 0.0, position, velocity: [0.0; 3], yaw: 0.0, landed }
    }

    #[test]
    fn climbs_returns_and_lands() {
        let home = [0.0, 0.0, 0.1];
        let s = Settings::default();
        let mut rtl = Rtl::start(0.5, home, &s);
        assert_eq!(rtl, Rtl::Climb { z: 1.6 }, "at least RTL_ALT above home");
        assert_eq!(Rtl::start(3.0, home, &s), Rtl::Climb { z: 3.0 }, "never lower than now");
        let hold = [4.0, 3.0, 0.5];
        rtl.step(&view([4.0, 3.0, 1.0], false), home, hold, &s);
        assert_eq!(rtl, Rtl::Climb { z: 1.6 });
        rtl.step(&view([4.0, 3.0, 1.55], false), home, hold, &s);
        assert_eq!(rtl, Rtl::Return { z: 1.6 });
        rtl.step(&view([0.1, 0.1, 1.6], false), home, hold, &s);
        assert_eq!(rtl, Rtl::Land);
        assert!(!rtl.step(&view([0.0, 0.0, 0.5], false), home, hold, &s).1);
        assert!(rtl.step(&view([0.0, 0.0, 0.1], true), home, hold, &s).1);
    }
}
