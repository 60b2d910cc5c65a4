//! [`Bag`]: opens a rosbag2-style MCAP bag, lists its topics and reads its messages in
//! log-time order, raw or decoded into the hcas_msgs types.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use hcas_msgs::RosMessage;
use mcap::read::{parse_record, LinearReader, Options};
use mcap::records::{op, Record};
use mcap::sans_io::indexed_reader::{
    IndexedReadEvent, IndexedReader, IndexedReaderOptions, ReadOrder,
};
use mcap::sans_io::{LinearReadEvent, LinearReader as RecordReader, LinearReaderOptions};
use mcap::{McapError, Summary, MAGIC};

use crate::error::{BagError, Result};
use crate::qos::{QosDescription, QOS_METADATA_KEY};
use crate::run_info::{RunInfo, RUN_METADATA};
use crate::types::{first_difference, known_names, known_type};
use crate::write::{MESSAGE_ENCODING, PROFILE, SCHEMA_ENCODING};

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

/// How much of an unfinished bag [`Bag::recover`] read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recovery {
    /// Complete chunks read.
    pub chunks: usize,
    /// Messages read (from complete chunks, and any outside chunks).
    pub messages: usize,
    /// True if the file ended with its footer and end magic (nothing was lost).
    pub finished: bool,
    /// Why reading stopped before the end of the data section, if it did (the cut-off
    /// chunk of a killed recorder, for instance).
    pub stopped_by: Option<String>,
}

#[derive(Debug)]
struct RawRecord {
    channel: usize,
    sequence: u32,
    log_time_ns: u64,
    publish_time_ns: u64,
    data: Vec<u8>,
}

#[derive(Debug)]
enum Source {
    Indexed(Box<Summary>),
    Recovered(Vec<RawRecord>),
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
    metadata: Vec<(String, BTreeMap<String, String>)>,
    source: Source,
    recovery: Option<Recovery>,
}

