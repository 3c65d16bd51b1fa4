//! COMMAND_LONG and COMMAND_INT, one function per `MAV_CMD` as ArduPilot's `handle_command_*`,
//! and SET_MODE. Commands are read raw, so an id the dialect lacks is still answered
//! (UNSUPPORTED); every command addressed to us gets exactly one COMMAND_ACK, after the status
//! texts it caused.

// GET_HOME_POSITION, GET_MESSAGE_INTERVAL, REQUEST_AUTOPILOT_CAPABILITIES and SET_MODE are
// deprecated in MAVLink; ArduCopter still answers them and ground stations still send them.
#![allow(deprecated)]

use mavlink::dialects::ardupilotmega::{
    HOME_POSITION_DATA, MavCmd, MavModeFlag, MavResult, MavSeverity, SET_MODE_DATA,
};
use num_traits::FromPrimitive;

use super::{Context, Followup, nav_command, requests, status_text};
use crate::mavlink::autopilot::Mode;
use crate::mavlink::copter;
use crate::mavlink::outbox::{Destination, Origin, Outbox, Payload};
use crate::mavlink::raw::CommandRequest;

/// HOME_POSITION's message id, broadcast after DO_SET_HOME.
pub(crate) const HOME_POSITION_ID: u32 = <HOME_POSITION_DATA as mavlink::MessageData>::ID;

/// COMPONENT_ARM_DISARM param2 that arms or disarms whatever the checks say (ArduPilot's).
const FORCE_ARM_DISARM: f32 = 2989.0;
/// COMPONENT_ARM_DISARM param2 that disarms in flight (ArduPilot's).
const FORCE_DISARM: f32 = 21196.0;

/// Handles a command addressed to us: runs it, reports what the autopilot said, acknowledges it.
pub fn handle(cx: &mut Context, from: Origin, cmd: &CommandRequest) -> Followup {
    let command = MavCmd::from_u16(cmd.command);
    let result = command.map_or(MavResult::MAV_RESULT_UNSUPPORTED, |c| run(cx, c, cmd));
    cx.report();
    ack(cx.out, from, cmd.command, result);
    match command {
        Some(c) if result == MavResult::MAV_RESULT_ACCEPTED => after_ack(cx, from, c, cmd),
        _ => Followup::None,
    }
}

/// SET_MODE: as DO_SET_MODE, and acknowledged as DO_SET_MODE (as ArduPilot does).
pub fn set_mode(cx: &mut Context, from: Origin, m: &SET_MODE_DATA) {
    let result = if m.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) {
        change_mode(cx, m.custom_mode)
    } else {
        MavResult::MAV_RESULT_FAILED
    };
    cx.report();
    ack(cx.out, from, MavCmd::MAV_CMD_DO_SET_MODE as u16, result);
}

fn ack(out: &mut Outbox, from: Origin, command: u16, result: MavResult) {
    out.push(
        Destination::Link(from.link),
        Payload::CommandAck {
            command,
            result,
            target_system: from.system_id,
            target_component: from.component_id,
        },
    );
}

fn accepted(r: Result<(), String>) -> MavResult {
    if r.is_ok() { MavResult::MAV_RESULT_ACCEPTED } else { MavResult::MAV_RESULT_FAILED }
}

