//! The recorder: every cycle of a run into an MCAP file that Foxglove opens.
//!
//! Messages are JSON with a JSON schema per channel (MCAP's `json` message encoding, `jsonschema`
//! schemas), stamped with the backend's clock:
//!
//! | topic | content | when |
//! |---|---|---|
//! | `/sous/arms` | tool pose, twist, wrench, joints of every arm | every cycle |
//! | `/sous/commands` | impedance target, stiffness, feed-forward of every arm | every cycle |
//! | `/sous/tree` | root status and the Running leaves | every cycle |
//! | `/sous/audio` | the cycle's new microphone samples, interleaved | every cycle with audio |
//! | `/sous/blackboard` | a key and its new value | on change |
//! | `/sous/events` | a monitor's event | when posted |
//! | `/sous/safety` | why the run stopped | on a safety stop |

use crate::engine::Engine;
use crate::executor::EventRecord;
use crate::safety::SafetyStop;
use serde::Serialize;
use serde_json::json;
use sous_api::{ArmCommand, Blackboard, KeyId, Observation, Status, StreamInfo};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
}

struct Channels {
    arms: u16,
    commands: u16,
    tree: u16,
    audio: u16,
    blackboard: u16,
    events: u16,
    safety: u16,
    /// One channel per sensor stream of the tree, in stream order, with its channel names.
    streams: Vec<(u16, Vec<String>)>,
}

/// Writes a run to MCAP.
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    channels: Channels,
    sequence: u32,
    leaf_paths: Vec<String>,
    changed: Vec<KeyId>,
    last_t: f64,
    failed: Option<String>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("sequence", &self.sequence)
            .finish()
    }
}

const OBJECT_SCHEMA: &str = r#"{"type":"object"}"#;

