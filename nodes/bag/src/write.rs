//! [`BagWriter`]: writes a bag the way rosbag2's MCAP storage plugin does.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use hcas_msgs::RosMessage;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};

use crate::error::{BagError, Result};
use crate::qos::{QosDescription, QOS_METADATA_KEY};
use crate::run_info::{RunInfo, RUN_METADATA};

/// The MCAP profile of rosbag2 bags.
pub const PROFILE: &str = "ros2";
/// Schema encoding of rosbag2 bags: `.msg` text with its dependencies.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of rosbag2 bags.
pub const MESSAGE_ENCODING: &str = "cdr";
/// The library string of the MCAP header.
pub const LIBRARY: &str = concat!("hcas_bag ", env!("CARGO_PKG_VERSION"), " (mcap-rust 0.26)");

/// A channel of a bag being written, as returned by [`BagWriter::add_channel`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ChannelId(u16);

impl ChannelId {
    /// The MCAP channel id.
    pub fn get(self) -> u16 {
        self.0
    }
}

/// How a [`BagWriter`] chunks and flushes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BagOptions {
    /// Uncompressed size (bytes) past which a chunk is closed (rosbag2's default is
    /// 768 KiB).
    pub chunk_size_bytes: u64,
    /// Longest wall time data may wait in memory: once the oldest unflushed message is
    /// this old, the current chunk is closed and every byte is written to the file.
    pub max_unflushed: Duration,
    /// Compress chunks with zstd (true) or store them uncompressed.
    pub zstd: bool,
    /// The zstd level, 1 (fastest) to 22 (smallest); 0 is zstd's default (3).
    pub zstd_level: u32,
}

/// rosbag2's MCAP storage presets (`ros2 bag record --storage-preset-profile`), as far
/// as they concern compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StoragePreset {
    /// Uncompressed chunks (the fastest to write).
    None,
    /// zstd at its fastest level (1).
    ZstdFast,
    /// zstd at a small-output level (19): several times slower to write.
    ZstdSmall,
}

impl StoragePreset {
    /// The preset's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            StoragePreset::None => "none",
            StoragePreset::ZstdFast => "zstd_fast",
            StoragePreset::ZstdSmall => "zstd_small",
        }
    }

    /// The preset named `name`, or the names there are.
    pub fn parse(name: &str) -> std::result::Result<Self, String> {
        [Self::None, Self::ZstdFast, Self::ZstdSmall]
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| format!("{name:?}: expected none, zstd_fast or zstd_small"))
    }

    /// `options` with this preset's compression.
    pub fn apply(self, options: BagOptions) -> BagOptions {
        let (zstd, zstd_level) = match self {
            StoragePreset::None => (false, 0),
            StoragePreset::ZstdFast => (true, 1),
            StoragePreset::ZstdSmall => (true, 19),
        };
        BagOptions {
            zstd,
            zstd_level,
            ..options
        }
    }
}

impl Default for BagOptions {
    /// 768 KiB chunks, flushed at least once a second, zstd at its default level.
    fn default() -> Self {
        Self {
            chunk_size_bytes: 768 * 1024,
            max_unflushed: Duration::from_secs(1),
            zstd: true,
            zstd_level: 0,
        }
    }
}

impl BagOptions {
    /// The options of a live recorder (`hcas launch`): 4 MiB chunks, which the
    /// one-second flush closes sooner at a lockstep launch's data rate (about 1 MB/s
    /// uncompressed for the paper scenario), and zstd level 6. The recorder compresses
    /// on a thread of its own, off the run's path, with time to spare at that rate;
    /// the paper scenario's bag is about 7 % smaller than with
    /// [`BagOptions::default`] (docs/bags.md).
    pub fn live_recorder() -> Self {
        Self {
            chunk_size_bytes: 4 * 1024 * 1024,
            zstd_level: 6,
            ..Self::default()
        }
    }
}

/// What a finished bag holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagSummary {
    /// The file written.
    pub path: PathBuf,
    /// Messages written.
    pub messages: u64,
    /// Channels (topics).
    pub channels: usize,
    /// Schemas (types).
    pub schemas: usize,
    /// Chunks.
    pub chunks: usize,
    /// Smallest and largest log time (ns), `None` without messages.
    pub log_time_range_ns: Option<(u64, u64)>,
}

struct Topic {
    id: ChannelId,
    type_name: String,
    sequence: u32,
}

