//! The recorder: every cycle of a run into MCAP files that Foxglove opens, readable after a crash.
//!
//! Messages are stamped with the backend's clock (log and publish time, in ns of robot time). Most
//! are JSON with a JSON schema per channel (MCAP's `json` message encoding, `jsonschema` schemas);
//! the audio, by far the heaviest topic, is a binary array in ROS 2's CDR encoding:
//!
//! | topic | encoding | content | when |
//! |---|---|---|---|
//! | `/sous/arms` | `json` | tool pose, twist, wrench, joints of every arm | every cycle |
//! | `/sous/commands` | `json` | impedance target, stiffness, feed-forward of every arm | every cycle |
//! | `/sous/tree` | `json` | root status and the Running leaves | every cycle |
//! | `/sous/audio` | `cdr` (schema `sous_msgs/msg/Audio`, `ros2msg`) | the cycle's new microphone samples, interleaved, as little-endian `f32` (layout below) | every cycle with audio |
//! | `/sous/blackboard` | `json` | a key and its new value | on change |
//! | `/sous/events` | `json` | a monitor's event | when posted |
//! | `/sous/safety` | `json` | why the run stopped | on a safety stop |
//! | `/sous/stream/NAME` | `json` | the frames a sensor stream published this cycle | every cycle with frames |
//! | `/sous/truth` | `json` | the backend's ground truth: the knife's true contact state (`in_air`, `hitting_board`, `hitting_object`, `scraping_object`, `slicing_object`, `scraping_board`), the food, slices cut so far, peak contact force | every cycle, on backends that know it (the simulator) |
//!
//! With `/sous/truth` any recorded simulator run is labelled training data: a window's label is the
//! contact state of its cycles, beside the features the other topics give.
//!
//! An `/sous/audio` message is this ROS 2 message in little-endian CDR; Foxglove and the Python
//! `mcap-ros2-support` decoder read it as such, and anyone else reads it by offset (the same text is
//! in the channel's `layout` metadata):
//!
//! | bytes | type | content |
//! |---|---|---|
//! | 0..4 | — | CDR header `00 01 00 00` (little-endian) |
//! | 4..12 | `f64` | `t`, robot time of the cycle (s) |
//! | 12..20 | `u64` | `first_frame`, index per channel of the first frame since the start of the run |
//! | 20..24 | `u32` | `channels`, number of interleaved channels |
//! | 24..28 | `u32` | `n`, number of samples (frames × channels) |
//! | 28..28+4n | `f32` × n | the samples, frame 0 of every channel, then frame 1, …, in [-1, 1] |
//!
//! In Python: `numpy.frombuffer(message.data, "<f4", offset=28)`.
//!
//! # Surviving a crash
//!
//! Chunks are closed on robot time, every [`RecorderOptions::flush_period_s`] (0.05 s by default)
//! and on a safety stop, and handed to the operating system at once, so a process that is killed
//! (`kill -9`, a panic that aborts) loses at most that much of the run. After each flush the file
//! ends with a provisional end (an MCAP data end record and a footer without summary), which makes it
//! a complete, unindexed MCAP file that any reader opens as it is; the next flush writes past it
//! before overwriting it, so at every moment the file ends with a valid footer. The file is not
//! `fsync`ed: a process crash loses nothing the operating system was given, a power cut may. When the
//! run ends, the file gets its summary (schemas, channels, statistics, chunk indexes).
//!
//! Every file holds its own schemas and channels, in its first chunk, written to disk when the file
//! is created, before any message; a finished file repeats them in its summary.
//!
//! # Rotation
//!
//! With [`RecorderOptions::max_bytes`], a file that would grow past that size is finished (summary and
//! footer) and the recording goes on in the next one: `NAME.mcap`, then `NAME-001.mcap`,
//! `NAME-002.mcap`, … beside it (`NAME-1000.mcap` after `NAME-999.mcap`; the extension, if any, is
//! kept). Each file is a recording of its own, with every schema and channel. A file always takes at
//! least one message, so a limit smaller than one message's file gives one message a file.

use crate::engine::Engine;
use crate::executor::EventRecord;
use crate::safety::SafetyStop;
use serde::Serialize;
use serde_json::json;
use sous_api::{
    ArmCommand, AudioBlock, Blackboard, GroundTruth, KeyId, Observation, Status, StreamInfo,
};
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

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
    /// The MCAP writer failed on a file of the recording; the recording stopped there.
    #[error("{path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The error.
        source: mcap::McapError,
    },
    /// A message could not be encoded.
    #[error("{topic}: {source}")]
    Encode {
        /// Its topic.
        topic: String,
        /// The error.
        source: serde_json::Error,
    },
}

