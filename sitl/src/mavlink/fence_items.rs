//! Fence items over the mission protocol (MAV_MISSION_TYPE_FENCE), as ArduPilot takes them:
//! each item read as it arrives (`MissionItemProtocol_Fence`: frame, param1, command), the whole
//! upload checked once complete (`AC_PolyFence_loader::validate_fence`: vertex counts and types,
//! radii, one return point, latitudes and longitudes, the storage it needs), and the zones the
//! autopilot checks built from it ([`FenceZones`], metres from home by the SITL's flat-earth
//! scaling). A download returns the items as ArduPilot rebuilds them from its storage.

use mavlink::dialects::ardupilotmega::{MavCmd, MavMissionResult, MavMissionType};
use num_traits::FromPrimitive;

use super::autopilot::{Circle, FenceZones};
use super::geo::GeoOrigin;
use super::mav_frame;
use super::raw::MissionItem;

/// Bytes of fence storage (ArduCopter SITL's three fence areas, 48 + 256 + 256).
const STORAGE_BYTES: usize = 560;
/// Most items a fence upload may hold (ArduPilot's `max_items`: the storage over 8 bytes an item).
pub const MAX_FENCE_ITEMS: usize = STORAGE_BYTES / 8;

/// What a fence item is, with its param1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FenceItemKind {
    /// A vertex of a polygon to stay inside, of `vertex_count` vertices.
    InclusionVertex {
        /// The polygon's vertices, each of its items repeating it.
        vertex_count: u8,
    },
    /// A vertex of a polygon to stay outside.
    ExclusionVertex {
        /// The polygon's vertices.
        vertex_count: u8,
    },
    /// The centre of a circle to stay inside.
    InclusionCircle {
        /// Radius, m.
        radius_m: f32,
    },
    /// The centre of a circle to stay outside.
    ExclusionCircle {
        /// Radius, m.
        radius_m: f32,
    },
    /// Where Plane returns after a breach (Copter's RTL goes home).
    ReturnPoint,
}

impl FenceItemKind {
    /// ArduPilot's `AC_PolyFenceType` number, which its refusals name.
    fn type_number(self) -> u8 {
        match self {
            FenceItemKind::InclusionVertex { .. } => 98,
            FenceItemKind::ExclusionVertex { .. } => 97,
            FenceItemKind::ReturnPoint => 95,
            FenceItemKind::ExclusionCircle { .. } => 93,
            FenceItemKind::InclusionCircle { .. } => 92,
        }
    }

    fn command(self) -> MavCmd {
        use MavCmd::*;
        match self {
            FenceItemKind::InclusionVertex { .. } => MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            FenceItemKind::ExclusionVertex { .. } => MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
            FenceItemKind::InclusionCircle { .. } => MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
            FenceItemKind::ExclusionCircle { .. } => MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            FenceItemKind::ReturnPoint => MAV_CMD_NAV_FENCE_RETURN_POINT,
        }
    }

    fn param1(self) -> f32 {
        match self {
            FenceItemKind::InclusionVertex { vertex_count }
            | FenceItemKind::ExclusionVertex { vertex_count } => vertex_count as f32,
            FenceItemKind::InclusionCircle { radius_m }
            | FenceItemKind::ExclusionCircle { radius_m } => radius_m,
            FenceItemKind::ReturnPoint => 0.0,
        }
    }
}

/// One stored fence item.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceItem {
    /// What it is.
    pub kind: FenceItemKind,
    /// Latitude, degrees ×1e7.
    pub lat_e7: i32,
    /// Longitude, degrees ×1e7.
    pub lon_e7: i32,
}

