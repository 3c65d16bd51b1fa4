//! Home's latitude, longitude and altitude, and the flat-earth mapping between them and the
//! simulator's local ENU metres (ArduPilot's `Location` scaling: 1e-7° of latitude is
//! 0.011131884502145034 m, longitude scaled by cos(latitude)). Rooms are tens of metres, so the
//! flat-earth error is far below a millimetre.

/// Metres per 1e-7 degree of latitude (ArduPilot's LOCATION_SCALING_FACTOR).
const METRES_PER_E7: f64 = 0.011_131_884_502_145_034;

/// The geodetic position of home (the local origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoOrigin {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude of the floor at home, m above mean sea level.
    pub alt_amsl_m: f64,
}

impl Default for GeoOrigin {
    /// ArduPilot SITL's default home, CMAC (Canberra Model Aircraft Club): -35.363261, 149.165230, 584 m.
    fn default() -> Self {
        Self { lat_deg: -35.363_261, lon_deg: 149.165_230, alt_amsl_m: 584.0 }
    }
}

impl std::str::FromStr for GeoOrigin {
    type Err = String;

    /// Parses `LAT,LON[,ALT]` (degrees, degrees, metres AMSL), as sim_vehicle's `--custom-location`.
    fn from_str(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if !(2..=4).contains(&parts.len()) {
            return Err(format!("bad home \"{s}\": expected LAT,LON[,ALT]"));
        }
        let num = |i: usize, what: &str| -> Result<f64, String> {
            parts[i]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or(format!("bad {what} \"{}\" in \"{s}\"", parts[i]))
        };
        let lat_deg = num(0, "latitude")?;
        let lon_deg = num(1, "longitude")?;
        let alt_amsl_m = if parts.len() > 2 { num(2, "altitude")? } else { 0.0 };
        if lat_deg.abs() > 89.0 || lon_deg.abs() > 180.0 {
            return Err(format!("home \"{s}\" out of range (|lat| ≤ 89, |lon| ≤ 180)"));
        }
        Ok(Self { lat_deg, lon_deg, alt_amsl_m })
    }
}

impl GeoOrigin {
    fn lon_scale(&self) -> f64 {
        self.lat_deg.to_radians().cos().max(0.01)
    }

    /// The origin's latitude and longitude, degrees ×1e7 (MAVLink's integer form).
    pub fn origin_e7(&self) -> (i32, i32) {
        ((self.lat_deg * 1e7).round() as i32, (self.lon_deg * 1e7).round() as i32)
    }

    /// Offset from the origin `[east, north]` (m) → latitude, longitude, degrees ×1e7.
    pub fn to_global(&self, east_north_m: [f32; 2]) -> (i32, i32) {
        let (lat0, lon0) = (self.lat_deg * 1e7, self.lon_deg * 1e7);
        let lat = lat0 + east_north_m[1] as f64 / METRES_PER_E7;
        let lon = lon0 + east_north_m[0] as f64 / (METRES_PER_E7 * self.lon_scale());
        (lat.round() as i32, lon.round() as i32)
    }

    /// Latitude, longitude (degrees ×1e7) → offset from the origin `[east, north]`, m.
    pub fn to_local(&self, lat_e7: i32, lon_e7: i32) -> [f32; 2] {
        let (lat0, lon0) = (self.lat_deg * 1e7, self.lon_deg * 1e7);
        let north = (lat_e7 as f64 - lat0) * METRES_PER_E7;
        let east = (lon_e7 as f64 - lon0) * METRES_PER_E7 * self.lon_scale();
        [east as f32, north as f32]
    }

    /// Offset from the origin `[east, north, up]` (m) → latitude, longitude (degrees ×1e7) and
    /// altitude above sea level (mm).
    pub fn to_geodetic(&self, enu_m: [f32; 3]) -> (i32, i32, i32) {
        let (lat, lon) = self.to_global([enu_m[0], enu_m[1]]);
        (lat, lon, ((self.alt_amsl_m + enu_m[2] as f64) * 1000.0).round() as i32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_centimetre_exact() {
        let g = GeoOrigin::default();
        for en in [[0.0, 0.0], [10.0, -7.5], [-9.99, 9.99]] {
            let (lat, lon) = g.to_global(en);
            let back = g.to_local(lat, lon);
            assert!(
                (back[0] - en[0]).abs() < 0.01 && (back[1] - en[1]).abs() < 0.01,
                "{en:?} → {back:?}"
            );
        }
        assert_eq!(g.to_global([0.0, 0.0]), g.origin_e7());
    }

    #[test]
    fn one_metre_north_is_about_nine_microdegrees() {
        let g = GeoOrigin::default();
        let (lat, _) = g.to_global([0.0, 1.0]);
        assert_eq!(lat - g.origin_e7().0, 90);
    }

    #[test]
    fn parses_home_strings() {
        let g: GeoOrigin = "47.397742,8.545594,488".parse().unwrap();
        assert_eq!((g.lat_deg, g.lon_deg, g.alt_amsl_m), (47.397742, 8.545594, 488.0));
        assert!("1,2,3,4,5".parse::<GeoOrigin>().is_err());
        assert!("north,2".parse::<GeoOrigin>().unwrap_err().contains("latitude"));
        assert!("95,2".parse::<GeoOrigin>().is_err());
    }
}
