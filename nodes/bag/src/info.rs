//! What a bag holds, as `ros2 bag info` prints it ([`BagInfo`]), and a finished,
//! indexed copy of a bag ([`write_copy`]: `hcas bag recover`, what `mcap recover` does).

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use crate::error::Result;
use crate::read::Bag;
use crate::write::{BagOptions, BagSummary, BagWriter};

/// One topic of a [`BagInfo`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// The topic name.
    pub topic: String,
    /// The ROS 2 type (`pkg/msg/Type`).
    pub type_name: String,
    /// Messages read on it.
    pub count: u64,
    /// `cdr` in rosbag2 bags.
    pub serialization: String,
}

/// What `ros2 bag info` says of a bag, counted from the messages themselves (so a
/// recovered bag's figures are those of what was read).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagInfo {
    /// The file's name.
    pub file: String,
    /// Its size (bytes).
    pub size_bytes: u64,
    /// The writer's library string.
    pub library: String,
    /// First and last log time (ns since the epoch; hcas bags are stamped in sim time,
    /// step k at k·T); `None` without messages.
    pub log_time_range_ns: Option<(u64, u64)>,
    /// Messages in all.
    pub messages: u64,
    /// By topic, sorted.
    pub topics: Vec<TopicInfo>,
    /// Chunk compression → chunks (`None`: not indexed, a recovered bag).
    pub compression: Option<BTreeMap<String, usize>>,
    /// Metadata records by name, in file order.
    pub metadata: Vec<String>,
    /// For a recovered bag: complete chunks read and why reading stopped early.
    pub recovered: Option<(usize, Option<String>)>,
}

impl BagInfo {
    /// Reads every message of `bag` once.
    pub fn of(bag: &Bag) -> Result<Self> {
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        let mut range: Option<(u64, u64)> = None;
        let mut messages = 0u64;
        for m in bag.messages(None)? {
            let m = m?;
            *counts.entry(m.channel.id).or_default() += 1;
            messages += 1;
            let t = m.log_time_ns;
            range = Some(range.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        }
        let topics = bag
            .channels()
            .iter()
            .map(|c| TopicInfo {
                topic: c.topic.clone(),
                type_name: c.type_name.clone(),
                count: counts.get(&c.id).copied().unwrap_or(0),
                serialization: c.message_encoding.clone(),
            })
            .collect();
        Ok(Self {
            file: bag.path().file_name().map_or_else(
                || bag.path().display().to_string(),
                |n| n.to_string_lossy().into(),
            ),
            size_bytes: bag.size_bytes(),
            library: bag.library().to_string(),
            log_time_range_ns: range,
            messages,
            topics,
            compression: bag.chunk_compression(),
            metadata: bag.metadata().iter().map(|(n, _)| n.clone()).collect(),
            recovered: bag.recovery().map(|r| (r.chunks, r.stopped_by.clone())),
        })
    }
}

/// `bytes` as `ros2 bag info` writes sizes: `1.7 MiB`, `512 B`.
fn size(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[unit])
    }
}

/// `ns` since the epoch as `seconds.nanoseconds`.
fn stamp(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

impl fmt::Display for BagInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "Files:             {}", self.file)?;
        writeln!(f, "Bag size:          {}", size(self.size_bytes))?;
        writeln!(f, "Storage id:        mcap")?;
        writeln!(f, "Written by:        {}", self.library)?;
        match self.log_time_range_ns {
            Some((start, end)) => {
                writeln!(f, "Duration:          {}s", stamp(end - start))?;
                writeln!(f, "Start:             {} (log time, s)", stamp(start))?;
                writeln!(f, "End:               {} (log time, s)", stamp(end))?;
            }
            None => writeln!(f, "Duration:          0s (no messages)")?,
        }
        writeln!(f, "Messages:          {}", self.messages)?;
        let compression = match &self.compression {
            None => "not indexed (a recovered bag)".to_string(),
            Some(c) if c.is_empty() => "no chunks".to_string(),
            Some(c) => c
                .iter()
                .map(|(kind, n)| {
                    let kind = if kind.is_empty() { "none" } else { kind };
                    format!("{kind} ({n} chunks)")
                })
                .collect::<Vec<_>>()
                .join(", "),
        };
        writeln!(f, "Compression:       {compression}")?;
        if let Some((chunks, stopped)) = &self.recovered {
            writeln!(
                f,
                "Recovered:         {chunks} complete chunks{}",
                stopped
                    .as_deref()
                    .map_or_else(String::new, |why| format!("; reading stopped at {why}"))
            )?;
        }
        if !self.metadata.is_empty() {
            writeln!(f, "Metadata:          {}", self.metadata.join(", "))?;
        }
        for (i, t) in self.topics.iter().enumerate() {
            writeln!(
                f,
                "{}Topic: {} | Type: {} | Count: {} | Serialization Format: {}",
                if i == 0 {
                    "Topic information: "
                } else {
                    "                   "
                },
                t.topic,
                t.type_name,
                t.count,
                t.serialization
            )?;
        }
        Ok(())
    }
}

/// Writes a finished, indexed copy of `bag` to `out` (which must not exist): its
/// metadata records first, then every channel with its schema and metadata and every
/// message in log-time order, in chunks as `options` says, with message and chunk
/// indexes, statistics and a summary. Message sequence numbers are renumbered per
/// channel from 1; log and publish times and bytes are kept.
pub fn write_copy(bag: &Bag, out: &Path, options: BagOptions) -> Result<BagSummary> {
    let mut w = BagWriter::create_new(out, options)?;
    for (name, map) in bag.metadata() {
        w.write_metadata(name, map.clone())?;
    }
    let mut ids = BTreeMap::new();
    for c in bag.channels() {
        let id = w.add_channel_with_metadata(&c.topic, &c.type_name, &c.definition, &c.metadata)?;
        ids.insert(c.id, id);
    }
    for m in bag.messages(None)? {
        let m = m?;
        let id = ids[&m.channel.id];
        w.write_raw(id, m.log_time_ns, m.publish_time_ns, &m.data)?;
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_stamps_read_as_ros2_bag_info_writes_them() {
        assert_eq!(size(512), "512 B");
        assert_eq!(size(1536), "1.5 KiB");
        assert_eq!(size(183 * 1024 * 1024), "183.0 MiB");
        assert_eq!(stamp(500_100_000_000), "500.100000000");
        assert_eq!(stamp(7), "0.000000007");
    }
}
