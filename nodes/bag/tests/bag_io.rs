//! Writing and reading bags: the rosbag2 layout, log-time order, typed decoding, the
//! errors on bad bags (never a panic), and recovery of an unfinished bag.

use std::path::{Path, PathBuf};

use hcas_bag::{Bag, BagError, BagOptions, BagWriter, QosDescription, RunInfo};
use hcas_msgs::msg::{ObstacleArray, State2D, UavState};
use hcas_msgs::rosgraph_msgs::msg::Clock;
use hcas_msgs::RosMessage;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hcas_bag_io_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn state(step: u64) -> UavState {
    UavState {
        uav_id: 1,
        step,
        pose: State2D {
            x: step as f64 * 1.9,
            y: -3.0,
            heading: 0.25,
        },
        speed: 19.0,
        heading_rate: 0.01 * step as f64,
        ..Default::default()
    }
}

fn info() -> RunInfo {
    RunInfo {
        scenario: "io".into(),
        seed: 3,
        policy: "hierarchical".into(),
        sensing: "deterministic".into(),
        radius_safe_m: 30.0,
        period_s: 0.1,
        steps: 199,
        uav_ids: vec![1],
        judge: None,
    }
}

/// 200 states and clocks in small chunks; returns the file's bytes.
fn write_bag(path: &Path, options: BagOptions) -> Vec<u8> {
    let mut w = BagWriter::create(path, options).unwrap();
    w.write_run_info(&info()).unwrap();
    let qos = QosDescription::default();
    for k in 0..200u64 {
        let t = k * 100_000_000;
        w.write("/clock", &qos, t, t, &Clock::default()).unwrap();
        w.write("/uav1/state", &qos, t + 5, t, &state(k)).unwrap();
    }
    let s = w.finish().unwrap();
    assert_eq!(s.messages, 400);
    assert_eq!((s.channels, s.schemas), (2, 2));
    assert!(s.chunks > 5, "{} chunks", s.chunks);
    assert_eq!(s.log_time_range_ns, Some((0, 199 * 100_000_000 + 5)));
    std::fs::read(path).unwrap()
}

fn small_chunks() -> BagOptions {
    BagOptions {
        chunk_size_bytes: 2_000,
        ..BagOptions::default()
    }
}

#[test]
fn written_bag_reads_back_in_log_time_order() {
    let path = tmp("round_trip.mcap");
    write_bag(&path, small_chunks());
    let bag = Bag::open(&path).unwrap();
    assert_eq!(bag.profile(), "ros2");
    assert!(bag.library().starts_with("hcas_bag "), "{}", bag.library());
    assert!(bag.recovery().is_none());
    let topics: Vec<_> = bag.channels().iter().map(|c| c.topic.as_str()).collect();
    assert_eq!(topics, ["/clock", "/uav1/state"]);
    let c = bag.channel("/uav1/state").unwrap();
    assert_eq!(c.type_name, "hcas_msgs/msg/UavState");
    assert_eq!(c.schema_encoding, "ros2msg");
    assert_eq!(c.message_encoding, "cdr");
    assert_eq!(c.definition, UavState::DEFINITION);
    assert_eq!(c.message_count, 200);
    assert_eq!(c.qos().unwrap(), vec![QosDescription::default()]);
    assert_eq!(bag.run_info().unwrap(), Some(info()));

    let states = bag.decode::<UavState>("/uav1/state").unwrap();
    assert_eq!(states.len(), 200);
    for (k, s) in states.iter().enumerate() {
        assert_eq!(s.msg, state(k as u64));
        assert_eq!(s.log_time_ns, k as u64 * 100_000_000 + 5);
        assert_eq!(s.publish_time_ns, k as u64 * 100_000_000);
    }
    let all: Vec<_> = bag.messages(None).unwrap().map(|m| m.unwrap()).collect();
    assert_eq!(all.len(), 400);
    assert!(all.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    assert_eq!(all[0].channel.topic, "/clock");
    assert_eq!(all[1].channel.topic, "/uav1/state");
}

#[test]
fn messages_written_out_of_order_come_back_sorted() {
    let path = tmp("unordered.mcap");
    let mut w = BagWriter::create(&path, small_chunks()).unwrap();
    let qos = QosDescription::default();
    for k in [5u64, 1, 4, 0, 3, 2] {
        w.write("/uav1/state", &qos, k * 10, k * 10, &state(k))
            .unwrap();
        w.flush().unwrap(); // one chunk each: chunks overlap in no particular order
    }
    w.finish().unwrap();
    for bag in [Bag::open(&path).unwrap(), Bag::recover(&path).unwrap()] {
        let steps: Vec<u64> = bag
            .decode::<UavState>("/uav1/state")
            .unwrap()
            .into_iter()
            .map(|s| s.msg.step)
            .collect();
        assert_eq!(steps, [0, 1, 2, 3, 4, 5]);
    }
}

#[test]
fn writer_refuses_a_topic_with_two_types_and_keeps_one_schema_per_type() {
    let path = tmp("types.mcap");
    let mut w = BagWriter::create(&path, BagOptions::default()).unwrap();
    let qos = QosDescription::default();
    w.write("/uav1/state", &qos, 0, 0, &state(0)).unwrap();
    w.write("/uav2/state", &qos, 0, 0, &state(0)).unwrap();
    let e = w
        .write("/uav1/state", &qos, 1, 1, &Clock::default())
        .unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("types.mcap") && text.contains("/uav1/state"),
        "{text}"
    );
    let e = w
        .add_channel("/x", UavState::TYPE_NAME, "float64 other", &qos)
        .unwrap_err();
    assert!(e.to_string().contains("another definition"), "{e}");
    let s = w.finish().unwrap();
    assert_eq!((s.channels, s.schemas), (2, 1));
}