/// Writes an MCAP bag as rosbag2's MCAP storage does: profile `ros2`, one `ros2msg`
/// schema per type (registered once), one `cdr` channel per topic with its
/// `offered_qos_profiles`, log and publish times in ns, zstd chunks with message
/// indexes, chunk indexes, statistics and a summary.
///
/// Durability: the current chunk is closed and everything reaches the file (a
/// `BufWriter` flushed to the OS; no `fsync`) whenever the oldest unflushed message is
/// older than [`BagOptions::max_unflushed`] (1 s) — checked on each write and by
/// [`BagWriter::flush_if_due`], which a recorder should call from a timer so that a quiet
/// topic does not hold data back — or when the chunk passes
/// [`BagOptions::chunk_size_bytes`]. A recorder killed with SIGKILL therefore leaves a
/// file whose complete chunks hold everything but (at most) the last second;
/// [`crate::Bag::recover`] reads them. [`BagWriter::finish`] writes the summary and
/// footer; dropping an unfinished writer finishes it as well as it can, ignoring errors.
pub struct BagWriter {
    path: PathBuf,
    inner: Option<mcap::Writer<BufWriter<File>>>,
    options: BagOptions,
    schemas: BTreeMap<String, (u16, String)>,
    topics: BTreeMap<String, Topic>,
    by_id: BTreeMap<u16, String>,
    unflushed_since: Option<Instant>,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("path", &self.path)
            .field("topics", &self.topics.keys().collect::<Vec<_>>())
            .field("finished", &self.inner.is_none())
            .finish()
    }
}

/// The bag file name `<scenario>-<seed>-<UTC time>.mcap`, e.g.
/// `paper-42-20261216T160500Z.mcap`. Characters of `scenario` other than ASCII letters,
/// digits, `_`, `.` and `-` become `_`.
pub fn bag_file_name(scenario: &str, seed: u64, time: SystemTime) -> String {
    let safe: String = scenario
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let safe = if safe.is_empty() { "run".into() } else { safe };
    format!("{safe}-{seed}-{}.mcap", utc_stamp(time))
}