impl Recorder {
    /// Creates the file and its channels.
    pub fn create(path: &Path, leaf_paths: Vec<String>) -> Result<Recorder, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let mut writer = mcap::WriteOptions::new()
            .profile("")
            .library("sous")
            .create(BufWriter::new(file))?;
        let mut channel = |topic: &str, schema: &str| -> Result<u16, RecordError> {
            let id = writer.add_schema(
                topic.trim_start_matches('/'),
                "jsonschema",
                schema.as_bytes(),
            )?;
            Ok(writer.add_channel(id, topic, "json", &BTreeMap::new())?)
        };
        let channels = Channels {
            arms: channel("/sous/arms", OBJECT_SCHEMA)?,
            commands: channel("/sous/commands", OBJECT_SCHEMA)?,
            tree: channel("/sous/tree", OBJECT_SCHEMA)?,
            audio: channel("/sous/audio", OBJECT_SCHEMA)?,
            blackboard: channel("/sous/blackboard", OBJECT_SCHEMA)?,
            events: channel("/sous/events", OBJECT_SCHEMA)?,
            safety: channel("/sous/safety", OBJECT_SCHEMA)?,
            streams: Vec::new(),
        };
        Ok(Recorder {
            writer,
            channels,
            sequence: 0,
            leaf_paths,
            changed: Vec::new(),
            last_t: 0.0,
            failed: None,
        })
    }

    /// Adds a channel for each sensor stream (`/sous/stream/NAME`), recorded like the built-in
    /// streams whenever a frame is published.
    pub fn add_streams(&mut self, streams: &[StreamInfo]) -> Result<(), RecordError> {
        for s in streams {
            let topic = format!("/sous/stream/{}", s.name);
            let schema = json!({
                "type": "object",
                "description": format!("sensor stream `{}` at {} Hz", s.name, s.rate),
                "properties": {
                    "t": {"type": "number"},
                    "first_frame": {"type": "integer"},
                    "channels": {"type": "array", "items": {"type": "string"}},
                    "frames": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
                },
            })
            .to_string();
            let id = self.writer.add_schema(
                topic.trim_start_matches('/'),
                "jsonschema",
                schema.as_bytes(),
            )?;
            let channel = self
                .writer
                .add_channel(id, &topic, "json", &BTreeMap::new())?;
            self.channels.streams.push((channel, s.channels.clone()));
        }
        Ok(())
    }

    fn write(&mut self, channel: u16, t: f64, value: &impl Serialize) {
        if self.failed.is_some() {
            return;
        }
        let ns = (t.max(0.0) * 1e9) as u64;
        let data = match serde_json::to_vec(value) {
            Ok(d) => d,
            Err(e) => {
                self.failed = Some(e.to_string());
                return;
            }
        };
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        if let Err(e) = self.writer.write_to_known_channel(&header, &data) {
            self.failed = Some(e.to_string());
        }
    }

    /// Records one cycle.
    pub fn cycle(
        &mut self,
        t: f64,
        obs: &Observation,
        commands: &[ArmCommand],
        status: Status,
        blackboard: &mut Blackboard,
        engine: &Engine,
    ) {
        self.last_t = t;
        let arms: Vec<_> = obs
            .arms
            .iter()
            .map(|a| {
                let p = a.pose.translation.vector;
                let q = a.pose.rotation.coords;
                json!({
                    "position": {"x": p.x, "y": p.y, "z": p.z},
                    "orientation": {"x": q.x, "y": q.y, "z": q.z, "w": q.w},
                    "twist": a.twist.as_slice(),
                    "force": {"x": a.wrench.force.x, "y": a.wrench.force.y, "z": a.wrench.force.z},
                    "torque": {"x": a.wrench.torque.x, "y": a.wrench.torque.y, "z": a.wrench.torque.z},
                    "wrench_t": a.wrench_t,
                    "q": a.q,
                    "gripper_width": a.gripper_width,
                })
            })
            .collect();
        self.write(self.channels.arms, t, &json!({"t": t, "arms": arms}));
        let cmds: Vec<_> = commands
            .iter()
            .map(|c| {
                let p = c.target.translation.vector;
                let q = c.target.rotation.coords;
                json!({
                    "position": {"x": p.x, "y": p.y, "z": p.z},
                    "orientation": {"x": q.x, "y": q.y, "z": q.z, "w": q.w},
                    "stiffness": c.stiffness,
                    "feedforward": {"x": c.feedforward.force.x, "y": c.feedforward.force.y, "z": c.feedforward.force.z},
                    "gripper": c.gripper.map(|g| json!({"width": g.width, "force": g.force})),
                })
            })
            .collect();
        self.write(self.channels.commands, t, &json!({"t": t, "arms": cmds}));
        let running: Vec<&str> = (0..engine.leaf_count())
            .filter(|&i| engine.is_running(i))
            .map(|i| self.leaf_paths.get(i).map(String::as_str).unwrap_or("?"))
            .collect();
        let tree = json!({"t": t, "status": status.name(), "running": running});
        self.write(self.channels.tree, t, &tree);
        if obs.audio.channels > 0 && !obs.audio.samples.is_empty() {
            let audio = json!({
                "t": t,
                "first_frame": obs.audio.first_frame,
                "channels": obs.audio.channels,
                "samples": obs.audio.samples,
            });
            self.write(self.channels.audio, t, &audio);
        }
        for (i, block) in obs.streams.iter().enumerate() {
            let Some((channel, names)) = self.channels.streams.get(i) else {
                break;
            };
            if block.samples.is_empty() || block.channels == 0 {
                continue;
            }
            let frames: Vec<&[f64]> = block.samples.chunks(block.channels).collect();
            let msg = json!({
                "t": block.t,
                "first_frame": block.first_frame,
                "channels": names,
                "frames": frames,
            });
            let channel = *channel;
            self.write(channel, t, &msg);
        }
        let mut changed = std::mem::take(&mut self.changed);
        blackboard.take_changed(&mut changed);
        for k in &changed {
            let msg = json!({"t": t, "key": blackboard.name(*k), "value": blackboard.get(*k)});
            self.write(self.channels.blackboard, t, &msg);
        }
        self.changed = changed;
    }

    /// Records an event.
    pub fn event(&mut self, e: &EventRecord) {
        self.write(self.channels.events, e.t, e);
    }

    /// Records a safety stop.
    pub fn safety(&mut self, s: &SafetyStop) {
        self.write(self.channels.safety, s.t, s);
    }

    /// Writes the summary section and closes the file.
    pub fn finish(mut self) -> Result<(), RecordError> {
        if let Some(e) = self.failed.take() {
            return Err(RecordError::Io {
                path: "recording".into(),
                source: std::io::Error::other(e),
            });
        }
        self.writer.finish()?;
        Ok(())
    }
}