#[test]
fn create_in_names_the_file_and_never_overwrites() {
    let dir = tmp("bags_dir");
    let _ = std::fs::remove_dir_all(&dir);
    let a = BagWriter::create_in(&dir, "paper", 7, BagOptions::default()).unwrap();
    let b = BagWriter::create_in(&dir, "paper", 7, BagOptions::default()).unwrap();
    let name_a = a.path().file_name().unwrap().to_str().unwrap().to_string();
    let name_b = b.path().file_name().unwrap().to_str().unwrap().to_string();
    assert!(
        name_a.starts_with("paper-7-") && name_a.ends_with("Z.mcap"),
        "{name_a}"
    );
    assert_ne!(name_a, name_b);
    a.finish().unwrap();
    b.finish().unwrap();
    assert!(Bag::open(dir.join(&name_a)).is_ok());
}

#[test]
fn dropping_an_unfinished_writer_finishes_the_file() {
    let path = tmp("dropped.mcap");
    {
        let mut w = BagWriter::create(&path, BagOptions::default()).unwrap();
        w.write("/uav1/state", &QosDescription::default(), 1, 1, &state(1))
            .unwrap();
    }
    let bag = Bag::open(&path).unwrap();
    assert_eq!(bag.decode::<UavState>("/uav1/state").unwrap().len(), 1);
}

fn assert_names_file(e: &BagError, path: &Path) {
    let text = e.to_string();
    assert!(
        text.contains(&path.display().to_string()),
        "error does not name {}: {text}",
        path.display()
    );
}

#[test]
fn truncated_bags_are_an_error_and_recover_every_complete_chunk() {
    let full_path = tmp("full.mcap");
    let bytes = write_bag(&full_path, small_chunks());
    let full = Bag::open(&full_path).unwrap();
    let total = full.decode::<UavState>("/uav1/state").unwrap();
    let cut_path = tmp("cut.mcap");
    let mut recovered_counts = Vec::new();
    // Offsets all through the file: in the header, in chunks, in the summary, the footer.
    let cuts: Vec<usize> = (0..40)
        .map(|i| i * bytes.len() / 40)
        .chain([1, 8, 9, 20, bytes.len() - 1, bytes.len() - 8])
        .collect();
    for cut in cuts {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let e = Bag::open(&cut_path).expect_err("a cut file must not open");
        assert_names_file(&e, &cut_path);
        if cut > 40 {
            assert!(
                matches!(e, BagError::Unfinished { .. }),
                "cut at {cut}: {e}"
            );
            assert!(e.to_string().contains("recover"), "{e}");
        }
        match Bag::recover(&cut_path) {
            Ok(bag) => {
                let r = bag.recovery().unwrap().clone();
                assert!(!r.finished, "cut at {cut}");
                let got = match bag.decode::<UavState>("/uav1/state") {
                    Ok(v) => v,
                    Err(BagError::NoTopic { .. }) => Vec::new(),
                    Err(e) => panic!("cut at {cut}: {e}"),
                };
                // A prefix of the run, in order, equal to what was written.
                assert_eq!(got[..], total[..got.len()], "cut at {cut}");
                recovered_counts.push((cut, got.len(), r.chunks));
                if got.len() > 5 {
                    assert_eq!(bag.run_info().unwrap(), Some(info()));
                }
            }
            Err(e) => {
                assert_names_file(&e, &cut_path);
                assert!(cut < 40, "cut at {cut}: {e}");
            }
        }
    }
    // The recovered part grows with the cut; a file cut in its summary loses nothing.
    recovered_counts.sort();
    assert!(recovered_counts.windows(2).all(|w| w[0].1 <= w[1].1));
    let (_, most, _) = recovered_counts.last().unwrap();
    assert_eq!(*most, 200);
    // A complete file recovers completely.
    let bag = Bag::recover(&full_path).unwrap();
    assert!(bag.recovery().unwrap().finished);
    assert_eq!(bag.decode::<UavState>("/uav1/state").unwrap(), total);
}