/// How a run is recorded. `RecorderOptions::default()` flushes every 0.05 s of robot time and never
/// rotates.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderOptions {
    /// Seconds of robot time between two flushes: the open chunk is closed, written to the file with
    /// a provisional end, and handed to the operating system. A crash loses at most this much (and
    /// the cycle in progress). 0 (or a negative or NaN value) flushes every cycle; infinity flushes
    /// only when a chunk reaches 1 MiB. Each flush costs a few system calls and about 100 bytes
    /// of indexes a channel. Default: 0.05.
    pub flush_period_s: f64,
    /// Largest size of one file in bytes: a file that would grow past it is finished and the
    /// recording goes on in the next (see the module documentation for the names). `None`: one
    /// file, however large. Default: `None`.
    pub max_bytes: Option<u64>,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            flush_period_s: 0.05,
            max_bytes: None,
        }
    }
}

/// A chunk is closed when it reaches this size, whatever the flush period.
const CHUNK_BYTES: u64 = 1 << 20;

/// What ends the file between two flushes: a data end record (opcode 0x0F, no data section CRC), a
/// footer (opcode 0x02) that says there is no summary, and the magic.
const PROVISIONAL_END: [u8; 50] = [
    0x0F, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, // data end: length 4, CRC 0 (not computed)
    0x02, 20, 0, 0, 0, 0, 0, 0, 0, // footer: length 20
    0, 0, 0, 0, 0, 0, 0, 0, // summary start: none
    0, 0, 0, 0, 0, 0, 0, 0, // summary offset start: none
    0, 0, 0, 0, // summary CRC: none
    0x89, b'M', b'C', b'A', b'P', b'0', b'\r', b'\n',
];

/// Bytes a message takes in a chunk besides its data: opcode, length, channel, sequence, two times.
const MESSAGE_OVERHEAD: u64 = 31;
/// Bytes a message's entry takes in its chunk's message index: time and offset.
const INDEX_ENTRY: u64 = 16;
/// Bytes a message index record takes besides its entries, one a channel in a chunk.
const INDEX_OVERHEAD: u64 = 15;
/// Bytes a chunk record takes besides its records.
const CHUNK_OVERHEAD: u64 = 49;
/// Bytes a chunk index takes in the summary besides its offsets, and an offset (one a channel).
const CHUNK_INDEX: u64 = 73;
/// One entry of a chunk index's or the statistics' map from channel to a number.
const CHANNEL_ENTRY: u64 = 10;
/// The data end record, the statistics, the summary offsets, the footer and the magic, at most.
const SUMMARY_FIXED: u64 = 13 + 55 + 6 * 26 + 29 + 8;

const OBJECT_SCHEMA: &str = r#"{"type":"object"}"#;

/// The `ros2msg` definition of an `/sous/audio` message.
const AUDIO_SCHEMA: &str = "\
# One cycle's microphone samples (sous recorder).
float64 t             # robot time of the cycle (s)
uint64 first_frame    # index per channel of the first frame since the start of the run
uint32 channels       # number of interleaved channels
float32[] samples     # frame 0 of every channel, then frame 1, ...; values in [-1, 1]
";

/// The layout of an `/sous/audio` message, in its channel's metadata.
const AUDIO_LAYOUT: &str = "CDR little-endian: bytes 0..4 header 00 01 00 00; 4..12 f64 t (s); \
12..20 u64 first_frame; 20..24 u32 channels; 24..28 u32 n; 28.. n x f32 samples, interleaved";

/// Where a CDR `/sous/audio` message's samples start.
const AUDIO_HEADER: usize = 28;

/// A channel, as every file of the recording declares it.
#[derive(Debug, Clone)]
struct ChannelSpec {
    topic: String,
    schema_name: String,
    schema_encoding: &'static str,
    schema: Vec<u8>,
    message_encoding: &'static str,
    metadata: BTreeMap<String, String>,
}

impl ChannelSpec {
    fn json(topic: &str, schema: String) -> ChannelSpec {
        ChannelSpec {
            topic: topic.to_string(),
            schema_name: topic.trim_start_matches('/').to_string(),
            schema_encoding: "jsonschema",
            schema: schema.into_bytes(),
            message_encoding: "json",
            metadata: BTreeMap::new(),
        }
    }

    fn audio() -> ChannelSpec {
        ChannelSpec {
            topic: "/sous/audio".into(),
            schema_name: "sous_msgs/msg/Audio".into(),
            schema_encoding: "ros2msg",
            schema: AUDIO_SCHEMA.as_bytes().to_vec(),
            message_encoding: "cdr",
            metadata: BTreeMap::from([("layout".to_string(), AUDIO_LAYOUT.to_string())]),
        }
    }

    /// Bytes its schema and channel records take when the summary repeats them.
    fn summary_bytes(&self) -> u64 {
        let schema = 9 + 2 + 4 + self.schema_name.len() + 4 + self.schema_encoding.len();
        let schema = schema + 4 + self.schema.len();
        let channel = 9 + 2 + 2 + 4 + self.topic.len() + 4 + self.message_encoding.len() + 4;
        let metadata: usize = self
            .metadata
            .iter()
            .map(|(k, v)| 8 + k.len() + v.len())
            .sum();
        (schema + channel + metadata) as u64
    }
}

