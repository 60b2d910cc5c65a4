//! Length prefixes checked before the mcap crate parses a record. Its parser reserves
//! a string's or byte array's declared length before reading the bytes, so one
//! corrupt `u32` length made it reserve up to 4 GiB for a record of a few bytes.
//! [`check`] walks a record body by the layout of its opcode (MCAP specification)
//! and refuses a length beyond the bytes left; fixed-size fields and arrays of
//! fixed-size entries allocate only as they are read, and need no check.

use mcap::records::op;

/// A field of a record body.
#[derive(Clone, Copy)]
enum Field {
    /// Fixed size, bytes.
    Fixed(usize),
    /// A `u32` length, then that many bytes (a string or byte array).
    Bytes32,
    /// A `u64` length, then that many bytes.
    Bytes64,
    /// A `u32` byte length, then (string, string) pairs.
    StringMap,
    /// A `u32` byte length, then fixed-size entries.
    FixedArray,
}

use Field::*;

fn layout(opcode: u8) -> &'static [Field] {
    match opcode {
        op::HEADER => &[Bytes32, Bytes32],
        op::SCHEMA => &[Fixed(2), Bytes32, Bytes32, Bytes32],
        op::CHANNEL => &[Fixed(4), Bytes32, Bytes32, StringMap],
        op::CHUNK => &[Fixed(28), Bytes32, Bytes64],
        op::MESSAGE_INDEX => &[Fixed(2), FixedArray],
        op::CHUNK_INDEX => &[Fixed(32), FixedArray, Fixed(8), Bytes32, Fixed(16)],
        op::ATTACHMENT => &[Fixed(16), Bytes32, Bytes32, Bytes64],
        op::ATTACHMENT_INDEX => &[Fixed(40), Bytes32, Bytes32],
        op::STATISTICS => &[Fixed(42), FixedArray],
        op::METADATA => &[Bytes32, StringMap],
        op::METADATA_INDEX => &[Fixed(16), Bytes32],
        // Fixed layouts (footer, message, summary offset, data end) and unknown opcodes.
        _ => &[],
    }
}

/// Reads a little-endian length of `n` bytes at `at`, if there.
fn length(body: &[u8], at: usize, n: usize) -> Option<u64> {
    let b = body.get(at..at.checked_add(n)?)?;
    Some(b.iter().rev().fold(0u64, |v, &x| (v << 8) | u64::from(x)))
}

/// Checks the length prefixes of one record body: every string and byte array fits
/// in what is left of it. A body too short for its fixed fields passes (the parser
/// reports it without allocating).
pub(super) fn check(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut at = 0usize;
    let too_long = |what: &str, len: u64, at: usize| {
        Err(format!(
            "record opcode {opcode:#04x}: a {what} of {len} bytes at byte {at} of a {}-byte record",
            body.len()
        ))
    };
    for field in layout(opcode) {
        match *field {
            Fixed(n) => at = at.saturating_add(n),
            Bytes32 | Bytes64 | FixedArray => {
                let n = if matches!(field, Bytes64) { 8 } else { 4 };
                let Some(len) = length(body, at, n) else {
                    return Ok(());
                };
                let left = (body.len() - at - n) as u64;
                if len > left {
                    return too_long("length", len, at);
                }
                at += n + len as usize;
            }
            StringMap => {
                let Some(map_len) = length(body, at, 4) else {
                    return Ok(());
                };
                at += 4;
                let end = at.saturating_add(map_len as usize);
                while at < end {
                    let Some(len) = length(body, at, 4) else {
                        return Ok(());
                    };
                    if len > (body.len() - at - 4) as u64 {
                        return too_long("map string", len, at);
                    }
                    at += 4 + len as usize;
                }
            }
        }
    }
    Ok(())
}

/// Checks every record of `bytes`, a run of records (opcode, `u64` length, body) such
/// as the summary section; stops quietly at one cut short (the parser reports it).
pub(super) fn check_records(bytes: &[u8]) -> Result<(), String> {
    let mut at = 0usize;
    while let (Some(&opcode), Some(len)) = (bytes.get(at), length(bytes, at + 1, 8)) {
        let start = at + 9;
        let Some(body) = usize::try_from(len)
            .ok()
            .and_then(|len| bytes.get(start..start.checked_add(len)?))
        else {
            return Ok(());
        };
        check(opcode, body)?;
        at = start + body.len();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &str) -> Vec<u8> {
        let mut b = (s.len() as u32).to_le_bytes().to_vec();
        b.extend_from_slice(s.as_bytes());
        b
    }

    #[test]
    fn lengths_within_the_record_pass_and_beyond_it_fail() {
        let header = [string("ros2"), string("hcas")].concat();
        assert!(check(op::HEADER, &header).is_ok());
        let mut bad = header.clone();
        bad[3] = 0x7f; // profile length 0x7f000004
        let e = check(op::HEADER, &bad).unwrap_err();
        assert!(e.contains("2130706436 bytes at byte 0"), "{e}");
        // A metadata record whose map holds a key of 2 GiB.
        let mut map = [string("k"), string("v")].concat();
        let mut metadata = string("hcas_run");
        metadata.extend_from_slice(&(map.len() as u32).to_le_bytes());
        metadata.append(&mut map.clone());
        assert!(check(op::METADATA, &metadata).is_ok());
        map[3] = 0x80;
        let mut bad = string("hcas_run");
        bad.extend_from_slice(&(map.len() as u32).to_le_bytes());
        bad.append(&mut map);
        assert!(check(op::METADATA, &bad)
            .unwrap_err()
            .contains("map string"));
        // A body cut short is left to the parser.
        assert!(check(op::SCHEMA, &[1]).is_ok());
    }

    #[test]
    fn a_run_of_records_is_checked_record_by_record() {
        let body = [string("ros2"), string("hcas")].concat();
        let mut run = vec![op::HEADER];
        run.extend_from_slice(&(body.len() as u64).to_le_bytes());
        run.extend_from_slice(&body);
        run.extend_from_slice(&run.clone());
        assert!(check_records(&run).is_ok());
        let last = run.len() - body.len() + 3;
        run[last] = 0x10;
        assert!(check_records(&run).is_err());
    }
}
