//! The parameters of the links, as ArduPilot names them per serial port: `SRn_*` (stream rates,
//! Hz, one per [`StreamGroup`]), `SERIALn_PROTOCOL`, `SERIALn_BAUD` and `BRD_SERn_RTSCTS`, for the
//! first [`ENDPOINTS`] `--mavlink` endpoints (endpoint n is ArduPilot's SERIALn and SRn).
//!
//! - `SRn_*` set the rate of every message of their group on every link of endpoint n, from
//!   the set on (links opened later included, and after a reboot); until set, a link streams the
//!   default column of [`streams`](super::streams), which is also each parameter's start value.
//! - The links are sockets (or a serial port opened at the `--mavlink` baud rate), and they
//!   speak MAVLink 2 whatever is set: `SERIALn_PROTOCOL` takes 2 (MAVLink 2) only,
//!   `SERIALn_BAUD` takes ArduPilot's values and is stored without effect (TCP and UDP have no
//!   baud rate), `BRD_SERn_RTSCTS` takes 0 (off) and 2 (auto: a socket has no flow control to
//!   find). Other values are refused with the reason ([`check`]), never stored as if honoured.

use super::params::{ParamDef, ParamType};
use super::streams::StreamGroup;

/// Endpoints with their own parameters, as ArduPilot's SR0–SR6 (SERIAL0–SERIAL6); links of later
/// endpoints keep the default streams.
pub const ENDPOINTS: usize = 7;

/// Parameters per endpoint in [`DEFS`]: the ten `SRn_*`, then `SERIALn_PROTOCOL`, `SERIALn_BAUD`.
const PER_ENDPOINT: usize = 12;

macro_rules! stream_rate {
    ($n:literal, $suffix:literal) => {
        ParamDef {
            name: concat!("SR", $n, "_", $suffix),
            kind: ParamType::Int16,
            min: 0.0,
            max: 50.0,
            doc: concat!("stream rate of the ", $suffix, " group on endpoint ", $n, ", Hz"),
        }
    };
}

macro_rules! endpoint_params {
    ($($n:literal)*) => {
        /// The per-endpoint parameters, [`PER_ENDPOINT`] per endpoint, then `BRD_SERn_RTSCTS`.
        pub const DEFS: &[ParamDef] = &[
            $(
                stream_rate!($n, "RAW_SENS"),
                stream_rate!($n, "EXT_STAT"),
                stream_rate!($n, "RC_CHAN"),
                stream_rate!($n, "RAW_CTRL"),
                stream_rate!($n, "POSITION"),
                stream_rate!($n, "EXTRA1"),
                stream_rate!($n, "EXTRA2"),
                stream_rate!($n, "EXTRA3"),
                stream_rate!($n, "PARAMS"),
                stream_rate!($n, "ADSB"),
                ParamDef {
                    name: concat!("SERIAL", $n, "_PROTOCOL"),
                    kind: ParamType::Int8,
                    min: -1.0,
                    max: 50.0,
                    doc: "link protocol: only 2 (MAVLink 2) is spoken",
                },
                ParamDef {
                    name: concat!("SERIAL", $n, "_BAUD"),
                    kind: ParamType::Int32,
                    min: 1.0,
                    max: 12_500_000.0,
                    doc: "baud rate (ArduPilot's codes: 57 = 57600, 921 = 921600); stored, no effect on sockets",
                },
            )*
            rtscts!(1),
            rtscts!(2),
            rtscts!(3),
        ];
    };
}

macro_rules! rtscts {
    ($n:literal) => {
        ParamDef {
            name: concat!("BRD_SER", $n, "_RTSCTS"),
            kind: ParamType::Int8,
            min: 0.0,
            max: 3.0,
            doc: "flow control: 0 off or 2 auto (sockets have none)",
        }
    };
}

endpoint_params!(0 1 2 3 4 5 6);

/// What a parameter of [`DEFS`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkParam {
    /// `SRn_<group>`.
    StreamRate {
        /// The `--mavlink` endpoint.
        endpoint: usize,
        /// The group.
        group: StreamGroup,
    },
    /// `SERIALn_PROTOCOL`.
    Protocol,
    /// `SERIALn_BAUD`.
    Baud,
    /// `BRD_SERn_RTSCTS`.
    FlowControl,
}

/// The parameter at `index` of [`DEFS`].
pub fn param(index: usize) -> Option<LinkParam> {
    if index >= DEFS.len() {
        return None;
    }
    if index >= ENDPOINTS * PER_ENDPOINT {
        return Some(LinkParam::FlowControl);
    }
    let (endpoint, k) = (index / PER_ENDPOINT, index % PER_ENDPOINT);
    Some(match StreamGroup::ALL.get(k) {
        Some(group) => LinkParam::StreamRate { endpoint, group: *group },
        None if k == StreamGroup::ALL.len() => LinkParam::Protocol,
        None => LinkParam::Baud,
    })
}

