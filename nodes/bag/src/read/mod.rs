//! [`Bag`]: opens a rosbag2-style MCAP bag, lists its topics and reads its messages in
//! log-time order, raw or decoded into the hcas_msgs types: a finished bag through
//! its indexes ([`indexed`]), an unfinished one by a sequential scan ([`recover`]).

mod chunk_size;
mod indexed;
mod lengths;
mod recover;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use hcas_msgs::RosMessage;
use mcap::read::{LinearReader, Options};
use mcap::records::Record;
use mcap::sans_io::indexed_reader::IndexedReader;
use mcap::{Summary, MAGIC};

use crate::error::{BagError, Result};
use crate::qos::{QosDescription, QOS_METADATA_KEY};
use crate::run_info::{RunInfo, RUN_METADATA};
use crate::types::{first_difference, known_names, known_type};
use crate::write::{MESSAGE_ENCODING, PROFILE, SCHEMA_ENCODING};

use recover::RawRecord;
pub use recover::Recovery;

/// Largest chunk (compressed or not) or record read (bytes); larger ones are an error, so
/// a corrupt length cannot make the reader allocate without bound.
const RECORD_LIMIT: usize = 512 * 1024 * 1024;

/// One topic of a bag: its MCAP channel and schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// MCAP channel id.
    pub id: u16,
    /// Topic name, e.g. `/uav1/state`.
    pub topic: String,
    /// Schema name, the ROS 2 type (`hcas_msgs/msg/UavState`); empty without a schema.
    pub type_name: String,
    /// Schema encoding (`ros2msg` in rosbag2 bags).
    pub schema_encoding: String,
    /// Schema text (the `.msg` with its dependencies); lossy UTF-8.
    pub definition: String,
    /// Message encoding (`cdr` in rosbag2 bags).
    pub message_encoding: String,
    /// The channel metadata (`offered_qos_profiles`...).
    pub metadata: BTreeMap<String, String>,
    /// Messages on the channel: from the statistics for a complete bag, counted for a
    /// recovered one.
    pub message_count: u64,
}

impl ChannelInfo {
    /// The QoS profiles the topic was offered with (`offered_qos_profiles`); an empty
    /// list when the key is absent. The error names the profile and key.
    pub fn qos(&self) -> Result<Vec<QosDescription>, String> {
        match self.metadata.get(QOS_METADATA_KEY) {
            None => Ok(Vec::new()),
            Some(yaml) => QosDescription::from_yaml_list(yaml),
        }
    }

    /// A channel as the bag lists it; `schema` is (name, encoding, text) where the
    /// channel has one.
    fn new(
        id: u16,
        topic: String,
        schema: Option<(&str, &str, &[u8])>,
        message_encoding: String,
        metadata: BTreeMap<String, String>,
        message_count: u64,
    ) -> Self {
        let (type_name, schema_encoding, definition) = match schema {
            Some((name, encoding, data)) => (
                name.to_string(),
                encoding.to_string(),
                String::from_utf8_lossy(data).into_owned(),
            ),
            None => Default::default(),
        };
        Self {
            id,
            topic,
            type_name,
            schema_encoding,
            definition,
            message_encoding,
            metadata,
            message_count,
        }
    }
}

/// A metadata record: its name and key/value map.
type Metadata = (String, BTreeMap<String, String>);

/// Sorts `channels` by topic (then id) and returns the index of each id.
fn index(channels: &mut [ChannelInfo]) -> BTreeMap<u16, usize> {
    channels.sort_by(|a, b| (&a.topic, a.id).cmp(&(&b.topic, b.id)));
    channels
        .iter()
        .enumerate()
        .map(|(i, c)| (c.id, i))
        .collect()
}

