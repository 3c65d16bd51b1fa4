//! Depth sources on real sockets and files: the UDP source delivers valid datagrams and counts and
//! drops damaged, truncated and padded ones; what it records replays frame for frame, in time.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use companion::source::{
    DepthSource, InvalidFrame, Recorder, ReplaySource, SourceEvent, UdpSource,
};
use depthnav_contract::{CAMERA, DepthFrame, DepthImage, WireError};

const WAIT: Duration = Duration::from_secs(2);

fn frame(counter: u32, timestamp_us: u64) -> DepthFrame {
    let (width, height) = (CAMERA.width, CAMERA.height);
    let data = (0..width * height).map(|i| 0.5 + (i % 97) as f32 * 0.1 + counter as f32).collect();
    let image = DepthImage { width, height, data };
    DepthFrame::new(counter, timestamp_us, Default::default(), image)
}

fn encoded(f: &DepthFrame) -> Vec<u8> {
    let mut buf = Vec::new();
    f.encode_into(&mut buf);
    buf
}

fn bound() -> (UdpSource, UdpSocket, SocketAddr) {
    let source = UdpSource::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let addr = source.local_addr().unwrap();
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    (source, sender, addr)
}

fn scratch(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("companion-{}-{name}", std::process::id()))
}

#[test]
fn udp_source_delivers_good_frames_and_drops_bad_ones() {
    let (mut source, sender, addr) = bound();
    let good = encoded(&frame(1, 100_000));
    let mut flipped = good.clone();
    flipped[500] ^= 0xff;
    let mut padded = good.clone();
    padded.extend_from_slice(&[0, 0, 0, 0]);
    sender.send_to(&good, addr).unwrap();
    sender.send_to(&good[..good.len() - 10], addr).unwrap();
    sender.send_to(&flipped, addr).unwrap();
    sender.send_to(&padded, addr).unwrap();
    sender.send_to(b"hello", addr).unwrap();
    sender.send_to(&encoded(&frame(2, 166_666)), addr).unwrap();

    let mut events = Vec::new();
    while events.len() < 6 {
        match source.next_frame(WAIT).unwrap() {
            SourceEvent::Timeout => {
                panic!("datagram lost on loopback after {} events", events.len())
            }
            e => events.push(e),
        }
    }
    match &events[0] {
        SourceEvent::Frame(r) => assert_eq!(r.frame, frame(1, 100_000)),
        e => panic!("expected a frame, got {e:?}"),
    }
    assert!(matches!(
        &events[1],
        SourceEvent::Invalid(InvalidFrame::Wire(WireError::Incomplete { .. }))
    ));
    assert!(matches!(
        &events[2],
        SourceEvent::Invalid(InvalidFrame::Wire(WireError::Checksum { .. }))
    ));
    assert!(matches!(&events[3], SourceEvent::Invalid(InvalidFrame::TrailingBytes { .. })));
    assert!(matches!(&events[4], SourceEvent::Invalid(InvalidFrame::Wire(WireError::BadMagic(_)))));
    assert!(matches!(&events[5], SourceEvent::Frame(r) if r.frame.counter == 2));
    let stats = source.stats();
    assert_eq!((stats.frames, stats.invalid, stats.truncated), (2, 4, 1));
    assert!(matches!(source.next_frame(Duration::from_millis(30)).unwrap(), SourceEvent::Timeout));
}

#[test]
fn recorded_frames_replay_in_order_and_in_time() {
    let path = scratch("record.dndf");
    let (source, sender, addr) = bound();
    let mut source = source.record_to(Recorder::create(&path).unwrap());
    let sent: Vec<DepthFrame> = (0..6).map(|i| frame(i, 1_000_000 + i as u64 * 66_667)).collect();
    for f in &sent {
        sender.send_to(&encoded(f), addr).unwrap();
        sender.send_to(b"noise", addr).unwrap();
    }
    let mut got = 0;
    while got < sent.len() {
        match source.next_frame(WAIT).unwrap() {
            SourceEvent::Frame(_) => got += 1,
            SourceEvent::Invalid(_) => {}
            e => panic!("unexpected {e:?}"),
        }
    }
    drop(source);

    // At 2x, six frames 66.7 ms apart take ~167 ms of wall time; at 0 (as fast as possible) none.
    let mut replay = ReplaySource::open(&path, 2.0).unwrap();
    let start = Instant::now();
    let mut played = Vec::new();
    loop {
        match replay.next_frame(Duration::from_millis(50)).unwrap() {
            SourceEvent::Frame(r) => played.push((r.frame, r.at)),
            SourceEvent::Timeout => {}
            SourceEvent::End => break,
            SourceEvent::Invalid(e) => panic!("recording holds an invalid frame: {e}"),
        }
    }
    let frames: Vec<DepthFrame> = played.iter().map(|(f, _)| f.clone()).collect();
    assert_eq!(frames, sent);
    // Each frame is released no earlier than its recorded offset / speed.
    for (f, at) in &played {
        let due = Duration::from_micros((f.timestamp_us - 1_000_000) / 2);
        assert!(
            at.duration_since(start) + Duration::from_millis(2) >= due,
            "frame {} early",
            f.counter
        );
    }
    assert_eq!(replay.stats().frames, 6);
    std::fs::remove_file(path).unwrap();
}

#[test]
fn replay_resynchronises_after_damage_and_reports_a_cut_tail() {
    let path = scratch("damaged.dndf");
    let mut bytes = encoded(&frame(0, 0));
    bytes.extend_from_slice(b"garbage between frames");
    bytes.extend_from_slice(&encoded(&frame(1, 200_000)));
    let last = encoded(&frame(2, 400_000));
    bytes.extend_from_slice(&last[..last.len() / 2]);
    std::fs::write(&path, &bytes).unwrap();

    let mut replay = ReplaySource::open(&path, 0.0).unwrap();
    let mut counters = Vec::new();
    let mut invalid = Vec::new();
    loop {
        match replay.next_frame(Duration::from_millis(10)).unwrap() {
            SourceEvent::Frame(r) => counters.push(r.frame.counter),
            SourceEvent::Invalid(e) => invalid.push(e.kind()),
            SourceEvent::Timeout => {}
            SourceEvent::End => break,
        }
    }
    assert_eq!(counters, vec![0, 1]);
    assert_eq!(invalid.first(), Some(&"magic"));
    assert_eq!(invalid.last(), Some(&"truncated"));
    std::fs::remove_file(path).unwrap();
}
