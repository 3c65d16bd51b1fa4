//! The MAVLink front end served in-process, as mini-redis tests its server: bound to a free port
//! (`tcpin:127.0.0.1:0`), driven over a real TCP socket with the crate's encoder, stopped by its
//! shutdown future. Expected: a heartbeat at once, COMMAND_ACKs for a mode change and arming, the
//! armed heartbeat, depth frames on the UDP port, and the logs written when it stops.

use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use depthnav_contract::CAMERA;
use depthnav_contract::wire::DepthFrame;
use mavlink::dialects::ardupilotmega::{
    COMMAND_LONG_DATA, MavCmd, MavMessage, MavModeFlag, MavResult,
};
use sitl::mavlink::framing::{FrameReader, Sender, encode_message};
use sitl::mavlink::geo::GeoOrigin;
use sitl::mavlink::links::DEFAULT_MAX_CLIENTS;
use sitl::mavlink::options::HeadingRule;
use sitl::mavlink::{RunConfig, Server};

const GCS: Sender = Sender { system_id: 255, component_id: 190 };

const ROOM: &str = r#"
name = "server_test"

[arena]
size = [10.0, 10.0]
ceiling = 3.0

[spawn]
position = [0.0, 0.0]
altitude = 1.5

[[obstacle]]
kind = "cylinder"
center = [4.0, 4.0]
radius = 0.3
"#;

struct Gcs {
    stream: TcpStream,
    reader: FrameReader,
    sequence: u8,
}

impl Gcs {
    fn send(&mut self, msg: &MavMessage) {
        use std::io::Write;
        let mut bytes = Vec::new();
        encode_message(&mut bytes, GCS, self.sequence, msg);
        self.sequence = self.sequence.wrapping_add(1);
        self.stream.write_all(&bytes).unwrap();
    }

    /// The first message from the vehicle (1, 1) that `want` accepts, within 10 s.
    fn expect<T>(&mut self, mut want: impl FnMut(&MavMessage) -> Option<T>) -> T {
        use std::io::Read;
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut buf = [0u8; 4096];
        while Instant::now() < deadline {
            while let Some(frame) = self.reader.next_frame() {
                if (frame.system_id, frame.component_id) != (1, 1) {
                    continue;
                }
                if let Some(t) = frame.decode().as_ref().and_then(&mut want) {
                    return t;
                }
            }
            match self.stream.read(&mut buf) {
                Ok(0) => panic!("the vehicle closed the link"),
                Ok(n) => self.reader.push(&buf[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) => panic!("{e}"),
            }
        }
        panic!("no such message within 10 s");
    }

    fn command(&mut self, command: MavCmd, param1: f32, param2: f32) -> MavResult {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1,
            param2,
            command,
            target_system: 1,
            target_component: 1,
            ..COMMAND_LONG_DATA::DEFAULT
        }));
        self.expect(|m| match m {
            MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
            _ => None,
        })
    }
}