/// One message of a bag, raw.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMessage<'a> {
    /// Its topic.
    pub channel: &'a ChannelInfo,
    /// MCAP sequence number.
    pub sequence: u32,
    /// When it was recorded (ns).
    pub log_time_ns: u64,
    /// When it was published (ns).
    pub publish_time_ns: u64,
    /// Its serialized bytes (CDR with the encapsulation header).
    pub data: Vec<u8>,
}

/// A decoded message with its times.
#[derive(Debug, Clone, PartialEq)]
pub struct Stamped<M> {
    /// When it was recorded (ns).
    pub log_time_ns: u64,
    /// When it was published (ns).
    pub publish_time_ns: u64,
    /// The message.
    pub msg: M,
}

#[derive(Debug)]
enum Source {
    /// Read through the chunk and message indexes.
    Indexed(Box<Summary>),
    /// Read by a sequential scan, in log-time order: a recovered bag, or a finished one
    /// with messages outside chunks (which no index reaches).
    Scanned(Vec<RawRecord>),
}

/// An MCAP bag read into memory, checked to be a rosbag2 (`ros2` profile) bag.
///
/// [`Bag::open`] needs a finished file (summary and footer) and reads messages through
/// the chunk and message indexes, the way Foxglove's indexed reader does.
/// [`Bag::recover`] reads an unfinished one: see there.
#[derive(Debug)]
pub struct Bag {
    path: PathBuf,
    bytes: Vec<u8>,
    library: String,
    channels: Vec<ChannelInfo>,
    by_id: BTreeMap<u16, usize>,
    metadata: Vec<Metadata>,
    source: Source,
    recovery: Option<Recovery>,
}

impl Bag {
    /// The bag file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The MCAP profile (always `ros2`: other profiles are refused).
    pub fn profile(&self) -> &str {
        PROFILE
    }

    /// The library string of the writer that made the bag.
    pub fn library(&self) -> &str {
        &self.library
    }

    /// `Some` for a bag read with [`Bag::recover`]: how much was read.
    pub fn recovery(&self) -> Option<&Recovery> {
        self.recovery.as_ref()
    }

    /// The bag file's size (bytes).
    pub fn size_bytes(&self) -> u64 {
        self.bytes.len() as u64
    }

    /// The chunks' compression (`zstd`, `lz4`, `""` for none) and how many chunks use
    /// each, from the chunk indexes; `None` for a bag read by a sequential scan (a
    /// recovered bag), which has no index to say it.
    pub fn chunk_compression(&self) -> Option<BTreeMap<String, usize>> {
        match &self.source {
            Source::Indexed(summary) => {
                let mut out = BTreeMap::new();
                for c in &summary.chunk_indexes {
                    *out.entry(c.compression.clone()).or_default() += 1;
                }
                Some(out)
            }
            Source::Scanned(_) => None,
        }
    }

    /// Every channel, sorted by topic.
    pub fn channels(&self) -> &[ChannelInfo] {
        &self.channels
    }

    /// The channel of `topic` (the first, if the bag has several for it).
    pub fn channel(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.iter().find(|c| c.topic == topic)
    }

    /// Every metadata record, (name, key/value map), in file order.
    pub fn metadata(&self) -> &[(String, BTreeMap<String, String>)] {
        &self.metadata
    }

    /// The run parameters (metadata record `hcas_run`, see [`crate::run_info`]); `None`
    /// if the bag has no such record, an error if a key is missing or bad.
    pub fn run_info(&self) -> Result<Option<RunInfo>> {
        match self.metadata.iter().rev().find(|(n, _)| n == RUN_METADATA) {
            None => Ok(None),
            Some((_, map)) => {
                RunInfo::from_metadata(map)
                    .map(Some)
                    .map_err(|problem| BagError::Metadata {
                        path: self.path.clone(),
                        record: RUN_METADATA.into(),
                        problem,
                    })
            }
        }
    }

