//! Writes TensorBoard event files ("tfevents") holding scalar summaries, with no dependencies.
//!
//! An events file is a sequence of TFRecord records, each one a serialized `tensorboard.Event`
//! protobuf. The first event carries `file_version: "brain.Event:2"`; each scalar is one event
//! with a single `Summary.Value { tag, simple_value }`, the form `tf.summary.scalar` (v1) and
//! most writers outside TensorFlow use; TensorBoard reads it as a scalar (checked against
//! TensorBoard 2.22.0 by `tools/tensorboard_check.py golden`).
//!
//! [`EventsFile`] builds the whole file in memory; writing it (atomically, under a name from
//! [`file_name`]) is up to the caller. NaN and ±inf are written as they are, and TensorBoard
//! shows them.
//!
//! ```
//! use tb_tfevents::{file_name, EventsFile, Scalar};
//!
//! let mut events = EventsFile::new(1_700_000_000.0);
//! events.push(&Scalar { tag: "eval/return", step: 1000, value: 12.5, wall_time: 1_700_000_010.0 });
//! events.push(&Scalar { tag: "train/critic_loss", step: 1000, value: f32::NAN, wall_time: 1_700_000_010.0 });
//!
//! let name = file_name(1_700_000_000, "transfer-bench");
//! assert_eq!(name, "events.out.tfevents.1700000000.transfer-bench");
//!
//! // Each record: u64 length, masked CRC of the length, the event, masked CRC of the event.
//! let bytes = events.into_bytes();
//! let first_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
//! assert_eq!(&bytes[12 + first_len - 13..12 + first_len], b"brain.Event:2");
//! # let dir = std::env::temp_dir().join(format!("tb-tfevents-doctest-{}", std::process::id()));
//! # std::fs::create_dir_all(&dir).unwrap();
//! // Write under a temporary name and rename, so TensorBoard never sees a half-written file.
//! // The temporary name must not contain "tfevents": TensorBoard would load it too.
//! let tmp = dir.join(".events.partial");
//! std::fs::write(&tmp, &bytes).unwrap();
//! std::fs::rename(&tmp, dir.join(&name)).unwrap();
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

#![warn(missing_docs)]

mod crc32c;
mod proto;

pub use crate::crc32c::{crc32c, masked_crc32c};

/// One scalar point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scalar<'a> {
    /// Summary tag, e.g. `"eval/return"`; TensorBoard groups charts by the part before the
    /// first `/`.
    pub tag: &'a str,
    /// Global step (the x axis in TensorBoard's "STEP" mode).
    pub step: i64,
    /// The value, written as-is: NaN and ±inf included.
    pub value: f32,
    /// Seconds since the Unix epoch (the x axis in TensorBoard's "WALL"/"RELATIVE" modes).
    pub wall_time: f64,
}

/// Builds the bytes of a whole events file in memory (the caller writes them atomically).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EventsFile {
    bytes: Vec<u8>,
}

impl EventsFile {
    /// Starts a file with the `file_version: "brain.Event:2"` event at `wall_time`.
    ///
    /// TensorBoard takes this event's `wall_time` as the run's start time, and with a
    /// file_version of 2 or more it no longer discards points whose step goes backwards.
    pub fn new(wall_time: f64) -> Self {
        let mut bytes = Vec::new();
        write_record(&mut bytes, &proto::file_version_event(wall_time));
        EventsFile { bytes }
    }

    /// Appends one scalar event (`Event{wall_time, step, summary{value{tag, simple_value}}}`).
    ///
    /// Step 0 is left out of the encoding (the proto3 default), which reads back as 0.
    pub fn push(&mut self, s: &Scalar) {
        write_record(&mut self.bytes, &proto::scalar_event(s));
    }

    /// The bytes so far.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// The bytes so far, by value.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

/// TensorBoard's file name convention, `events.out.tfevents.{timestamp:010}.{host}`, e.g.
/// `events.out.tfevents.0000000000.transfer-bench`.
///
/// TensorBoard loads every file whose name contains `tfevents`, in name order, so the
/// zero-padded timestamp keeps files of one run in time order.
pub fn file_name(timestamp: u64, host: &str) -> String {
    format!("events.out.tfevents.{timestamp:010}.{host}")
}

/// Appends one TFRecord: u64 LE length, masked CRC of those 8 bytes, the data, masked CRC of
/// the data (CRCs as u32 LE).
fn write_record(out: &mut Vec<u8>, data: &[u8]) {
    let len = (data.len() as u64).to_le_bytes();
    out.reserve(data.len() + 16);
    out.extend_from_slice(&len);
    out.extend_from_slice(&masked_crc32c(&len).to_le_bytes());
    out.extend_from_slice(data);
    out.extend_from_slice(&masked_crc32c(data).to_le_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn record_framing_by_hand() {
        // Expected CRCs from tensorboard.compat.tensorflow_stub.pywrap_tensorflow.masked_crc32c.
        let mut out = Vec::new();
        write_record(&mut out, b"abc");
        let want: Vec<u8> = [
            &[3, 0, 0, 0, 0, 0, 0, 0][..],
            &0x0e49_99b0u32.to_le_bytes(),
            b"abc",
            &0x21f1_576eu32.to_le_bytes(),
        ]
        .concat();
        assert_eq!(out, want);
    }

    #[test]
    fn empty_record() {
        let mut out = Vec::new();
        write_record(&mut out, b"");
        assert_eq!(out.len(), 16);
        assert_eq!(out[..8], [0; 8]);
        assert_eq!(out[12..], 0xa282_ead8u32.to_le_bytes());
    }

    #[test]
    fn file_starts_with_file_version_record() {
        let f = EventsFile::new(1.5);
        let event = proto::file_version_event(1.5);
        let mut want = Vec::new();
        write_record(&mut want, &event);
        assert_eq!(f.bytes(), &want[..]);
        assert_eq!(f.clone().into_bytes(), want);
    }

    #[test]
    fn push_appends_one_record() {
        let mut f = EventsFile::new(1.0);
        let before = f.bytes().len();
        let s = Scalar { tag: "x", step: -5, value: f32::INFINITY, wall_time: 2.0 };
        f.push(&s);
        let event = proto::scalar_event(&s);
        assert_eq!(f.bytes().len(), before + 16 + event.len());
        assert_eq!(&f.bytes()[before + 12..before + 12 + event.len()], &event[..]);
    }

    #[test]
    fn file_names() {
        assert_eq!(file_name(0, "transfer-bench"), "events.out.tfevents.0000000000.transfer-bench");
        assert_eq!(file_name(1_700_000_000, "h"), "events.out.tfevents.1700000000.h");
    }
}
