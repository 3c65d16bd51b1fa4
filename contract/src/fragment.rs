//! Depth frames larger than one UDP datagram (a 640×480 camera: 614 kB in millimetres, 1.2 MB in
//! metres), split into fragments and put back together. A frame that fits in one datagram is sent
//! whole, as it always was; a larger one as fragments, each its own datagram:
//!
//! ```text
//! offset size  field
//!      0    4  magic "DNFG"
//!      4    1  version (1)
//!      5    1  reserved, 0
//!      6    2  fragment index (u16 LE), 0 first
//!      8    2  fragment count (u16 LE), ≥ 2
//!     10    2  share (u16 LE): bytes of the frame in every fragment but the last
//!     12    4  frame counter (u32 LE): the frame's own, so fragments of two frames never mix
//!     16    4  frame length, bytes (u32 LE): the whole encoded frame
//!     20  ...  this fragment's bytes of the frame; every fragment but the last has the same size
//! ```
//!
//! The fragments carry no checksum of their own: the frame they rebuild carries its CRC-32, which
//! [`DepthFrame::check`](crate::wire::DepthFrame::check) verifies. [`Reassembler`] holds one frame
//! in progress: a fragment of a newer frame abandons an unfinished one (a lost fragment costs
//! that frame, never a stall), and its memory is bounded by the largest frame the format allows.

use crate::wire::{HEADER_V2_LEN, MAX_PIXELS, TRAILER_LEN};

/// First four bytes of a fragment.
pub const FRAGMENT_MAGIC: [u8; 4] = *b"DNFG";
/// The fragment format version.
pub const FRAGMENT_VERSION: u8 = 1;
/// Bytes before a fragment's share of the frame.
pub const FRAGMENT_HEADER_LEN: usize = 20;
/// The largest UDP payload over IPv4.
pub const MAX_DATAGRAM: usize = 65_507;
/// Largest encoded frame a reassembler accepts: the format's largest (f32 pixels).
pub const MAX_FRAME_LEN: usize = HEADER_V2_LEN + 4 * MAX_PIXELS + TRAILER_LEN;

/// The datagrams that carry `frame` (encoded bytes, counter `counter`), none over `max_datagram`
/// bytes: the frame itself if it fits, else fragments.
pub fn datagrams(frame: &[u8], counter: u32, max_datagram: usize) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for_each_datagram(frame, counter, max_datagram, |d| out.push(d.to_vec()));
    out
}

/// Hands `send` each datagram that carries `frame`, as [`datagrams`] makes them, without copying a
/// frame that fits in one and with one buffer for all its fragments: a sender's path.
pub fn for_each_datagram(
    frame: &[u8],
    counter: u32,
    max_datagram: usize,
    mut send: impl FnMut(&[u8]),
) {
    assert!(
        (FRAGMENT_HEADER_LEN + 1..=MAX_DATAGRAM).contains(&max_datagram),
        "datagrams must hold more than a fragment header and fit in UDP"
    );
    if frame.len() <= max_datagram {
        return send(frame);
    }
    let share = max_datagram - FRAGMENT_HEADER_LEN;
    let count = frame.len().div_ceil(share);
    assert!(count <= u16::MAX as usize, "frame too large for {max_datagram}-byte datagrams");
    let mut d = Vec::with_capacity(max_datagram);
    for (index, chunk) in frame.chunks(share).enumerate() {
        d.clear();
        d.extend_from_slice(&FRAGMENT_MAGIC);
        d.extend_from_slice(&[FRAGMENT_VERSION, 0]);
        d.extend_from_slice(&(index as u16).to_le_bytes());
        d.extend_from_slice(&(count as u16).to_le_bytes());
        d.extend_from_slice(&(share as u16).to_le_bytes());
        d.extend_from_slice(&counter.to_le_bytes());
        d.extend_from_slice(&(frame.len() as u32).to_le_bytes());
        d.extend_from_slice(chunk);
        send(&d);
    }
}

/// Whether a datagram is a fragment (else it should be a whole frame).
pub fn is_fragment(datagram: &[u8]) -> bool {
    datagram.starts_with(&FRAGMENT_MAGIC)
}

/// Why a fragment cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FragmentError {
    /// Shorter than its header, an unknown version, or fields that contradict each other.
    #[error("malformed depth frame fragment: {0}")]
    Malformed(&'static str),
    /// The frame it belongs to would be larger than any frame of the format.
    #[error("depth frame fragment of a {0}-byte frame (at most {MAX_FRAME_LEN})")]
    TooLarge(usize),
}

/// What a fragment did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Assembled {
    /// The frame is not complete yet.
    Pending,
    /// The last missing fragment came: the frame's bytes (to check and decode).
    Frame(Vec<u8>),
}

#[derive(Debug)]
struct InProgress {
    counter: u32,
    len: usize,
    count: usize,
    share: usize,
    have: Vec<bool>,
    missing: usize,
    bytes: Vec<u8>,
}

/// Puts fragments back together, one frame at a time.
#[derive(Debug, Default)]
pub struct Reassembler {
    current: Option<InProgress>,
    /// Frames abandoned unfinished (a fragment lost, or overtaken by a newer frame).
    pub abandoned: u64,
}