fn run(cx: &mut Context, command: MavCmd, cmd: &CommandRequest) -> MavResult {
    use MavCmd::*;
    match command {
        MAV_CMD_COMPONENT_ARM_DISARM => arm_disarm(cx, cmd),
        MAV_CMD_NAV_TAKEOFF => accepted(cx.autopilot.takeoff(cmd.param(7), &cx.view)),
        MAV_CMD_CONDITION_YAW => nav_command::condition_yaw(cx, cmd),
        MAV_CMD_DO_CHANGE_SPEED => nav_command::change_speed(cx, cmd),
        MAV_CMD_DO_REPOSITION => nav_command::reposition(cx, cmd),
        MAV_CMD_DO_SET_HOME => nav_command::set_home(cx, cmd),
        MAV_CMD_NAV_LAND => fly_mode(cx, Mode::Land),
        MAV_CMD_NAV_RETURN_TO_LAUNCH => fly_mode(cx, Mode::Rtl),
        MAV_CMD_DO_SET_MODE => {
            let custom = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as u32;
            if (cmd.param(1) as u32) & custom != 0 {
                change_mode(cx, cmd.param(2) as u32)
            } else {
                MavResult::MAV_RESULT_FAILED
            }
        }
        MAV_CMD_MISSION_START => {
            let first = cmd.param(1).max(0.0) as u16;
            accepted(cx.autopilot.mission_start(&cx.view, cx.missions.commands(), first))
        }
        MAV_CMD_DO_SET_MISSION_CURRENT => {
            let seq = cmd.param(1).max(0.0) as u16;
            accepted(cx.autopilot.set_mission_current(seq, cx.missions.commands()))
        }
        MAV_CMD_SET_MESSAGE_INTERVAL => requests::set_message_interval(cx, cmd),
        MAV_CMD_GET_MESSAGE_INTERVAL => MavResult::MAV_RESULT_ACCEPTED,
        MAV_CMD_REQUEST_MESSAGE
        | MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
        | MAV_CMD_GET_HOME_POSITION => requests::can_send(requests::requested_id(command, cmd)),
        MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN => reboot(cx, cmd),
        _ => MavResult::MAV_RESULT_UNSUPPORTED,
    }
}

/// What follows an accepted command's ACK: a requested message, a MESSAGE_INTERVAL, a reboot.
fn after_ack(cx: &mut Context, from: Origin, command: MavCmd, cmd: &CommandRequest) -> Followup {
    use MavCmd::*;
    match command {
        MAV_CMD_REQUEST_MESSAGE
        | MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
        | MAV_CMD_GET_HOME_POSITION => Followup::Send(requests::requested_id(command, cmd)),
        MAV_CMD_GET_MESSAGE_INTERVAL => {
            requests::message_interval(cx, from, cmd.param(1).max(0.0) as u32);
            Followup::None
        }
        MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN => Followup::Reboot,
        MAV_CMD_DO_SET_HOME => Followup::Broadcast(HOME_POSITION_ID),
        _ => Followup::None,
    }
}

/// COMPONENT_ARM_DISARM: param1 1 arms (pre-arm checks unless forced), 0 disarms (refused in
/// flight unless forced).
fn arm_disarm(cx: &mut Context, cmd: &CommandRequest) -> MavResult {
    let p2 = cmd.param(2);
    if cmd.param(1) == 1.0 {
        let settings = cx.params.settings();
        accepted(cx.autopilot.arm(&cx.view, p2 == FORCE_ARM_DISARM, &settings))
    } else if cmd.param(1) == 0.0 {
        accepted(cx.autopilot.disarm(p2 == FORCE_DISARM || p2 == FORCE_ARM_DISARM))
    } else {
        MavResult::MAV_RESULT_DENIED
    }
}

/// NAV_LAND, NAV_RETURN_TO_LAUNCH: the mode that flies it.
fn fly_mode(cx: &mut Context, mode: Mode) -> MavResult {
    accepted(cx.autopilot.set_mode(mode, &cx.view, cx.missions.commands()))
}

/// DO_SET_MODE and SET_MODE: the ArduCopter mode `custom_mode`.
fn change_mode(cx: &mut Context, custom_mode: u32) -> MavResult {
    let Some(mode) = copter::mode(custom_mode) else {
        let text = format!("Mode change to {custom_mode} failed");
        status_text(cx.out, MavSeverity::MAV_SEVERITY_WARNING, &text);
        return MavResult::MAV_RESULT_FAILED;
    };
    let result = cx.autopilot.set_mode(mode, &cx.view, cx.missions.commands());
    cx.report();
    accepted(result)
}

/// PREFLIGHT_REBOOT_SHUTDOWN: param1 1 reboots the autopilot, disarmed only.
fn reboot(cx: &mut Context, cmd: &CommandRequest) -> MavResult {
    if cmd.param(1) != 1.0 {
        MavResult::MAV_RESULT_UNSUPPORTED
    } else if cx.autopilot.armed() {
        status_text(cx.out, MavSeverity::MAV_SEVERITY_WARNING, "Reboot: disarm first");
        MavResult::MAV_RESULT_FAILED
    } else {
        MavResult::MAV_RESULT_ACCEPTED
    }
}