#[test]
fn wrong_profile_garbage_and_unknown_schemas_are_errors_naming_the_file() {
    // Wrong profile: an MCAP written by the mcap crate directly.
    let path = tmp("profile.mcap");
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        let mut w = mcap::WriteOptions::new().profile("ros1").create(f).unwrap();
        w.finish().unwrap();
    }
    for e in [
        Bag::open(&path).unwrap_err(),
        Bag::recover(&path).unwrap_err(),
    ] {
        assert!(
            matches!(&e, BagError::Profile { found, .. } if found == "ros1"),
            "{e}"
        );
        assert_names_file(&e, &path);
        assert!(e.to_string().contains("expected \"ros2\""), "{e}");
    }

    // Garbage and empty files.
    let path = tmp("garbage.mcap");
    for content in [&b""[..], b"hello world, this is not a bag", &[0u8; 4096]] {
        std::fs::write(&path, content).unwrap();
        for e in [
            Bag::open(&path).unwrap_err(),
            Bag::recover(&path).unwrap_err(),
        ] {
            assert!(matches!(e, BagError::NotMcap { .. }), "{e}");
            assert_names_file(&e, &path);
        }
    }
    // The magic followed by garbage.
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend((0..3000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8));
    std::fs::write(&path, &bytes).unwrap();
    for e in [
        Bag::open(&path).unwrap_err(),
        Bag::recover(&path).unwrap_err(),
    ] {
        assert_names_file(&e, &path);
    }
    let missing = tmp("does_not_exist.mcap");
    let e = Bag::open(&missing).unwrap_err();
    assert!(matches!(e, BagError::Io { .. }));
    assert_names_file(&e, &missing);

    // An unknown schema, and a known one asked for as another type.
    let path = tmp("unknown_schema.mcap");
    let mut w = BagWriter::create(&path, BagOptions::default()).unwrap();
    let qos = QosDescription::default();
    let id = w
        .add_channel("/odd", "odd_msgs/msg/Thing", "float64 x\n", &qos)
        .unwrap();
    w.write_raw(id, 0, 0, &[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
        .unwrap();
    w.write("/uav1/state", &qos, 0, 0, &state(0)).unwrap();
    w.finish().unwrap();
    let bag = Bag::open(&path).unwrap();
    assert_eq!(bag.channel("/odd").unwrap().type_name, "odd_msgs/msg/Thing");
    let e = bag.decode::<UavState>("/odd").unwrap_err();
    assert!(matches!(e, BagError::UnknownSchema { .. }), "{e}");
    assert!(e.to_string().contains("odd_msgs/msg/Thing"), "{e}");
    assert_names_file(&e, &path);
    let e = bag.decode::<ObstacleArray>("/uav1/state").unwrap_err();
    assert!(matches!(e, BagError::TypeMismatch { .. }), "{e}");
    let e = bag.decode::<UavState>("/nope").unwrap_err();
    assert!(matches!(e, BagError::NoTopic { .. }), "{e}");
    assert_names_file(&e, &path);
}

#[test]
fn a_changed_definition_or_bad_bytes_are_errors() {
    let path = tmp("changed_schema.mcap");
    let mut w = BagWriter::create(&path, BagOptions::default()).unwrap();
    let qos = QosDescription::default();
    let changed = UavState::DEFINITION.replacen("float64 speed", "float32 speed", 1);
    assert_ne!(changed, UavState::DEFINITION);
    let id = w
        .add_channel("/uav1/state", UavState::TYPE_NAME, &changed, &qos)
        .unwrap();
    let bytes = hcas_msgs::cdr::to_bytes(&state(0)).unwrap();
    w.write_raw(id, 0, 0, &bytes).unwrap();
    let id = w
        .add_channel("/x/state2d", State2D::TYPE_NAME, State2D::DEFINITION, &qos)
        .unwrap();
    w.write_raw(id, 7, 7, &[0, 1, 0, 0, 1, 2]).unwrap();
    w.finish().unwrap();
    let bag = Bag::open(&path).unwrap();
    let e = bag.decode::<UavState>("/uav1/state").unwrap_err();
    assert!(matches!(e, BagError::SchemaMismatch { .. }), "{e}");
    assert!(e.to_string().contains("float32 speed"), "{e}");
    let e = bag.decode::<State2D>("/x/state2d").unwrap_err();
    assert!(matches!(e, BagError::Decode { log_time_ns: 7, .. }), "{e}");
    assert_names_file(&e, &path);
}

/// A corruption of any single byte of a small bag gives a bag or an error, never a panic
/// (nor an abort on a huge allocation).
#[test]
fn corrupted_bytes_never_panic() {
    let path = tmp("flip_src.mcap");
    let mut w = BagWriter::create(
        &path,
        BagOptions {
            chunk_size_bytes: 300,
            ..BagOptions::default()
        },
    )
    .unwrap();
    w.write_run_info(&info()).unwrap();
    for k in 0..5u64 {
        w.write("/uav1/state", &QosDescription::default(), k, k, &state(k))
            .unwrap();
    }
    w.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.len() < 6000, "{} bytes", bytes.len());
    let flipped = tmp("flipped.mcap");
    for i in 0..bytes.len() {
        // Alternately the lowest bit and the whole byte.
        for mask in [if i % 2 == 0 { 0x01u8 } else { 0xff }] {
            let mut b = bytes.clone();
            b[i] ^= mask;
            let opened = Bag::open_bytes(&flipped, b.clone());
            for bag in [opened, Bag::recover_bytes(&flipped, &b)] {
                match bag {
                    Ok(bag) => {
                        let _ = bag.run_info();
                        let _ = bag.decode::<UavState>("/uav1/state");
                        if let Ok(m) = bag.messages(None) {
                            m.for_each(drop);
                        }
                        let _ = hcas_bag::report(&bag);
                    }
                    Err(e) => assert_names_file(&e, &flipped),
                }
            }
        }
    }
}

