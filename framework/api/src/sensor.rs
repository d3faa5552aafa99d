//! Sensor streams that nodes add: a derived or extra sensor publishes frames at its own rate, and
//! monitors subscribe to it by name.
//!
//! The backend's own streams (wrench, audio, arm state) are typed fields of [`Observation`]. A sensor
//! node adds one more stream, described by a [`StreamInfo`] (name, rate, channel names). The executor
//! samples every sensor after the backend has observed and before the monitors run, so a monitor sees
//! the frames of the same cycle in [`Observation::streams`]; the recorder writes every stream to the
//! recording beside the built-in ones.

use crate::backend::Observation;
use crate::node::NodeError;
use serde::{Deserialize, Serialize};

/// The description of one sensor stream.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamInfo {
    /// The name monitors subscribe to (`knife_edge_speed`).
    pub name: String,
    /// Frames per second (at most the control rate: one frame per cycle at most).
    pub rate: f64,
    /// One name per channel, in frame order (`along`, `across`, `accel`).
    pub channels: Vec<String>,
}

/// The index of a stream in [`Observation::streams`], handed out when a monitor subscribes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct StreamId(pub u32);

/// The frames a sensor stream produced in the current cycle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StreamBlock {
    /// Index of the first frame in `samples` since the start of the run.
    pub first_frame: u64,
    /// Number of channels interleaved in `samples`.
    pub channels: usize,
    /// Time (s, backend clock) of the latest frame, or of none yet (−∞).
    pub t: f64,
    /// This cycle's frames, interleaved by channel (empty when no frame was due).
    pub samples: Vec<f64>,
}

impl StreamBlock {
    /// Number of frames in this cycle's block.
    pub fn frames(&self) -> usize {
        self.samples.len().checked_div(self.channels).unwrap_or(0)
    }

    /// The latest frame of this cycle, if one arrived.
    pub fn latest(&self) -> Option<&[f64]> {
        let n = self.frames();
        (n > 0).then(|| &self.samples[(n - 1) * self.channels..n * self.channels])
    }
}

/// A sensor: turns each cycle's observation into frames of a stream of its own.
pub trait Sensor: Send {
    /// The stream this sensor publishes. Fixed once the sensor is built.
    fn stream(&self) -> StreamInfo;

    /// Called when a frame is due (every `1 / rate` seconds of backend time): writes one value per
    /// channel into `frame`. An error is a sensor failure, and a sensor failure stops motion.
    fn sample(&mut self, obs: &Observation, frame: &mut [f64]) -> Result<(), NodeError>;
}
