//! What a ground station asks of telemetry, per link: REQUEST_DATA_STREAM (ArduPilot's stream
//! groups), SET/GET_MESSAGE_INTERVAL, REQUEST_MESSAGE and its older forms; and TIMESYNC, answered
//! with the simulated clock.

// REQUEST_DATA_STREAM, GET_HOME_POSITION and REQUEST_AUTOPILOT_CAPABILITIES are deprecated in
// MAVLink; ArduCopter still answers them.
#![allow(deprecated)]

use mavlink::MessageData;
use mavlink::dialects::ardupilotmega::{
    AUTOPILOT_VERSION_DATA, GPS_GLOBAL_ORIGIN_DATA, HOME_POSITION_DATA, MESSAGE_INTERVAL_DATA,
    MavCmd, MavMessage, MavResult, REQUEST_DATA_STREAM_DATA, TIMESYNC_DATA,
};

use super::{Context, Followup};
use crate::mavlink::outbox::{Destination, Origin};
use crate::mavlink::raw::CommandRequest;
use crate::mavlink::streams::{Streams, stream_group};

/// REQUEST_DATA_STREAM: the sender's link gets the group at the rate asked (or not at all), and,
/// as ArduPilot writes the channel's stream rates, its endpoint's `SRn_*` follow
/// ([`Followup::StreamRates`]).
pub fn request_data_stream(cx: &mut Context, m: &REQUEST_DATA_STREAM_DATA) -> Followup {
    let now = cx.view.time_s;
    let hz = if m.start_stop != 0 { m.req_message_rate } else { 0 };
    if let Some(streams) = cx.streams.as_deref_mut() {
        streams.request_data_stream(m.req_stream_id, m.req_message_rate, m.start_stop != 0, now);
    }
    Followup::StreamRates { groups: stream_group(m.req_stream_id), hz }
}

/// SET_MESSAGE_INTERVAL (param1 message id, param2 µs): DENIED for messages not streamed.
pub fn set_message_interval(cx: &mut Context, cmd: &CommandRequest) -> MavResult {
    let now = cx.view.time_s;
    let (id, interval) = (cmd.param(1), cmd.param(2));
    let set = match cx.streams.as_deref_mut() {
        Some(streams) if id >= 0.0 => streams.set_interval(id as u32, interval, now),
        _ => false,
    };
    if set { MavResult::MAV_RESULT_ACCEPTED } else { MavResult::MAV_RESULT_DENIED }
}

/// MESSAGE_INTERVAL for message `id` on the sender's link (GET_MESSAGE_INTERVAL's answer).
pub fn message_interval(cx: &mut Context, from: Origin, id: u32) {
    let interval_us = cx.streams.as_deref().map_or(0, |s| s.interval_us(id));
    cx.out.message(
        Destination::Link(from.link),
        MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA { interval_us, message_id: id as u16 }),
    );
}

/// The message REQUEST_MESSAGE (param1), REQUEST_AUTOPILOT_CAPABILITIES or GET_HOME_POSITION asks
/// for.
pub fn requested_id(command: MavCmd, cmd: &CommandRequest) -> u32 {
    match command {
        MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => AUTOPILOT_VERSION_DATA::ID,
        MavCmd::MAV_CMD_GET_HOME_POSITION => HOME_POSITION_DATA::ID,
        _ => cmd.param(1).max(0.0) as u32,
    }
}

/// Messages sent only on request, never streamed.
const REQUEST_ONLY: [u32; 2] = [AUTOPILOT_VERSION_DATA::ID, GPS_GLOBAL_ORIGIN_DATA::ID];

/// Whether message `id` can be sent on request: any streamed message, AUTOPILOT_VERSION and
/// GPS_GLOBAL_ORIGIN.
pub fn can_send(id: u32) -> MavResult {
    if Streams::streamable(id) || REQUEST_ONLY.contains(&id) {
        MavResult::MAV_RESULT_ACCEPTED
    } else {
        MavResult::MAV_RESULT_FAILED
    }
}

/// TIMESYNC: a request (`tc1` 0) is answered with `tc1` the simulated time in ns.
pub fn timesync(cx: &mut Context, from: Origin, m: &TIMESYNC_DATA) {
    if m.tc1 != 0 {
        return;
    }
    cx.out.message(
        Destination::Link(from.link),
        MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: (cx.view.time_s * 1e9) as i64,
            ts1: m.ts1,
            target_system: from.system_id,
            target_component: from.component_id,
        }),
    );
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        ATTITUDE_DATA, GPS_RAW_INT_DATA, MavDataStream, SYS_STATUS_DATA,
    };

    use super::*;
    use crate::mavlink::gcs::harness::{GCS, Harness};

    #[test]
    fn data_streams_set_the_senders_rates() {
        let mut h = Harness::new();
        let m = REQUEST_DATA_STREAM_DATA {
            req_message_rate: 5,
            target_system: 1,
            target_component: 1,
            req_stream_id: MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS,
            start_stop: 1,
        };
        request_data_stream(&mut h.cx(), &m);
        assert_eq!(h.streams.interval_us(GPS_RAW_INT_DATA::ID), 200_000);
        assert_eq!(h.streams.interval_us(SYS_STATUS_DATA::ID), 200_000);
        assert_eq!(h.streams.interval_us(ATTITUDE_DATA::ID), 250_000, "another group");
        request_data_stream(&mut h.cx(), &REQUEST_DATA_STREAM_DATA { start_stop: 0, ..m });
        assert_eq!(h.streams.interval_us(GPS_RAW_INT_DATA::ID), -1);
        assert!(h.replies().is_empty(), "no reply");
    }

    #[test]
    fn requestable_messages() {
        assert_eq!(can_send(AUTOPILOT_VERSION_DATA::ID), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(can_send(HOME_POSITION_DATA::ID), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(can_send(ATTITUDE_DATA::ID), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(can_send(GPS_GLOBAL_ORIGIN_DATA::ID), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(can_send(TIMESYNC_DATA::ID), MavResult::MAV_RESULT_FAILED);
    }

    #[test]
    fn timesync_answers_requests_only() {
        let mut h = Harness::new();
        h.view.time_s = 2.5;
        let request = TIMESYNC_DATA { tc1: 0, ts1: 7, target_system: 1, target_component: 1 };
        timesync(&mut h.cx(), GCS, &TIMESYNC_DATA { tc1: 5, ..request });
        assert!(h.replies().is_empty(), "a reply to someone else's request");
        timesync(&mut h.cx(), GCS, &request);
        match &h.messages()[..] {
            [MavMessage::TIMESYNC(t)] => assert_eq!((t.tc1, t.ts1), (2_500_000_000, 7)),
            other => panic!("{other:?}"),
        }
    }
}