/// A fresh temporary folder for test `name`, holding [`ROOM`] as `room.toml`: (folder, map).
fn room(name: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("sitl-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("room.toml");
    std::fs::write(&map, ROOM).unwrap();
    (dir, map)
}

/// A configuration flying `map` at 1×, one tcpin link on a free port, depth frames to the
/// discard port, no logs.
fn config(map: PathBuf) -> RunConfig {
    RunConfig {
        map,
        speedup: 1.0,
        seed: 0,
        heading: HeadingRule::MapOrEast,
        links: vec!["tcpin:127.0.0.1:0".parse().unwrap()],
        depth_out: "127.0.0.1:9".into(),
        home: GeoOrigin::default(),
        log_dir: None,
        max_clients: DEFAULT_MAX_CLIENTS,
    }
}

/// A SITL of `config` running on a thread of its own: its first link's bound address, and a
/// function that stops it and waits for it.
fn serve(config: &RunConfig) -> (SocketAddr, impl FnOnce()) {
    let server = Server::bind(config).expect("binds");
    let addr = server.local_addrs()[0].expect("a bound tcpin port");
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let running = std::thread::spawn(move || {
        server.run(async {
            let _ = stopped.await;
        })
    });
    let stop = move || {
        stop.send(()).unwrap();
        running.join().expect("the loop ends");
    };
    (addr, stop)
}

#[test]
fn serves_on_a_free_port_until_shut_down() {
    let (dir, map) = room("server-test");
    let depth = UdpSocket::bind("127.0.0.1:0").unwrap();
    depth.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let config = RunConfig {
        speedup: 2.0,
        seed: 3,
        depth_out: depth.local_addr().unwrap().to_string(),
        log_dir: Some(dir.join("logs")),
        ..config(map)
    };
    let (addr, stop) = serve(&config);
    assert_ne!(addr.port(), 0);

    let stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
    let mut gcs = Gcs { stream, reader: FrameReader::new(), sequence: 0 };
    let mode = gcs.expect(|m| match m {
        MavMessage::HEARTBEAT(h) => Some(h.custom_mode),
        _ => None,
    });
    assert_eq!(mode, 0, "STABILIZE");
    assert_eq!(gcs.command(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 4.0), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(
        gcs.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    gcs.expect(|m| match m {
        MavMessage::HEARTBEAT(h)
            if h.custom_mode == 4
                && h.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) =>
        {
            Some(())
        }
        _ => None,
    });
    let mut datagram = vec![0u8; 65_536];
    let n = depth.recv(&mut datagram).expect("a depth frame");
    let (frame, _) = DepthFrame::decode(&datagram[..n]).expect("a whole frame");
    assert_eq!((frame.image.width, frame.image.height), (CAMERA.width, CAMERA.height));

    stop();
    let logs: Vec<_> = std::fs::read_dir(dir.join("logs")).unwrap().flatten().collect();
    let tlog = logs.iter().find(|e| e.path().extension().is_some_and(|x| x == "tlog")).unwrap();
    assert!(tlog.metadata().unwrap().len() > 100, "frames logged and flushed");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_options_are_errors_before_anything_is_bound() {
    let config = RunConfig { speedup: 0.0, ..config("no/such/map.toml".into()) };
    let err = sitl::mavlink::server::run(config.clone(), async {}).unwrap_err();
    assert!(err.to_string().contains("--speedup"), "{err}");
    let err = Server::bind(&RunConfig { speedup: 1.0, ..config }).err().expect("no map");
    assert!(err.to_string().starts_with("map no/such/map.toml"), "{err}");
}

/// Whether the vehicle at `addr` sends this client a heartbeat (true) or closes it (false).
fn served(stream: &TcpStream) -> bool {
    use std::io::Read;
    stream.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
    let mut reader = FrameReader::new();
    let mut buf = [0u8; 4096];
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        match (&*stream).read(&mut buf) {
            Ok(0) => return false,
            Ok(n) => reader.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => return false,
        }
        if std::iter::from_fn(|| reader.next_frame()).any(|f| f.message_id == 0) {
            return true;
        }
    }
    panic!("neither served nor closed within 10 s");
}

#[test]
fn a_tcpin_endpoint_serves_max_clients_and_refuses_the_next() {
    let (dir, map) = room("cap-test");
    let config = RunConfig { max_clients: 2, ..config(map) };
    let (addr, stop) = serve(&config);

    let first = TcpStream::connect(addr).unwrap();
    let second = TcpStream::connect(addr).unwrap();
    assert!(served(&first) && served(&second), "two clients are served");
    let third = TcpStream::connect(addr).unwrap();
    assert!(!served(&third), "the third is closed");
    // A client leaving frees its place.
    drop(first);
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let next = TcpStream::connect(addr).unwrap();
        if served(&next) {
            break;
        }
        assert!(Instant::now() < deadline, "the freed place was never given again");
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(served(&second), "the second client is still served");

    stop();
    std::fs::remove_dir_all(&dir).unwrap();
}