/// The index in [`DEFS`] of `SR<endpoint>_<group>`, for an endpoint that has them.
pub fn stream_rate_index(endpoint: usize, group: StreamGroup) -> Option<usize> {
    let k = StreamGroup::ALL.iter().position(|g| *g == group)?;
    (endpoint < ENDPOINTS).then_some(endpoint * PER_ENDPOINT + k)
}

/// ArduPilot's `SERIALn_BAUD` codes (values above 2000 are rates in baud).
const BAUD_CODES: [f32; 16] =
    [1., 2., 4., 9., 19., 38., 57., 111., 115., 230., 256., 460., 500., 921., 1500., 2000.];

/// The start values, in [`DEFS`] order: the default streams, MAVLink 2, ArduPilot's default
/// baud rates (SERIAL0 115200, the others 57600), flow control auto.
pub fn start_values() -> Vec<f32> {
    (0..DEFS.len())
        .map(|i| match param(i) {
            Some(LinkParam::StreamRate { group, .. }) => group.default_hz(),
            Some(LinkParam::Protocol) => 2.0,
            Some(LinkParam::Baud) if i / PER_ENDPOINT == 0 => 115.0,
            Some(LinkParam::Baud) => 57.0,
            Some(LinkParam::FlowControl) | None => 2.0,
        })
        .collect()
}

/// Whether `value` (rounded, in range) can be honoured by the parameter at `index` of [`DEFS`];
/// `Err` says why not.
pub fn check(index: usize, value: f32) -> Result<(), String> {
    match param(index) {
        Some(LinkParam::Protocol) if value != 2.0 => Err(format!(
            "{value} is not available here: the SITL's links speak MAVLink 2 (protocol 2) only"
        )),
        Some(LinkParam::Baud) if value <= 2000.0 && !BAUD_CODES.contains(&value) => {
            Err(format!("{value} is not one of ArduPilot's baud codes"))
        }
        Some(LinkParam::FlowControl) if value != 0.0 && value != 2.0 => Err(format!(
            "{value} is not available here: the SITL's links are sockets without RTS/CTS (0 or 2 only)"
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_ardupilot_and_decode_back() {
        let name = |i: usize| DEFS[i].name;
        assert_eq!(name(0), "SR0_RAW_SENS");
        assert_eq!(name(PER_ENDPOINT + 4), "SR1_POSITION");
        assert_eq!(name(2 * PER_ENDPOINT + 10), "SERIAL2_PROTOCOL");
        assert_eq!(name(2 * PER_ENDPOINT + 11), "SERIAL2_BAUD");
        assert_eq!(name(DEFS.len() - 2), "BRD_SER2_RTSCTS");
        assert_eq!(
            param(2 * PER_ENDPOINT + 7),
            Some(LinkParam::StreamRate { endpoint: 2, group: StreamGroup::Extra3 })
        );
        assert_eq!(param(3 * PER_ENDPOINT + 10), Some(LinkParam::Protocol));
        assert_eq!(name(6 * PER_ENDPOINT + 4), "SR6_POSITION");
        assert_eq!(name(6 * PER_ENDPOINT + 11), "SERIAL6_BAUD");
        assert_eq!(stream_rate_index(6, StreamGroup::Position).map(name), Some("SR6_POSITION"));
        assert_eq!(stream_rate_index(7, StreamGroup::Position), None);
        assert_eq!(param(DEFS.len()), None);
        assert_eq!(DEFS.len(), ENDPOINTS * PER_ENDPOINT + 3);
    }

    #[test]
    fn start_values_are_todays_streams_and_ardupilots_ports() {
        let v = start_values();
        let at = |name: &str| v[DEFS.iter().position(|d| d.name == name).unwrap()];
        assert_eq!(at("SR0_EXT_STAT"), 2.0);
        assert_eq!(at("SR3_POSITION"), 4.0);
        assert_eq!(at("SR1_EXTRA3"), 1.0);
        assert_eq!(at("SR2_RAW_SENS"), 0.0);
        assert_eq!(at("SERIAL0_BAUD"), 115.0);
        assert_eq!(at("SERIAL2_BAUD"), 57.0);
        assert_eq!(at("SERIAL1_PROTOCOL"), 2.0);
    }

    #[test]
    fn only_what_a_socket_does_is_accepted() {
        let protocol = 2 * PER_ENDPOINT + 10;
        assert!(check(protocol, 2.0).is_ok());
        assert!(check(protocol, 1.0).unwrap_err().contains("MAVLink 2"));
        assert!(check(protocol, 5.0).is_err());
        let baud = protocol + 1;
        assert!(check(baud, 921.0).is_ok() && check(baud, 115_200.0).is_ok());
        assert!(check(baud, 922.0).is_err());
        let rtscts = DEFS.len() - 2;
        assert!(check(rtscts, 0.0).is_ok() && check(rtscts, 2.0).is_ok());
        assert!(check(rtscts, 1.0).is_err());
        assert!(check(0, 50.0).is_ok(), "stream rates are all honoured");
    }
}