impl FenceItem {
    /// Reads an uploaded item; `Err` is the MISSION_ACK result that ends the upload, as
    /// ArduPilot's (a frame without latitude and longitude, param1 NaN or a vertex count outside
    /// 0–255, another command).
    pub fn from_mission_item(item: &MissionItem) -> Result<Self, MavMissionResult> {
        if !mav_frame::is_global(item.frame) {
            return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
        }
        let param1 = item.params[0];
        if !param1.is_finite() {
            return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1);
        }
        let vertex_count = || {
            (0.0..=255.0)
                .contains(&param1)
                .then_some(param1 as u8)
                .ok_or(MavMissionResult::MAV_MISSION_INVALID_PARAM1)
        };
        use MavCmd::*;
        let kind = match MavCmd::from_u16(item.command) {
            Some(MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION) => {
                FenceItemKind::InclusionVertex { vertex_count: vertex_count()? }
            }
            Some(MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION) => {
                FenceItemKind::ExclusionVertex { vertex_count: vertex_count()? }
            }
            Some(MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION) => {
                FenceItemKind::InclusionCircle { radius_m: param1 }
            }
            Some(MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION) => {
                FenceItemKind::ExclusionCircle { radius_m: param1 }
            }
            Some(MAV_CMD_NAV_FENCE_RETURN_POINT) => FenceItemKind::ReturnPoint,
            _ => return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED),
        };
        Ok(Self { kind, lat_e7: item.x, lon_e7: item.y })
    }

    /// The item a download sends as item `seq`: as ArduPilot rebuilds it from storage (frame
    /// GLOBAL, altitude 0, param1 the vertex count or radius, the other params 0).
    pub fn to_mission_item(&self, seq: u16) -> MissionItem {
        MissionItem {
            seq,
            command: self.kind.command() as u16,
            frame: 0,
            params: [self.kind.param1(), 0.0, 0.0, 0.0],
            x: self.lat_e7,
            y: self.lon_e7,
            z: 0.0,
            current: 0,
            autocontinue: 0,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE as u8,
            target_system: 0,
            target_component: 0,
        }
    }
}

/// A polygon whose vertices are still being read.
struct OpenPolygon {
    kind: FenceItemKind,
    vertex_count: u8,
    vertices: Vec<[f32; 2]>,
}

