//! The MCAP primitive types (little-endian integers, strings, maps) and the record frame
//! (opcode, length, body) over a byte buffer.

use std::collections::BTreeMap;

/// Little-endian field writers over a byte buffer (the MCAP primitive types).
pub(super) trait Fields {
    fn u8(&mut self, v: u8);
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    fn string(&mut self, s: &str);
    fn string_map(&mut self, map: &BTreeMap<String, String>);
}

impl Fields for Vec<u8> {
    fn u8(&mut self, v: u8) {
        self.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(len_u32(s.len()));
        self.extend_from_slice(s.as_bytes());
    }
    fn string_map(&mut self, map: &BTreeMap<String, String>) {
        let bytes: usize = map.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
        self.u32(len_u32(bytes));
        for (k, v) in map {
            self.string(k);
            self.string(v);
        }
    }
}

pub(super) fn len_u32(n: usize) -> u32 {
    u32::try_from(n).expect("an MCAP string, map or schema is under 4 GiB")
}

/// Appends one record: opcode, length, then what `body` writes.
pub(super) fn record(buf: &mut Vec<u8>, opcode: u8, body: impl FnOnce(&mut Vec<u8>)) {
    buf.u8(opcode);
    let len_at = buf.len();
    buf.u64(0);
    body(buf);
    let len = (buf.len() - len_at - 8) as u64;
    buf[len_at..len_at + 8].copy_from_slice(&len.to_le_bytes());
}
