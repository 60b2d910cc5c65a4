//! Generators the targets share (numbers, states, objects, intents, paths, byte
//! mutations) and the fixtures they start from: the paper's parameters, scenario and
//! sample bag, compiled in so that the fuzz binary runs from any directory.
//!
//! Numbers come in three [`Range`]s: `Realistic` (the scale of the paper scenario,
//! where outputs must be finite), `Extreme` (any finite value: no panic, outputs
//! within their bounds) and `NonFinite` (NaN and ±∞ among realistic values: no
//! panic, a safe output or an error).

use std::sync::OnceLock;

use hcas_core::intent::Intent;
use hcas_core::params::ParamFile;
use hcas_core::path::ClosedPath;
use hcas_core::scenario::Scenario;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState};
use hcas_stack::fleet_params::{SimParams, UavParams};
use hcas_stack::FleetParams;
use nalgebra::{Point2, Vector2};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::Index;

/// `params/paper.yaml`.
pub const PAPER_PARAMS: &str = include_str!("../../../params/paper.yaml");
/// `params/scenarios/paper.yaml`.
pub const PAPER_SCENARIO: &str = include_str!("../../../params/scenarios/paper.yaml");
/// `bags/paper-sample.mcap`.
pub const SAMPLE_BAG: &[u8] = include_bytes!("../../../bags/paper-sample.mcap");

/// The paper's parameters (of UAV 1 and the simulator) and scenario.
pub struct Paper {
    /// The parameters of UAV 1's nodes.
    pub uav: UavParams,
    /// The simulator's.
    pub sim: SimParams,
    /// The scenario, its paths built.
    pub scenario: Scenario,
}

/// The paper fixtures, built once.
pub fn paper() -> &'static Paper {
    static PAPER: OnceLock<Paper> = OnceLock::new();
    PAPER.get_or_init(|| {
        let file = ParamFile::parse(PAPER_PARAMS, "params/paper.yaml").expect("paper params");
        let fleet = FleetParams::resolve(&[file], &[], &[1]).expect("paper params resolve");
        let scenario = Scenario::parse(
            PAPER_SCENARIO,
            "params/scenarios/paper.yaml",
            &fleet.sim.vehicle,
        )
        .expect("paper scenario");
        Paper {
            uav: fleet.uavs.into_iter().next().expect("UAV 1"),
            sim: fleet.sim,
            scenario,
        }
    })
}

/// Which numbers a case draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Range {
    /// Within ±3 km (positions), the scale of the paper scenario.
    Realistic,
    /// Any finite value, realistic ones included.
    Extreme,
    /// NaN, ±∞ and extreme values among realistic ones.
    NonFinite,
}

/// A range, realistic half the time.
pub fn range() -> impl Strategy<Value = Range> {
    prop_oneof![
        2 => Just(Range::Realistic),
        1 => Just(Range::Extreme),
        1 => Just(Range::NonFinite),
    ]
}

/// A number of `range`, realistic ones within ±`scale`.
pub fn num(range: Range, scale: f64) -> BoxedStrategy<f64> {
    let realistic = -scale..scale;
    match range {
        Range::Realistic => realistic.boxed(),
        Range::Extreme => prop_oneof![
            3 => realistic,
            1 => proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO,
            1 => prop_oneof![Just(f64::MAX), Just(-f64::MAX), Just(f64::MIN_POSITIVE)],
        ]
        .boxed(),
        Range::NonFinite => prop_oneof![
            6 => realistic,
            1 => any::<f64>(),
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => Just(f64::NEG_INFINITY),
        ]
        .boxed(),
    }
}

/// A non-negative number of `range` (realistic ones in [0, `scale`)).
pub fn size(range: Range, scale: f64) -> BoxedStrategy<f64> {
    match range {
        Range::Realistic => (0.0..scale).boxed(),
        _ => num(range, scale).prop_map(f64::abs).boxed(),
    }
}

/// A UAV state: position within ±3 km, heading within ±10 rad (unwrapped on purpose).
pub fn state(range: Range) -> impl Strategy<Value = UavState> {
    (num(range, 3000.0), num(range, 3000.0), num(range, 10.0))
        .prop_map(|(x, y, heading)| UavState { x, y, heading })
}

/// States near one another: a start, then steps of up to 40 m (a predicted track).
pub fn track(range: Range, max_len: usize) -> impl Strategy<Value = Vec<UavState>> {
    (state(range), vec(state(range), 0..max_len)).prop_map(|(start, steps)| {
        let mut at = start;
        steps
            .into_iter()
            .map(|d| {
                at = UavState {
                    x: at.x + d.x / 75.0,
                    y: at.y + d.y / 75.0,
                    heading: d.heading,
                };
                at
            })
            .collect()
    })
}

/// An object of any kind.
pub fn object(range: Range) -> impl Strategy<Value = ObjectSnapshot> {
    (
        0u32..12,
        prop_oneof![
            Just(ObjectKind::Static),
            Just(ObjectKind::Dynamic),
            Just(ObjectKind::Uav)
        ],
        num(range, 3000.0),
        num(range, 3000.0),
        num(range, 40.0),
        num(range, 40.0),
        size(range, 120.0),
    )
        .prop_map(|(id, kind, x, y, vx, vy, radius_m)| ObjectSnapshot {
            id,
            kind,
            position: Point2::new(x, y),
            velocity: if kind == ObjectKind::Static {
                Vector2::zeros()
            } else {
                Vector2::new(vx, vy)
            },
            radius_m,
        })
}