/// Data older than `max_unflushed` reaches the file while the writer is still open (what
/// a SIGKILLed recorder leaves), on the next write or on `flush_if_due`.
#[test]
fn old_data_is_flushed_to_the_file_while_recording() {
    let path = tmp("live.mcap");
    let options = BagOptions {
        max_unflushed: std::time::Duration::from_millis(200),
        ..BagOptions::default()
    };
    let mut w = BagWriter::create(&path, options).unwrap();
    w.write_run_info(&info()).unwrap();
    let qos = QosDescription::default();
    let on_disk = |path: &Path| -> Vec<u64> {
        Bag::recover(path)
            .unwrap()
            .decode::<UavState>("/uav1/state")
            .map(|v| v.into_iter().map(|s| s.msg.step).collect())
            .unwrap_or_default()
    };
    w.write("/uav1/state", &qos, 0, 0, &state(0)).unwrap();
    w.flush_if_due().unwrap();
    assert_eq!(
        on_disk(&path),
        Vec::<u64>::new(),
        "fresh data stays buffered"
    );
    std::thread::sleep(std::time::Duration::from_millis(250));
    w.flush_if_due().unwrap();
    assert_eq!(on_disk(&path), [0]);
    w.write("/uav1/state", &qos, 1, 1, &state(1)).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(250));
    // The next write closes the chunk holding step 1 first.
    w.write("/uav1/state", &qos, 2, 2, &state(2)).unwrap();
    assert_eq!(on_disk(&path), [0, 1]);
    assert!(Bag::open(&path).is_err(), "not finished yet");
    w.finish().unwrap();
    assert_eq!(on_disk(&path), [0, 1, 2]);
}

