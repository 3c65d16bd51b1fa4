//! MAVLink connection strings, as MAVProxy, pymavlink and ArduPilot SITL write them.
//!
//! ```text
//! tcpin:127.0.0.1:5760        listen for TCP clients (the SITL's ground-station port)
//! tcpout:127.0.0.1:5762       connect to a TCP server (`tcp:` means the same, as in MAVProxy)
//! udpin:0.0.0.0:14550         listen for UDP datagrams, answer each sender (`udp:` means the same)
//! udpout:127.0.0.1:14550      send UDP datagrams to a fixed peer
//! serial:/dev/ttyAMA0:921600  a serial port at a baud rate (`/dev/ttyAMA0:921600` bare too)
//! ```
//!
//! Listening addresses must be numeric (`IP:PORT`, `[v6]:PORT`) because they are bound as given;
//! outgoing ones keep the host name as written and are resolved when connecting.

use std::fmt;
use std::net::SocketAddr;
use std::str::FromStr;

/// Where a MAVLink link goes: one parsed connection string.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum LinkAddress {
    /// TCP server listening on this address; every client that connects is a link.
    TcpIn(SocketAddr),
    /// TCP client connecting to `host:port` (host name or IP, as written).
    TcpOut(String),
    /// UDP socket bound to this address; every peer that sends to it is answered.
    UdpIn(SocketAddr),
    /// UDP socket sending to the fixed peer `host:port`.
    UdpOut(String),
    /// Serial port.
    Serial {
        /// Device path, e.g. `/dev/ttyAMA0` or `COM3`.
        path: String,
        /// Baud rate, bits per second (e.g. 57600, 921600).
        baud: u32,
    },
}

/// Why a connection string could not be parsed. Each message quotes the whole input.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LinkAddressError {
    /// Nothing to parse.
    #[error("empty connection string")]
    Empty,
    /// The part before the first `:` is not a known scheme.
    #[error(
        "unknown scheme \"{scheme}\" in \"{input}\" (expected tcpin, tcpout, tcp, udpin, udp, udpout or serial)"
    )]
    UnknownScheme {
        /// The scheme as written.
        scheme: String,
        /// The whole connection string.
        input: String,
    },
    /// No `:PORT` after the host.
    #[error("missing port in \"{input}\" (expected HOST:PORT)")]
    MissingPort {
        /// The whole connection string.
        input: String,
    },
    /// The port is not a number in 1..=65535 (0 is allowed only for listening sockets).
    #[error("bad port \"{port}\" in \"{input}\"")]
    BadPort {
        /// The port as written.
        port: String,
        /// The whole connection string.
        input: String,
    },
    /// No host before `:PORT`.
    #[error("missing host in \"{input}\"")]
    MissingHost {
        /// The whole connection string.
        input: String,
    },
    /// A listening address that is not `IP:PORT`.
    #[error(
        "bad listen address \"{address}\" in \"{input}\" (expected IP:PORT, e.g. 0.0.0.0:14550)"
    )]
    BadListenAddress {
        /// The address as written.
        address: String,
        /// The whole connection string.
        input: String,
    },
    /// A serial string without a device path.
    #[error("missing serial device in \"{input}\" (expected serial:DEVICE:BAUD)")]
    MissingDevice {
        /// The whole connection string.
        input: String,
    },
    /// The baud rate is missing, not a number, or zero.
    #[error("bad baud rate \"{baud}\" in \"{input}\" (expected a positive integer, e.g. 921600)")]
    BadBaud {
        /// The baud rate as written.
        baud: String,
        /// The whole connection string.
        input: String,
    },
}

impl FromStr for LinkAddress {
    type Err = LinkAddressError;

