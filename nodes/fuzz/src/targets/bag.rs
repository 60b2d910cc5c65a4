//! `bag`: the bag reader ([`Bag::open_bytes`], indexed) and recovery
//! ([`Bag::recover_bytes`], a sequential scan), then everything `hcas report` reads
//! (every message, the run record, [`report`]), on mutated copies of the first 40 ms
//! (log time) of `bags/paper-sample.mcap` (every topic, schema, QoS and the run record,
//! rewritten by [`BagWriter`] in 32 KiB chunks, 355 kB: a case of the whole 1.7 MB bag
//! took 20 ms): flipped bits, bytes and 32-bit fields set, cuts,
//! deletions, insertions and spliced ranges, placed anywhere, in the header and first
//! records, or in the summary and footer. Half the cases then rewrite the data and
//! summary section CRCs the mutation broke, so that the reader gets past its CRC
//! check and parses the damaged records (chunk CRCs cover only decompressed data:
//! a mutated chunk header gets through as it is).
//!
//! Property: `Ok` or a [`hcas_bag::BagError`], never a panic or a hang; a recovered
//! bag never holds more messages than the seed. Bound: 32 MiB a case. A chunk's
//! declared decompressed size, which its CRC does not cover, is checked against what
//! its records decompress to (streamed into a fixed buffer) before a reader reserves
//! it, so a shifted or flipped chunk header no longer reserves up to the reader's
//! 512 MiB record limit; the copies of the bag, the decompressed chunks and the
//! report's frames take under 16 MiB.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use hcas_bag::{report, Bag, BagOptions, BagWriter};
use proptest::collection::vec;
use proptest::prelude::*;

use crate::gen::{apply, mutation, Mutation, SAMPLE_BAG};
use crate::Target;

pub(super) const TARGET: Target = Target {
    name: "bag",
    about: "bag open and recovery, then a report: mutated bags/paper-sample.mcap",
    max_case_bytes: 32 << 20,
    drive: |runner, guard| crate::drive(runner, guard, input(), check),
};

/// Where the mutations of a case fall.
#[derive(Debug, Clone, Copy)]
pub enum Region {
    /// Anywhere.
    All,
    /// The first 4 KiB: magic, header, schemas, channels, first chunk.
    Start,
    /// The last 64 KiB: summary, indexes, statistics, footer.
    End,
}

/// The input of one case.
#[derive(Debug, Clone)]
pub struct Input {
    region: Region,
    mutations: Vec<Mutation>,
    fix_crcs: bool,
}

fn input() -> impl Strategy<Value = Input> {
    // Built here, before the first case, so that no case counts its cost.
    seed();
    let region = prop_oneof![Just(Region::All), Just(Region::Start), Just(Region::End)];
    (region, vec(mutation(), 1..4), any::<bool>()).prop_map(|(region, mutations, fix_crcs)| Input {
        region,
        mutations,
        fix_crcs,
    })
}

/// How much of the sample the seed bag keeps.
/// 40 ms of log time: the sample was recorded at about 75 steps/s, so its first
/// three steps or so (its whole recording spans 0.69 s).
const SEED_SPAN_NS: u64 = 40_000_000;

/// The seed bag and its message count: the sample's first [`SEED_SPAN_NS`].
fn seed() -> &'static (Vec<u8>, usize) {
    static SEED: OnceLock<(Vec<u8>, usize)> = OnceLock::new();
    SEED.get_or_init(|| {
        let sample = Bag::open_bytes("paper-sample.mcap", SAMPLE_BAG.to_vec()).expect("sample bag");
        let path = std::env::temp_dir().join(format!("hcas-fuzz-seed-{}.mcap", std::process::id()));
        let options = BagOptions {
            chunk_size_bytes: 32 * 1024,
            ..BagOptions::default()
        };
        let mut w = BagWriter::create(&path, options).expect("a bag in the temporary folder");
        if let Some(info) = sample.run_info().expect("the sample's run record") {
            w.write_run_info(&info).expect("run record written");
        }
        let mut ids = BTreeMap::new();
        for c in sample.channels() {
            let qos = c
                .qos()
                .expect("the sample's QoS")
                .into_iter()
                .next()
                .unwrap_or_default();
            let id = w
                .add_channel(&c.topic, &c.type_name, &c.definition, &qos)
                .expect("channel");
            ids.insert(c.topic.clone(), id);
        }
        let mut count = 0;
        let mut first = None;
        for m in sample.messages(None).expect("the sample's messages") {
            let m = m.expect("a sample message");
            let start = *first.get_or_insert(m.log_time_ns);
            if m.log_time_ns > start + SEED_SPAN_NS {
                break;
            }
            w.write_raw(
                ids[&m.channel.topic],
                m.log_time_ns,
                m.publish_time_ns,
                &m.data,
            )
            .expect("message written");
            count += 1;
        }
        let written = w.finish().expect("seed bag finished");
        let bytes = std::fs::read(&written.path).expect("seed bag read");
        let _ = std::fs::remove_file(&written.path);
        (bytes, count)
    })
}

