//! The two wire formats of a recording, written straight into a byte buffer: protocol buffers
//! (<https://protobuf.dev/programming-guides/encoding/>) and JSON (RFC 8259).
//!
//! Why not prost and serde_json for every message: a recording writes eleven messages per update, and
//! building prost structs (strings, vectors) then encoding them, or serialising with serde (every key
//! escaped at run time), cost more than the simulation itself. These writers allocate nothing. The
//! protobuf bytes are prost's (fields in tag order, proto3 defaults left out); JSON numbers are
//! serde_json's (shortest round-trip form, `null` when not finite), or fixed point for values
//! recorded at a set resolution. The tests in `record::encode` hold them to that on real runs.

/// A protobuf message being written at the end of a buffer.
pub struct Proto<'a>(pub &'a mut Vec<u8>);

/// Wire types (protobuf encoding guide, "Message Structure").
const VARINT: u8 = 0;
const FIXED64: u8 = 1;
const LENGTH_DELIMITED: u8 = 2;

impl Proto<'_> {
    /// A field key. Every field written here has a number below 16, so its key is one byte.
    fn key(&mut self, field: u8, wire_type: u8) {
        debug_assert!(field < 16, "field {field} needs a two-byte key");
        self.0.push((field << 3) | wire_type);
    }

    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.0.push((v as u8) | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }

    /// A `double` field; 0 (the proto3 default) is left out.
    pub fn double(&mut self, field: u8, v: f64) {
        if v != 0.0 {
            self.key(field, FIXED64);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// A `uint32` field; 0 is left out.
    pub fn uint32(&mut self, field: u8, v: u32) {
        if v != 0 {
            self.key(field, VARINT);
            self.varint(u64::from(v));
        }
    }

    /// An enum field (a non-negative value); 0 is left out.
    pub fn enumeration(&mut self, field: u8, v: u32) {
        self.uint32(field, v);
    }

    /// A `bool` field; false is left out.
    pub fn bool(&mut self, field: u8, v: bool) {
        if v {
            self.key(field, VARINT);
            self.0.push(1);
        }
    }

    /// A `string` field; "" is left out.
    pub fn string(&mut self, field: u8, s: &str) {
        if !s.is_empty() {
            self.key(field, LENGTH_DELIMITED);
            self.varint(s.len() as u64);
            self.0.extend_from_slice(s.as_bytes());
        }
    }

    /// A message field (present, even when empty), its fields written by `body`.
    pub fn message(&mut self, field: u8, body: impl FnOnce(&mut Proto<'_>)) {
        self.key(field, LENGTH_DELIMITED);
        // One byte for the length, which fits most messages; moved along when it does not.
        let at = self.0.len();
        self.0.push(0);
        body(&mut Proto(self.0));
        let end = self.0.len();
        let len = end - at - 1;
        if len < 0x80 {
            self.0[at] = len as u8;
        } else {
            let mut length = [0u8; 10];
            let mut n = 0;
            let mut v = len;
            while v >= 0x80 {
                length[n] = (v as u8) | 0x80;
                v >>= 7;
                n += 1;
            }
            length[n] = v as u8;
            n += 1;
            self.0.resize(end + n - 1, 0);
            self.0.copy_within(at + 1..end, at + n);
            self.0[at..at + n].copy_from_slice(&length[..n]);
        }
    }

    /// Fields encoded beforehand (a constant part of a message).
    pub fn encoded(&mut self, fields: &[u8]) {
        self.0.extend_from_slice(fields);
    }
}

/// A JSON text being written at the end of a buffer. Keys and punctuation are written as given
/// (`raw`): the callers' keys are literals that need no escaping.
pub struct Json<'a>(pub &'a mut Vec<u8>);

impl Json<'_> {
    /// Text written as it is.
    pub fn raw(&mut self, s: &str) {
        self.0.extend_from_slice(s.as_bytes());
    }

    /// A number, as serde_json writes an `f64`: shortest round-trip form, `null` if not finite.
    pub fn number(&mut self, v: f64) {
        if v.is_finite() {
            self.raw(zmij::Buffer::new().format_finite(v));
        } else {
            self.raw("null");
        }
    }

    /// `x` rounded to `decimals` places (at most 9), written in fixed point with its trailing zeros
    /// left out: what a value recorded at that resolution needs, at a fraction of a float
    /// formatter's cost. It reads back as `(x·10^decimals).round() / 10^decimals`.
    pub fn fixed(&mut self, x: f64, decimals: usize) {
        const SCALE: [f64; 10] = [1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];
        let scale = SCALE[decimals];
        let y = x * scale;
        if y == 0.0 {
            // Most error components of most links.
            return self.0.push(b'0');
        }
        if !(y.abs() < 1e15) {
            return self.number(y.round() / scale);
        }
        // Rounded half away from zero, as f64::round, without its software fallback (baseline
        // x86-64 has no rounding instruction): below 2^53 the truncation and the rest are exact.
        let truncated = y as i64;
        let rest = y - truncated as f64;
        let units = truncated + i64::from(rest >= 0.5) - i64::from(rest <= -0.5);
        // Digits from the last, into a stack buffer: sign, ≤ 16 digits, the point.
        let mut n = units.unsigned_abs();
        let mut text = [0u8; 24];
        let mut at = text.len();
        let mut fraction = false;
        for _ in 0..decimals {
            let digit = (n % 10) as u8;
            n /= 10;
            // Trailing zeros of the fraction are left out.
            if fraction || digit != 0 {
                at -= 1;
                text[at] = b'0' + digit;
                fraction = true;
            }
        }
        if fraction {
            at -= 1;
            text[at] = b'.';
        }
        loop {
            at -= 1;
            text[at] = b'0' + (n % 10) as u8;
            n /= 10;
            if n == 0 {
                break;
            }
        }
        if units < 0 {
            at -= 1;
            text[at] = b'-';
        }
        self.0.extend_from_slice(&text[at..]);
    }

    /// A non-negative integer.
    pub fn integer(&mut self, v: usize) {
        self.raw(itoa::Buffer::new().format(v));
    }

    /// A string, quoted and escaped as serde_json does.
    pub fn string(&mut self, s: &str) {
        if s.bytes().all(|b| b >= 0x20 && b != b'"' && b != b'\\') {
            self.0.push(b'"');
            self.raw(s);
            self.0.push(b'"');
        } else {
            // A Vec takes every byte, and a &str always serialises.
            let _ = serde_json::to_writer(&mut *self.0, s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;

    #[test]
    fn a_long_message_gets_a_multi_byte_length_like_prost() {
        // foxglove.KeyValuePair { key = 1, value = 2 }: lengths across the one-byte limit.
        for n in [0usize, 1, 120, 127, 128, 300, 20_000] {
            let value = "v".repeat(n);
            let mut ours = Vec::new();
            Proto(&mut ours).message(1, |p| {
                p.string(1, "k");
                p.string(2, &value);
            });
            let theirs = foxglove::messages::KeyValuePair {
                key: "k".into(),
                value: value.clone(),
            };
            // As field 1 of an enclosing message: key byte, then the length-delimited body.
            let mut expected = vec![0x0a];
            theirs.encode_length_delimited(&mut expected).unwrap();
            assert_eq!(ours, expected, "value of {n} bytes");
        }
    }

    #[test]
    fn strings_and_numbers_are_written_as_serde_json_writes_them() {
        for s in [
            "plain",
            "with \"quotes\"",
            "back\\slash",
            "tab\there",
            "ünïcode",
            "",
        ] {
            let mut ours = Vec::new();
            Json(&mut ours).string(s);
            assert_eq!(ours, serde_json::to_vec(s).unwrap(), "{s:?}");
        }
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            -2.5e-7,
            1e21,
            123_456.789,
            f64::NAN,
            f64::INFINITY,
        ] {
            let mut ours = Vec::new();
            Json(&mut ours).number(v);
            assert_eq!(ours, serde_json::to_vec(&v).unwrap(), "{v}");
        }
    }

    #[test]
    fn a_fixed_point_number_reads_back_as_the_rounded_value() {
        use rand::{Rng, SeedableRng};
        let mut cases = vec![
            (0.0, 6),
            (-0.0, 6),
            (2.1e-5, 6),
            (-3e-6, 6),
            (-4e-7, 6),
            (0.23985, 6),
            (2.5e-6, 6),
            (-2.5e-6, 6),
            (-66.62, 2),
            (-66.0, 2),
            (1.0, 6),
            (-123_456.789_012, 6),
            (1e12, 6),
            (f64::NAN, 6),
        ];
        // Seeded draws over twenty decades, both signs.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..20_000 {
            let x = rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-8..12));
            cases.push((x, rng.random_range(0..=9)));
        }
        for (x, decimals) in cases {
            let mut ours = Vec::new();
            Json(&mut ours).fixed(x, decimals);
            let text = String::from_utf8(ours).unwrap();
            let scale = 10f64.powi(decimals as i32);
            let expected = (x * scale).round() / scale;
            if expected.is_finite() {
                let back: f64 = text.parse().unwrap();
                assert_eq!(back, expected, "{x} at {decimals} places written as {text}");
            } else {
                assert_eq!(text, "null", "{x}");
            }
        }
    }
}
