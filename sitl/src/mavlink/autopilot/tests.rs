//! The mode machine against a point-mass "vehicle" that goes where the setpoint says: no physics,
//! just the decisions.

use depthnav_contract::frames::wrap_pi;

use super::*;
use crate::vehicle::{HorizontalSetpoint, Setpoint, VerticalSetpoint, YawSetpoint};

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
            HorizontalSetpoint::World { east_mps, north_mps }
            | HorizontalSetpoint::WorldAccel { east_mps, north_mps, .. } => (east_mps, north_mps),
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

fn run(ap: &mut Autopilot, pm: &mut PointMass, seconds: f64, mission: &[MissionCommand]) {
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
    let mut ap = Autopilot::new(HOME);
    let mut pm = PointMass::new();
    assert_eq!(ap.guided_now(), None, "not in GUIDED");
    ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
    ap.arm(&pm.view, false, &Settings::default()).unwrap();
    ap.takeoff(1.5, &pm.view).unwrap();
    let climb = GuidedTarget::Position { position: [HOME[0], HOME[1], 1.6], yaw: YawTarget::Hold };
    assert_eq!(ap.guided_now(), Some(climb), "the takeoff's target");
    run(&mut ap, &mut pm, 3.0, &[]);
    assert!((pm.view.position[2] - 1.6).abs() < 0.1, "{:?}", pm.view.position);
    assert!(!pm.view.landed && ap.armed());
    (ap, pm)
}

#[test]
fn arming_rules() {
    let mut ap = Autopilot::new(HOME);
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
    let mut ap = Autopilot::new(HOME);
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
    let target = GuidedTarget::Velocity {
        velocity: [0.5, 0.0, 0.0],
        accel: [0.0; 2],
        yaw: YawTarget::Rate(0.2),
    };
    assert!(ap.guided_target(Ok(target), &pm.view));
    assert_eq!(ap.guided_now(), Some(target));
    run(&mut ap, &mut pm, 2.0, &[]);
    assert!(pm.view.velocity[0] > 0.4 && pm.view.yaw > 0.3);
    let z = pm.view.position[2];
    run(&mut ap, &mut pm, 1.5, &[]); // past GUID_TIMEOUT (3 s)
    let stopped_at = pm.view.position;
    // What GUIDED reports flying now is the position it holds.
    let Some(GuidedTarget::Position { position, yaw: YawTarget::Hold }) = ap.guided_now() else {
        panic!("{:?}", ap.guided_now())
    };
    assert!((position[0] - stopped_at[0]).abs() < 0.05 && (position[2] - z).abs() < 0.05);
    run(&mut ap, &mut pm, 2.0, &[]);
    assert!((pm.view.position[0] - stopped_at[0]).abs() < 0.05, "holds after the timeout");
    assert!((pm.view.position[2] - z).abs() < 0.05, "zero climb holds the altitude");
}

#[test]
fn refused_setpoint_stops_and_says_why() {
    let (mut ap, mut pm) = airborne();
    ap.guided_target(
        Ok(GuidedTarget::Velocity {
            velocity: [1.0, 0.0, 0.0],
            accel: [0.0; 2],
            yaw: YawTarget::Hold,
        }),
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
    let mut ap = Autopilot::new(HOME);
    let pm = PointMass::new();
    ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
    ap.arm(&pm.view, false, &Settings::default()).unwrap();
    let t =
        GuidedTarget::Velocity { velocity: [1.0, 0.0, 0.0], accel: [0.0; 2], yaw: YawTarget::Hold };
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
        (pm.view.position[0] - HOME[0]).abs() < 0.5 && (pm.view.position[1] - HOME[1]).abs() < 0.5
    );
}

fn cmd(item: NavItem) -> MissionCommand {
    MissionCommand { item, autocontinue: true }
}

/// Item 0: home (never flown).
fn home() -> MissionCommand {
    cmd(NavItem::Waypoint {
        at: Location { offset: Some([0.0, 0.0]), up_m: 0.0, absolute: false },
        hold_s: 0.0,
    })
}