impl Bag {
    /// Opens a finished bag: MCAP magic, header with profile `ros2`, footer, summary with
    /// schemas, channels, statistics, chunk and metadata indexes. A file without summary
    /// or footer is [`BagError::Unfinished`] (read it with [`Bag::recover`]).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let bytes = read_file(&path)?;
        Self::open_bytes(path, bytes)
    }

    /// [`Bag::open`] on a bag already in memory; `path` is the name errors give.
    pub fn open_bytes(path: impl Into<PathBuf>, bytes: Vec<u8>) -> Result<Self> {
        let path = path.into();
        let library = check_header(&path, &bytes)?;
        if bytes.len() < 2 * MAGIC.len() + 29 || !bytes.ends_with(MAGIC) {
            return Err(BagError::Unfinished {
                path,
                detail: "no footer and end magic".into(),
            });
        }
        let summary = match Summary::read(&bytes) {
            Ok(Some(s)) => s,
            Ok(None) => {
                return Err(BagError::Unfinished {
                    path,
                    detail: "the footer points to no summary section".into(),
                })
            }
            Err(source) => {
                return Err(BagError::Mcap {
                    path,
                    context: "reading the summary and footer".into(),
                    source,
                })
            }
        };
        let len = bytes.len() as u64;
        for c in &summary.chunk_indexes {
            if c.chunk_start_offset
                .checked_add(c.chunk_length)
                .is_none_or(|end| end > len)
            {
                return Err(malformed(
                    &path,
                    format!(
                        "a chunk index points to bytes {}+{} past the end of the {len}-byte file",
                        c.chunk_start_offset, c.chunk_length
                    ),
                ));
            }
        }
        let mut metadata = Vec::new();
        for m in &summary.metadata_indexes {
            if m.offset.checked_add(m.length).is_none_or(|end| end > len) {
                return Err(malformed(
                    &path,
                    format!(
                        "the index of metadata record {:?} points past the end of the file",
                        m.name
                    ),
                ));
            }
            let record = mcap::read::metadata(&bytes, m).map_err(|source| BagError::Mcap {
                path: path.clone(),
                context: format!("reading metadata record {:?}", m.name),
                source,
            })?;
            metadata.push((record.name, record.metadata));
        }
        let counts = summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        let mut channels: Vec<ChannelInfo> = summary
            .channels
            .values()
            .map(|c| {
                let (type_name, schema_encoding, definition) = match &c.schema {
                    Some(s) => (
                        s.name.clone(),
                        s.encoding.clone(),
                        String::from_utf8_lossy(&s.data).into_owned(),
                    ),
                    None => Default::default(),
                };
                ChannelInfo {
                    id: c.id,
                    topic: c.topic.clone(),
                    type_name,
                    schema_encoding,
                    definition,
                    message_encoding: c.message_encoding.clone(),
                    metadata: c.metadata.clone(),
                    message_count: counts.get(&c.id).copied().unwrap_or(0),
                }
            })
            .collect();
        channels.sort_by(|a, b| (&a.topic, a.id).cmp(&(&b.topic, b.id)));
        let by_id = channels
            .iter()
            .enumerate()
            .map(|(i, c)| (c.id, i))
            .collect();
        Ok(Self {
            path,
            bytes,
            library,
            channels,
            by_id,
            metadata,
            source: Source::Indexed(Box::new(summary)),
            recovery: None,
        })
    }

    /// Reads a bag that may be unfinished — the file a recorder killed with SIGKILL (or
    /// a crash, or a full disk) leaves — without its summary or indexes.
    ///
    /// How recovery works: the writer ([`crate::BagWriter`]) writes the header, schemas,
    /// channels and metadata records before any message that needs them, and closes
    /// each chunk (with its records' lengths and CRC filled in) and flushes it to the
    /// file at least once a second. This function scans the file sequentially from the
    /// start, record by record (the mcap crate's linear reader, end magic not required),
    /// decompresses each chunk record, and keeps the schemas, channels, messages and
    /// metadata of every chunk that decodes completely. It stops at the first record that
    /// is cut off or malformed — the chunk being written when the recorder died, whose
    /// length field is still a placeholder — and at the data-end record of a finished
    /// file. So everything but the last second (at most [`crate::BagOptions::max_unflushed`])
    /// comes back; [`Bag::recovery`] says how much and why reading stopped. The magic and
    /// the `ros2` profile are still required. Messages are then served in log-time order
    /// like those of [`Bag::open`].
    pub fn recover(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let bytes = read_file(&path)?;
        Self::recover_bytes(path, &bytes)
    }

    /// [`Bag::recover`] on a bag already in memory; `path` is the name errors give.
    pub fn recover_bytes(path: impl Into<PathBuf>, bytes: &[u8]) -> Result<Self> {
        let path = path.into();
        let library = check_header(&path, bytes)?;
        let mut scan = Scan::default();
        let (stopped_by, finished) = scan_records(bytes, &mut scan);
        let (channels, by_id, records) = scan.channels_and_messages();
        let recovery = Recovery {
            chunks: scan.chunks,
            messages: records.len(),
            finished,
            stopped_by,
        };
        Ok(Self {
            path,
            bytes: Vec::new(),
            library,
            channels,
            by_id,
            metadata: scan.metadata,
            source: Source::Recovered(records),
            recovery: Some(recovery),
        })
    }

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
                let mut options = IndexedReaderOptions::new().with_order(ReadOrder::LogTime);
                options.record_length_limit = Some(RECORD_LIMIT);
                if let Some(list) = topics {
                    options = options.include_topics(list.iter().map(|t| t.to_string()));
                }
                let reader =
                    IndexedReader::new_with_options(summary, options).map_err(|source| {
                        BagError::Mcap {
                            path: self.path.clone(),
                            context: "reading the chunk indexes".into(),
                            source,
                        }
                    })?;
                Inner::Indexed(Box::new(reader))
            }
            Source::Recovered(records) => Inner::Recovered(records.iter()),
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
        let mut out = Vec::with_capacity(channel.message_count.min(1 << 20) as usize);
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
    Recovered(std::slice::Iter<'a, RawRecord>),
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
            Inner::Recovered(iter) => loop {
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
            Inner::Indexed(reader) => next_indexed(bag, reader)?,
        };
        if item.is_err() {
            self.failed = true;
        }
        Some(item)
    }
}

