//! Reading a finished bag through its summary, chunk and message indexes, the way
//! Foxglove's indexed reader does.

use std::path::{Path, PathBuf};

use mcap::sans_io::indexed_reader::{
    IndexedReadEvent, IndexedReader, IndexedReaderOptions, ReadOrder,
};
use mcap::sans_io::{LinearReader, LinearReaderOptions};
use mcap::{McapError, Summary, MAGIC};

use super::{
    check_header, index, malformed, read_file, Bag, BagMessage, ChannelInfo, Metadata, Source,
    RECORD_LIMIT,
};
use crate::error::{BagError, Result};

impl Bag {
    /// Opens a finished bag: MCAP magic, header with profile `ros2`, footer, summary with
    /// schemas, channels, statistics, chunk and metadata indexes. A file without summary
    /// or footer is [`BagError::Unfinished`] (read it with [`Bag::recover`]). A bag with
    /// messages outside chunks (an unchunked MCAP, which no chunk index reaches) has its
    /// messages read by a sequential scan instead, in the same log-time order.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let bytes = read_file(&path)?;
        Self::open_bytes(path, bytes)
    }

    /// [`Bag::open`] on a bag already in memory; `path` is the name errors give.
    pub fn open_bytes(path: impl Into<PathBuf>, bytes: Vec<u8>) -> Result<Self> {
        let path = path.into();
        let library = check_header(&path, &bytes)?;
        check_finished(&path, &bytes)?;
        // CRCs before the summary is parsed: a flipped bit in a length there made the
        // parser reserve a gigabyte.
        check_crcs(&path, &bytes)?;
        let summary = read_summary(&path, &bytes)?;
        check_chunk_indexes(&path, &bytes, &summary)?;
        let metadata = metadata_records(&path, &bytes, &summary)?;
        let mut channels = channels_of(&summary);
        let by_id = index(&mut channels);
        let loose = super::recover::has_messages_outside_chunks(&bytes).map_err(|source| {
            BagError::Mcap {
                path: path.clone(),
                context: "reading its records".into(),
                source,
            }
        })?;
        let source = if loose {
            Source::Scanned(super::recover::scan_messages(&path, &bytes, &by_id)?)
        } else {
            Source::Indexed(Box::new(summary))
        };
        Ok(Self {
            path,
            bytes,
            library,
            channels,
            by_id,
            metadata,
            source,
            recovery: None,
        })
    }

    /// A reader of the messages (of `topics` only, when given) in log-time order.
    pub(super) fn indexed_reader(
        &self,
        summary: &Summary,
        topics: Option<&[&str]>,
    ) -> Result<IndexedReader> {
        let mut options = IndexedReaderOptions::new().with_order(ReadOrder::LogTime);
        options.record_length_limit = Some(RECORD_LIMIT);
        if let Some(list) = topics {
            options = options.include_topics(list.iter().map(|t| t.to_string()));
        }
        let reader =
            IndexedReader::new_with_options(summary, options).map_err(|source| BagError::Mcap {
                path: self.path.clone(),
                context: "reading the chunk indexes".into(),
                source,
            })?;
        Ok(reader)
    }
}

/// Every CRC the file carries, checked once at open: each chunk's (over its
/// decompressed records, streamed with its declared size checked: see
/// [`super::chunk_size`]), the data section's and the summary section's (those a
/// writer left 0 are not set). A flipped bit is an error naming the file, not a wrong
/// table.
fn check_crcs(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(RECORD_LIMIT),
    );
    let mut chunks = 0usize;
    let mut bad_chunk = None;
    let walked = super::recover::drive(&mut reader, bytes, |opcode, body| {
        if opcode != mcap::records::op::CHUNK {
            return Ok(true);
        }
        chunks += 1;
        match super::chunk_size::check(body, RECORD_LIMIT) {
            Ok(()) => Ok(true),
            Err(problem) => {
                bad_chunk = Some(problem);
                Ok(false)
            }
        }
    });
    if let Some(problem) = bad_chunk {
        return Err(malformed(
            path,
            format!("chunk {chunks} (the file is corrupted): {problem}"),
        ));
    }
    walked.map_err(|source| BagError::Mcap {
        path: path.to_path_buf(),
        context: "checking its CRCs (the file is corrupted)".into(),
        source,
    })
}

/// Whether the file ends with a footer and the end magic.
fn check_finished(path: &Path, bytes: &[u8]) -> Result<()> {
    if bytes.len() < 2 * MAGIC.len() + 29 || !bytes.ends_with(MAGIC) {
        return Err(BagError::Unfinished {
            path: path.to_path_buf(),
            detail: "no footer and end magic".into(),
        });
    }
    Ok(())
}