impl Reassembler {
    /// An empty reassembler.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes one fragment datagram.
    pub fn push(&mut self, datagram: &[u8]) -> Result<Assembled, FragmentError> {
        if datagram.len() < FRAGMENT_HEADER_LEN || !is_fragment(datagram) {
            return Err(FragmentError::Malformed("shorter than its header or no magic"));
        }
        if datagram[4] != FRAGMENT_VERSION {
            return Err(FragmentError::Malformed("unknown fragment version"));
        }
        let u16_at = |i: usize| u16::from_le_bytes([datagram[i], datagram[i + 1]]) as usize;
        let u32_at = |i: usize| u32::from_le_bytes(datagram[i..i + 4].try_into().expect("4 bytes"));
        let (index, count, share) = (u16_at(6), u16_at(8), u16_at(10));
        let (counter, len) = (u32_at(12), u32_at(16) as usize);
        let chunk = &datagram[FRAGMENT_HEADER_LEN..];
        if count < 2 || index >= count || chunk.is_empty() {
            return Err(FragmentError::Malformed("index or count out of range"));
        }
        if len > MAX_FRAME_LEN {
            return Err(FragmentError::TooLarge(len));
        }
        let fresh = match &self.current {
            Some(f) => f.counter != counter || f.len != len || f.count != count || f.share != share,
            None => true,
        };
        if fresh {
            if self.current.take().is_some() {
                self.abandoned += 1;
            }
            if share == 0 || share * (count - 1) >= len || share * count < len {
                return Err(FragmentError::Malformed("fragment sizes do not add up to the frame"));
            }
            self.current = Some(InProgress {
                counter,
                len,
                count,
                share,
                have: vec![false; count],
                missing: count,
                bytes: vec![0; len],
            });
        }
        let f = self.current.as_mut().expect("set above");
        let start = index * f.share;
        let expected = if index + 1 < count { f.share } else { f.len - start };
        if chunk.len() != expected {
            // A fragment whose size contradicts its frame's: drop the frame, it cannot be trusted.
            self.current = None;
            self.abandoned += 1;
            return Err(FragmentError::Malformed("fragment size differs from its frame's"));
        }
        if !f.have[index] {
            f.bytes[start..start + expected].copy_from_slice(chunk);
            f.have[index] = true;
            f.missing -= 1;
        }
        if f.missing > 0 {
            return Ok(Assembled::Pending);
        }
        Ok(Assembled::Frame(self.current.take().expect("complete").bytes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(n: usize) -> Vec<u8> {
        (0..n).map(|i| (i * 7 % 251) as u8).collect()
    }

    #[test]
    fn a_small_frame_is_one_datagram_and_a_large_one_comes_back_whole_in_any_order() {
        let small = bytes(100);
        assert_eq!(datagrams(&small, 1, 1_000), vec![small.clone()]);
        let big = bytes(10_000);
        let mut parts = datagrams(&big, 9, 1_400);
        assert_eq!(parts.len(), 10_000usize.div_ceil(1_380));
        assert!(parts.iter().all(|d| d.len() <= 1_400 && is_fragment(d)));
        parts.reverse();
        let mut r = Reassembler::new();
        let (last, rest) = parts.split_last().unwrap();
        for p in rest {
            assert_eq!(r.push(p).unwrap(), Assembled::Pending);
        }
        assert_eq!(r.push(&rest[0]).unwrap(), Assembled::Pending, "a duplicate changes nothing");
        assert_eq!(r.push(last).unwrap(), Assembled::Frame(big));
        assert_eq!(r.abandoned, 0);
    }

    #[test]
    fn a_lost_fragment_costs_its_frame_only() {
        let (a, b) = (bytes(5_000), bytes(6_000));
        let mut r = Reassembler::new();
        let first = datagrams(&a, 1, 1_000);
        for p in &first[1..] {
            r.push(p).unwrap();
        }
        let mut out = None;
        for p in datagrams(&b, 2, 1_000) {
            if let Assembled::Frame(f) = r.push(&p).unwrap() {
                out = Some(f);
            }
        }
        assert_eq!(out, Some(b));
        assert_eq!(r.abandoned, 1);
    }

    #[test]
    fn malformed_fragments_are_refused_without_allocating_a_huge_frame() {
        let mut r = Reassembler::new();
        let good = datagrams(&bytes(3_000), 5, 1_000);
        let mut huge = good[0].clone();
        huge[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(r.push(&huge), Err(FragmentError::TooLarge(_))));
        let mut bad_index = good[0].clone();
        bad_index[6..8].copy_from_slice(&9u16.to_le_bytes());
        assert!(r.push(&bad_index).is_err());
        assert!(r.push(&good[0][..10]).is_err());
        let mut short = good[1].clone();
        short.truncate(500);
        r.push(&good[0]).unwrap();
        assert!(r.push(&short).is_err(), "a middle fragment of the wrong size");
        let mut count_lies = good[0].clone();
        count_lies[8..10].copy_from_slice(&100u16.to_le_bytes());
        assert!(r.push(&count_lies).is_err(), "100 fragments cannot make 3,000 bytes of 980");
        // The last fragment first: the share in its header places it.
        let mut r = Reassembler::new();
        let (last, rest) = good.split_last().unwrap();
        assert_eq!(r.push(last).unwrap(), Assembled::Pending);
        let done: Vec<_> = rest.iter().map(|p| r.push(p).unwrap()).collect();
        assert_eq!(done.last().unwrap(), &Assembled::Frame(bytes(3_000)));
    }
}