/// Encodes one cycle's audio as an `/sous/audio` message (see the module documentation).
fn encode_audio(t: f64, audio: &AudioBlock, out: &mut Vec<u8>) {
    out.clear();
    out.reserve(AUDIO_HEADER + 4 * audio.samples.len());
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&t.to_le_bytes());
    out.extend_from_slice(&audio.first_frame.to_le_bytes());
    out.extend_from_slice(
        &u32::try_from(audio.channels)
            .unwrap_or(u32::MAX)
            .to_le_bytes(),
    );
    out.extend_from_slice(
        &u32::try_from(audio.samples.len())
            .unwrap_or(u32::MAX)
            .to_le_bytes(),
    );
    for s in &audio.samples {
        out.extend_from_slice(&s.to_le_bytes());
    }
}

/// What a file's sink and its recorder share.
#[derive(Debug, Default)]
struct SinkShared {
    /// Whether a flush ends the file with a provisional end; off while the writer finishes it.
    provisional: AtomicBool,
    /// Bytes of the file that hold the recording (a provisional end may follow).
    written: AtomicU64,
}

/// The file under the MCAP writer: it holds what the writer writes until the writer flushes, then
/// writes it out so that the file always ends with a valid footer.
///
/// The writer runs with seeking disabled, so it only ever asks where it is.
struct Sink {
    file: File,
    /// Bytes of the file that hold the recording.
    written: u64,
    /// Whether a provisional end follows them in the file.
    has_end: bool,
    /// What the writer wrote since the last flush.
    buf: Vec<u8>,
    shared: Arc<SinkShared>,
}

/// Writes `data` at `offset` of `file`.
fn write_at(file: &mut File, offset: u64, data: &[u8]) -> std::io::Result<()> {
    file.seek(SeekFrom::Start(offset))?;
    file.write_all(data)
}

impl Sink {
    /// Writes out the buffer followed by a provisional end. With an end already in the file, the
    /// new end goes first, past the room the buffer takes, then the buffer but its first bytes,
    /// and last those over the old end: until that last small write, readers stop at the old end
    /// (the file's last bytes are a valid footer, and reading from the start meets the old one).
    fn flush_provisional(&mut self) -> std::io::Result<()> {
        let n = self.buf.len();
        let split = PROVISIONAL_END.len();
        if self.has_end && n >= split {
            write_at(&mut self.file, self.written + n as u64, &PROVISIONAL_END)?;
            let (head, rest) = self.buf.split_at(split);
            write_at(&mut self.file, self.written + split as u64, rest)?;
            write_at(&mut self.file, self.written, head)?;
        } else {
            self.buf.extend_from_slice(&PROVISIONAL_END);
            write_at(&mut self.file, self.written, &self.buf)?;
        }
        self.written += n as u64;
        self.has_end = true;
        Ok(())
    }

    /// Writes out the buffer, which holds the writer's own end, and cuts whatever followed it.
    fn flush_final(&mut self) -> std::io::Result<()> {
        write_at(&mut self.file, self.written, &self.buf)?;
        self.written += self.buf.len() as u64;
        self.file.set_len(self.written)?;
        self.has_end = false;
        Ok(())
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.buf.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        if self.shared.provisional.load(Ordering::Relaxed) {
            self.flush_provisional()?;
        } else {
            self.flush_final()?;
        }
        self.buf.clear();
        self.shared.written.store(self.written, Ordering::Relaxed);
        Ok(())
    }
}

impl Seek for Sink {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        let here = self.written + self.buf.len() as u64;
        match to {
            SeekFrom::Current(0) => Ok(here),
            SeekFrom::Start(n) if n == here => Ok(here),
            _ => Err(std::io::Error::new(
                std::io::ErrorKind::Unsupported,
                "the recorder's MCAP writer only appends",
            )),
        }
    }

    fn stream_position(&mut self) -> std::io::Result<u64> {
        Ok(self.written + self.buf.len() as u64)
    }
}

/// One file of the recording, open.
struct Part {
    path: PathBuf,
    writer: mcap::Writer<Sink>,
    shared: Arc<SinkShared>,
    /// The MCAP channel of each [`ChannelSpec`].
    ids: Vec<u16>,
    messages: u64,
    /// Chunks written (with or without messages).
    chunks: u64,
    /// Bytes the open chunk will add to the file once written, with its message indexes.
    pending: u64,
    /// The channels that have a message in the open chunk.
    in_chunk: Vec<bool>,
    /// Bytes the summary repeats of the schemas and channels.
    declared: u64,
    /// How many channels are declared in chunks written so far.
    chunk_declared: usize,
}

impl Drop for Part {
    fn drop(&mut self) {
        // The writer, dropped next, finishes the file: with its own end, not a provisional one.
        self.shared.provisional.store(false, Ordering::Relaxed);
    }
}