/// Checks a complete upload as ArduPilot's `validate_fence` and its storage check do, and builds
/// its zones (positions m east and north of `geo`'s home). `Err` is ArduPilot's STATUSTEXT for the
/// refusal; the upload is then acknowledged MAV_MISSION_ERROR and the fence kept as it was.
pub fn fence_zones(items: &[FenceItem], geo: &GeoOrigin) -> Result<FenceZones, String> {
    let mut zones = FenceZones::default();
    let mut open: Option<OpenPolygon> = None;
    // The storage's header; each zone adds its type byte and data.
    let mut storage_bytes = 4;
    for item in items {
        let kind = item.kind;
        let got = kind.type_number();
        let wanted = open.as_ref().map(|p| p.kind.type_number());
        match kind {
            FenceItemKind::InclusionVertex { vertex_count }
            | FenceItemKind::ExclusionVertex { vertex_count } => {
                if vertex_count < 3 {
                    return Err(format!("Invalid vertex count ({vertex_count})"));
                }
                let polygon = open.get_or_insert_with(|| {
                    // Type and vertex count bytes.
                    storage_bytes += 2;
                    OpenPolygon { kind, vertex_count, vertices: Vec::new() }
                });
                if polygon.kind.type_number() != got {
                    let want = polygon.kind.type_number();
                    return Err(format!("Received incorrect vertex type (want={want} got={got})"));
                }
                if polygon.vertex_count != vertex_count {
                    let want = polygon.vertex_count;
                    return Err(format!("Unexpected vertex count want={want} got={vertex_count}"));
                }
                storage_bytes += 8;
            }
            FenceItemKind::InclusionCircle { radius_m }
            | FenceItemKind::ExclusionCircle { radius_m } => {
                if let Some(want) = wanted {
                    return Err(format!("Received incorrect type (want={want} got={got})"));
                }
                if radius_m <= 0.0 {
                    return Err("Non-positive circle radius".into());
                }
                storage_bytes += 13;
            }
            FenceItemKind::ReturnPoint => {
                if let Some(want) = wanted {
                    return Err(format!("Received incorrect type (want={want} got={got})"));
                }
                if zones.return_point_m.is_some() {
                    return Err("Multiple return points".into());
                }
                storage_bytes += 9;
            }
        }
        if item.lat_e7.unsigned_abs() > 900_000_000 || item.lon_e7.unsigned_abs() > 1_800_000_000 {
            return Err("Bad lat or lon".into());
        }
        let at = geo.to_local(item.lat_e7, item.lon_e7);
        match kind {
            FenceItemKind::InclusionCircle { radius_m } => {
                zones.inclusion_circles.push(Circle { centre_m: at, radius_m })
            }
            FenceItemKind::ExclusionCircle { radius_m } => {
                zones.exclusion_circles.push(Circle { centre_m: at, radius_m })
            }
            FenceItemKind::ReturnPoint => zones.return_point_m = Some(at),
            FenceItemKind::InclusionVertex { .. } | FenceItemKind::ExclusionVertex { .. } => {
                let polygon = open.as_mut().expect("opened above");
                polygon.vertices.push(at);
                if polygon.vertices.len() == polygon.vertex_count as usize {
                    let done = open.take().expect("open");
                    match done.kind {
                        FenceItemKind::InclusionVertex { .. } => {
                            zones.inclusion_polygons.push(done.vertices)
                        }
                        _ => zones.exclusion_polygons.push(done.vertices),
                    }
                }
            }
        }
    }
    if open.is_some() {
        return Err("Incorrect item count".into());
    }
    if storage_bytes > STORAGE_BYTES {
        return Err("Fence exceeds storage size".into());
    }
    Ok(zones)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geo() -> GeoOrigin {
        GeoOrigin::default()
    }

    /// The item at `east_north_m` from home.
    fn item(kind: FenceItemKind, east_north_m: [f32; 2]) -> FenceItem {
        let (lat_e7, lon_e7) = geo().to_global(east_north_m);
        FenceItem { kind, lat_e7, lon_e7 }
    }

    fn polygon(kind: FenceItemKind, corners: &[[f32; 2]]) -> Vec<FenceItem> {
        corners.iter().map(|c| item(kind, *c)).collect()
    }

    const SQUARE: [[f32; 2]; 4] = [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]];
    const INCLUDE_4: FenceItemKind = FenceItemKind::InclusionVertex { vertex_count: 4 };
    const EXCLUDE_3: FenceItemKind = FenceItemKind::ExclusionVertex { vertex_count: 3 };

    fn wire(command: MavCmd, param1: f32, frame: u8) -> MissionItem {
        let mut m = item(FenceItemKind::ReturnPoint, [1.0, 2.0]).to_mission_item(0);
        (m.command, m.params[0], m.frame) = (command as u16, param1, frame);
        m
    }

    #[test]
    fn items_read_as_ardupilot_reads_them() {
        use MavCmd::*;
        use MavMissionResult::*;
        let read =
            |command, param1, frame| FenceItem::from_mission_item(&wire(command, param1, frame));
        let vertex = read(MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 4.0, 3).unwrap();
        assert_eq!(vertex.kind, INCLUDE_4);
        let circle = read(MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 2.5, 6).unwrap();
        assert_eq!(circle.kind, FenceItemKind::ExclusionCircle { radius_m: 2.5 });
        assert_eq!(
            read(MAV_CMD_NAV_FENCE_RETURN_POINT, 0.0, 0).unwrap().kind,
            FenceItemKind::ReturnPoint
        );
        assert_eq!(
            read(MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 2.0, 1),
            Err(MAV_MISSION_UNSUPPORTED_FRAME)
        );
        assert_eq!(
            read(MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, f32::NAN, 3),
            Err(MAV_MISSION_INVALID_PARAM1)
        );
        let too_many = read(MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 256.0, 3);
        assert_eq!(too_many, Err(MAV_MISSION_INVALID_PARAM1));
        assert_eq!(read(MAV_CMD_NAV_WAYPOINT, 0.0, 3), Err(MAV_MISSION_UNSUPPORTED));
        // A download gives back what was read.
        let back = FenceItem::from_mission_item(&vertex.to_mission_item(3)).unwrap();
        assert_eq!(back, vertex);
        let m = circle.to_mission_item(5);
        assert_eq!((m.seq, m.frame, m.params[0], m.z, m.mission_type), (5, 0, 2.5, 0.0, 1));
    }

    #[test]
    fn a_valid_fence_becomes_zones_in_metres_from_home() {
        let mut items = polygon(INCLUDE_4, &SQUARE);
        items.extend(polygon(EXCLUDE_3, &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]));
        items.push(item(FenceItemKind::InclusionCircle { radius_m: 5.0 }, [1.0, 1.0]));
        items.push(item(FenceItemKind::ExclusionCircle { radius_m: 0.5 }, [-1.0, 1.0]));
        items.push(item(FenceItemKind::ReturnPoint, [0.5, -0.5]));
        let zones = fence_zones(&items, &geo()).unwrap();
        assert_eq!((zones.inclusion_polygons.len(), zones.exclusion_polygons.len()), (1, 1));
        assert_eq!(zones.count(), 4);
        let corner = zones.inclusion_polygons[0][2];
        assert!((corner[0] - 2.0).abs() < 0.01 && (corner[1] - 2.0).abs() < 0.01, "{corner:?}");
        assert!((zones.inclusion_circles[0].radius_m - 5.0).abs() < 1e-6);
        let back = zones.return_point_m.unwrap();
        assert!((back[0] - 0.5).abs() < 0.01 && (back[1] + 0.5).abs() < 0.01);
        assert_eq!(fence_zones(&[], &geo()).unwrap(), FenceZones::default(), "empty: cleared");
    }

    #[test]
    fn malformed_fences_are_refused_with_ardupilots_words() {
        let refused = |items: Vec<FenceItem>| fence_zones(&items, &geo()).unwrap_err();
        let two = FenceItemKind::InclusionVertex { vertex_count: 2 };
        assert_eq!(refused(polygon(two, &SQUARE[..2])), "Invalid vertex count (2)");
        assert_eq!(refused(polygon(INCLUDE_4, &SQUARE[..3])), "Incorrect item count");
        let mut mixed = polygon(INCLUDE_4, &SQUARE[..2]);
        mixed.push(item(FenceItemKind::ExclusionVertex { vertex_count: 4 }, [0.0, 0.0]));
        assert_eq!(refused(mixed), "Received incorrect vertex type (want=98 got=97)");
        let mut recount = polygon(INCLUDE_4, &SQUARE[..2]);
        recount.push(item(FenceItemKind::InclusionVertex { vertex_count: 5 }, [0.0, 0.0]));
        assert_eq!(refused(recount), "Unexpected vertex count want=4 got=5");
        let mut interrupted = polygon(INCLUDE_4, &SQUARE[..2]);
        interrupted.push(item(FenceItemKind::InclusionCircle { radius_m: 1.0 }, [0.0, 0.0]));
        assert_eq!(refused(interrupted), "Received incorrect type (want=98 got=92)");
        let flat = item(FenceItemKind::ExclusionCircle { radius_m: 0.0 }, [0.0, 0.0]);
        assert_eq!(refused(vec![flat]), "Non-positive circle radius");
        let home = item(FenceItemKind::ReturnPoint, [0.0, 0.0]);
        assert_eq!(refused(vec![home, home]), "Multiple return points");
        let off_earth = FenceItem { lat_e7: 910_000_000, ..home };
        assert_eq!(refused(vec![off_earth]), "Bad lat or lon");
        // 69 vertices of one polygon: 4 + 2 + 69 × 8 = 558 bytes fit; 70 need 566.
        let ring = |n: u8| {
            let kind = FenceItemKind::InclusionVertex { vertex_count: n };
            let corner = |i: u8| {
                let a = i as f32 / n as f32 * std::f32::consts::TAU;
                [3.0 * a.cos(), 3.0 * a.sin()]
            };
            (0..n).map(|i| item(kind, corner(i))).collect::<Vec<_>>()
        };
        assert!(fence_zones(&ring(69), &geo()).is_ok());
        assert_eq!(refused(ring(70)), "Fence exceeds storage size");
    }
}
