//! The few protobuf encodings an `Event` with a scalar summary needs.
//!
//! Output is canonical proto3, i.e. the bytes protobuf's own serializer produces for the same
//! message: fields in field-number order, and fields without presence (`wall_time`, `step`,
//! `tag`) left out when they hold their default (0, +0.0, ""). Fields inside a `oneof`
//! (`file_version`, `summary`, `simple_value`) have presence and are always written; an omitted
//! `simple_value = 0.0` would leave the `Value` without a value and TensorBoard would drop it.
//!
//! Field numbers from `tensorboard/compat/proto/event.proto` and `summary.proto`.

use crate::Scalar;

const WIRE_VARINT: u8 = 0;
const WIRE_I64: u8 = 1;
const WIRE_LEN: u8 = 2;
const WIRE_I32: u8 = 5;

/// `Event.wall_time` (double).
const EVENT_WALL_TIME: u32 = 1;
/// `Event.step` (int64).
const EVENT_STEP: u32 = 2;
/// `Event.file_version` (string, oneof `what`).
const EVENT_FILE_VERSION: u32 = 3;
/// `Event.summary` (Summary, oneof `what`).
const EVENT_SUMMARY: u32 = 5;
/// `Summary.value` (repeated Summary.Value).
const SUMMARY_VALUE: u32 = 1;
/// `Summary.Value.tag` (string).
const VALUE_TAG: u32 = 1;
/// `Summary.Value.simple_value` (float, oneof `value`).
const VALUE_SIMPLE_VALUE: u32 = 2;

/// The version string TensorFlow's writers put in the first event of every file.
pub(crate) const FILE_VERSION: &str = "brain.Event:2";

/// Appends `v` as a base-128 varint.
pub(crate) fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn put_key(out: &mut Vec<u8>, field: u32, wire: u8) {
    put_varint(out, (u64::from(field) << 3) | u64::from(wire));
}

/// int64 is a plain varint of the two's complement, so negatives take 10 bytes.
pub(crate) fn put_int64(out: &mut Vec<u8>, field: u32, v: i64) {
    put_key(out, field, WIRE_VARINT);
    put_varint(out, v as u64);
}

pub(crate) fn put_double(out: &mut Vec<u8>, field: u32, v: f64) {
    put_key(out, field, WIRE_I64);
    out.extend_from_slice(&v.to_le_bytes());
}

/// Writes the bits unchanged, so NaN (with its payload) and ±inf survive.
pub(crate) fn put_float(out: &mut Vec<u8>, field: u32, v: f32) {
    put_key(out, field, WIRE_I32);
    out.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn put_bytes(out: &mut Vec<u8>, field: u32, data: &[u8]) {
    put_key(out, field, WIRE_LEN);
    put_varint(out, data.len() as u64);
    out.extend_from_slice(data);
}

/// proto3 leaves out a double only when its bits are zero, so -0.0 is still written.
fn put_wall_time(out: &mut Vec<u8>, wall_time: f64) {
    if wall_time.to_bits() != 0 {
        put_double(out, EVENT_WALL_TIME, wall_time);
    }
}

/// `Event { wall_time, file_version: "brain.Event:2" }`.
pub(crate) fn file_version_event(wall_time: f64) -> Vec<u8> {
    let mut out = Vec::with_capacity(24);
    put_wall_time(&mut out, wall_time);
    put_bytes(&mut out, EVENT_FILE_VERSION, FILE_VERSION.as_bytes());
    out
}

/// `Event { wall_time, step, summary { value { tag, simple_value } } }`.
pub(crate) fn scalar_event(s: &Scalar) -> Vec<u8> {
    let mut value = Vec::with_capacity(s.tag.len() + 8);
    if !s.tag.is_empty() {
        put_bytes(&mut value, VALUE_TAG, s.tag.as_bytes());
    }
    put_float(&mut value, VALUE_SIMPLE_VALUE, s.value);

    let mut summary = Vec::with_capacity(value.len() + 2);
    put_bytes(&mut summary, SUMMARY_VALUE, &value);

    let mut out = Vec::with_capacity(summary.len() + 24);
    put_wall_time(&mut out, s.wall_time);
    // Step 0 is omitted (proto3 default); TensorBoard reads a missing step as 0.
    if s.step != 0 {
        put_int64(&mut out, EVENT_STEP, s.step);
    }
    put_bytes(&mut out, EVENT_SUMMARY, &summary);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn varint(v: u64) -> Vec<u8> {
        let mut out = Vec::new();
        put_varint(&mut out, v);
        out
    }

    #[test]
    fn varints() {
        assert_eq!(varint(0), [0x00]);
        assert_eq!(varint(1), [0x01]);
        assert_eq!(varint(127), [0x7f]);
        assert_eq!(varint(128), [0x80, 0x01]);
        assert_eq!(varint(300), [0xac, 0x02]);
        assert_eq!(varint(u64::MAX).len(), 10);
    }

    #[test]
    fn negative_int64_is_ten_bytes() {
        let mut out = Vec::new();
        put_int64(&mut out, EVENT_STEP, -1);
        assert_eq!(out, [0x10, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01]);
    }

    #[test]
    fn file_version_event_by_hand() {
        let mut want = vec![0x09];
        want.extend_from_slice(&1.5f64.to_le_bytes());
        want.extend_from_slice(&[0x1a, 13]);
        want.extend_from_slice(b"brain.Event:2");
        assert_eq!(file_version_event(1.5), want);
    }

    #[test]
    fn scalar_event_by_hand() {
        let s = Scalar { tag: "a/b", step: 300, value: 1.0, wall_time: 2.0 };
        let mut want = vec![0x09];
        want.extend_from_slice(&2.0f64.to_le_bytes());
        want.extend_from_slice(&[0x10, 0xac, 0x02]); // step = 300
        want.extend_from_slice(&[0x2a, 12, 0x0a, 10]); // summary { value {
        want.extend_from_slice(&[0x0a, 3, b'a', b'/', b'b']); // tag
        want.push(0x15); // simple_value
        want.extend_from_slice(&1.0f32.to_le_bytes());
        assert_eq!(scalar_event(&s), want);
    }

    #[test]
    fn defaults_omitted_but_zero_value_kept() {
        let s = Scalar { tag: "t", step: 0, value: 0.0, wall_time: 0.0 };
        // No wall_time, no step; simple_value 0.0 still present (oneof member).
        assert_eq!(scalar_event(&s), [0x2a, 10, 0x0a, 8, 0x0a, 1, b't', 0x15, 0, 0, 0, 0]);
        // -0.0 has nonzero bits, so it is written.
        let s = Scalar { wall_time: -0.0, ..s };
        assert_eq!(scalar_event(&s)[0], 0x09);
    }

    #[test]
    fn non_finite_values_keep_their_bits() {
        for v in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::from_bits(0x7fc0_1234)] {
            let s = Scalar { tag: "t", step: 1, value: v, wall_time: 1.0 };
            let bytes = scalar_event(&s);
            assert_eq!(bytes[bytes.len() - 4..], v.to_bits().to_le_bytes());
        }
    }
}