impl Part {
    /// Creates the file, declares every channel and writes them to disk.
    fn create(path: &Path, specs: &[ChannelSpec]) -> Result<Part, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let shared = Arc::new(SinkShared {
            provisional: AtomicBool::new(true),
            written: AtomicU64::new(0),
        });
        let sink = Sink {
            file,
            written: 0,
            has_end: false,
            buf: Vec::new(),
            shared: shared.clone(),
        };
        let writer = mcap::WriteOptions::new()
            .profile("")
            .library("sous")
            .compression(None)
            .chunk_size(None)
            .disable_seeking(true)
            .create(sink)
            .map_err(|source| RecordError::Write {
                path: path.display().to_string(),
                source,
            })?;
        let mut part = Part {
            path: path.to_path_buf(),
            writer,
            shared,
            ids: Vec::new(),
            messages: 0,
            chunks: 0,
            pending: 0,
            in_chunk: Vec::new(),
            declared: 0,
            chunk_declared: 0,
        };
        part.declare(specs)?;
        Ok(part)
    }

    fn error(&self, source: mcap::McapError) -> RecordError {
        RecordError::Write {
            path: self.path.display().to_string(),
            source,
        }
    }

    /// Declares the channels of `specs` past those already declared, and flushes them to disk.
    fn declare(&mut self, specs: &[ChannelSpec]) -> Result<(), RecordError> {
        for spec in specs.iter().skip(self.ids.len()) {
            let schema = self
                .writer
                .add_schema(&spec.schema_name, spec.schema_encoding, &spec.schema)
                .map_err(|e| self.error(e))?;
            let id = self
                .writer
                .add_channel(schema, &spec.topic, spec.message_encoding, &spec.metadata)
                .map_err(|e| self.error(e))?;
            self.ids.push(id);
            self.in_chunk.push(false);
            self.declared += spec.summary_bytes();
        }
        if specs.len() > self.chunk_declared {
            // The declarations take a chunk of their own.
            self.chunk_declared = specs.len();
            self.chunks += 1;
        }
        self.flush()
    }

    /// Bytes the file would take, finished, with one more message of `len` bytes on `channel`.
    fn projected(&self, channel: usize, len: usize) -> u64 {
        let first = !self.in_chunk.get(channel).copied().unwrap_or(false);
        let message = MESSAGE_OVERHEAD + len as u64 + INDEX_ENTRY;
        let message = message + if first { INDEX_OVERHEAD } else { 0 };
        let chunk = if self.pending == 0 { CHUNK_OVERHEAD } else { 0 };
        let channels = self.ids.len() as u64;
        let summary = SUMMARY_FIXED
            + self.declared
            + channels * CHANNEL_ENTRY
            + (self.chunks + 1) * (CHUNK_INDEX + channels * CHANNEL_ENTRY);
        self.shared.written.load(Ordering::Relaxed) + self.pending + chunk + message + summary
    }

    fn write(
        &mut self,
        channel: usize,
        header: &mcap::records::MessageHeader,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let Some(&id) = self.ids.get(channel) else {
            return Ok(());
        };
        let header = mcap::records::MessageHeader {
            channel_id: id,
            ..*header
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| self.error(e))?;
        if self.pending == 0 {
            self.pending = CHUNK_OVERHEAD;
        }
        self.pending += MESSAGE_OVERHEAD + data.len() as u64 + INDEX_ENTRY;
        if let Some(seen) = self.in_chunk.get_mut(channel)
            && !*seen
        {
            *seen = true;
            self.pending += INDEX_OVERHEAD;
        }
        self.messages += 1;
        Ok(())
    }

    /// Closes the open chunk and writes it out, with a provisional end.
    fn flush(&mut self) -> Result<(), RecordError> {
        self.writer.flush().map_err(|e| self.error(e))?;
        if self.pending > 0 {
            self.chunks += 1;
        }
        self.pending = 0;
        self.in_chunk.iter_mut().for_each(|c| *c = false);
        Ok(())
    }

    /// Writes the summary and the footer.
    fn finish(&mut self) -> Result<(), RecordError> {
        self.shared.provisional.store(false, Ordering::Relaxed);
        self.writer.finish().map_err(|e| self.error(e))?;
        Ok(())
    }
}

/// The name of file `n` of a recording that starts at `path` (see the module documentation).
fn part_path(path: &Path, n: usize) -> PathBuf {
    if n == 0 {
        return path.to_path_buf();
    }
    let mut name: OsString = path
        .file_stem()
        .map(|s| s.to_os_string())
        .unwrap_or_else(|| "recording".into());
    name.push(format!("-{n:03}"));
    if let Some(ext) = path.extension() {
        name.push(".");
        name.push(ext);
    }
    path.with_file_name(name)
}

struct Channels {
    arms: usize,
    commands: usize,
    tree: usize,
    audio: usize,
    blackboard: usize,
    events: usize,
    safety: usize,
    /// One channel per sensor stream of the tree, in stream order, with its channel names.
    streams: Vec<(usize, Vec<String>)>,
    /// The ground-truth channel, on backends that have one.
    truth: Option<usize>,
}