/// `time` in UTC as a filename-safe ISO 8601 basic timestamp, `YYYYMMDDTHHMMSSZ`
/// (times before 1970 are written as 1970-01-01).
pub fn utc_stamp(time: SystemTime) -> String {
    let secs = time
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

impl BagWriter {
    /// Creates (or truncates) the bag at `path`.
    pub fn create(path: impl AsRef<Path>, options: BagOptions) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| BagError::Io {
            path: path.clone(),
            action: "create the bag file",
            source,
        })?;
        Self::from_file(path, file, options)
    }

    /// Creates the bag at `path`, which must not exist (an existing file is an error,
    /// never overwritten).
    pub fn create_new(path: impl AsRef<Path>, options: BagOptions) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|source| BagError::Io {
                path: path.clone(),
                action: "create the bag file (it must not exist)",
                source,
            })?;
        Self::from_file(path, file, options)
    }

    /// Creates `<dir>/<scenario>-<seed>-<UTC now>.mcap` ([`bag_file_name`]), creating
    /// `dir` if needed. An existing file is never overwritten: a `-2`, `-3`... suffix is
    /// added before `.mcap` instead.
    pub fn create_in(
        dir: impl AsRef<Path>,
        scenario: &str,
        seed: u64,
        options: BagOptions,
    ) -> Result<Self> {
        let dir = dir.as_ref();
        std::fs::create_dir_all(dir).map_err(|source| BagError::Io {
            path: dir.to_path_buf(),
            action: "create the bag directory",
            source,
        })?;
        let name = bag_file_name(scenario, seed, SystemTime::now());
        let stem = name.trim_end_matches(".mcap").to_string();
        for n in 1.. {
            let path = if n == 1 {
                dir.join(&name)
            } else {
                dir.join(format!("{stem}-{n}.mcap"))
            };
            match File::options().write(true).create_new(true).open(&path) {
                Ok(file) => return Self::from_file(path, file, options),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < 1000 => {}
                Err(source) => {
                    return Err(BagError::Io {
                        path,
                        action: "create the bag file",
                        source,
                    })
                }
            }
        }
        unreachable!("the loop returns by n = 1000")
    }

    fn from_file(path: PathBuf, file: File, options: BagOptions) -> Result<Self> {
        let opts = WriteOptions::new()
            .profile(PROFILE)
            .library(LIBRARY)
            .compression(options.zstd.then_some(Compression::Zstd))
            .compression_level(options.zstd_level.min(22))
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size_bytes.max(1)))
            .use_chunks(true)
            .emit_statistics(true)
            .emit_summary_offsets(true)
            .emit_message_indexes(true)
            .emit_chunk_indexes(true)
            .emit_metadata_indexes(true)
            .repeat_channels(true)
            .repeat_schemas(true);
        let mut writer = opts
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|source| mcap_error(&path, "write the MCAP header", source))?;
        // The header reaches the file at once: even an empty, killed recording is an MCAP.
        writer
            .flush()
            .map_err(|source| mcap_error(&path, "flush the MCAP header", source))?;
        Ok(Self {
            path,
            inner: Some(writer),
            options,
            schemas: BTreeMap::new(),
            topics: BTreeMap::new(),
            by_id: BTreeMap::new(),
            unflushed_since: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Registers `topic` with its ROS 2 type (`pkg/msg/Type`), its `ros2msg`
    /// `definition` ([`RosMessage::DEFINITION`]) and the QoS it was offered with. The
    /// schema is written once per type name. Registering a topic again with the same
    /// type returns its channel; with another type (or another definition of a type
    /// already written) it is an error.
    pub fn add_channel(
        &mut self,
        topic: &str,
        type_name: &str,
        definition: &str,
        qos: &QosDescription,
    ) -> Result<ChannelId> {
        let metadata = BTreeMap::from([(
            QOS_METADATA_KEY.to_string(),
            QosDescription::to_yaml_list(std::slice::from_ref(qos)),
        )]);
        self.add_channel_with_metadata(topic, type_name, definition, &metadata)
    }

    /// [`BagWriter::add_channel`] with the channel's metadata given whole (a copy of
    /// another bag's channel keeps its `offered_qos_profiles` as they were).
    pub fn add_channel_with_metadata(
        &mut self,
        topic: &str,
        type_name: &str,
        definition: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<ChannelId> {
        if let Some(t) = self.topics.get(topic) {
            if t.type_name == type_name {
                return Ok(t.id);
            }
            return Err(self.usage(format!(
                "topic {topic} is already recorded with type {}, cannot add it as {type_name}",
                t.type_name
            )));
        }
        if !type_name.contains('/') || topic.is_empty() {
            return Err(self.usage(format!(
                "topic {topic:?} with type {type_name:?}: expected a topic name and a type `pkg/msg/Type`"
            )));
        }
        let schema_id = match self.schemas.get(type_name) {
            Some((id, def)) if def == definition => *id,
            Some(_) => {
                return Err(self.usage(format!(
                    "type {type_name} was already written with another definition (topic {topic})"
                )))
            }
            None => {
                let path = self.path.clone();
                let id = self
                    .writer()?
                    .add_schema(type_name, SCHEMA_ENCODING, definition.as_bytes())
                    .map_err(|e| {
                        mcap_error(&path, format!("write the schema of {type_name}"), e)
                    })?;
                self.schemas
                    .insert(type_name.to_string(), (id, definition.to_string()));
                id
            }
        };
        let path = self.path.clone();
        let id = self
            .writer()?
            .add_channel(schema_id, topic, MESSAGE_ENCODING, metadata)
            .map_err(|e| mcap_error(&path, format!("write the channel of {topic}"), e))?;
        let id = ChannelId(id);
        self.topics.insert(
            topic.to_string(),
            Topic {
                id,
                type_name: type_name.to_string(),
                sequence: 0,
            },
        );
        self.by_id.insert(id.0, topic.to_string());
        Ok(id)
    }

    /// The channel of a registered topic.
    pub fn channel(&self, topic: &str) -> Option<ChannelId> {
        self.topics.get(topic).map(|t| t.id)
    }

    /// Writes one message's CDR bytes (with the 4-byte encapsulation header, as
    /// [`hcas_msgs::cdr::to_bytes`] gives them) on a registered channel. `log_time_ns` is
    /// when it was recorded, `publish_time_ns` when it was published (both ns; in sim
    /// time for the hcas runs: step k is k·T).
    pub fn write_raw(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()> {
        let Some(topic) = self.by_id.get(&channel.0) else {
            return Err(self.usage(format!("channel {} was not added", channel.0)));
        };
        let topic = topic.clone();
        self.flush_if_due()?;
        let sequence = {
            let t = self
                .topics
                .get_mut(&topic)
                .expect("by_id and topics are filled together");
            t.sequence = t.sequence.wrapping_add(1);
            t.sequence
        };
        let header = MessageHeader {
            channel_id: channel.0,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let path = self.path.clone();
        self.writer()?
            .write_to_known_channel(&header, cdr)
            .map_err(|e| mcap_error(&path, format!("write a message on {topic}"), e))?;
        self.unflushed_since.get_or_insert_with(Instant::now);
        Ok(())
    }

    /// Encodes `msg` as CDR and writes it on `topic`, registering the topic with `M`'s
    /// type, schema and `qos` on first use (`qos` is ignored afterwards).
    pub fn write<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: &QosDescription,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &M,
    ) -> Result<()> {
        let channel = match self.topics.get(topic) {
            Some(t) if t.type_name == M::TYPE_NAME => t.id,
            _ => self.add_channel(topic, M::TYPE_NAME, M::DEFINITION, qos)?,
        };
        let bytes = hcas_msgs::cdr::to_bytes(msg).map_err(|source| BagError::Encode {
            path: self.path.clone(),
            topic: topic.to_string(),
            source,
        })?;
        self.write_raw(channel, log_time_ns, publish_time_ns, &bytes)
    }

    /// Writes the run parameters as the metadata record `hcas_run` (see
    /// [`crate::run_info`]). Call it right after creating the bag, so that a recording cut
    /// short still carries it. It closes the current chunk.
    pub fn write_run_info(&mut self, info: &RunInfo) -> Result<()> {
        self.write_metadata(RUN_METADATA, info.to_metadata())
    }

    /// Writes an MCAP metadata record (closes the current chunk and flushes).
    pub fn write_metadata(&mut self, name: &str, map: BTreeMap<String, String>) -> Result<()> {
        let path = self.path.clone();
        let record = Metadata {
            name: name.to_string(),
            metadata: map,
        };
        let w = self.writer()?;
        w.write_metadata(&record)
            .map_err(|e| mcap_error(&path, format!("write the metadata record {name}"), e))?;
        w.flush()
            .map_err(|e| mcap_error(&path, "flush the file", e))?;
        self.unflushed_since = None;
        Ok(())
    }

    /// Closes the current chunk and writes every byte to the file if the oldest
    /// unflushed message is older than [`BagOptions::max_unflushed`]. Cheap; call it
    /// from a timer (every 100–500 ms) while recording.
    pub fn flush_if_due(&mut self) -> Result<()> {
        match self.unflushed_since {
            Some(t) if t.elapsed() >= self.options.max_unflushed => self.flush(),
            _ => Ok(()),
        }
    }

    /// Closes the current chunk and writes every byte to the file now.
    pub fn flush(&mut self) -> Result<()> {
        let path = self.path.clone();
        self.writer()?
            .flush()
            .map_err(|e| mcap_error(&path, "flush the file", e))?;
        self.unflushed_since = None;
        Ok(())
    }

    /// Closes the last chunk, writes the summary (schemas, channels, statistics, chunk
    /// and metadata indexes) and the footer, and flushes the file.
    pub fn finish(mut self) -> Result<BagSummary> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<BagSummary> {
        let path = self.path.clone();
        let mut writer = self.inner.take().ok_or_else(|| BagError::Usage {
            path: path.clone(),
            problem: "the bag was already finished".into(),
        })?;
        let summary = writer
            .finish()
            .map_err(|e| mcap_error(&path, "write the summary", e))?;
        let mut buffered = writer.into_inner();
        buffered.flush().map_err(|source| BagError::Io {
            path: path.clone(),
            action: "flush the finished bag",
            source,
        })?;
        let stats = summary.stats.unwrap_or_default();
        Ok(BagSummary {
            path,
            messages: stats.message_count,
            channels: summary.channels.len(),
            schemas: summary.schemas.len(),
            chunks: summary.chunk_indexes.len(),
            log_time_range_ns: (stats.message_count > 0)
                .then_some((stats.message_start_time, stats.message_end_time)),
        })
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>> {
        let path = &self.path;
        self.inner.as_mut().ok_or_else(|| BagError::Usage {
            path: path.clone(),
            problem: "the bag was already finished".into(),
        })
    }

    fn usage(&self, problem: String) -> BagError {
        BagError::Usage {
            path: self.path.clone(),
            problem,
        }
    }
}

impl Drop for BagWriter {
    /// Finishes an unfinished bag, best effort (errors are ignored: call
    /// [`BagWriter::finish`] to see them).
    fn drop(&mut self) {
        if self.inner.is_some() {
            let _ = self.finish_inner();
        }
    }
}

fn mcap_error(path: &Path, context: impl Into<String>, source: mcap::McapError) -> BagError {
    BagError::Mcap {
        path: path.to_path_buf(),
        context: context.into(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamps_and_file_names() {
        let t = UNIX_EPOCH + Duration::from_secs(1_797_437_100); // 2026-12-16 16:05:00 UTC
        assert_eq!(utc_stamp(t), "20261216T160500Z");
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101T000000Z");
        // 2000-02-29 23:59:59 (a leap day of a year divisible by 400).
        assert_eq!(
            utc_stamp(UNIX_EPOCH + Duration::from_secs(951_868_799)),
            "20000229T235959Z"
        );
        assert_eq!(
            bag_file_name("paper", 42, t),
            "paper-42-20261216T160500Z.mcap"
        );
        assert_eq!(
            bag_file_name("a b/c", 0, t),
            "a_b_c-0-20261216T160500Z.mcap"
        );
    }
}
