//! ROS 2 CDR (OMG XCDR1, little endian), written by hand: a [`CdrWriter`] and a [`CdrReader`]
//! that align every primitive to its own size, relative to the start of the payload (the byte
//! after the 4-byte encapsulation header `00 01 00 00`).
//!
//! Strings are a `u32` length that counts the terminating NUL, the bytes, then the NUL;
//! sequences a `u32` element count, then the elements; fixed arrays just the elements.

/// The encapsulation header of little-endian plain CDR (`CDR_LE`).
pub const ENCAPSULATION_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a CDR (or ROS 1) payload cannot be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The payload ends before a field does.
    #[error("truncated message: {what} needs {need} bytes at offset {at}, only {have} left")]
    Truncated {
        /// The field being read.
        what: &'static str,
        /// Bytes it needs.
        need: usize,
        /// Offset in the payload.
        at: usize,
        /// Bytes left.
        have: usize,
    },
    /// The encapsulation header is not little-endian plain CDR.
    #[error("unsupported CDR encapsulation {0:02x?} (expected 00 01 00 00, little-endian CDR)")]
    Encapsulation([u8; 4]),
    /// A string is not NUL-terminated or not UTF-8.
    #[error("bad string at offset {at}: {reason}")]
    BadString {
        /// Offset in the payload.
        at: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// A field holds a value the message cannot have.
    #[error("bad value: {0}")]
    BadValue(String),
}

/// Builds a CDR payload, encapsulation header included.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// An empty little-endian payload (just the encapsulation header).
    pub fn new() -> Self {
        Self { buf: ENCAPSULATION_LE.to_vec() }
    }

    /// Pads with zeros until the payload offset is a multiple of `n`.
    pub fn align(&mut self, n: usize) {
        let offset = self.buf.len() - 4;
        let pad = (n - offset % n) % n;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }

    /// A `bool` (one byte, 0 or 1).
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }
    /// A `uint8`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `float32`.
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `string`.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// A sequence length (the `u32` before a sequence's elements).
    pub fn len(&mut self, n: usize) {
        self.u32(n as u32);
    }
    /// A `float32[]`.
    pub fn f32_seq(&mut self, v: &[f32]) {
        self.len(v.len());
        for &x in v {
            self.f32(x);
        }
    }
    /// A `uint8[]`.
    pub fn u8_seq(&mut self, v: &[u8]) {
        self.len(v.len());
        self.buf.extend_from_slice(v);
    }
    /// The payload, encapsulation header included.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

/// The `n` bytes of `data` at `*pos`, advancing it; a [`DecodeError::Truncated`] naming `what`
/// when fewer are left. The bounds check of both readers (CDR here, ROS 1 in `bag`).
pub(crate) fn take_bytes<'a>(
    data: &'a [u8],
    pos: &mut usize,
    n: usize,
    what: &'static str,
) -> Result<&'a [u8], DecodeError> {
    let have = data.len().saturating_sub(*pos);
    if have < n {
        return Err(DecodeError::Truncated { what, need: n, at: *pos, have });
    }
    let s = &data[*pos..*pos + n];
    *pos += n;
    Ok(s)
}

/// Reads a CDR payload, checking the encapsulation header and every length.
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Starts reading `bytes` (encapsulation header included).
    pub fn new(bytes: &'a [u8]) -> Result<Self, DecodeError> {
        let head: [u8; 4] =
            bytes.get(..4).and_then(|h| h.try_into().ok()).ok_or(DecodeError::Truncated {
                what: "encapsulation header",
                need: 4,
                at: 0,
                have: bytes.len(),
            })?;
        if head != ENCAPSULATION_LE {
            return Err(DecodeError::Encapsulation(head));
        }
        Ok(Self { data: &bytes[4..], pos: 0 })
    }

    /// Skips padding until the payload offset is a multiple of `n`.
    pub fn align(&mut self, n: usize) {
        self.pos += (n - self.pos % n) % n;
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], DecodeError> {
        take_bytes(self.data, &mut self.pos, n, what)
    }

    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], DecodeError> {
        self.align(N);
        let s = self.take(N, what)?;
        Ok(s.try_into().unwrap_or([0; N]))
    }

    /// A `bool`.
    pub fn bool(&mut self, what: &'static str) -> Result<bool, DecodeError> {
        Ok(self.take(1, what)?[0] != 0)
    }
    /// A `uint32`.
    pub fn u32(&mut self, what: &'static str) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    /// An `int32`.
    pub fn i32(&mut self, what: &'static str) -> Result<i32, DecodeError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }
    /// A `float32`.
    pub fn f32(&mut self, what: &'static str) -> Result<f32, DecodeError> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }
    /// A `float64`.
    pub fn f64(&mut self, what: &'static str) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }
    /// A `string`.
    pub fn string(&mut self, what: &'static str) -> Result<String, DecodeError> {
        let n = self.u32(what)? as usize;
        let at = self.pos;
        if n == 0 {
            // Some writers send an empty string as length 0 without a NUL.
            return Ok(String::new());
        }
        let bytes = self.take(n, what)?;
        let (last, text) = bytes.split_last().unwrap_or((&0, &[]));
        if *last != 0 {
            return Err(DecodeError::BadString { at, reason: "no terminating NUL" });
        }
        String::from_utf8(text.to_vec())
            .map_err(|_| DecodeError::BadString { at, reason: "not UTF-8" })
    }
    /// A sequence length, checked against the bytes left (each element takes at least
    /// `min_elem_bytes`).
    pub fn len(&mut self, what: &'static str, min_elem_bytes: usize) -> Result<usize, DecodeError> {
        let n = self.u32(what)? as usize;
        let need = n.saturating_mul(min_elem_bytes);
        if need > self.remaining() {
            return Err(DecodeError::Truncated {
                what,
                need,
                at: self.pos,
                have: self.remaining(),
            });
        }
        Ok(n)
    }
    /// A `float32[]`.
    pub fn f32_seq(&mut self, what: &'static str) -> Result<Vec<f32>, DecodeError> {
        let n = self.len(what, 4)?;
        (0..n).map(|_| self.f32(what)).collect()
    }
}
