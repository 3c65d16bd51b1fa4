//! The parameter protocol, as ArduPilot's `GCS_Param`: PARAM_REQUEST_LIST, PARAM_REQUEST_READ
//! (by name or index) and PARAM_SET, answered with PARAM_VALUE. A set is stored rounded and
//! clamped (see [`params`](crate::mavlink::params)) and its PARAM_VALUE goes to every link; an
//! unknown name or a value that is not a number is refused with a status text, and so is a value
//! this SITL cannot honour (`SERIALn_PROTOCOL` 1 …), whose PARAM_VALUE then carries the value
//! kept.

use mavlink::dialects::ardupilotmega::{
    MavMessage, MavSeverity, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA, PARAM_VALUE_DATA,
};

use super::{Context, Followup, status_text};
use crate::mavlink::outbox::{Destination, Origin};
use crate::mavlink::params::{ParamError, Params};

/// PARAM_VALUE of the parameter at `index`.
pub fn value(params: &Params, index: usize) -> Option<MavMessage> {
    let (def, value) = params.at(index)?;
    Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: value,
        param_count: params.count() as u16,
        param_index: index as u16,
        param_id: def.name.into(),
        param_type: def.kind.mav_type(),
    }))
}

fn send(cx: &mut Context, to: Destination, index: usize) {
    if let Some(m) = value(cx.params, index) {
        cx.out.message(to, m);
    }
}

/// PARAM_REQUEST_LIST: every parameter, in index order, to the sender.
pub fn request_list(cx: &mut Context, from: Origin) {
    for i in 0..cx.params.count() {
        send(cx, Destination::Link(from.link), i);
    }
}

/// PARAM_REQUEST_READ: one parameter by index (≥ 0) or by name, to the sender.
pub fn request_read(cx: &mut Context, from: Origin, m: &PARAM_REQUEST_READ_DATA) {
    let index = if m.param_index >= 0 {
        Some(m.param_index as usize).filter(|i| *i < cx.params.count())
    } else {
        m.param_id.to_str().ok().and_then(|n| cx.params.index_of(n))
    };
    if let Some(i) = index {
        send(cx, Destination::Link(from.link), i);
    }
}

/// PARAM_SET: stores the value and tells every link (ArduPilot does), or says why not.
pub fn set(cx: &mut Context, m: &PARAM_SET_DATA) -> Followup {
    let name = m.param_id.to_str().unwrap_or("");
    match cx.params.set(name, m.param_value) {
        Ok((index, _)) => {
            send(cx, Destination::All, index);
            Followup::ParamSet(index)
        }
        Err(e) => {
            status_text(cx.out, MavSeverity::MAV_SEVERITY_WARNING, &format!("Param: {e}"));
            if let ParamError::Refused { .. } = e
                && let Some(index) = cx.params.index_of(name)
            {
                send(cx, Destination::All, index);
            }
            Followup::None
        }
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::MavParamType;

    use super::*;
    use crate::mavlink::gcs::harness::{GCS, Harness, text};
    use crate::mavlink::params::Id;

    fn param_set(name: &str, value: f32) -> PARAM_SET_DATA {
        PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }
    }

    fn values(h: &mut Harness) -> Vec<(Destination, String, f32, u16)> {
        h.replies()
            .into_iter()
            .filter_map(|r| match r.payload {
                crate::mavlink::outbox::Payload::Message(MavMessage::PARAM_VALUE(v)) => Some((
                    r.to,
                    v.param_id.to_str().unwrap().to_string(),
                    v.param_value,
                    v.param_index,
                )),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn list_and_read_by_name_or_index() {
        let mut h = Harness::new();
        request_list(&mut h.cx(), GCS);
        let all = values(&mut h);
        assert_eq!(all.len(), h.params.count());
        assert!(
            all.iter().enumerate().all(|(i, v)| v.3 as usize == i && v.0 == Destination::Link(7))
        );
        let read = |index: i16, name: &str| PARAM_REQUEST_READ_DATA {
            param_index: index,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
        };
        request_read(&mut h.cx(), GCS, &read(-1, "GUID_TIMEOUT"));
        request_read(&mut h.cx(), GCS, &read(Id::RTL_ALT as i16, ""));
        request_read(&mut h.cx(), GCS, &read(500, ""));
        request_read(&mut h.cx(), GCS, &read(-1, "NOPE"));
        let got: Vec<_> = values(&mut h).into_iter().map(|v| (v.1, v.2)).collect();
        assert_eq!(got, [("GUID_TIMEOUT".to_string(), 3.0), ("RTL_ALT".to_string(), 150.0)]);
    }

    #[test]
    fn set_is_clamped_and_told_to_every_link() {
        let mut h = Harness::new();
        let f = set(&mut h.cx(), &param_set("GUID_TIMEOUT", 99.0));
        assert_eq!(f, Followup::ParamSet(Id::GUID_TIMEOUT as usize));
        assert_eq!(
            values(&mut h),
            [(Destination::All, "GUID_TIMEOUT".to_string(), 5.0, Id::GUID_TIMEOUT as u16)]
        );
        assert_eq!(h.params.get(Id::GUID_TIMEOUT), 5.0);
    }

    #[test]
    fn unknown_names_and_nan_are_refused() {
        let mut h = Harness::new();
        assert_eq!(set(&mut h.cx(), &param_set("NOPE", 1.0)), Followup::None);
        assert_eq!(set(&mut h.cx(), &param_set("GUID_TIMEOUT", f32::NAN)), Followup::None);
        let texts: Vec<String> = h.messages().iter().filter_map(text).collect();
        assert_eq!(texts.len(), 2, "{texts:?}");
        assert!(texts[0].starts_with("Param: unknown parameter"));
        assert!(texts[1].starts_with("Param: GUID_TIMEOUT: value NaN"), "{}", texts[1]);
        assert_eq!(h.params.get(Id::GUID_TIMEOUT), 3.0);
    }

    #[test]
    fn a_value_this_sitl_cannot_honour_is_refused_and_the_kept_value_sent() {
        let mut h = Harness::new();
        assert_eq!(set(&mut h.cx(), &param_set("SERIAL2_PROTOCOL", 5.0)), Followup::None);
        let replies = h.replies();
        let texts: Vec<String> = replies
            .iter()
            .filter_map(|r| match &r.payload {
                crate::mavlink::outbox::Payload::Message(m) => text(m),
                _ => None,
            })
            .collect();
        assert!(texts[0].contains("SERIAL2_PROTOCOL 5 refused"), "{texts:?}");
        assert!(replies.iter().any(|r| matches!(&r.payload,
            crate::mavlink::outbox::Payload::Message(MavMessage::PARAM_VALUE(v)) if v.param_value == 2.0)));
        let index = h.params.index_of("SERIAL2_BAUD").unwrap();
        assert_eq!(set(&mut h.cx(), &param_set("SERIAL2_BAUD", 921.0)), Followup::ParamSet(index));
        assert_eq!(h.params.at(index).unwrap().1, 921.0);
    }
}