    fn from_str(input: &str) -> Result<Self, Self::Err> {
        let s = input.trim();
        if s.is_empty() {
            return Err(LinkAddressError::Empty);
        }
        // A bare device path: `/dev/ttyUSB0:57600`.
        if s.starts_with('/') {
            return parse_serial(s, input);
        }
        let Some((scheme, rest)) = s.split_once(':') else {
            return Err(LinkAddressError::UnknownScheme {
                scheme: s.to_string(),
                input: input.to_string(),
            });
        };
        match scheme.to_ascii_lowercase().as_str() {
            "tcpin" => parse_listen(rest, input).map(LinkAddress::TcpIn),
            "tcpout" | "tcp" => parse_remote(rest, input).map(LinkAddress::TcpOut),
            "udpin" | "udp" => parse_listen(rest, input).map(LinkAddress::UdpIn),
            "udpout" => parse_remote(rest, input).map(LinkAddress::UdpOut),
            "serial" => parse_serial(rest, input),
            _ => Err(LinkAddressError::UnknownScheme {
                scheme: scheme.to_string(),
                input: input.to_string(),
            }),
        }
    }
}

impl fmt::Display for LinkAddress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinkAddress::TcpIn(a) => write!(f, "tcpin:{a}"),
            LinkAddress::TcpOut(a) => write!(f, "tcpout:{a}"),
            LinkAddress::UdpIn(a) => write!(f, "udpin:{a}"),
            LinkAddress::UdpOut(a) => write!(f, "udpout:{a}"),
            LinkAddress::Serial { path, baud } => write!(f, "serial:{path}:{baud}"),
        }
    }
}

/// Splits `host:port` at the last `:` and checks both halves; returns the port.
fn split_host_port<'a>(
    rest: &'a str,
    input: &str,
    allow_zero: bool,
) -> Result<(&'a str, u16), LinkAddressError> {
    let Some((host, port)) = rest.rsplit_once(':') else {
        return Err(LinkAddressError::MissingPort { input: input.to_string() });
    };
    if host.is_empty() {
        return Err(LinkAddressError::MissingHost { input: input.to_string() });
    }
    let bad = || LinkAddressError::BadPort { port: port.to_string(), input: input.to_string() };
    let number: u16 = port.parse().map_err(|_| bad())?;
    if number == 0 && !allow_zero {
        return Err(bad());
    }
    Ok((host, number))
}

fn parse_listen(rest: &str, input: &str) -> Result<SocketAddr, LinkAddressError> {
    split_host_port(rest, input, true)?;
    rest.parse().map_err(|_| LinkAddressError::BadListenAddress {
        address: rest.to_string(),
        input: input.to_string(),
    })
}

fn parse_remote(rest: &str, input: &str) -> Result<String, LinkAddressError> {
    split_host_port(rest, input, false)?;
    Ok(rest.to_string())
}