/// Any layer.
pub fn layer() -> impl Strategy<Value = Layer> {
    proptest::sample::select(Layer::ALL.to_vec())
}

/// A neighbour's intent stamped near `step` 100.
pub fn intent(range: Range) -> impl Strategy<Value = Intent> {
    (
        0u32..6,
        95u64..105,
        layer(),
        prop_oneof![3 => Just(0.1), 1 => num(range, 1.0)],
        prop_oneof![3 => Just(19.0), 1 => num(range, 40.0)],
        state(range),
        track(range, 40),
        vec(num(range, 0.6), 0..40),
    )
        .prop_map(
            |(uav_id, step, layer, dt_s, speed_m_s, state, predicted, controls)| Intent {
                uav_id,
                step,
                layer,
                dt_s,
                speed_m_s,
                state,
                predicted,
                controls,
            },
        )
}

/// A reference path, built by the case (so that a panic building it is the case's).
#[derive(Debug, Clone)]
pub enum PathChoice {
    /// The path of UAV `i + 1` of the paper scenario.
    Paper(usize),
    /// A polygon through these vertices, sampled at V·T.
    Polygon(Vec<(f64, f64)>),
}

impl PathChoice {
    /// The path; a polygon [`ClosedPath::from_polygon`] refuses falls back to the
    /// first paper path.
    pub fn build(&self) -> ClosedPath {
        let paths = &paper().scenario.paths;
        match self {
            PathChoice::Paper(i) => paths[*i].clone(),
            PathChoice::Polygon(v) => {
                let vertices: Vec<Point2<f64>> =
                    v.iter().map(|&(x, y)| Point2::new(x, y)).collect();
                ClosedPath::from_polygon(&vertices, paper().uav.vehicle.step_length_m())
                    .unwrap_or_else(|_| paths[0].clone())
            }
        }
    }
}

/// A path of the paper scenario, or a random polygon.
pub fn path(range: Range) -> impl Strategy<Value = PathChoice> {
    let paths = paper().scenario.paths.len();
    prop_oneof![
        3 => (0..paths).prop_map(PathChoice::Paper),
        1 => vec((num(range, 3000.0), num(range, 3000.0)), 3..7).prop_map(PathChoice::Polygon),
    ]
}

/// One change to a byte string (a copy of a valid input).
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Flip one bit.
    Flip(Index, u8),
    /// Overwrite a byte.
    Set(Index, u8),
    /// Write a little-endian 32-bit value (a length or count field, typically).
    Word(Index, u32),
    /// Cut the bytes from here on.
    Truncate(Index),
    /// Remove up to `len` bytes.
    Delete(Index, usize),
    /// Copy up to `len` bytes from one place over another.
    Splice(Index, Index, usize),
    /// Insert bytes.
    Insert(Index, Vec<u8>),
}

/// A mutation anywhere (positions are fractions of the length, see [`apply`]).
pub fn mutation() -> impl Strategy<Value = Mutation> {
    let word = prop_oneof![
        Just(0u32),
        Just(u32::MAX),
        Just(0x7fff_ffff),
        Just(0x0001_0000),
        any::<u32>()
    ];
    prop_oneof![
        4 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        2 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::Set(i, b)),
        2 => (any::<Index>(), word).prop_map(|(i, w)| Mutation::Word(i, w)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
        1 => (any::<Index>(), 1usize..64).prop_map(|(i, n)| Mutation::Delete(i, n)),
        1 => (any::<Index>(), any::<Index>(), 1usize..256).prop_map(|(a, b, n)| Mutation::Splice(a, b, n)),
        1 => (any::<Index>(), vec(any::<u8>(), 1..16)).prop_map(|(i, b)| Mutation::Insert(i, b)),
    ]
}

/// Applies `m` to `bytes`; positions fall in `bytes[from..]` (all of it for 0).
pub fn apply(bytes: &mut Vec<u8>, from: usize, m: &Mutation) {
    let from = from.min(bytes.len());
    let span = bytes.len() - from;
    let at = |i: &Index| {
        if span == 0 {
            from
        } else {
            from + i.index(span)
        }
    };
    match m {
        Mutation::Flip(i, bit) if span > 0 => bytes[at(i)] ^= 1 << bit,
        Mutation::Set(i, b) if span > 0 => bytes[at(i)] = *b,
        Mutation::Word(i, w) if span > 0 => {
            let p = at(i);
            for (k, b) in w.to_le_bytes().into_iter().enumerate() {
                if let Some(slot) = bytes.get_mut(p + k) {
                    *slot = b;
                }
            }
        }
        Mutation::Truncate(i) => bytes.truncate(at(i)),
        Mutation::Delete(i, n) if span > 0 => {
            let p = at(i);
            bytes.drain(p..(p + n).min(bytes.len()));
        }
        Mutation::Splice(a, b, n) if span > 0 => {
            let (src, dst) = (at(a), at(b));
            let n = (*n).min(bytes.len() - src).min(bytes.len() - dst);
            bytes.copy_within(src..src + n, dst);
        }
        Mutation::Insert(i, b) => {
            let p = at(i);
            bytes.splice(p..p, b.iter().copied());
        }
        _ => {}
    }
}
