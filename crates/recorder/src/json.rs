//! A minimal JSON text writer into a reused byte buffer: no per-message allocation once the
//! buffer has grown to the largest message.
//!
//! Floats use the shortest decimal that parses back to the same `f64` (Schubfach via `zmij`,
//! the formatter `serde_json` uses), so a correctly rounding parser (Python's `json`,
//! `serde_json` with `float_roundtrip`) reads back bit-identical values. JSON has no NaN or
//! infinity: non-finite values are written as `null`.

/// Reusable JSON output buffer.
#[derive(Debug, Default)]
pub(crate) struct JsonBuf {
    buf: Vec<u8>,
}

impl JsonBuf {
    /// An empty buffer with room for `capacity` bytes.
    pub(crate) fn with_capacity(capacity: usize) -> Self {
        Self { buf: Vec::with_capacity(capacity) }
    }

    /// Empties the buffer, keeping its capacity.
    pub(crate) fn clear(&mut self) {
        self.buf.clear();
    }

    /// The text written so far.
    pub(crate) fn as_bytes(&self) -> &[u8] {
        &self.buf
    }

    /// Appends raw JSON text (punctuation and keys); the caller guarantees it is valid JSON.
    #[inline]
    pub(crate) fn raw(&mut self, s: &str) {
        self.buf.extend_from_slice(s.as_bytes());
    }

    /// Appends an unsigned integer.
    #[inline]
    pub(crate) fn u64(&mut self, v: u64) {
        let mut b = itoa::Buffer::new();
        self.buf.extend_from_slice(b.format(v).as_bytes());
    }

    /// Appends a float as its shortest round-trip decimal, or `null` when not finite.
    #[inline]
    pub(crate) fn f64(&mut self, v: f64) {
        if v.is_finite() {
            let mut b = zmij::Buffer::new();
            self.buf.extend_from_slice(b.format_finite(v).as_bytes());
        } else {
            self.buf.extend_from_slice(b"null");
        }
    }

    /// Appends `[a,b,…]`.
    #[inline]
    pub(crate) fn f64_array(&mut self, vs: &[f64]) {
        self.buf.push(b'[');
        for (i, &v) in vs.iter().enumerate() {
            if i > 0 {
                self.buf.push(b',');
            }
            self.f64(v);
        }
        self.buf.push(b']');
    }

    /// Appends a quoted, escaped string.
    pub(crate) fn string(&mut self, s: &str) {
        self.buf.push(b'"');
        let bytes = s.as_bytes();
        let mut start = 0;
        for (i, &c) in bytes.iter().enumerate() {
            let esc: &[u8] = match c {
                b'"' => b"\\\"",
                b'\\' => b"\\\\",
                b'\n' => b"\\n",
                b'\r' => b"\\r",
                b'\t' => b"\\t",
                0x00..=0x1f => b"",
                _ => continue,
            };
            self.buf.extend_from_slice(&bytes[start..i]);
            if esc.is_empty() {
                const HEX: &[u8; 16] = b"0123456789abcdef";
                self.buf.extend_from_slice(b"\\u00");
                self.buf.push(HEX[(c >> 4) as usize]);
                self.buf.push(HEX[(c & 0xf) as usize]);
            } else {
                self.buf.extend_from_slice(esc);
            }
            start = i + 1;
        }
        self.buf.extend_from_slice(&bytes[start..]);
        self.buf.push(b'"');
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(f: impl FnOnce(&mut JsonBuf)) -> String {
        let mut b = JsonBuf::default();
        f(&mut b);
        String::from_utf8(b.as_bytes().to_vec()).unwrap()
    }

    /// Floats written are valid JSON numbers that parse back to the identical bits, over
    /// awkward values (subnormals, extremes, negative zero, values needing 17 digits).
    #[test]
    fn floats_round_trip_bit_identically_through_serde_json() {
        let mut vals = vec![
            0.0,
            -0.0,
            1.0,
            -1.5,
            0.1,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            5e-324,
            f64::MAX,
            f64::MIN,
            1e21,
            1e-7,
            123456789012345680.0,
            std::f64::consts::PI,
        ];
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if v.is_finite() {
                vals.push(v);
            }
        }
        for v in vals {
            let s = text(|b| b.f64(v));
            let back: f64 = serde_json::from_str(&s).unwrap_or_else(|e| panic!("{s}: {e}"));
            assert_eq!(back.to_bits(), v.to_bits(), "{v:e} written as {s}");
        }
    }

    /// NaN and infinities become `null`, so the message stays valid JSON.
    #[test]
    fn non_finite_floats_are_null() {
        assert_eq!(
            text(|b| b.f64_array(&[f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 2.0])),
            "[null,null,null,2.0]"
        );
    }

    /// Strings with quotes, backslashes, control characters and non-ASCII text survive a
    /// JSON parse unchanged.
    #[test]
    fn strings_are_escaped() {
        let s = "a\"b\\c\nd\te\u{1}f — ü";
        let t = text(|b| b.string(s));
        let back: String = serde_json::from_str(&t).unwrap();
        assert_eq!(back, s);
    }
}
