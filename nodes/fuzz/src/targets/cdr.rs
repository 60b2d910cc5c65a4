//! `cdr`: [`hcas_msgs::cdr::from_bytes`] of every hcas message type and of the
//! standard types the nodes read (`Header`, `Clock`, `MarkerArray`), on arbitrary
//! bytes and on mutated valid encodings (flipped bits, counts and lengths set to
//! 0, 2³¹−1 or 2³²−1, cuts, splices).
//!
//! Property: `Ok` or an [`hcas_msgs::cdr::Error`], never a panic; a decoded message
//! encodes again, and that encoding decodes to a message with the same encoding
//! (decoding is stable). Bound: a string or sequence length is checked against the
//! bytes left before anything is read or reserved (sequence counts reserve nothing),
//! so one case allocates a small multiple of its input, under 1 MiB for inputs of at
//! most 4 KiB.

use hcas_msgs::cdr::{from_bytes, to_bytes, CDR_LE_HEADER};
use hcas_msgs::msg;
use hcas_msgs::RosMessage;
use proptest::collection::vec;
use proptest::prelude::*;

use crate::gen::{apply, mutation, Mutation};
use crate::Target;

pub(super) const TARGET: Target = Target {
    name: "cdr",
    about: "CDR decoding of every message type: arbitrary and mutated encodings",
    max_case_bytes: 1 << 20,
    drive: |runner, guard| crate::drive(runner, guard, input(), check),
};

/// The input of one case: a type and the bytes to decode as it.
#[derive(Debug, Clone)]
pub enum Input {
    /// Arbitrary bytes, after a valid header when `header`.
    Bytes {
        ty: usize,
        header: bool,
        bytes: Vec<u8>,
    },
    /// A valid encoding of a populated message of the type, mutated.
    Mutated { ty: usize, mutations: Vec<Mutation> },
}

/// One message type: its name, its decode-and-check, a valid encoding.
struct Type {
    name: &'static str,
    check: fn(&[u8]) -> Result<(), String>,
    seed: Vec<u8>,
}

fn ty<T: RosMessage>(seed: fn() -> T) -> Type {
    Type {
        name: T::TYPE_NAME,
        check: decode::<T>,
        seed: to_bytes(&seed()).expect("a seed message encodes"),
    }
}

fn header() -> hcas_msgs::std_msgs::msg::Header {
    hcas_msgs::std_msgs::msg::Header {
        frame_id: "world".into(),
        ..Default::default()
    }
}

fn state2d() -> msg::State2D {
    msg::State2D {
        x: 1.0,
        y: -2.0,
        heading: 0.5,
    }
}

fn obstacle() -> msg::Obstacle {
    msg::Obstacle {
        id: 7,
        kind: msg::Obstacle::DYNAMIC,
        radius: 20.0,
        ..Default::default()
    }
}

fn conflict() -> msg::Conflict {
    msg::Conflict {
        object_id: 3,
        region: msg::Conflict::INNER,
        distance: 12.0,
        ..Default::default()
    }
}

fn types() -> Vec<Type> {
    vec![
        ty(state2d),
        ty(|| msg::UavState {
            header: header(),
            pose: state2d(),
            speed: 19.0,
            ..Default::default()
        }),
        ty(obstacle),
        ty(|| msg::ObstacleArray {
            header: header(),
            obstacles: vec![obstacle(), obstacle()],
            ..Default::default()
        }),
        ty(|| msg::ReferencePath {
            header: header(),
            points: vec![state2d(); 3],
            spacing: 1.9,
            ..Default::default()
        }),
        ty(|| msg::ReferenceRevision {
            header: header(),
            revision: 2,
            ..Default::default()
        }),
        ty(conflict),
        ty(|| msg::ConflictStatus {
            header: header(),
            inner: true,
            conflicts: vec![conflict(), conflict()],
            ..Default::default()
        }),
        ty(|| msg::HeadingRateCommand {
            header: header(),
            valid: true,
            predicted: vec![state2d(); 2],
            controls: vec![0.1, -0.2],
            ..Default::default()
        }),
        ty(|| msg::Intent {
            header: header(),
            dt: 0.1,
            predicted: vec![state2d(); 2],
            controls: vec![0.3; 2],
            ..Default::default()
        }),
        ty(header),
        ty(hcas_msgs::rosgraph_msgs::msg::Clock::default),
        ty(|| hcas_msgs::visualization_msgs::msg::MarkerArray {
            markers: vec![
                hcas_msgs::visualization_msgs::msg::Marker {
                    header: header(),
                    ns: "uav".into(),
                    text: "1".into(),
                    ..Default::default()
                };
                2
            ],
        }),
    ]
}

fn all() -> &'static [Type] {
    static TYPES: std::sync::OnceLock<Vec<Type>> = std::sync::OnceLock::new();
    TYPES.get_or_init(types)
}

fn input() -> impl Strategy<Value = Input> {
    let n = all().len();
    prop_oneof![
        (0..n, any::<bool>(), vec(any::<u8>(), 0..256))
            .prop_map(|(ty, header, bytes)| Input::Bytes { ty, header, bytes }),
        (0..n, vec(mutation(), 1..5)).prop_map(|(ty, mutations)| Input::Mutated { ty, mutations }),
    ]
}

fn check(input: &Input) -> Result<(), String> {
    let (ty, bytes) = match input {
        Input::Bytes { ty, header, bytes } => {
            let mut b = if *header {
                CDR_LE_HEADER.to_vec()
            } else {
                Vec::new()
            };
            b.extend_from_slice(bytes);
            (&all()[*ty], b)
        }
        Input::Mutated { ty, mutations } => {
            let ty = &all()[*ty];
            let mut b = ty.seed.clone();
            for m in mutations {
                apply(&mut b, 0, m);
            }
            (ty, b)
        }
    };
    (ty.check)(&bytes).map_err(|e| format!("{}: {e}", ty.name))
}

/// Decodes `bytes` as `T`; a decoded message must round-trip.
fn decode<T: RosMessage>(bytes: &[u8]) -> Result<(), String> {
    let Ok(msg) = from_bytes::<T>(bytes) else {
        return Ok(());
    };
    let again = to_bytes(&msg).map_err(|e| format!("decoded, but does not encode: {e}"))?;
    let back: T = from_bytes(&again).map_err(|e| format!("its encoding does not decode: {e}"))?;
    let third = to_bytes(&back).map_err(|e| format!("decoded twice, does not encode: {e}"))?;
    if third != again {
        return Err("decoding its encoding changed the message".into());
    }
    Ok(())
}
