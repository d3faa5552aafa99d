//! The byte records that carry blackboard values, events and sensor frames across the plugin
//! boundary.
//!
//! Both sides are built from this module, so the format only needs to be unambiguous, not
//! self-describing: little-endian integers and floats, strings and vectors prefixed by their length
//! as a `u32`. A buffer is a sequence of records, each starting with a one-byte tag:
//!
//! | tag | record | payload |
//! |---|---|---|
//! | [`TAG_VALUE`] | a blackboard value | key id `u32`, then a value |
//! | [`TAG_EVENT`] | an event | name (length-prefixed UTF-8), time `f64` |
//! | [`TAG_FRAME`] | a sensor frame | count `u32`, then that many `f64` |
//!
//! A value is its type byte ([`ValueType`] order: bool, number, text, vector, pose, classes) and its
//! payload: a byte, an `f64`, a string, a length-prefixed vector of `f64`, seven `f64` (translation,
//! then the rotation quaternion x, y, z, w), or a length-prefixed list of (label, probability).
//!
//! Decoding never trusts a length: a record that runs past the end of its buffer is an error, not a
//! read out of bounds.

use sous_api::nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use sous_api::{ClassProbabilities, Value};

/// Record tag: a blackboard value.
pub const TAG_VALUE: u8 = 1;
/// Record tag: an event.
pub const TAG_EVENT: u8 = 2;
/// Record tag: a sensor frame.
pub const TAG_FRAME: u8 = 3;

/// One decoded record.
#[derive(Debug, Clone, PartialEq)]
pub enum Record {
    /// Key `key` (the node's own key id) has a new value.
    Value {
        /// The node's key id.
        key: u32,
        /// The value.
        value: Value,
    },
    /// An event was posted.
    Event {
        /// Its kind's name.
        name: String,
        /// When (s).
        t: f64,
    },
    /// A sensor frame, one value per channel.
    Frame(Vec<f64>),
}

/// Why a buffer could not be decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("malformed record buffer at byte {at}: {what}")]
pub struct CodecError {
    /// Where decoding stopped.
    pub at: usize,
    /// What was wrong.
    pub what: &'static str,
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_f64(out: &mut Vec<u8>, v: f64) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    put_u32(out, s.len() as u32);
    out.extend_from_slice(s.as_bytes());
}

/// Appends a value (type byte and payload).
pub fn put_value(out: &mut Vec<u8>, value: &Value) {
    match value {
        Value::Bool(b) => {
            out.push(0);
            out.push(u8::from(*b));
        }
        Value::Number(v) => {
            out.push(1);
            put_f64(out, *v);
        }
        Value::Text(s) => {
            out.push(2);
            put_str(out, s);
        }
        Value::Vector(v) => {
            out.push(3);
            put_u32(out, v.len() as u32);
            for x in v {
                put_f64(out, *x);
            }
        }
        Value::Pose(p) => {
            out.push(4);
            let t = p.translation.vector;
            let q = p.rotation.coords;
            for x in [t.x, t.y, t.z, q.x, q.y, q.z, q.w] {
                put_f64(out, x);
            }
        }
        Value::Classes(c) => {
            out.push(5);
            put_u32(out, c.labels.len() as u32);
            for (label, p) in c.labels.iter().zip(&c.p) {
                put_str(out, label);
                put_f64(out, *p);
            }
        }
    }
}

/// Appends a value record.
pub fn put_value_record(out: &mut Vec<u8>, key: u32, value: &Value) {
    out.push(TAG_VALUE);
    put_u32(out, key);
    put_value(out, value);
}

/// Appends an event record.
pub fn put_event_record(out: &mut Vec<u8>, name: &str, t: f64) {
    out.push(TAG_EVENT);
    put_str(out, name);
    put_f64(out, t);
}

/// Appends a sensor-frame record.
pub fn put_frame_record(out: &mut Vec<u8>, frame: &[f64]) {
    out.push(TAG_FRAME);
    put_u32(out, frame.len() as u32);
    for x in frame {
        put_f64(out, *x);
    }
}

