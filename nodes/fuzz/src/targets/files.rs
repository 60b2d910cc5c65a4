//! `params` and `scenario`: the parameter file parser and validation
//! ([`ParamFile::parse`], then [`FleetParams::resolve`], which reads and checks every
//! node's parameters) and the scenario parser, validation and path building
//! ([`Scenario::parse`], then the world's placement, [`World::new`]), on mutated
//! copies of `params/paper.yaml` and `params/scenarios/paper.yaml`: numbers replaced
//! by extreme, negative, non-finite and non-numeric literals, bytes flipped, cut and
//! spliced.
//!
//! Property: `Ok` or a named error (`ParamError`, `ScenarioError`, `PlacementError`),
//! never a panic; a scenario that parses has finite paths. Bounds: 16 MiB a case
//! for parameters, 384 MiB for scenarios (five paths of up to 2¹⁸ samples, about
//! 280 bytes a sample with their bounding volumes).

use hcas_core::params::ParamFile;
use hcas_core::scenario::Scenario;
use hcas_sensing_sim::World;
use hcas_stack::FleetParams;
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::{select, Index};

use crate::gen::{apply, mutation, paper, Mutation, PAPER_PARAMS, PAPER_SCENARIO};
use crate::Target;

pub(super) const PARAMS: Target = Target {
    name: "params",
    about: "parameter files: parse and resolve mutated params/paper.yaml",
    max_case_bytes: 16 << 20,
    drive: |runner, guard| crate::drive(runner, guard, edits(), check_params),
};

pub(super) const SCENARIO: Target = Target {
    name: "scenario",
    about: "scenario files: parse, build paths, place mutated params/scenarios/paper.yaml",
    max_case_bytes: 384 << 20,
    drive: |runner, guard| crate::drive(runner, guard, edits(), check_scenario),
};

/// One change to a text.
#[derive(Debug, Clone)]
pub enum Edit {
    /// Replace the n-th number (modulo their count) by a literal.
    Number(Index, &'static str),
    /// Change its bytes (invalid UTF-8 becomes U+FFFD).
    Bytes(Mutation),
}

/// The edits of one case, applied in order.
#[derive(Debug, Clone)]
pub struct Edits(Vec<Edit>);

fn edits() -> impl Strategy<Value = Edits> {
    let literal = select(vec![
        "0",
        "-0",
        "-1",
        "1e308",
        "-1e308",
        "1e-320",
        "1e999",
        ".nan",
        ".inf",
        "-.inf",
        "nan",
        "18446744073709551616",
        "9223372036854775807",
        "-9223372036854775808",
        "4294967296",
        "0.5",
        "1000000",
        "2.5e6",
        "\"3\"",
        "true",
        "~",
        "[]",
        "{}",
        "[1, 2]",
        "0x10",
    ]);
    let edit = prop_oneof![
        3 => (any::<Index>(), literal).prop_map(|(i, l)| Edit::Number(i, l)),
        1 => mutation().prop_map(Edit::Bytes),
    ];
    vec(edit, 1..4).prop_map(Edits)
}

/// `text` with `edits` applied.
fn edited(text: &str, edits: &[Edit]) -> String {
    let mut text = text.to_string();
    for e in edits {
        match e {
            Edit::Number(i, literal) => {
                let b = text.as_bytes();
                let starts: Vec<usize> = (0..b.len())
                    .filter(|&k| {
                        b[k].is_ascii_digit()
                            && (k == 0
                                || !(b[k - 1].is_ascii_alphanumeric()
                                    || b[k - 1] == b'.'
                                    || b[k - 1] == b'-'
                                    || b[k - 1] == b'_'))
                    })
                    .collect();
                if starts.is_empty() {
                    continue;
                }
                let start = starts[i.index(starts.len())];
                let start = if start > 0 && b[start - 1] == b'-' {
                    start - 1
                } else {
                    start
                };
                let end = (start + 1..b.len())
                    .find(|&k| {
                        !(b[k].is_ascii_alphanumeric() || matches!(b[k], b'.' | b'-' | b'+'))
                    })
                    .unwrap_or(b.len());
                text.replace_range(start..end, literal);
            }
            Edit::Bytes(m) => {
                let mut bytes = text.into_bytes();
                apply(&mut bytes, 0, m);
                text = String::from_utf8_lossy(&bytes).into_owned();
            }
        }
    }
    text
}

fn check_params(edits: &Edits) -> Result<(), String> {
    let text = edited(PAPER_PARAMS, &edits.0);
    let Ok(file) = ParamFile::parse(&text, "params/paper.yaml") else {
        return Ok(());
    };
    // A file alone, and as an override of the paper's file.
    let paper_file =
        ParamFile::parse(PAPER_PARAMS, "params/paper.yaml").map_err(|e| e.to_string())?;
    let _ = FleetParams::resolve(std::slice::from_ref(&file), &[], &[1, 2]);
    let _ = FleetParams::resolve(&[paper_file, file], &[], &[1]);
    Ok(())
}

fn check_scenario(edits: &Edits) -> Result<(), String> {
    let text = edited(PAPER_SCENARIO, &edits.0);
    let vehicle = paper().sim.vehicle;
    let Ok(scenario) = Scenario::parse(&text, "params/scenarios/paper.yaml", &vehicle) else {
        return Ok(());
    };
    for (i, path) in scenario.paths.iter().enumerate() {
        let finite = path
            .points()
            .iter()
            .all(|p| p.x.is_finite() && p.y.is_finite());
        if !finite || !path.length_m().is_finite() {
            return Err(format!("path of UAV {i} is not finite"));
        }
    }
    let _ = World::new(&scenario, vehicle, scenario.spec.seed);
    Ok(())
}
