//! Reading an unfinished bag (see [`Bag::recover`]) by a sequential scan of its
//! records.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::read::parse_record;
use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader as RecordReader, LinearReaderOptions};
use mcap::{McapError, MAGIC};

use super::{
    check_header, index, lengths, malformed, read_file, Bag, ChannelInfo, Source, RECORD_LIMIT,
};
use crate::error::Result;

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
pub(super) struct RawRecord {
    pub(super) channel: usize,
    pub(super) sequence: u32,
    pub(super) log_time_ns: u64,
    pub(super) publish_time_ns: u64,
    pub(super) data: Vec<u8>,
}

impl Bag {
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
            source: Source::Scanned(records),
            recovery: Some(recovery),
        })
    }
}

/// Every message of a finished bag by a sequential scan, in log-time order (ties in
/// file order), each referring to its channel in `by_id` (the summary's): how a bag
/// with messages outside chunks is read, since no index reaches those.
pub(super) fn scan_messages(
    path: &Path,
    bytes: &[u8],
    by_id: &BTreeMap<u16, usize>,
) -> Result<Vec<RawRecord>> {
    let mut scan = Scan::default();
    let (stopped_by, _) = scan_records(bytes, &mut scan);
    if let Some(why) = stopped_by {
        return Err(malformed(
            path,
            format!("reading its messages in file order, stopped at {why}"),
        ));
    }
    let (channels, _, records) = scan.channels_and_messages();
    records
        .into_iter()
        .map(|r| {
            let id = channels[r.channel].id;
            match by_id.get(&id) {
                Some(&channel) => Ok(RawRecord { channel, ..r }),
                None => Err(malformed(
                    path,
                    format!("a message refers to channel {id}, which the summary does not list"),
                )),
            }
        })
        .collect()
}

/// Whether the data section holds message records outside chunks (an unchunked
/// MCAP): the chunk indexes do not reach them. Chunks are skipped, not decompressed.
pub(super) fn has_messages_outside_chunks(bytes: &[u8]) -> Result<bool, McapError> {
    let mut reader = RecordReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_record_length_limit(RECORD_LIMIT),
    );
    let mut found = false;
    drive(&mut reader, bytes, |opcode, _| {
        found |= opcode == op::MESSAGE;
        Ok(!found && opcode != op::DATA_END)
    })?;
    Ok(found)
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
                let schema = match (c.schema_id, schema) {
                    (0, _) => None,
                    (_, Some((n, e, d))) => Some((n.as_str(), e.as_str(), &d[..])),
                    (id, None) => return Err(McapError::UnknownSchema(c.topic, id)),
                };
                let channel =
                    ChannelInfo::new(c.id, c.topic, schema, c.message_encoding, c.metadata, 0);
                self.channels.insert(c.id, channel);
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
        let by_id = index(&mut channels);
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
pub(super) fn drive(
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
                // Its declared size first: the reader below allocates it.
                if let Err(problem) = super::chunk_size::check(body, RECORD_LIMIT) {
                    stopped_by = Some(format!("record {index} (a chunk): {problem}"));
                    return Ok(false);
                }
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
                let mut bad_length = None;
                let done = drive(&mut inner, &record, |op, data| {
                    if let Err(problem) = lengths::check(op, data) {
                        bad_length = Some(problem);
                        return Ok(false);
                    }
                    chunk.add(scan, parse_record(op, data)?)?;
                    Ok(true)
                });
                if let Some(e) = done.err().map(|e| e.to_string()).or(bad_length) {
                    stopped_by = Some(format!("record {index} (a chunk): {e}"));
                    return Ok(false);
                }
                scan.merge(chunk);
                scan.chunks += 1;
            }
            _ => {
                let mut one = Scan::default();
                if let Err(problem) = lengths::check(opcode, body) {
                    stopped_by = Some(format!("record {index}: {problem}"));
                    return Ok(false);
                }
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