#[test]
fn auto_flies_takeoff_waypoint_land() {
    let mission = [
        home(),
        cmd(NavItem::Takeoff { up_m: 1.5 }),
        cmd(NavItem::Waypoint {
            at: Location { offset: Some([2.0, 1.0]), up_m: 1.0, absolute: false },
            hold_s: 0.0,
        }),
        cmd(NavItem::Do { id: 183, quiet: true }), // DO_SET_SERVO: done at once
        cmd(NavItem::Land { offset: None }),
    ];
    let mut ap = Autopilot::new(HOME);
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
fn waypoint_waits_its_hold_time_and_autocontinue_off_stops() {
    let at = Location { offset: Some([1.0, 0.0]), up_m: 1.5, absolute: false };
    let mission = [
        home(),
        cmd(NavItem::Takeoff { up_m: 1.5 }),
        MissionCommand { item: NavItem::Waypoint { at, hold_s: 2.0 }, autocontinue: false },
        cmd(NavItem::Land { offset: None }),
    ];
    let mut ap = Autopilot::new(HOME);
    let mut pm = PointMass::new();
    ap.set_mode(Mode::Guided, &pm.view, &mission).unwrap();
    ap.arm(&pm.view, false, &Settings::default()).unwrap();
    ap.set_mode(Mode::Auto, &pm.view, &mission).unwrap();
    run(&mut ap, &mut pm, 6.0, &mission);
    let reached: Vec<u16> = ap
        .drain_events()
        .filter_map(|e| if let Event::MissionItemReached(s) = e { Some(s) } else { None })
        .collect();
    // Reached on arrival (it waits), then again when the wait is over.
    assert_eq!(reached, vec![1, 2, 2]);
    assert!(!ap.mission_running() && ap.armed(), "stopped after the item, holding");
    assert_eq!(ap.mission_seq(), 2);
}

#[test]
fn rtl_item_returns_home_and_skipped_commands_are_reported() {
    let mission = [
        home(),
        cmd(NavItem::Takeoff { up_m: 1.0 }),
        cmd(NavItem::OtherNav(17)),
        cmd(NavItem::Rtl),
    ];
    let (mut ap, mut pm) = airborne();
    ap.guided_target(
        Ok(GuidedTarget::Position { position: [-3.0, -5.0, 1.6], yaw: YawTarget::Hold }),
        &pm.view,
    );
    run(&mut ap, &mut pm, 4.0, &mission);
    ap.mission_changed(&mission);
    ap.set_mode(Mode::Auto, &pm.view, &mission).unwrap();
    run(&mut ap, &mut pm, 15.0, &mission);
    assert!(texts(&mut ap).iter().any(|t| t == "Mission: skipping command 17"));
    assert!(!ap.armed(), "the RTL item lands and disarms");
    assert!((pm.view.position[0] - HOME[0]).abs() < 0.5, "{:?}", pm.view.position);
}

#[test]
fn auto_on_the_floor_needs_a_takeoff_first() {
    let mission = [
        home(),
        cmd(NavItem::Waypoint {
            at: Location { offset: None, up_m: 1.0, absolute: false },
            hold_s: 0.0,
        }),
    ];
    let mut ap = Autopilot::new(HOME);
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
fn change_speed_lasts_for_guided_and_auto_until_the_mode_changes() {
    let (mut ap, pm) = airborne();
    assert!(ap.set_position_speed(f32::NAN).is_err());
    assert!(ap.set_position_speed(0.0).is_err());
    assert_eq!(ap.position_speed_mps(), None, "refusals change nothing");
    ap.set_position_speed(0.7).unwrap();
    // Targets come and go; the speed stays for GUIDED.
    let target = GuidedTarget::Position { position: [0.0, 0.0, 1.6], yaw: YawTarget::Hold };
    assert!(ap.guided_target(Ok(target), &pm.view));
    assert_eq!(ap.position_speed_mps(), Some(0.7));
    ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
    assert_eq!(ap.position_speed_mps(), Some(0.7), "GUIDED again is no mode change");
    ap.set_mode(Mode::Brake, &pm.view, &[]).unwrap();
    assert_eq!(ap.position_speed_mps(), None);
    assert!(ap.set_position_speed(1.0).is_err(), "BRAKE has no position moves to speed");
    // AUTO takes it too.
    let mission = [
        home(),
        cmd(NavItem::Waypoint {
            at: Location { offset: Some([1.0, 0.0]), up_m: 1.5, absolute: false },
            hold_s: 0.0,
        }),
    ];
    ap.set_mode(Mode::Auto, &pm.view, &mission).unwrap();
    ap.set_position_speed(3.0).unwrap();
    assert_eq!(ap.position_speed_mps(), Some(3.0));
    ap.set_mode(Mode::Rtl, &pm.view, &mission).unwrap();
    assert_eq!(ap.position_speed_mps(), None, "RTL starts at WPNAV_SPEED");
    ap.set_position_speed(1.0).unwrap();
    assert_eq!(ap.position_speed_mps(), Some(1.0), "and takes one, as Copter's RTL does");
}

/// Flies `seconds` under `settings`.
fn run_with(ap: &mut Autopilot, pm: &mut PointMass, seconds: f64, settings: &Settings) {
    for _ in 0..(seconds / DT).round() as usize {
        let sp = ap.update(&pm.view, settings, &[]);
        pm.step(&sp, ap.armed());
    }
}

/// Flies GUIDED east at 1 m/s from over home under `settings`, whose fence is 2 m out: still in
/// GUIDED at 1.5 m, in `then` (the action) once past it.
fn fly_east_out_of_2m(ap: &mut Autopilot, pm: &mut PointMass, settings: &Settings, then: Mode) {
    let east =
        GuidedTarget::Velocity { velocity: [1.0, 0.0, 0.0], accel: [0.0; 2], yaw: YawTarget::Hold };
    assert!(ap.guided_target(Ok(east), &pm.view));
    run_with(ap, pm, 1.5, settings);
    assert_eq!(ap.mode(), Mode::Guided, "1.5 m east: inside the fence");
    run_with(ap, pm, 1.0, settings);
    assert_eq!(ap.mode(), then);
}

fn fenced(action: FenceAction) -> Settings {
    let fence = FenceConfig {
        enabled: true,
        alt_max: false,
        radius_m: 2.0,
        action,
        ..FenceConfig::default()
    };
    Settings { fence, ..Settings::default() }
}

#[test]
fn a_circle_breach_in_guided_switches_to_rtl_which_clears_it() {
    let (mut ap, mut pm) = airborne();
    let settings = fenced(FenceAction::Rtl);
    fly_east_out_of_2m(&mut ap, &mut pm, &settings, Mode::Rtl);
    assert!(ap.fence_status(&settings.fence).breach_time_s > 0.0);
    run_with(&mut ap, &mut pm, 12.0, &settings);
    let said = texts(&mut ap);
    let at = |t: &str| said.iter().position(|s| s == t);
    let (breached, cleared) = (at("Circle fence breached"), at("Fence breach cleared"));
    assert!(breached.is_some() && breached < cleared, "{said:?}");
    assert!(!ap.armed(), "RTL landed at home");
    let status = ap.fence_status(&settings.fence);
    assert!(!status.breached.any() && status.count == 1);
}

#[test]
fn fence_actions_report_land_or_brake() {
    for (action, mode) in [
        (FenceAction::ReportOnly, Mode::Guided),
        (FenceAction::Land, Mode::Land),
        (FenceAction::Brake, Mode::Brake),
        (FenceAction::SmartRtlOrLand, Mode::Land),
        (FenceAction::SmartRtlOrRtl, Mode::Rtl),
    ] {
        let (mut ap, mut pm) = airborne();
        fly_east_out_of_2m(&mut ap, &mut pm, &fenced(action), mode);
        assert!(texts(&mut ap).iter().any(|t| t == "Circle fence breached"), "{action:?}");
    }
}

#[test]
fn the_fence_refuses_arming_and_disarms_on_the_floor() {
    let mut ap = Autopilot::new(HOME);
    let mut pm = PointMass::new();
    ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
    let none = Settings {
        fence: FenceConfig { circle: false, alt_max: false, ..fenced(FenceAction::Rtl).fence },
        ..Settings::default()
    };
    assert_eq!(
        ap.arm(&pm.view, false, &none).unwrap_err(),
        "PreArm: Fences enabled, but none selected"
    );
    // Armed on the floor outside the fence (forced): a new breach disarms.
    let tiny = Settings {
        fence: FenceConfig { radius_m: 1.0, margin_m: 0.5, ..fenced(FenceAction::Rtl).fence },
        ..Settings::default()
    };
    // Home locked where it is (DO_SET_HOME), so arming 1.5 m away does not move the circle.
    ap.set_home(HOME);
    pm.view.position[0] += 1.5;
    ap.arm(&pm.view, true, &tiny).unwrap();
    run_with(&mut ap, &mut pm, 0.05, &tiny);
    assert!(!ap.armed());
    assert!(!texts(&mut ap).iter().any(|t| t.contains("breached")), "not reported on the floor");
    assert!(ap.arm(&pm.view, false, &tiny).unwrap_err().contains("Vehicle breaching Circle fence"));
}

/// The fence `FENCE_TYPE` `types` only (1 max altitude, 2 circle, 4 polygon, 8 min altitude).
fn fenced_by(types: u8, action: FenceAction) -> Settings {
    let fence = FenceConfig {
        alt_max: types & 1 != 0,
        circle: types & 2 != 0,
        polygon: types & 4 != 0,
        alt_min: types & 8 != 0,
        ..fenced(action).fence
    };
    Settings { fence, ..Settings::default() }
}

#[test]
fn a_polygon_breach_in_guided_brakes_and_then_refuses_arming() {
    let (mut ap, mut pm) = airborne();
    let square = vec![[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]];
    ap.fence_changed(&FenceZones { inclusion_polygons: vec![square], ..FenceZones::default() });
    let settings = fenced_by(4, FenceAction::Brake);
    fly_east_out_of_2m(&mut ap, &mut pm, &settings, Mode::Brake);
    assert!(texts(&mut ap).iter().any(|t| t == "Polygon fence breached"));
    let status = ap.fence_status(&settings.fence);
    assert!(status.present && status.breached.polygon && status.count == 1, "{status:?}");
    // Landed outside the square, the vehicle cannot arm again.
    ap.set_mode(Mode::Land, &pm.view, &[]).unwrap();
    run_with(&mut ap, &mut pm, 5.0, &settings);
    assert!(!ap.armed());
    ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
    let refused = ap.arm(&pm.view, false, &settings).unwrap_err();
    assert_eq!(refused, "PreArm: Vehicle breaching Polygon fence");
}

#[test]
fn the_min_altitude_fence_enables_on_the_climb_breaches_on_a_descent_and_rtl_lands() {
    let mut ap = Autopilot::new(HOME);
    let mut pm = PointMass::new();
    let mut settings = fenced_by(8, FenceAction::Rtl);
    (settings.fence.alt_min_m, settings.fence.margin_m) = (1.0, 0.3);
    ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
    ap.arm(&pm.view, false, &settings).unwrap();
    ap.takeoff(1.5, &pm.view).unwrap();
    run_with(&mut ap, &mut pm, 3.0, &settings);
    assert_eq!(texts(&mut ap).last().unwrap(), "Min Alt fence enabled (auto enable)");
    let down = GuidedTarget::Velocity {
        velocity: [0.0, 0.0, -0.5],
        accel: [0.0; 2],
        yaw: YawTarget::Hold,
    };
    assert!(ap.guided_target(Ok(down), &pm.view));
    run_with(&mut ap, &mut pm, 0.5, &settings);
    assert_eq!(ap.mode(), Mode::Guided, "0.25 m down: still above 1 m");
    run_with(&mut ap, &mut pm, 1.0, &settings);
    assert_eq!(ap.mode(), Mode::Rtl);
    assert_eq!(ap.fence_status(&settings.fence).count, 1);
    run_with(&mut ap, &mut pm, 15.0, &settings);
    assert!(!ap.armed(), "RTL climbed back over the floor, came home and landed");
    let said = texts(&mut ap);
    let at = |t: &str| said.iter().position(|s| s == t).unwrap_or_else(|| panic!("{t}: {said:?}"));
    let breached = at("Min Alt fence breached");
    let cleared = at("Fence breach cleared");
    let disabled = at("Min Alt fence auto-disabled");
    assert!(breached < cleared && cleared < disabled, "{said:?}");
}

#[test]
fn arming_moves_home_unless_do_set_home_locked_it() {
    let mut ap = Autopilot::new(HOME);
    let mut pm = PointMass::new();
    ap.set_mode(Mode::Guided, &pm.view, &[]).unwrap();
    // Carried 2 m east and armed there: home follows, the origin stays (ArduCopter's arming).
    pm.view.position[0] += 2.0;
    ap.arm(&pm.view, false, &Settings::default()).unwrap();
    assert_eq!(ap.home(), pm.view.position);
    assert_eq!(ap.origin(), HOME);
    ap.disarm(true).unwrap();
    // Locked by DO_SET_HOME: arming elsewhere leaves it.
    let locked = [HOME[0] - 1.0, HOME[1] + 1.0, HOME[2]];
    ap.set_home(locked);
    pm.view.position[1] += 3.0;
    ap.arm(&pm.view, false, &Settings::default()).unwrap();
    assert_eq!(ap.home(), locked);
    assert_eq!(ap.origin(), HOME);
}