fn check(input: &Input) -> Result<(), String> {
    let (seed, seed_messages) = seed();
    let mut bytes = seed.clone();
    for m in &input.mutations {
        match input.region {
            Region::All => apply(&mut bytes, 0, m),
            Region::End => {
                let from = bytes.len().saturating_sub(64 << 10);
                apply(&mut bytes, from, m);
            }
            Region::Start => {
                let cut = bytes.len().min(4096);
                let mut head = bytes[..cut].to_vec();
                apply(&mut head, 0, m);
                bytes.splice(..cut, head);
            }
        }
    }
    if input.fix_crcs {
        fix_crcs(&mut bytes);
    }
    if let Ok(bag) = Bag::open_bytes("fuzz.mcap", bytes.clone()) {
        read(&bag);
    }
    if let Ok(bag) = Bag::recover_bytes("fuzz.mcap", &bytes) {
        // Recovery reads an unfinished file as it stands, without the data section's
        // CRC: an edit can forge a record (a flipped opcode turns the message index
        // after a chunk into a message), one per edit at most.
        let n = read(&bag);
        let bound = *seed_messages + input.mutations.len();
        if n > bound {
            return Err(format!(
                "recovered {n} messages, the seed has {seed_messages} and {} edits were made",
                input.mutations.len()
            ));
        }
    }
    Ok(())
}

/// Reads what `hcas report` reads; the number of messages that came out.
fn read(bag: &Bag) -> usize {
    let mut n = 0;
    if let Ok(messages) = bag.messages(None) {
        for m in messages {
            if m.is_err() {
                break;
            }
            n += 1;
        }
    }
    let _ = bag.run_info();
    let _ = report(bag);
    n
}

const FOOTER_LEN: usize = 1 + 8 + 8 + 8 + 4;
const DATA_END_LEN: usize = 1 + 8 + 4;
const MAGIC_LEN: usize = 8;

/// Rewrites the footer's summary CRC and the data-end record's data section CRC to
/// match the bytes, where the footer and the summary start it names are still there.
fn fix_crcs(bytes: &mut [u8]) {
    let Some(footer) = bytes.len().checked_sub(MAGIC_LEN + FOOTER_LEN) else {
        return;
    };
    if bytes[footer] != 0x02 {
        return;
    }
    let u64_at =
        |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"));
    let summary_start = u64_at(bytes, footer + 9) as usize;
    let data_end = if summary_start == 0 {
        footer
    } else {
        summary_start
    };
    if summary_start != 0 && summary_start <= footer {
        let crc = crc32fast::hash(&bytes[summary_start..footer + 1 + 8 + 16]);
        bytes[footer + 25..footer + 29].copy_from_slice(&crc.to_le_bytes());
    }
    let Some(record) = data_end.checked_sub(DATA_END_LEN) else {
        return;
    };
    if record >= MAGIC_LEN && record + DATA_END_LEN <= bytes.len() && bytes[record] == 0x0F {
        let crc = crc32fast::hash(&bytes[..record]);
        bytes[record + 9..record + 13].copy_from_slice(&crc.to_le_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_is_a_bag_of_every_topic_of_the_sample() {
        let (bytes, count) = seed();
        let bag = Bag::open_bytes("seed.mcap", bytes.clone()).unwrap();
        let sample = Bag::open_bytes("paper-sample.mcap", SAMPLE_BAG.to_vec()).unwrap();
        assert_eq!(bag.channels().len(), sample.channels().len());
        assert!(bag.run_info().unwrap().is_some() && *count > 100);
        assert!(bytes.len() < SAMPLE_BAG.len() / 4, "{} bytes", bytes.len());
        let mut fixed = bytes.clone();
        fix_crcs(&mut fixed);
        assert!(&fixed == bytes, "fix_crcs computes other CRCs than mcap's");
    }

    #[test]
    fn rewriting_the_crcs_of_the_sample_changes_nothing() {
        let mut bytes = SAMPLE_BAG.to_vec();
        fix_crcs(&mut bytes);
        assert!(
            bytes == SAMPLE_BAG,
            "fix_crcs computes other CRCs than mcap's"
        );
    }

    #[test]
    fn rewritten_crcs_let_a_flipped_summary_byte_past_the_check() {
        let mut bytes = SAMPLE_BAG.to_vec();
        let at = bytes.len() - 100;
        bytes[at] ^= 0x01;
        assert!(Bag::open_bytes("x.mcap", bytes.clone())
            .unwrap_err()
            .to_string()
            .contains("CRC"));
        fix_crcs(&mut bytes);
        if let Err(e) = Bag::open_bytes("x.mcap", bytes) {
            assert!(!e.to_string().contains("CRC"), "{e}");
        }
    }

    #[test]
    fn a_corrupt_summary_length_with_good_crcs_is_an_error() {
        // A channel's metadata string length in the summary (its high byte set), the
        // CRCs rewritten: the summary parser reserved 1 GiB for it.
        let mut bytes = SAMPLE_BAG.to_vec();
        let at = bytes.len() - 10_945;
        bytes[at] = 64;
        fix_crcs(&mut bytes);
        let e = Bag::open_bytes("x.mcap", bytes).unwrap_err();
        assert!(e.to_string().contains("bytes at byte"), "{e}");
    }
}