/// The summary section of a finished bag (after its footer and end magic, see
/// [`check_finished`]).
fn read_summary(path: &Path, bytes: &[u8]) -> Result<Summary> {
    let footer = bytes.len() - MAGIC.len() - 29;
    let summary_start =
        u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().expect("8 bytes"));
    if let Some(section) = usize::try_from(summary_start)
        .ok()
        .and_then(|s| bytes.get(s..footer))
    {
        super::lengths::check_records(section)
            .map_err(|problem| super::malformed(path, problem))?;
    }
    match Summary::read(bytes) {
        Ok(Some(s)) => Ok(s),
        Ok(None) => Err(BagError::Unfinished {
            path: path.to_path_buf(),
            detail: "the footer points to no summary section".into(),
        }),
        Err(source) => Err(BagError::Mcap {
            path: path.to_path_buf(),
            context: "reading the summary and footer".into(),
            source,
        }),
    }
}

/// Checks that every chunk index points inside the file, to a chunk record whose
/// decompressed size (checked by [`check_crcs`]) is the one the index declares: the
/// indexed reader allocates the index's size.
fn check_chunk_indexes(path: &Path, bytes: &[u8], summary: &Summary) -> Result<()> {
    let len = bytes.len() as u64;
    for c in &summary.chunk_indexes {
        if c.chunk_start_offset
            .checked_add(c.chunk_length)
            .is_none_or(|end| end > len)
        {
            return Err(malformed(
                path,
                format!(
                    "a chunk index points to bytes {}+{} past the end of the {len}-byte file",
                    c.chunk_start_offset, c.chunk_length
                ),
            ));
        }
        // The record: opcode, length (8 bytes), start and end time (16), then the size.
        let at = c.chunk_start_offset as usize;
        let record_size = bytes
            .get(at..at + 33)
            .filter(|r| r[0] == mcap::records::op::CHUNK)
            .map(|r| u64::from_le_bytes(r[25..33].try_into().expect("8 bytes")));
        if record_size != Some(c.uncompressed_size) {
            return Err(malformed(
                path,
                format!(
                    "the chunk index at byte {} declares {} decompressed bytes; the chunk {}",
                    c.chunk_start_offset,
                    c.uncompressed_size,
                    match record_size {
                        Some(n) => format!("holds {n}"),
                        None => "is not there".to_string(),
                    }
                ),
            ));
        }
    }
    Ok(())
}

/// Every metadata record the summary indexes, (name, key/value map), in index order.
fn metadata_records(path: &Path, bytes: &[u8], summary: &Summary) -> Result<Vec<Metadata>> {
    let len = bytes.len() as u64;
    let mut metadata = Vec::new();
    for m in &summary.metadata_indexes {
        if m.offset.checked_add(m.length).is_none_or(|end| end > len) {
            return Err(malformed(
                path,
                format!(
                    "the index of metadata record {:?} points past the end of the file",
                    m.name
                ),
            ));
        }
        let body = (m.offset as usize)
            .checked_add(9)
            .and_then(|b| bytes.get(b..(m.offset + m.length) as usize));
        if let Some(body) = body {
            super::lengths::check(mcap::records::op::METADATA, body)
                .map_err(|problem| malformed(path, problem))?;
        }
        let record = mcap::read::metadata(bytes, m).map_err(|source| BagError::Mcap {
            path: path.to_path_buf(),
            context: format!("reading metadata record {:?}", m.name),
            source,
        })?;
        metadata.push((record.name, record.metadata));
    }
    Ok(metadata)
}

/// The summary's channels, with their message counts from its statistics.
fn channels_of(summary: &Summary) -> Vec<ChannelInfo> {
    let counts = summary
        .stats
        .as_ref()
        .map(|s| s.channel_message_counts.clone())
        .unwrap_or_default();
    summary
        .channels
        .values()
        .map(|c| {
            ChannelInfo::new(
                c.id,
                c.topic.clone(),
                c.schema
                    .as_ref()
                    .map(|s| (s.name.as_str(), s.encoding.as_str(), &s.data[..])),
                c.message_encoding.clone(),
                c.metadata.clone(),
                counts.get(&c.id).copied().unwrap_or(0),
            )
        })
        .collect()
}

pub(super) fn next<'a>(bag: &'a Bag, reader: &mut IndexedReader) -> Option<Result<BagMessage<'a>>> {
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