    /// Every message of the bag (of `topics` only, when given), in log-time order
    /// (ties in file order). A topic not in the bag is an error.
    pub fn messages(&self, topics: Option<&[&str]>) -> Result<Messages<'_>> {
        let wanted: Option<BTreeSet<u16>> = match topics {
            None => None,
            Some(list) => {
                let mut ids = BTreeSet::new();
                for t in list {
                    let found: Vec<u16> = self
                        .channels
                        .iter()
                        .filter(|c| c.topic == *t)
                        .map(|c| c.id)
                        .collect();
                    if found.is_empty() {
                        return Err(self.no_topic(t));
                    }
                    ids.extend(found);
                }
                Some(ids)
            }
        };
        let inner = match &self.source {
            Source::Indexed(summary) => {
                Inner::Indexed(Box::new(self.indexed_reader(summary, topics)?))
            }
            Source::Scanned(records) => Inner::Scanned(records.iter()),
        };
        Ok(Messages {
            bag: self,
            inner,
            wanted,
            failed: false,
        })
    }

    /// Every message on `topic`, decoded as `M`, in log-time order.
    ///
    /// Checks first that the topic exists, that its schema is a type this build knows
    /// ([`crate::KNOWN_TYPES`]: [`BagError::UnknownSchema`] otherwise), that it is `M`
    /// ([`BagError::TypeMismatch`]), that its `ros2msg` text describes the same fields as
    /// `M`'s definition ([`BagError::SchemaMismatch`]) and that messages are `cdr`.
    pub fn decode<M: RosMessage>(&self, topic: &str) -> Result<Vec<Stamped<M>>> {
        let channel = self.channel(topic).ok_or_else(|| self.no_topic(topic))?;
        self.check_channel::<M>(channel)?;
        // The count is the summary's: a hint only, never more than the file could hold
        // at 16 bytes a message (a corrupted count reserved 130 MB).
        let hint = channel.message_count.min(self.bytes.len() as u64 / 16);
        let mut out = Vec::with_capacity(hint as usize);
        for m in self.messages(Some(&[topic]))? {
            let m = m?;
            if m.channel.type_name != M::TYPE_NAME {
                self.check_channel::<M>(m.channel)?;
            }
            let msg =
                hcas_msgs::cdr::from_bytes::<M>(&m.data).map_err(|source| BagError::Decode {
                    path: self.path.clone(),
                    topic: topic.to_string(),
                    log_time_ns: m.log_time_ns,
                    source,
                })?;
            out.push(Stamped {
                log_time_ns: m.log_time_ns,
                publish_time_ns: m.publish_time_ns,
                msg,
            });
        }
        Ok(out)
    }

    /// Topics whose name matches `pred`, sorted.
    pub fn topics_where(&self, pred: impl Fn(&str) -> bool) -> Vec<&str> {
        let mut t: Vec<&str> = self
            .channels
            .iter()
            .map(|c| c.topic.as_str())
            .filter(|t| pred(t))
            .collect();
        t.dedup();
        t
    }

    fn check_channel<M: RosMessage>(&self, c: &ChannelInfo) -> Result<()> {
        let Some(known) = known_type(&c.type_name) else {
            return Err(BagError::UnknownSchema {
                path: self.path.clone(),
                topic: c.topic.clone(),
                schema: c.type_name.clone(),
                known: known_names(),
            });
        };
        if known.type_name != M::TYPE_NAME {
            return Err(BagError::TypeMismatch {
                path: self.path.clone(),
                topic: c.topic.clone(),
                found: c.type_name.clone(),
                expected: M::TYPE_NAME,
            });
        }
        if c.schema_encoding != SCHEMA_ENCODING {
            return Err(malformed(
                &self.path,
                format!(
                    "topic {}: schema encoding {:?}, expected {SCHEMA_ENCODING:?}",
                    c.topic, c.schema_encoding
                ),
            ));
        }
        if c.message_encoding != MESSAGE_ENCODING {
            return Err(malformed(
                &self.path,
                format!(
                    "topic {}: message encoding {:?}, expected {MESSAGE_ENCODING:?}",
                    c.topic, c.message_encoding
                ),
            ));
        }
        if let Some((line, found, expected)) = first_difference(&c.definition, M::DEFINITION) {
            return Err(BagError::SchemaMismatch {
                path: self.path.clone(),
                topic: c.topic.clone(),
                schema: c.type_name.clone(),
                difference: format!("at line {line}: bag has {found:?}, expected {expected:?}"),
            });
        }
        Ok(())
    }

    fn no_topic(&self, topic: &str) -> BagError {
        BagError::NoTopic {
            path: self.path.clone(),
            topic: topic.to_string(),
            available: self
                .channels
                .iter()
                .map(|c| c.topic.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        }
    }
}