/// Reads records out of a buffer.
#[derive(Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader over `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Reader { buf, at: 0 }
    }

    fn err(&self, what: &'static str) -> CodecError {
        CodecError { at: self.at, what }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CodecError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or_else(|| self.err("a length runs past the end"))?;
        let s = &self.buf[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8, CodecError> {
        Ok(self.take(1)?[0])
    }

    fn u32(&mut self) -> Result<u32, CodecError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn f64(&mut self) -> Result<f64, CodecError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }

    fn count(&mut self, item_size: usize) -> Result<usize, CodecError> {
        let n = self.u32()? as usize;
        // A count whose items cannot fit in what is left is refused before anything is allocated.
        if n.saturating_mul(item_size) > self.buf.len() - self.at {
            return Err(self.err("a count exceeds the buffer"));
        }
        Ok(n)
    }

    fn string(&mut self) -> Result<String, CodecError> {
        let n = self.count(1)?;
        let b = self.take(n)?;
        std::str::from_utf8(b)
            .map(str::to_string)
            .map_err(|_| self.err("a string is not UTF-8"))
    }

    fn floats(&mut self) -> Result<Vec<f64>, CodecError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }

    /// Reads one value (type byte and payload).
    pub fn value(&mut self) -> Result<Value, CodecError> {
        Ok(match self.u8()? {
            0 => Value::Bool(self.u8()? != 0),
            1 => Value::Number(self.f64()?),
            2 => Value::Text(self.string()?),
            3 => Value::Vector(self.floats()?),
            4 => {
                let mut v = [0.0; 7];
                for x in &mut v {
                    *x = self.f64()?;
                }
                Value::Pose(Isometry3::from_parts(
                    Translation3::new(v[0], v[1], v[2]),
                    UnitQuaternion::new_normalize(Quaternion::new(v[6], v[3], v[4], v[5])),
                ))
            }
            5 => {
                let n = self.count(12)?;
                let mut labels = Vec::with_capacity(n);
                let mut p = Vec::with_capacity(n);
                for _ in 0..n {
                    labels.push(self.string()?);
                    p.push(self.f64()?);
                }
                Value::Classes(ClassProbabilities { labels, p })
            }
            _ => return Err(self.err("unknown value type")),
        })
    }

    /// The next record, or `None` at the end of the buffer.
    pub fn next_record(&mut self) -> Result<Option<Record>, CodecError> {
        if self.at >= self.buf.len() {
            return Ok(None);
        }
        Ok(Some(match self.u8()? {
            TAG_VALUE => {
                let key = self.u32()?;
                Record::Value {
                    key,
                    value: self.value()?,
                }
            }
            TAG_EVENT => {
                let name = self.string()?;
                Record::Event {
                    name,
                    t: self.f64()?,
                }
            }
            TAG_FRAME => Record::Frame(self.floats()?),
            _ => return Err(self.err("unknown record tag")),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_record_survives_the_round_trip() {
        let pose = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 0.3),
            UnitQuaternion::from_euler_angles(0.3, 0.2, -0.1),
        );
        let values = [
            Value::Bool(true),
            Value::Number(-1.25e-3),
            Value::Text("tomato — old".into()),
            Value::Vector(vec![0.0, 1.5, f64::INFINITY]),
            Value::Pose(pose),
            Value::Classes(ClassProbabilities {
                labels: vec!["apple".into(), "pear".into()],
                p: vec![0.75, 0.25],
            }),
        ];
        let mut buf = Vec::new();
        for (k, v) in values.iter().enumerate() {
            put_value_record(&mut buf, k as u32, v);
        }
        put_event_record(&mut buf, "hit_food", 2.5);
        put_frame_record(&mut buf, &[1.0, -2.0]);
        let mut r = Reader::new(&buf);
        for (k, v) in values.iter().enumerate() {
            let Some(Record::Value { key, value }) = r.next_record().expect("decodes") else {
                panic!("not a value record")
            };
            assert_eq!(key, k as u32);
            match (&value, v) {
                (Value::Pose(a), Value::Pose(b)) => {
                    assert!((a.translation.vector - b.translation.vector).norm() < 1e-15);
                    assert!(a.rotation.angle_to(&b.rotation) < 1e-12);
                }
                _ => assert_eq!(&value, v),
            }
        }
        assert_eq!(
            r.next_record().expect("decodes"),
            Some(Record::Event {
                name: "hit_food".into(),
                t: 2.5
            })
        );
        assert_eq!(
            r.next_record().expect("decodes"),
            Some(Record::Frame(vec![1.0, -2.0]))
        );
        assert_eq!(r.next_record().expect("end"), None);
    }

    #[test]
    fn truncated_and_lying_buffers_are_errors() {
        let mut buf = Vec::new();
        put_value_record(&mut buf, 3, &Value::Text("hello".into()));
        for cut in 1..buf.len() {
            assert!(
                Reader::new(&buf[..cut]).next_record().is_err(),
                "a record cut at {cut} bytes decoded"
            );
        }
        // A vector claiming four billion entries is refused without allocating them.
        let mut lying = vec![TAG_FRAME];
        lying.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(Reader::new(&lying).next_record().is_err());
        assert!(Reader::new(&[9]).next_record().is_err());
    }
}