/// Writes a run to MCAP (see the module documentation).
pub struct Recorder {
    options: RecorderOptions,
    /// Every file so far; the last is the one open.
    paths: Vec<PathBuf>,
    specs: Vec<ChannelSpec>,
    /// The open file; `None` once the recording failed or finished.
    part: Option<Part>,
    channels: Channels,
    sequence: u32,
    leaf_paths: Vec<String>,
    changed: Vec<KeyId>,
    /// Robot time of the last flush (or of the first cycle).
    last_flush: Option<f64>,
    failed: Option<RecordError>,
    scratch: Vec<u8>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("paths", &self.paths)
            .field("sequence", &self.sequence)
            .field("failed", &self.failed)
            .finish()
    }
}

impl Recorder {
    /// Creates the file and its channels, with the default [`RecorderOptions`].
    pub fn create(path: &Path, leaf_paths: Vec<String>) -> Result<Recorder, RecordError> {
        Recorder::create_with(path, leaf_paths, RecorderOptions::default())
    }

    /// Creates the first file and its channels: `leaf_paths[i]` names leaf `i` of the tree in
    /// `/sous/tree`.
    pub fn create_with(
        path: &Path,
        leaf_paths: Vec<String>,
        options: RecorderOptions,
    ) -> Result<Recorder, RecordError> {
        let mut options = options;
        if options.flush_period_s.is_nan() || options.flush_period_s < 0.0 {
            options.flush_period_s = 0.0;
        }
        let specs = vec![
            ChannelSpec::json("/sous/arms", OBJECT_SCHEMA.into()),
            ChannelSpec::json("/sous/commands", OBJECT_SCHEMA.into()),
            ChannelSpec::json("/sous/tree", OBJECT_SCHEMA.into()),
            ChannelSpec::audio(),
            ChannelSpec::json("/sous/blackboard", OBJECT_SCHEMA.into()),
            ChannelSpec::json("/sous/events", OBJECT_SCHEMA.into()),
            ChannelSpec::json("/sous/safety", OBJECT_SCHEMA.into()),
        ];
        let part = Part::create(path, &specs)?;
        Ok(Recorder {
            options,
            paths: vec![path.to_path_buf()],
            specs,
            part: Some(part),
            channels: Channels {
                arms: 0,
                commands: 1,
                tree: 2,
                audio: 3,
                blackboard: 4,
                events: 5,
                safety: 6,
                streams: Vec::new(),
                truth: None,
            },
            sequence: 0,
            leaf_paths,
            changed: Vec::new(),
            last_flush: None,
            failed: None,
            scratch: Vec::new(),
        })
    }