enum Inner<'a> {
    Indexed(Box<IndexedReader>),
    Scanned(std::slice::Iter<'a, RawRecord>),
}

/// The messages of a bag in log-time order, from [`Bag::messages`]. After an error the
/// iterator ends.
pub struct Messages<'a> {
    bag: &'a Bag,
    inner: Inner<'a>,
    wanted: Option<BTreeSet<u16>>,
    failed: bool,
}

impl std::fmt::Debug for Messages<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Messages")
            .field("bag", &self.bag.path)
            .finish_non_exhaustive()
    }
}

impl<'a> Iterator for Messages<'a> {
    type Item = Result<BagMessage<'a>>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let bag = self.bag;
        let item = match &mut self.inner {
            Inner::Scanned(iter) => loop {
                let r = iter.next()?;
                let channel = &bag.channels[r.channel];
                if self.wanted.as_ref().is_none_or(|w| w.contains(&channel.id)) {
                    break Ok(BagMessage {
                        channel,
                        sequence: r.sequence,
                        log_time_ns: r.log_time_ns,
                        publish_time_ns: r.publish_time_ns,
                        data: r.data.clone(),
                    });
                }
            },
            Inner::Indexed(reader) => indexed::next(bag, reader)?,
        };
        if item.is_err() {
            self.failed = true;
        }
        Some(item)
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|source| BagError::Io {
        path: path.to_path_buf(),
        action: "read the bag",
        source,
    })
}

/// Checks the magic and the header record; returns the library string.
fn check_header(path: &Path, bytes: &[u8]) -> Result<String> {
    if !bytes.starts_with(MAGIC) {
        let found = if bytes.is_empty() {
            "an empty file".to_string()
        } else {
            bytes
                .iter()
                .take(8)
                .map(|b| format!("{b:02X}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        return Err(BagError::NotMcap {
            path: path.to_path_buf(),
            found,
        });
    }
    let after_magic = &bytes[MAGIC.len()..];
    lengths::check_records(
        after_magic
            .get(..after_magic.len().min(1 << 16))
            .unwrap_or_default(),
    )
    .map_err(|problem| malformed(path, problem))?;
    let mut reader = LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into())
        .map_err(|source| BagError::Mcap {
            path: path.to_path_buf(),
            context: "reading the header record".into(),
            source,
        })?;
    match reader.next() {
        Some(Ok(Record::Header(h))) => {
            if h.profile != PROFILE {
                return Err(BagError::Profile {
                    path: path.to_path_buf(),
                    found: h.profile,
                });
            }
            Ok(h.library)
        }
        Some(Ok(other)) => Err(malformed(
            path,
            format!(
                "the first record has opcode {:#04x}, expected the header (0x01)",
                other.opcode()
            ),
        )),
        Some(Err(source)) => Err(BagError::Mcap {
            path: path.to_path_buf(),
            context: "reading the header record".into(),
            source,
        }),
        None => Err(BagError::Unfinished {
            path: path.to_path_buf(),
            detail: "the file ends after the magic, before the header record".into(),
        }),
    }
}

fn malformed(path: &Path, problem: String) -> BagError {
    BagError::Malformed {
        path: path.to_path_buf(),
        problem,
    }
}