/// A flipped bit inside a message of a finished bag is caught by the chunk's CRC when
/// the bag is opened (it used to decode as another value and give a wrong table).
#[test]
fn a_flipped_bit_in_a_message_is_a_crc_error_at_open() {
    let path = tmp("crc_src.mcap");
    let bytes = write_bag(
        &path,
        BagOptions {
            zstd: false,
            ..small_chunks()
        },
    );
    let cdr = hcas_msgs::cdr::to_bytes(&state(100)).unwrap();
    let at = bytes
        .windows(cdr.len())
        .position(|w| w == cdr.as_slice())
        .expect("the uncompressed bag holds the message's bytes");
    // The lowest bit of pose.x's last byte: a value still finite and plausible.
    let mut b = bytes.clone();
    b[at + cdr.len() - 1 - 8 * 4] ^= 0x01;
    let flipped = tmp("crc_flipped.mcap");
    let e = Bag::open_bytes(&flipped, b).unwrap_err();
    assert_names_file(&e, &flipped);
    assert!(
        e.to_string()
            .contains("(the file is corrupted): its records' CRC is"),
        "{e}"
    );
    // The untouched bag opens.
    Bag::open_bytes(&path, bytes).unwrap();
}

/// A chunk header that declares more decompressed bytes than its records hold (a
/// field no CRC covers) is refused before any reader allocates that size: at open
/// (the data section's CRC unset, as a writer may leave it) and in recovery, which
/// stops there and says why.
#[test]
fn a_chunk_declaring_more_than_it_holds_is_refused_before_it_is_allocated() {
    let path = tmp("size_src.mcap");
    let mut b = write_bag(&path, small_chunks());
    // The first chunk record (opcode 0x06; each record is opcode, 8-byte length, body);
    // its body starts with 16 bytes of times, then the uncompressed size.
    let mut chunk = 8;
    while b[chunk] != 0x06 {
        chunk += 9 + u64::from_le_bytes(b[chunk + 1..chunk + 9].try_into().unwrap()) as usize;
    }
    let size_at = chunk + 9 + 16;
    let held = u64::from_le_bytes(b[size_at..size_at + 8].try_into().unwrap());
    b[size_at..size_at + 8].copy_from_slice(&(400u64 << 20).to_le_bytes());
    // DataEnd (0x0F, length 4, CRC): CRC 0, not checked.
    let data_end = b
        .windows(13)
        .rposition(|w| w[0] == 0x0F && w[1..9] == 4u64.to_le_bytes())
        .unwrap();
    b[data_end + 9..data_end + 13].copy_from_slice(&0u32.to_le_bytes());
    let expected = format!("it declares 419430400 decompressed bytes and holds {held}");
    let e = Bag::open_bytes(&path, b.clone()).unwrap_err();
    assert_names_file(&e, &path);
    assert!(
        e.to_string()
            .contains(&format!("chunk 1 (the file is corrupted): {expected}")),
        "{e}"
    );
    let recovered = Bag::recover_bytes(&path, &b).unwrap();
    let why = recovered.recovery().unwrap().stopped_by.as_deref().unwrap();
    assert!(why.contains(&expected), "{why}");
}

/// The sample bag of the repository.
fn sample() -> Vec<u8> {
    std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../bags/paper-sample.mcap"
    ))
    .unwrap()
}

#[test]
fn a_corrupt_length_prefix_is_an_error_not_a_gigabyte_reservation() {
    // The metadata record's map length at byte 82 set to 0x7fffffff: the mcap parser
    // reserved 2 GiB for the key that followed, at open and at recovery alike.
    let mut bytes = sample();
    bytes[82..86].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
    for e in [
        Bag::open_bytes("x.mcap", bytes.clone()).unwrap_err(),
        Bag::recover_bytes("x.mcap", &bytes).unwrap_err(),
    ] {
        assert!(
            matches!(&e, BagError::Malformed { problem, .. } if problem.contains("bytes at byte")),
            "{e}"
        );
    }
    // A channel's metadata string length in the summary (its high byte set): the CRC
    // check, now before the summary is parsed, refuses it.
    let mut bytes = sample();
    let at = bytes.len() - 10_945;
    bytes[at] = 64;
    let e = Bag::open_bytes("x.mcap", bytes.clone()).unwrap_err();
    assert!(e.to_string().contains("CRC"), "{e}");
    assert!(Bag::recover_bytes("x.mcap", &bytes).is_ok());
}