fn parse_serial(rest: &str, input: &str) -> Result<LinkAddress, LinkAddressError> {
    let Some((path, baud)) = rest.rsplit_once(':') else {
        return Err(LinkAddressError::BadBaud { baud: String::new(), input: input.to_string() });
    };
    if path.is_empty() {
        return Err(LinkAddressError::MissingDevice { input: input.to_string() });
    }
    match baud.parse::<u32>() {
        Ok(b) if b > 0 => Ok(LinkAddress::Serial { path: path.to_string(), baud: b }),
        _ => Err(LinkAddressError::BadBaud { baud: baud.to_string(), input: input.to_string() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<LinkAddress, LinkAddressError> {
        s.parse()
    }

    #[test]
    fn every_scheme_parses() {
        assert_eq!(
            parse("tcpin:127.0.0.1:5760").unwrap(),
            LinkAddress::TcpIn("127.0.0.1:5760".parse().unwrap())
        );
        assert_eq!(
            parse("tcpout:127.0.0.1:5762").unwrap(),
            LinkAddress::TcpOut("127.0.0.1:5762".into())
        );
        assert_eq!(
            parse("udpin:0.0.0.0:14550").unwrap(),
            LinkAddress::UdpIn("0.0.0.0:14550".parse().unwrap())
        );
        assert_eq!(
            parse("udpout:localhost:14550").unwrap(),
            LinkAddress::UdpOut("localhost:14550".into())
        );
        assert_eq!(
            parse("serial:/dev/ttyAMA0:921600").unwrap(),
            LinkAddress::Serial { path: "/dev/ttyAMA0".into(), baud: 921_600 }
        );
        assert_eq!(
            parse("tcpin:[::1]:5760").unwrap(),
            LinkAddress::TcpIn("[::1]:5760".parse().unwrap())
        );
    }

    #[test]
    fn mavproxy_aliases_and_bare_device() {
        assert_eq!(
            parse("tcp:127.0.0.1:5760").unwrap(),
            LinkAddress::TcpOut("127.0.0.1:5760".into())
        );
        assert_eq!(
            parse("udp:127.0.0.1:14550").unwrap(),
            LinkAddress::UdpIn("127.0.0.1:14550".parse().unwrap())
        );
        assert_eq!(
            parse("/dev/ttyUSB0:57600").unwrap(),
            LinkAddress::Serial { path: "/dev/ttyUSB0".into(), baud: 57_600 }
        );
        assert_eq!(
            parse("  TCPIN:0.0.0.0:1 ").unwrap(),
            LinkAddress::TcpIn("0.0.0.0:1".parse().unwrap())
        );
    }

    #[test]
    fn display_round_trips() {
        for s in [
            "tcpin:127.0.0.1:5760",
            "tcpout:example.org:5762",
            "udpin:0.0.0.0:14550",
            "udpout:127.0.0.1:14550",
            "serial:/dev/ttyAMA0:921600",
            "serial:COM3:57600",
            "tcpin:[::1]:5760",
        ] {
            let a = parse(s).unwrap();
            assert_eq!(a.to_string(), s);
            assert_eq!(parse(&a.to_string()).unwrap(), a);
        }
        assert_eq!(parse("tcp:h:1").unwrap().to_string(), "tcpout:h:1");
        assert_eq!(parse("/dev/ttyS0:9600").unwrap().to_string(), "serial:/dev/ttyS0:9600");
    }

    #[test]
    fn unknown_scheme_is_named() {
        let e = parse("foo:1.2.3.4:5").unwrap_err();
        assert_eq!(
            e,
            LinkAddressError::UnknownScheme { scheme: "foo".into(), input: "foo:1.2.3.4:5".into() }
        );
        assert!(e.to_string().starts_with("unknown scheme \"foo\" in \"foo:1.2.3.4:5\""), "{e}");
        assert!(matches!(parse("localhost"), Err(LinkAddressError::UnknownScheme { .. })));
        assert_eq!(parse(""), Err(LinkAddressError::Empty));
    }

    #[test]
    fn bad_ports_are_refused() {
        for s in ["tcpout:host:abc", "udpout:1.2.3.4:70000", "tcpout:host:0", "udpin:0.0.0.0:-1"] {
            let e = parse(s).unwrap_err();
            assert!(matches!(e, LinkAddressError::BadPort { .. }), "{s}: {e}");
            assert!(e.to_string().contains(s), "{e}");
        }
        assert!(matches!(parse("tcpout:host"), Err(LinkAddressError::MissingPort { .. })));
        assert!(matches!(parse("tcpout::5760"), Err(LinkAddressError::MissingHost { .. })));
        assert!(matches!(
            parse("tcpin:localhost:5760"),
            Err(LinkAddressError::BadListenAddress { .. })
        ));
        // Port 0 asks the OS for a free port: fine for a listener.
        assert!(parse("udpin:127.0.0.1:0").is_ok());
    }

    #[test]
    fn bad_baud_is_refused() {
        for s in [
            "serial:/dev/ttyAMA0:fast",
            "serial:/dev/ttyAMA0:0",
            "serial:/dev/ttyAMA0",
            "/dev/ttyS0:",
        ] {
            let e = parse(s).unwrap_err();
            assert!(matches!(e, LinkAddressError::BadBaud { .. }), "{s}: {e}");
        }
        assert!(matches!(parse("serial::57600"), Err(LinkAddressError::MissingDevice { .. })));
    }
}
