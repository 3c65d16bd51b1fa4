//! The depth-frame wire format: [`DepthFrame::check`]/[`DepthFrame::decode`] on a datagram and
//! [`StreamDecoder`] on a byte stream, as the companion's UDP source and its replay read them.

use std::io::{self, Read};

use depthnav_contract::wire::{HEADER_LEN, MAX_PIXELS, TRAILER_LEN};
use depthnav_contract::{DepthFrame, StreamDecoder, WireError};

/// One datagram, then the same bytes as a stream (read whole, and in small uneven reads).
///
/// Checks: a decoded frame is what `check` measured, within [`MAX_PIXELS`], and encodes back to
/// exactly the bytes it came from; `Incomplete` says how much more is needed; the resync offset
/// always makes progress; the stream decoder ends, never yields more frame bytes than it was
/// given, and yields the same frames and errors however the reads are split.
pub fn depth_wire(data: &[u8]) {
    datagram(data);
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
            assert_eq!(len, DepthFrame::encoded_len(w, h));
            let mut again = Vec::new();
            frame.encode_into(&mut again);
            assert_eq!(again, data[..len], "a decoded frame re-encodes to other bytes");
        }
        Err(e) => {
            assert_eq!(checked, Err(e.clone()), "check and decode disagree");
            if let WireError::Incomplete { have, need } = e {
                assert_eq!(have, data.len());
                assert!(need > have && need <= HEADER_LEN + 4 * MAX_PIXELS + TRAILER_LEN);
            }
            assert!(!e.to_string().is_empty());
        }
    }
    if !data.is_empty() {
        let skip = DepthFrame::resync_offset(data);
        assert!((1..=data.len()).contains(&skip), "resync offset {skip} of {}", data.len());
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
                frame_bytes += bytes.len();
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
