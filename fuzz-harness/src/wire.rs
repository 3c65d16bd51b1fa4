//! The depth-frame wire format: [`DepthFrame::check`]/[`DepthFrame::decode`] on a datagram and
//! [`StreamDecoder`] on a byte stream, as the companion's UDP source and its replay read them.

use std::io::{self, Read};

use depthnav_contract::fragment::{self, Assembled, Reassembler};
use depthnav_contract::wire::{HEADER_LEN, HEADER_V2_LEN, MAX_PIXELS, TRAILER_LEN, VERSION};
use depthnav_contract::{DepthFrame, StreamDecoder, WireError};

/// One datagram, then the same bytes as a stream (read whole, and in small uneven reads).
///
/// Checks: a decoded frame is what `check` measured, within [`MAX_PIXELS`], and encodes back to
/// exactly the bytes it came from; `Incomplete` says how much more is needed; the resync offset
/// always makes progress; the stream decoder ends, never yields more frame bytes than it was
/// given, and yields the same frames and errors however the reads are split.
pub fn depth_wire(data: &[u8]) {
    datagram(data);
    fragments(data);
    let whole = stream(data, data.len());
    let trickled = stream(Trickle { data, next: 0 }, data.len());
    assert_eq!(whole, trickled, "the stream decoder depends on how reads are split");
}

fn datagram(data: &[u8]) {
    let checked = DepthFrame::check(data);
    match DepthFrame::decode(data) {
        Ok((frame, len)) => {
            assert_eq!(checked, Ok(len));
            assert!(len <= data.len());
            let (w, h) = (frame.image.width, frame.image.height);
            assert!(w > 0 && h > 0 && w * h <= MAX_PIXELS, "{w}x{h} accepted");
            assert_eq!(frame.image.data.len(), w * h);
            let header = if data[4] == VERSION { HEADER_V2_LEN } else { HEADER_LEN };
            assert_eq!(len, header + frame.encoding.pixel_bytes() * w * h + TRAILER_LEN);
            let mut again = Vec::new();
            frame.encode_into(&mut again);
            if header == HEADER_V2_LEN {
                assert_eq!(again, data[..len], "a decoded frame re-encodes to other bytes");
            } else {
                // Version 1 is written as version 2: the same pixels, behind the longer header.
                let pixels = &again[HEADER_V2_LEN..again.len() - TRAILER_LEN];
                assert_eq!(
                    pixels,
                    &data[HEADER_LEN..len - TRAILER_LEN],
                    "version 1 pixels changed"
                );
            }
        }
        Err(e) => {
            assert_eq!(checked, Err(e.clone()), "check and decode disagree");
            if let WireError::Incomplete { have, need } = e {
                assert_eq!(have, data.len());
                assert!(need > have && need <= HEADER_V2_LEN + 4 * MAX_PIXELS + TRAILER_LEN);
            }
            assert!(!e.to_string().is_empty());
        }
    }
    if !data.is_empty() {
        let skip = DepthFrame::resync_offset(data);
        assert!((1..=data.len()).contains(&skip), "resync offset {skip} of {}", data.len());
    }
}

/// `data` as one fragment, then as fragments of 64 bytes each: the reassembler never panics, and
/// what it puts together is never larger than a frame can be, nor than what it was given.
fn fragments(data: &[u8]) {
    let mut r = Reassembler::new();
    if fragment::is_fragment(data) {
        let _ = r.push(data);
    }
    let mut given = 0;
    for piece in data.chunks(64) {
        given += piece.len();
        if let Ok(Assembled::Frame(bytes)) = r.push(piece) {
            assert!(bytes.len() <= fragment::MAX_FRAME_LEN && bytes.len() <= given);
        }
    }
}

/// What the stream decoder made of the `len` bytes of `reader`: each frame re-encoded, or the
/// error.
fn stream(reader: impl Read, len: usize) -> Vec<Result<Vec<u8>, WireError>> {
    let mut decoder = StreamDecoder::new(reader);
    let mut out = Vec::new();
    let mut frame_bytes = 0;
    loop {
        // Every item consumes at least one byte, so a stream of n bytes ends within n + 1 calls.
        assert!(out.len() <= len + 1, "the stream decoder does not end");
        match decoder.next_frame().expect("reading from memory cannot fail") {
            None => break,
            Some(Ok(frame)) => {
                let mut bytes = Vec::new();
                frame.encode_into(&mut bytes);
                // The fewest bytes it can have come in (version 1's header).
                let pixels = frame.encoding.pixel_bytes() * frame.image.data.len();
                frame_bytes += HEADER_LEN + pixels + TRAILER_LEN;
                out.push(Ok(bytes));
            }
            Some(Err(e)) => out.push(Err(e)),
        }
        assert!(frame_bytes <= len, "{frame_bytes} frame bytes out of {len} bytes in");
    }
    out
}

/// A reader that hands out its bytes 1 to 7 at a time, as a slow socket might.
struct Trickle<'a> {
    data: &'a [u8],
    next: usize,
}

impl Read for Trickle<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let step = 1 + self.next % 7;
        self.next += 1;
        let n = step.min(buf.len()).min(self.data.len());
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}