#[cfg(test)]
mod tests {
    use mavlink::MessageData;
    use mavlink::dialects::ardupilotmega::{
        AUTOPILOT_VERSION_DATA, HOME_POSITION_DATA, MavMessage, SYS_STATUS_DATA,
    };

    use super::*;
    use crate::mavlink::gcs::harness::{GCS, Harness, text};

    const ACCEPTED: MavResult = MavResult::MAV_RESULT_ACCEPTED;
    const FAILED: MavResult = MavResult::MAV_RESULT_FAILED;

    fn p1(p: f32) -> [f32; 7] {
        [p, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    }

    fn guided(h: &mut Harness) {
        h.command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks(), [(176, ACCEPTED)]);
        assert_eq!(h.autopilot.mode(), Mode::Guided);
    }

    #[test]
    fn arm_is_accepted_and_arms() {
        let mut h = Harness::new();
        guided(&mut h);
        assert_eq!(h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0)), Followup::None);
        let replies = h.replies();
        assert!(h.autopilot.armed());
        // "Arming motors" first, then exactly one ACK, to the sender.
        assert!(
            matches!(&replies[0].payload, Payload::Message(m) if text(m).as_deref() == Some("Arming motors"))
        );
        assert_eq!(
            replies[1].payload,
            Payload::CommandAck {
                command: 400,
                result: ACCEPTED,
                target_system: 255,
                target_component: 190
            }
        );
        assert_eq!(replies[1].to, Destination::Link(GCS.link));
        assert_eq!(replies.len(), 2);
    }

    #[test]
    fn arming_refusals_and_disarm_rules() {
        let mut h = Harness::new();
        h.command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 9.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        h.replies();
        h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0));
        let messages = h.messages();
        assert_eq!(text(&messages[0]).as_deref(), Some("Arm: Mode not armable"));
        assert!(!h.autopilot.armed());
        // param2 2989 forces.
        h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 2989.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks(), [(400, ACCEPTED)]);
        assert!(h.autopilot.armed());
        // param1 neither 0 nor 1.
        h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(0.5));
        assert_eq!(h.acks(), [(400, MavResult::MAV_RESULT_DENIED)]);

        let mut h = Harness::airborne();
        h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(0.0));
        assert_eq!(h.acks(), [(400, FAILED)], "not in flight");
        h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks(), [(400, ACCEPTED)]);
        assert!(!h.autopilot.armed());
    }

    #[test]
    fn unknown_commands_and_modes_fail_as_copter_does() {
        let mut h = Harness::new();
        h.command_id(31_337, p1(0.0));
        assert_eq!(h.acks(), [(31_337, MavResult::MAV_RESULT_UNSUPPORTED)]);
        h.command(MavCmd::MAV_CMD_DO_REPOSITION, p1(0.0));
        assert_eq!(h.acks(), [(192, MavResult::MAV_RESULT_UNSUPPORTED)]);
        h.command(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let replies = h.replies();
        assert!(
            matches!(&replies[0].payload, Payload::Message(m) if text(m).as_deref() == Some("Mode change to 1 failed"))
        );
        assert!(matches!(
            replies[1].payload,
            Payload::CommandAck { command: 176, result: FAILED, .. }
        ));
        // Without CUSTOM_MODE_ENABLED in param1.
        h.command(MavCmd::MAV_CMD_DO_SET_MODE, [0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.acks(), [(176, FAILED)]);
        assert_eq!(h.autopilot.mode(), Mode::Stabilize);
    }

    #[test]
    fn set_mode_is_acknowledged_as_do_set_mode() {
        let mut h = Harness::new();
        let m = SET_MODE_DATA {
            custom_mode: 5,
            target_system: 1,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        };
        set_mode(&mut h.cx(), GCS, &m);
        assert_eq!(h.acks(), [(176, ACCEPTED)]);
        assert_eq!(h.autopilot.mode(), Mode::Loiter);
        set_mode(&mut h.cx(), GCS, &SET_MODE_DATA { base_mode: MavModeFlag::empty(), ..m });
        assert_eq!(h.acks(), [(176, FAILED)]);
    }

    #[test]
    fn takeoff_land_rtl_and_condition_yaw() {
        let mut h = Harness::new();
        h.command(MavCmd::MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5]);
        let messages = h.messages();
        assert_eq!(text(&messages[0]).as_deref(), Some("Takeoff: not in GUIDED"));
        guided(&mut h);
        h.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p1(1.0));
        h.command(MavCmd::MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5]);
        assert_eq!(h.acks(), [(400, ACCEPTED), (22, ACCEPTED)]);

        let mut h = Harness::airborne();
        h.command(MavCmd::MAV_CMD_CONDITION_YAW, p1(400.0));
        assert_eq!(h.acks(), [(115, FAILED)], "angle out of range");
        h.command(MavCmd::MAV_CMD_CONDITION_YAW, p1(90.0));
        assert_eq!(h.acks(), [(115, ACCEPTED)]);
        h.command(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, p1(0.0));
        assert_eq!(h.acks(), [(20, ACCEPTED)]);
        assert_eq!(h.autopilot.mode(), Mode::Rtl);
        h.command(MavCmd::MAV_CMD_CONDITION_YAW, p1(90.0));
        assert_eq!(h.acks(), [(115, FAILED)], "GUIDED only");
        h.command(MavCmd::MAV_CMD_NAV_LAND, p1(0.0));
        assert_eq!(h.acks(), [(21, ACCEPTED)]);
        assert_eq!(h.autopilot.mode(), Mode::Land);
    }

    #[test]
    fn mission_start_needs_a_mission() {
        let mut h = Harness::airborne();
        h.command(MavCmd::MAV_CMD_MISSION_START, p1(0.0));
        let replies = h.replies();
        assert!(
            matches!(&replies[0].payload, Payload::Message(m) if text(m).as_deref() == Some("Auto: no mission"))
        );
        assert!(matches!(
            replies[1].payload,
            Payload::CommandAck { command: 300, result: FAILED, .. }
        ));
        h.command(MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT, p1(1.0));
        assert_eq!(h.acks(), [(224, FAILED)]);
    }

    #[test]
    fn requested_messages_follow_their_ack() {
        let mut h = Harness::new();
        let home = HOME_POSITION_DATA::ID;
        assert_eq!(h.command(MavCmd::MAV_CMD_GET_HOME_POSITION, p1(0.0)), Followup::Send(home));
        assert_eq!(h.acks(), [(410, ACCEPTED)]);
        let version = AUTOPILOT_VERSION_DATA::ID;
        let caps = MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES;
        assert_eq!(h.command(caps, p1(1.0)), Followup::Send(version));
        let sys = SYS_STATUS_DATA::ID as f32;
        assert_eq!(h.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, p1(sys)), Followup::Send(1));
        h.acks();
        // Not a message this vehicle sends.
        assert_eq!(h.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, p1(12_345.0)), Followup::None);
        assert_eq!(h.acks(), [(512, FAILED)]);
    }

    #[test]
    fn message_intervals_are_set_and_reported_per_link() {
        let mut h = Harness::new();
        let attitude = [30.0, 50_000.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        h.command(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, attitude);
        assert_eq!(h.acks(), [(511, ACCEPTED)]);
        assert_eq!(h.streams.interval_us(30), 50_000);
        h.command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [12_345.0, 1000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        assert_eq!(h.acks(), [(511, MavResult::MAV_RESULT_DENIED)]);
        h.command(MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL, p1(30.0));
        let replies = h.replies();
        assert!(matches!(
            replies[0].payload,
            Payload::CommandAck { command: 510, result: ACCEPTED, .. }
        ));
        match &replies[1].payload {
            Payload::Message(MavMessage::MESSAGE_INTERVAL(m)) => {
                assert_eq!((m.message_id, m.interval_us), (30, 50_000));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn reboot_only_disarmed() {
        let mut h = Harness::airborne();
        assert_eq!(h.command(MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, p1(1.0)), Followup::None);
        let messages = h.messages();
        assert_eq!(text(&messages[0]).as_deref(), Some("Reboot: disarm first"));
        let mut h = Harness::new();
        assert_eq!(h.command(MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, p1(2.0)), Followup::None);
        assert_eq!(h.acks(), [(246, MavResult::MAV_RESULT_UNSUPPORTED)]);
        assert_eq!(h.command(MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, p1(1.0)), Followup::Reboot);
        assert_eq!(h.acks(), [(246, ACCEPTED)]);
    }
}