fn next_indexed<'a>(bag: &'a Bag, reader: &mut IndexedReader) -> Option<Result<BagMessage<'a>>> {
    next_indexed_inner(bag, reader).transpose()
}

fn next_indexed_inner<'a>(
    bag: &'a Bag,
    reader: &mut IndexedReader,
) -> Result<Option<BagMessage<'a>>> {
    let mcap_err = |context: &str, source: McapError| BagError::Mcap {
        path: bag.path.clone(),
        context: context.to_string(),
        source,
    };
    loop {
        let request = match reader.next_event() {
            None => return Ok(None),
            Some(Err(e)) => return Err(mcap_err("reading a chunk", e)),
            Some(Ok(IndexedReadEvent::ReadChunkRequest { offset, length })) => (offset, length),
            Some(Ok(IndexedReadEvent::Message { header, data })) => {
                let Some(&i) = bag.by_id.get(&header.channel_id) else {
                    return Err(malformed(
                        &bag.path,
                        format!(
                            "a message refers to channel {}, which the summary does not list",
                            header.channel_id
                        ),
                    ));
                };
                return Ok(Some(BagMessage {
                    channel: &bag.channels[i],
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    data: data.to_vec(),
                }));
            }
        };
        let (offset, length) = request;
        let start = usize::try_from(offset).unwrap_or(usize::MAX);
        let Some(slice) = start
            .checked_add(length)
            .and_then(|end| bag.bytes.get(start..end))
        else {
            return Err(malformed(
                &bag.path,
                format!("a chunk index points to bytes {offset}+{length} outside the file"),
            ));
        };
        reader
            .insert_chunk_record_data(offset, slice)
            .map_err(|e| mcap_err("decompressing a chunk", e))?;
    }
}

/// Accumulates the records of a sequential scan.
#[derive(Default)]
struct Scan {
    schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, ChannelInfo>,
    messages: Vec<(u16, u32, u64, u64, Vec<u8>)>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
    chunks: usize,
}

impl Scan {
    /// Adds one record; `outer` holds what earlier (complete) chunks defined.
    fn add(&mut self, outer: &Scan, record: Record<'_>) -> Result<(), McapError> {
        match record {
            Record::Schema { header, data } => {
                if header.id == 0 {
                    return Err(McapError::InvalidSchemaId);
                }
                self.schemas
                    .insert(header.id, (header.name, header.encoding, data.into_owned()));
            }
            Record::Channel(c) => {
                let schema = self
                    .schemas
                    .get(&c.schema_id)
                    .or_else(|| outer.schemas.get(&c.schema_id));
                let (type_name, schema_encoding, definition) = match (c.schema_id, schema) {
                    (0, _) => Default::default(),
                    (_, Some((n, e, d))) => (
                        n.clone(),
                        e.clone(),
                        String::from_utf8_lossy(d).into_owned(),
                    ),
                    (id, None) => return Err(McapError::UnknownSchema(c.topic, id)),
                };
                self.channels.insert(
                    c.id,
                    ChannelInfo {
                        id: c.id,
                        topic: c.topic,
                        type_name,
                        schema_encoding,
                        definition,
                        message_encoding: c.message_encoding,
                        metadata: c.metadata,
                        message_count: 0,
                    },
                );
            }
            Record::Message { header, data } => {
                let known = self.channels.contains_key(&header.channel_id)
                    || outer.channels.contains_key(&header.channel_id);
                if !known {
                    return Err(McapError::UnknownChannel(
                        header.sequence,
                        header.channel_id,
                    ));
                }
                self.messages.push((
                    header.channel_id,
                    header.sequence,
                    header.log_time,
                    header.publish_time,
                    data.into_owned(),
                ));
            }
            Record::Metadata(m) => self.metadata.push((m.name, m.metadata)),
            _ => {}
        }
        Ok(())
    }

    fn merge(&mut self, other: Scan) {
        self.schemas.extend(other.schemas);
        for (id, c) in other.channels {
            self.channels.entry(id).or_insert(c);
        }
        self.messages.extend(other.messages);
        self.metadata.extend(other.metadata);
    }

