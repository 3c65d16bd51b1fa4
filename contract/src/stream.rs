//! Depth frames back to back on a byte stream (TCP, a pipe, a recorded file): [`StreamDecoder`]
//! splits the stream into [`DepthFrame`]s and resynchronises after damaged bytes.

use std::io::{self, Read};

use crate::wire::{DepthFrame, WireError};

/// Splits a byte stream into frames, resynchronising after damaged bytes.
pub struct StreamDecoder<R> {
    reader: R,
    buf: Vec<u8>,
    eof: bool,
}

impl<R: Read> StreamDecoder<R> {
    /// Decodes frames from `reader`.
    pub fn new(reader: R) -> Self {
        Self { reader, buf: Vec::new(), eof: false }
    }

    /// The next frame, an invalid stretch of bytes (skipped), or `None` at a clean end of stream.
    /// A stream that ends inside a frame gives [`WireError::Incomplete`] once, then `None`.
    pub fn next_frame(&mut self) -> io::Result<Option<Result<DepthFrame, WireError>>> {
        loop {
            if self.buf.is_empty() && self.eof {
                return Ok(None);
            }
            match DepthFrame::check(&self.buf) {
                Ok(len) => {
                    let (frame, _) =
                        DepthFrame::decode(&self.buf[..len]).map_err(io::Error::other)?;
                    self.buf.drain(..len);
                    return Ok(Some(Ok(frame)));
                }
                Err(WireError::Incomplete { have, need }) if !self.eof => {
                    let mut chunk = (&mut self.reader).take((need - have) as u64);
                    if chunk.read_to_end(&mut self.buf)? == 0 {
                        self.eof = true;
                    }
                }
                Err(e @ WireError::Incomplete { .. }) => {
                    self.buf.clear();
                    return Ok(Some(Err(e)));
                }
                Err(e) => {
                    let skip = DepthFrame::resync_offset(&self.buf).min(self.buf.len());
                    self.buf.drain(..skip);
                    return Ok(Some(Err(e)));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::HEADER_V2_LEN;
    use crate::{DepthImage, FrameClock};

    fn frame(counter: u32) -> DepthFrame {
        let data = (0..12).map(|i| i as f32 * 0.5 + counter as f32).collect();
        let image = DepthImage { width: 4, height: 3, data };
        DepthFrame::new(counter, 100_000 * u64::from(counter), FrameClock::Autopilot, image)
    }

    /// Frames 0, 1, 2 encoded back to back, and where each one starts.
    fn three_frames() -> (Vec<u8>, [usize; 3]) {
        let (mut stream, mut starts, mut one) = (Vec::new(), [0; 3], Vec::new());
        for (i, start) in starts.iter_mut().enumerate() {
            *start = stream.len();
            frame(i as u32).encode_into(&mut one);
            stream.extend_from_slice(&one);
        }
        (stream, starts)
    }

    /// Everything the decoder gives until the end of the stream.
    fn decode_all(bytes: &[u8]) -> Vec<Result<DepthFrame, WireError>> {
        let mut decoder = StreamDecoder::new(bytes);
        std::iter::from_fn(|| decoder.next_frame().unwrap()).collect()
    }

    #[test]
    fn frames_back_to_back_decode_one_by_one() {
        let (stream, _) = three_frames();
        let got: Vec<_> = decode_all(&stream).into_iter().map(Result::unwrap).collect();
        assert_eq!(got, vec![frame(0), frame(1), frame(2)]);
    }

    #[test]
    fn a_damaged_frame_is_an_error_and_the_next_frame_is_found() {
        let (mut stream, starts) = three_frames();
        stream[starts[1] + HEADER_V2_LEN + 5] ^= 0x5a; // a pixel of the middle frame
        let got = decode_all(&stream);
        let frames: Vec<_> = got.iter().filter_map(|r| r.as_ref().ok()).cloned().collect();
        assert_eq!(frames, vec![frame(0), frame(2)], "{got:?}");
        assert!(matches!(got[1], Err(WireError::Checksum { .. })), "{:?}", got[1]);
        // The damaged frame's last bytes may be reported too, as the search for a magic passes them.
        assert_eq!(got.last(), Some(&Ok(frame(2))));
    }

    #[test]
    fn a_cut_tail_is_incomplete_then_the_end() {
        let (stream, starts) = three_frames();
        let got = decode_all(&stream[..starts[2] + 10]);
        assert_eq!(got.len(), 3, "{got:?}");
        assert_eq!(got[1], Ok(frame(1)));
        assert!(matches!(got[2], Err(WireError::Incomplete { .. })), "{:?}", got[2]);
    }
}