    /// The files of the recording so far, in order; the last is the one being written.
    pub fn paths(&self) -> &[PathBuf] {
        &self.paths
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
            self.channels
                .streams
                .push((self.specs.len(), s.channels.clone()));
            self.specs.push(ChannelSpec::json(&topic, schema));
        }
        let Some(part) = &mut self.part else {
            return Ok(());
        };
        part.declare(&self.specs)
    }

    /// Adds the `/sous/truth` channel, for a backend that knows the ground truth.
    pub fn add_truth(&mut self) -> Result<(), RecordError> {
        if self.channels.truth.is_some() {
            return Ok(());
        }
        let schema = json!({
            "type": "object",
            "description": "the backend's ground truth of the cycle",
            "properties": {
                "t": {"type": "number"},
                "contact": {"type": "string", "enum": sous_api::ContactState::ALL.iter().map(|c| c.name()).collect::<Vec<_>>()},
                "food": {"type": ["string", "null"]},
                "slices": {"type": "integer"},
                "peak_force": {"type": "number"},
            },
        })
        .to_string();
        self.channels.truth = Some(self.specs.len());
        self.specs.push(ChannelSpec::json("/sous/truth", schema));
        let Some(part) = &mut self.part else {
            return Ok(());
        };
        part.declare(&self.specs)
    }

    /// Records the backend's ground truth of a cycle (on a channel [`Recorder::add_truth`] added).
    pub fn truth(&mut self, t: f64, truth: &GroundTruth) {
        let Some(channel) = self.channels.truth else {
            return;
        };
        let msg = json!({
            "t": truth.t,
            "contact": truth.contact,
            "food": truth.food,
            "slices": truth.slices.len(),
            "peak_force": truth.peak_force,
        });
        self.write_json(channel, t, &msg);
    }

    /// Stops the recording on its first error, which [`Recorder::finish`] reports.
    fn fail(&mut self, e: RecordError) {
        tracing::warn!(error = %e, "the recording stopped");
        self.part = None;
        if self.failed.is_none() {
            self.failed = Some(e);
        }
    }

    /// Finishes the open file and opens the next.
    fn rotate(&mut self) -> Result<(), RecordError> {
        if let Some(mut part) = self.part.take() {
            part.finish()?;
        }
        let path = part_path(&self.paths[0], self.paths.len());
        self.part = Some(Part::create(&path, &self.specs)?);
        self.paths.push(path);
        Ok(())
    }

    fn write(&mut self, channel: usize, t: f64, data: &[u8]) {
        let Some(part) = &self.part else {
            return;
        };
        if let Some(max) = self.options.max_bytes
            && part.messages > 0
            && part.projected(channel, data.len()) > max
            && let Err(e) = self.rotate()
        {
            self.fail(e);
            return;
        }
        let ns = (t.max(0.0) * 1e9) as u64;
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: 0,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        let Some(part) = &mut self.part else {
            return;
        };
        let mut result = part.write(channel, &header, data);
        if result.is_ok() && part.pending >= CHUNK_BYTES {
            result = part.flush();
        }
        if let Err(e) = result {
            self.fail(e);
        }
    }

    fn write_json(&mut self, channel: usize, t: f64, value: &impl Serialize) {
        if self.part.is_none() {
            return;
        }
        let mut data = std::mem::take(&mut self.scratch);
        data.clear();
        match serde_json::to_writer(&mut data, value) {
            Ok(()) => self.write(channel, t, &data),
            Err(source) => {
                let topic = self.specs.get(channel).map(|s| s.topic.clone());
                self.fail(RecordError::Encode {
                    topic: topic.unwrap_or_default(),
                    source,
                });
            }
        }
        self.scratch = data;
    }

    fn write_audio(&mut self, t: f64, audio: &AudioBlock) {
        let mut data = std::mem::take(&mut self.scratch);
        encode_audio(t, audio, &mut data);
        self.write(self.channels.audio, t, &data);
        self.scratch = data;
    }

    /// Closes the open chunk and hands it to the operating system.
    fn flush(&mut self, t: f64) {
        self.last_flush = Some(t);
        if let Some(part) = &mut self.part
            && let Err(e) = part.flush()
        {
            self.fail(e);
        }
    }

    /// Flushes when a flush period of robot time has passed since the last flush.
    fn flush_on_time(&mut self, t: f64) {
        match self.last_flush {
            None => self.last_flush = Some(t),
            // A little slack, so that a period of 50 cycles of 1 ms is not 51 by rounding.
            Some(last) if t - last >= self.options.flush_period_s - 1e-9 => self.flush(t),
            Some(_) => {}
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
        self.write_json(self.channels.arms, t, &json!({"t": t, "arms": arms}));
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
        self.write_json(self.channels.commands, t, &json!({"t": t, "arms": cmds}));
        let running: Vec<&str> = (0..engine.leaf_count())
            .filter(|&i| engine.is_running(i))
            .map(|i| self.leaf_paths.get(i).map(String::as_str).unwrap_or("?"))
            .collect();
        let tree = json!({"t": t, "status": status.name(), "running": running});
        self.write_json(self.channels.tree, t, &tree);
        if obs.audio.channels > 0 && !obs.audio.samples.is_empty() {
            self.write_audio(t, &obs.audio);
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
            self.write_json(channel, t, &msg);
        }
        let mut changed = std::mem::take(&mut self.changed);
        blackboard.take_changed(&mut changed);
        for k in &changed {
            let msg = json!({"t": t, "key": blackboard.name(*k), "value": blackboard.get(*k)});
            self.write_json(self.channels.blackboard, t, &msg);
        }
        self.changed = changed;
        self.flush_on_time(t);
    }

    /// Records an event.
    pub fn event(&mut self, e: &EventRecord) {
        self.write_json(self.channels.events, e.t, e);
    }

    /// Records a safety stop, and flushes it to the file at once.
    pub fn safety(&mut self, s: &SafetyStop) {
        self.write_json(self.channels.safety, s.t, s);
        self.flush(s.t);
    }

    /// Writes the summary section and closes the file. Returns the first error of the recording,
    /// if it had one (the file is then finished as far as it can be).
    pub fn finish(mut self) -> Result<(), RecordError> {
        let finished = match self.part.take() {
            Some(mut part) => part.finish(),
            None => Ok(()),
        };
        match self.failed.take() {
            Some(e) => Err(e),
            None => finished,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::load::{PlanKind, PlanNode};
    use mcap::read::Options;
    use std::sync::atomic::AtomicUsize;

    /// A fresh, empty folder for one test.
    fn scratch(name: &str) -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("sous-recorder-{}-{name}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn engine() -> Engine {
        let root = PlanNode {
            kind: PlanKind::Succeed,
            label: "Succeed".into(),
            file: Arc::from(Path::new("t.ron")),
            span: Default::default(),
        };
        Engine::new(&root, Vec::new())
    }

    /// A cycle's observation with `frames` frames of two-channel audio, distinct for every cycle.
    fn observation(cycle: u64, frames: usize) -> Observation {
        let mut obs = Observation::default();
        obs.audio.channels = 2;
        obs.audio.first_frame = cycle * frames as u64;
        obs.audio.samples = (0..2 * frames)
            .map(|i| ((cycle as usize * 2 * frames + i) % 1000) as f32 / 1000.0 - 0.5)
            .collect();
        obs
    }

    /// Records `cycles` cycles of 1 ms into `rec`, from t = 0.001.
    fn run(rec: &mut Recorder, cycles: u64) {
        let engine = engine();
        let mut bb = Blackboard::new();
        for c in 0..cycles {
            let t = (c + 1) as f64 * 0.001;
            rec.cycle(
                t,
                &observation(c, 48),
                &[],
                Status::Running,
                &mut bb,
                &engine,
            );
        }
    }

    /// Every message of `bytes` the reader yields before it stops, and whether it stopped on an
    /// error. `strict`: the file must end with the MCAP magic.
    fn read(bytes: &[u8], strict: bool) -> (Vec<mcap::Message<'static>>, bool) {
        let stream = if strict {
            mcap::MessageStream::new(bytes)
        } else {
            mcap::MessageStream::new_with_options(bytes, Options::IgnoreEndMagic.into())
        };
        let mut out = Vec::new();
        for m in stream.unwrap() {
            match m {
                Ok(m) => out.push(m),
                Err(_) => return (out, true),
            }
        }
        (out, false)
    }

    fn topic_count(messages: &[mcap::Message<'_>], topic: &str) -> usize {
        messages.iter().filter(|m| m.channel.topic == topic).count()
    }

    #[test]
    fn a_killed_recording_is_a_valid_file_up_to_the_last_flush() {
        let dir = scratch("killed");
        let path = dir.join("r.mcap");
        let mut rec = Recorder::create(&path, vec![]).unwrap();
        run(&mut rec, 1234);
        // The process dies: nothing it held in memory reaches the file.
        std::mem::forget(rec);
        let bytes = std::fs::read(&path).unwrap();
        // The strict reader, which wants the end magic, reads it to the end without an error.
        let (messages, failed) = read(&bytes, true);
        assert!(!failed);
        let last = messages.iter().map(|m| m.log_time).max().unwrap() as f64 * 1e-9;
        // Flushed every 50 cycles from the first one at 1 ms: the last flush came at 1.201 s.
        assert!((last - 1.201).abs() < 1e-6, "last message at {last} s");
        assert_eq!(topic_count(&messages, "/sous/arms"), 1201);
        assert_eq!(topic_count(&messages, "/sous/audio"), 1201);
        // Nothing was lost before: the sequence numbers run without a gap.
        let mut seq: Vec<u32> = messages.iter().map(|m| m.sequence).collect();
        seq.sort_unstable();
        assert!(seq.iter().enumerate().all(|(i, &s)| s == i as u32 + 1));
    }

    #[test]
    fn a_file_cut_anywhere_keeps_every_message_but_the_last_flush_period() {
        let dir = scratch("cut");
        let path = dir.join("r.mcap");
        let mut rec = Recorder::create(&path, vec![]).unwrap();
        run(&mut rec, 400);
        rec.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let (all, failed) = read(&bytes, true);
        assert!(!failed);
        assert_eq!(all.len(), 4 * 400);
        // Where each message's bytes end in the file: a truncated file holds a message if it is
        // in a chunk that ends before the cut.
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert!(
            summary.chunk_indexes.len() >= 8,
            "{} chunks",
            summary.chunk_indexes.len()
        );
        for cut in (100..bytes.len()).step_by(4099) {
            let (kept, _) = read(&bytes[..cut], false);
            assert_eq!(
                kept.iter().map(|m| m.sequence).collect::<Vec<_>>(),
                all[..kept.len()]
                    .iter()
                    .map(|m| m.sequence)
                    .collect::<Vec<_>>(),
                "a cut file yields the first messages, in order"
            );
            // The messages that had begun to be written before the cut (the chunk in progress).
            let ended: u64 = summary
                .chunk_indexes
                .iter()
                .filter(|c| c.chunk_start_offset < cut as u64)
                .map(|c| c.message_end_time)
                .max()
                .unwrap_or(0);
            let last_kept = kept.last().map_or(0, |m| m.log_time);
            assert!(
                ended.saturating_sub(last_kept) <= 51_000_000,
                "cut at {cut}: the last message kept is at {last_kept} ns, the cut chunk ends at {ended} ns"
            );
        }
    }

    #[test]
    fn audio_decodes_back_to_its_samples_by_offset() {
        let dir = scratch("audio");
        let path = dir.join("r.mcap");
        let mut rec = Recorder::create(&path, vec![]).unwrap();
        run(&mut rec, 3);
        rec.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let (messages, _) = read(&bytes, true);
        let audio: Vec<_> = messages
            .iter()
            .filter(|m| m.channel.topic == "/sous/audio")
            .collect();
        assert_eq!(audio.len(), 3);
        for (c, m) in audio.iter().enumerate() {
            let expected = observation(c as u64, 48).audio;
            let d = &m.data;
            assert_eq!(m.channel.message_encoding, "cdr");
            let schema = m.channel.schema.as_ref().unwrap();
            assert_eq!(
                (schema.name.as_str(), schema.encoding.as_str()),
                ("sous_msgs/msg/Audio", "ros2msg")
            );
            assert_eq!(&d[..4], &[0, 1, 0, 0]);
            let t = f64::from_le_bytes(d[4..12].try_into().unwrap());
            assert!((t - (c + 1) as f64 * 0.001).abs() < 1e-12);
            assert_eq!(
                u64::from_le_bytes(d[12..20].try_into().unwrap()),
                expected.first_frame
            );
            assert_eq!(u32::from_le_bytes(d[20..24].try_into().unwrap()), 2);
            let n = u32::from_le_bytes(d[24..28].try_into().unwrap()) as usize;
            assert_eq!(n, 96);
            assert_eq!(d.len(), 28 + 4 * n);
            let samples: Vec<f32> = d[28..]
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect();
            assert_eq!(samples, expected.samples);
        }
    }

    #[test]
    fn rotation_gives_files_of_at_most_max_bytes_each_complete() {
        let dir = scratch("rotate");
        let path = dir.join("run.mcap");
        let max = 200_000;
        let options = RecorderOptions {
            max_bytes: Some(max),
            ..Default::default()
        };
        let mut rec = Recorder::create_with(&path, vec![], options).unwrap();
        rec.add_streams(&[StreamInfo {
            name: "edge".into(),
            rate: 500.0,
            channels: vec!["along".into()],
        }])
        .unwrap();
        run(&mut rec, 600);
        let paths = rec.paths().to_vec();
        rec.finish().unwrap();
        let names: Vec<_> = paths
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert!(names.len() >= 3, "{names:?}");
        assert_eq!(names[..3], ["run.mcap", "run-001.mcap", "run-002.mcap"]);
        let mut sequences = Vec::new();
        for p in &paths {
            let bytes = std::fs::read(p).unwrap();
            assert!(
                bytes.len() as u64 <= max,
                "{}: {} bytes",
                p.display(),
                bytes.len()
            );
            let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
            let mut topics: Vec<_> = summary.channels.values().map(|c| c.topic.clone()).collect();
            topics.sort();
            assert_eq!(
                topics,
                [
                    "/sous/arms",
                    "/sous/audio",
                    "/sous/blackboard",
                    "/sous/commands",
                    "/sous/events",
                    "/sous/safety",
                    "/sous/stream/edge",
                    "/sous/tree"
                ]
            );
            let (messages, failed) = read(&bytes, true);
            assert!(!failed, "{} reads on its own", p.display());
            sequences.extend(messages.iter().map(|m| m.sequence));
            if p != paths.last().unwrap() {
                // A full file: the next message did not fit.
                assert!(
                    bytes.len() as u64 > max - 10_000,
                    "{}: {} bytes",
                    p.display(),
                    bytes.len()
                );
            }
        }
        assert_eq!(
            sequences,
            (1..=4 * 600).collect::<Vec<u32>>(),
            "every message once, in order"
        );
    }

    #[test]
    fn rotated_names_keep_the_extension() {
        assert_eq!(part_path(Path::new("/d/r.mcap"), 0), Path::new("/d/r.mcap"));
        assert_eq!(
            part_path(Path::new("/d/r.mcap"), 2),
            Path::new("/d/r-002.mcap")
        );
        assert_eq!(part_path(Path::new("r"), 12), Path::new("r-012"));
        assert_eq!(
            part_path(Path::new("a.b.mcap"), 1000),
            Path::new("a.b-1000.mcap")
        );
    }

    #[test]
    fn a_safety_stop_is_on_disk_at_once() {
        let dir = scratch("safety");
        let path = dir.join("r.mcap");
        let mut rec = Recorder::create(&path, vec![]).unwrap();
        run(&mut rec, 10);
        rec.safety(&SafetyStop {
            t: 0.0105,
            reason: "force above 40 N".into(),
        });
        std::mem::forget(rec);
        let bytes = std::fs::read(&path).unwrap();
        let (messages, failed) = read(&bytes, true);
        assert!(!failed);
        assert_eq!(messages.len(), 4 * 10 + 1);
        let stop = messages.last().unwrap();
        assert_eq!(stop.channel.topic, "/sous/safety");
        let v: serde_json::Value = serde_json::from_slice(&stop.data).unwrap();
        assert_eq!(v["reason"], "force above 40 N");
    }

    #[test]
    fn a_file_that_cannot_be_created_is_an_error_naming_it() {
        let dir = scratch("missing");
        let path = dir.join("no/such/folder/r.mcap");
        let err = Recorder::create(&path, vec![]).unwrap_err();
        assert!(
            matches!(&err, RecordError::Io { path: p, .. } if p.ends_with("r.mcap")),
            "{err}"
        );
    }
}