    #[allow(clippy::type_complexity)]
    fn channels_and_messages(
        &mut self,
    ) -> (Vec<ChannelInfo>, BTreeMap<u16, usize>, Vec<RawRecord>) {
        let mut channels: Vec<ChannelInfo> =
            std::mem::take(&mut self.channels).into_values().collect();
        for (id, ..) in &self.messages {
            if let Some(c) = channels.iter_mut().find(|c| c.id == *id) {
                c.message_count += 1;
            }
        }
        channels.sort_by(|a, b| (&a.topic, a.id).cmp(&(&b.topic, b.id)));
        let by_id: BTreeMap<u16, usize> = channels
            .iter()
            .enumerate()
            .map(|(i, c)| (c.id, i))
            .collect();
        let mut records: Vec<RawRecord> = std::mem::take(&mut self.messages)
            .into_iter()
            .map(
                |(id, sequence, log_time_ns, publish_time_ns, data)| RawRecord {
                    channel: by_id[&id],
                    sequence,
                    log_time_ns,
                    publish_time_ns,
                    data,
                },
            )
            .collect();
        records.sort_by_key(|r| r.log_time_ns);
        (channels, by_id, records)
    }
}

/// Feeds `input` to a sans-I/O record reader, calling `on_record(opcode, body)` for each
/// record until it returns `Ok(false)`, the input ends, or an error.
fn drive(
    reader: &mut RecordReader,
    mut input: &[u8],
    mut on_record: impl FnMut(u8, &[u8]) -> Result<bool, McapError>,
) -> Result<(), McapError> {
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(input.len());
                reader.insert(n).copy_from_slice(&input[..n]);
                reader.notify_read(n);
                input = &input[n..];
            }
            LinearReadEvent::Record { opcode, data } => {
                if !on_record(opcode, data)? {
                    return Ok(());
                }
            }
        }
    }
    Ok(())
}

/// The sequential scan of [`Bag::recover`]: every record of the data section, each chunk
/// decompressed (CRC checked, record lengths bounded) and kept only if it decodes
/// completely. Returns why it stopped early (if it did) and whether the data section
/// ended with its data-end record and the file with its end magic.
fn scan_records(bytes: &[u8], scan: &mut Scan) -> (Option<String>, bool) {
    let limit = RECORD_LIMIT.min(bytes.len().max(1));
    let mut outer = RecordReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_emit_chunks(true)
            .with_record_length_limit(limit),
    );
    let mut index = 0usize;
    let mut finished = false;
    let mut stopped_by = None;
    let result = drive(&mut outer, bytes, |opcode, body| {
        index += 1;
        match opcode {
            op::DATA_END => {
                finished = bytes.ends_with(MAGIC);
                return Ok(false);
            }
            op::CHUNK => {
                // The chunk record again, through a reader that decompresses it.
                let mut record = Vec::with_capacity(9 + body.len());
                record.push(op::CHUNK);
                record.extend_from_slice(&(body.len() as u64).to_le_bytes());
                record.extend_from_slice(body);
                let mut inner = RecordReader::new_with_options(
                    LinearReaderOptions::default()
                        .with_skip_start_magic(true)
                        .with_skip_end_magic(true)
                        .with_validate_chunk_crcs(true)
                        .with_record_length_limit(RECORD_LIMIT),
                );
                let mut chunk = Scan::default();
                let done = drive(&mut inner, &record, |op, data| {
                    chunk.add(scan, parse_record(op, data)?)?;
                    Ok(true)
                });
                if let Err(e) = done {
                    stopped_by = Some(format!("record {index} (a chunk): {e}"));
                    return Ok(false);
                }
                scan.merge(chunk);
                scan.chunks += 1;
            }
            _ => {
                let mut one = Scan::default();
                let added = parse_record(opcode, body).and_then(|r| one.add(scan, r));
                if let Err(e) = added {
                    stopped_by = Some(format!("record {index}: {e}"));
                    return Ok(false);
                }
                scan.merge(one);
            }
        }
        Ok(true)
    });
    if let Err(e) = result {
        stopped_by.get_or_insert(format!("after record {index}: {e}"));
    }
    (stopped_by, finished)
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
