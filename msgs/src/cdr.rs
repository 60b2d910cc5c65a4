//! CDR encoding of messages as ROS 2 sends them over DDS and rosbag2 stores them (`cdr`
//! message encoding in MCAP), identical to what rclpy's `serialize_message` produces
//! except for alignment padding, which is zero here and left unset by Fast CDR.
//!
//! Layout: the 4-byte encapsulation header `00 01 00 00` (CDR, little-endian, no
//! options), then the fields in `.msg` order. Each primitive is aligned to its size
//! (1, 2, 4 or 8), counted from the first byte after the header; `bool` is one byte;
//! a string is a `u32` length that counts the terminating NUL, the UTF-8 bytes and the
//! NUL; a sequence is a `u32` element count then the elements; a fixed array is its
//! elements only; a nested message is its fields inline (no alignment of its own).
//! The encoding is done by `cdr-encoding` 0.11, the serializer ros2-client uses.

use byteorder::{BigEndian, LittleEndian};

use crate::RosMessage;

/// Encapsulation header of little-endian CDR (`CDR_LE`), written by [`to_bytes`].
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Trailing bytes [`from_bytes`] accepts after a message: other DDS implementations pad
/// the payload to a multiple of 4 (and say so in the header's option bits).
const MAX_PADDING: usize = 3;

/// An encoding or decoding failure, naming the ROS 2 type concerned.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The serializer refused the value.
    #[error("cannot encode {type_name} as CDR: {source}")]
    Encode {
        /// The ROS 2 type, e.g. `hcas_msgs/msg/UavState`.
        type_name: &'static str,
        /// What the serializer reported.
        #[source]
        source: cdr_encoding::Error,
    },
    /// Fewer than 4 bytes: no room for the encapsulation header.
    #[error("cannot decode {type_name}: {len} bytes is too short for the 4-byte CDR header")]
    TooShort {
        /// The ROS 2 type.
        type_name: &'static str,
        /// The input length in bytes.
        len: usize,
    },
    /// The header announces an encoding other than plain CDR.
    #[error(
        "cannot decode {type_name}: encapsulation {:02x} {:02x} is not CDR \
         (00 01 little-endian or 00 00 big-endian)", .header[0], .header[1]
    )]
    Encapsulation {
        /// The ROS 2 type.
        type_name: &'static str,
        /// The first two header bytes.
        header: [u8; 2],
    },
    /// The bytes do not hold a valid message of this type (too short, bad bool, bad UTF-8…).
    #[error("cannot decode {type_name} from {len} bytes: {source}")]
    Decode {
        /// The ROS 2 type.
        type_name: &'static str,
        /// The input length in bytes, header included.
        len: usize,
        /// What the deserializer reported.
        #[source]
        source: cdr_encoding::Error,
    },
    /// A valid message followed by more bytes than padding: most likely another type.
    #[error("cannot decode {type_name}: {extra} bytes left over after the message (is it another type?)")]
    TrailingBytes {
        /// The ROS 2 type.
        type_name: &'static str,
        /// How many bytes were left.
        extra: usize,
    },
}

/// Encodes `msg` as little-endian CDR with the encapsulation header [`CDR_LE_HEADER`].
pub fn to_bytes<T: RosMessage>(msg: &T) -> Result<Vec<u8>, Error> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg).map_err(|source| Error::Encode {
        type_name: T::TYPE_NAME,
        source,
    })?;
    let mut bytes = Vec::with_capacity(CDR_LE_HEADER.len() + body.len());
    bytes.extend_from_slice(&CDR_LE_HEADER);
    bytes.extend_from_slice(&body);
    Ok(bytes)
}

/// Decodes a message from CDR bytes that start with the encapsulation header (little- or
/// big-endian). Up to 3 bytes of padding after the message are accepted. Never panics.
pub fn from_bytes<T: RosMessage>(bytes: &[u8]) -> Result<T, Error> {
    let type_name = T::TYPE_NAME;
    let (header, body) = match bytes {
        [a, b, _, _, body @ ..] => ([*a, *b], body),
        _ => {
            return Err(Error::TooShort {
                type_name,
                len: bytes.len(),
            })
        }
    };
    let decoded = match header {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(body),
        _ => return Err(Error::Encapsulation { type_name, header }),
    };
    let (msg, consumed) = decoded.map_err(|source| Error::Decode {
        type_name,
        len: bytes.len(),
        source,
    })?;
    let extra = body.len() - consumed;
    if extra > MAX_PADDING {
        return Err(Error::TrailingBytes { type_name, extra });
    }
    Ok(msg)
}
