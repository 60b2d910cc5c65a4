//! A chunk's declared decompressed size checked against what its records truly
//! decompress to, streamed through the decompressor into a fixed buffer, before any
//! reader allocates that size.
//!
//! The mcap crate's readers reserve and zero a chunk's `uncompressed_size` before they
//! decompress it, and the chunk's CRC covers the records, not that field: one edited
//! header made a 32 KiB bag allocate up to the record limit. After [`check`] a chunk
//! is read into a buffer of the size it holds. Its CRC is checked in the same pass.

use std::io::Read;

/// Bytes decompressed at a time.
const BUFFER_BYTES: usize = 64 * 1024;

/// Checks one chunk record's body (MCAP specification: start and end time, declared
/// uncompressed size and CRC, compression, records): its records decompress (`""`,
/// `zstd` or `lz4`) to exactly the declared size, at most `limit` bytes, with the
/// declared CRC where it is not 0. The error says which field is wrong.
pub(super) fn check(body: &[u8], limit: usize) -> Result<(), String> {
    let u64_at = |at: usize| -> Option<u64> {
        Some(u64::from_le_bytes(body.get(at..at + 8)?.try_into().ok()?))
    };
    let u32_at = |at: usize| -> Option<u32> {
        Some(u32::from_le_bytes(body.get(at..at + 4)?.try_into().ok()?))
    };
    let short = || "the chunk is shorter than its header".to_string();
    let declared = u64_at(16).ok_or_else(short)?;
    let crc = u32_at(24).ok_or_else(short)?;
    let name_len = u32_at(28).ok_or_else(short)? as usize;
    let name = body
        .get(32..32usize.saturating_add(name_len))
        .ok_or_else(short)?;
    let compression =
        std::str::from_utf8(name).map_err(|_| "its compression name is not UTF-8".to_string())?;
    let records_at = 32 + name_len;
    let records_len = u64_at(records_at).ok_or_else(short)?;
    let records = usize::try_from(records_len)
        .ok()
        .and_then(|n| body.get(records_at + 8..(records_at + 8).checked_add(n)?))
        .ok_or_else(|| format!("its records length {records_len} runs past the chunk"))?;
    if declared > limit as u64 {
        return Err(format!(
            "it declares {declared} decompressed bytes, more than the reader's limit of {limit}"
        ));
    }
    let mut reader: Box<dyn Read> = match compression {
        "" => Box::new(records),
        "zstd" => Box::new(
            zstd::stream::read::Decoder::with_buffer(records)
                .map_err(|e| format!("its zstd records do not decompress: {e}"))?,
        ),
        "lz4" => Box::new(
            lz4::Decoder::new(records)
                .map_err(|e| format!("its lz4 records do not decompress: {e}"))?,
        ),
        other => return Err(format!("unknown compression {other:?}")),
    };
    let mut buffer = vec![0u8; BUFFER_BYTES];
    let mut held = 0u64;
    let mut hasher = crc32fast::Hasher::new();
    loop {
        let n = reader.read(&mut buffer).map_err(|e| {
            format!("its {compression} records do not decompress after {held} bytes: {e}")
        })?;
        if n == 0 {
            break;
        }
        held += n as u64;
        if held > declared {
            return Err(format!(
                "it declares {declared} decompressed bytes and holds more"
            ));
        }
        hasher.update(&buffer[..n]);
    }
    if held != declared {
        return Err(format!(
            "it declares {declared} decompressed bytes and holds {held}"
        ));
    }
    let actual = hasher.finalize();
    if crc != 0 && actual != crc {
        return Err(format!(
            "its records' CRC is {actual:#010x}, its header says {crc:#010x}"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chunk body around `records` (already compressed as `compression`) that
    /// declares `declared` bytes with `crc`.
    fn body(declared: u64, crc: u32, compression: &str, records: &[u8]) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(&1u64.to_le_bytes());
        b.extend_from_slice(&2u64.to_le_bytes());
        b.extend_from_slice(&declared.to_le_bytes());
        b.extend_from_slice(&crc.to_le_bytes());
        b.extend_from_slice(&(compression.len() as u32).to_le_bytes());
        b.extend_from_slice(compression.as_bytes());
        b.extend_from_slice(&(records.len() as u64).to_le_bytes());
        b.extend_from_slice(records);
        b
    }

    #[test]
    fn a_chunk_that_holds_its_declared_size_and_crc_passes() {
        let records = vec![7u8; 200_000];
        let crc = crc32fast::hash(&records);
        let zstd = zstd::encode_all(&records[..], 3).unwrap();
        for (name, data) in [("", records.clone()), ("zstd", zstd)] {
            check(&body(200_000, crc, name, &data), 1 << 20).unwrap();
            // CRC 0: not set.
            check(&body(200_000, 0, name, &data), 1 << 20).unwrap();
        }
    }

    #[test]
    fn a_size_or_crc_the_records_do_not_have_is_named() {
        let records = vec![7u8; 200_000];
        let crc = crc32fast::hash(&records);
        let zstd = zstd::encode_all(&records[..], 3).unwrap();
        let e = check(&body(400 << 20, crc, "zstd", &zstd), 512 << 20).unwrap_err();
        assert_eq!(
            e,
            "it declares 419430400 decompressed bytes and holds 200000"
        );
        let e = check(&body(1000, crc, "zstd", &zstd), 512 << 20).unwrap_err();
        assert_eq!(e, "it declares 1000 decompressed bytes and holds more");
        let e = check(&body(200_000, crc ^ 1, "", &records), 512 << 20).unwrap_err();
        assert!(e.starts_with("its records' CRC is"), "{e}");
        let e = check(&body(600 << 20, crc, "zstd", &zstd), 512 << 20).unwrap_err();
        assert!(
            e.contains("more than the reader's limit of 536870912"),
            "{e}"
        );
        let e = check(&body(200_000, crc, "brotli", &zstd), 512 << 20).unwrap_err();
        assert_eq!(e, "unknown compression \"brotli\"");
        let e = check(
            &body(200_000, crc, "zstd", &zstd[..zstd.len() / 2]),
            512 << 20,
        )
        .unwrap_err();
        assert!(e.contains("do not decompress"), "{e}");
        let mut cut = body(200_000, crc, "", &records);
        cut.truncate(100);
        assert!(check(&cut, 512 << 20)
            .unwrap_err()
            .contains("runs past the chunk"));
    }
}
