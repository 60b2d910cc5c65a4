//! `msg_parser`: the `.msg` parser of `hcas_msggen` ([`hcas_msggen::parse_message`])
//! and, on what it accepts, the code generator ([`hcas_msggen::generate`]), on lines
//! of hcas's own `.msg` files, lines composed of `.msg` tokens (every type form,
//! bounds and array sizes from 0 to past `u64`, names valid and not, constants and
//! defaults of every literal form), arbitrary text, and those lines mutated.
//!
//! Property: `Ok` or an [`hcas_msggen::Error`] whose line is a line of the text
//! (0 for the whole file), never a panic. Bound: 4 MiB a case (the text is at most
//! a few KiB; the generated code of a message with a `[N]` array is linear in the
//! text, not in `N`).

use hcas_msggen::{generate, parse_message, Options, Package};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::select;

use crate::gen::{apply, mutation, Mutation};
use crate::Target;

pub(super) const TARGET: Target = Target {
    name: "msg_parser",
    about: ".msg parsing and code generation: real, composed, arbitrary and mutated lines",
    max_case_bytes: 4 << 20,
    drive: |runner, guard| crate::drive(runner, guard, input(), check),
};

/// hcas's own message definitions, the source of real lines.
const REAL: &[&str] = &[
    include_str!("../../../../msgs/msg/Conflict.msg"),
    include_str!("../../../../msgs/msg/ConflictStatus.msg"),
    include_str!("../../../../msgs/msg/HeadingRateCommand.msg"),
    include_str!("../../../../msgs/msg/Intent.msg"),
    include_str!("../../../../msgs/msg/Obstacle.msg"),
    include_str!("../../../../msgs/msg/ObstacleArray.msg"),
    include_str!("../../../../msgs/msg/ReferencePath.msg"),
    include_str!("../../../../msgs/msg/ReferenceRevision.msg"),
    include_str!("../../../../msgs/msg/State2D.msg"),
    include_str!("../../../../msgs/msg/UavState.msg"),
];

fn real_lines() -> Vec<String> {
    REAL.iter()
        .flat_map(|t| t.lines())
        .map(str::to_string)
        .collect()
}

/// One line of a composed `.msg` text.
fn composed_line() -> impl Strategy<Value = String> {
    let types = select(vec![
        "bool",
        "byte",
        "char",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "float32",
        "float64",
        "string",
        "wstring",
        "string<=5",
        "string<=0",
        "string<=99999999999999999999",
        "wstring<=3",
        "State2D",
        "hcas_msgs/State2D",
        "std_msgs/Header",
        "Header",
        "pkg/Type/Extra",
        "time",
        "duration",
        "Fuzz",
        "",
        "int",
        "float128",
        "string<",
        "string<=",
    ]);
    let arrays = select(vec![
        "",
        "",
        "[]",
        "[3]",
        "[<=4]",
        "[0]",
        "[<=0]",
        "[99999999999999999999]",
        "[-1]",
        "[",
        "]",
        "[<=]",
        "[][]",
        "[3][4]",
        "[ 3]",
    ]);
    let names = select(vec![
        "x",
        "value",
        "heading_rate",
        "X",
        "MAX",
        "_a",
        "a__b",
        "b_",
        "type",
        "self",
        "1x",
        "ünï",
        "",
        "a b",
        "a=b",
        "LONG_NAME_2",
    ]);
    let values = select(vec![
        "",
        "0",
        "-1",
        "1.5",
        "nan",
        "inf",
        "-inf",
        "'a'",
        "\"s\"",
        "'",
        "\"",
        "[1, 2]",
        "[1,",
        "[]",
        "true",
        "false",
        "True",
        "300",
        "-129",
        "1e999",
        "0x10",
        "18446744073709551616",
        "[\"a,b\", 'c']",
        "abc",
    ]);
    let comment = select(vec!["", "", "  # a comment", "#", "# [m] unit"]);
    (types, arrays, names, 0u8..3, values, comment).prop_map(
        |(ty, array, name, form, value, comment)| match form {
            0 => format!("{ty}{array} {name}{comment}"),
            1 => format!("{ty}{array} {name} {value}{comment}"),
            _ => format!("{ty}{array} {name}={value}{comment}"),
        },
    )
}

/// The input of one case: lines, then mutations of their joined text.
#[derive(Debug, Clone)]
pub struct Input {
    lines: Vec<String>,
    mutations: Vec<Mutation>,
}

fn input() -> impl Strategy<Value = Input> {
    let real = select(real_lines());
    let line = prop_oneof![
        3 => real,
        4 => composed_line(),
        1 => "\\PC{0,40}",
        1 => Just(String::new()),
        1 => Just("   # indented comment".to_string()),
    ];
    (vec(line, 0..12), vec(mutation(), 0..3))
        .prop_map(|(lines, mutations)| Input { lines, mutations })
}

fn check(input: &Input) -> Result<(), String> {
    let mut bytes = input.lines.join("\n").into_bytes();
    for m in &input.mutations {
        apply(&mut bytes, 0, m);
    }
    let text = String::from_utf8_lossy(&bytes);
    let lines = text.lines().count();
    let spec = match parse_message("hcas_msgs", "Fuzz", &text, "Fuzz.msg") {
        Ok(spec) => spec,
        Err(e) if e.line <= lines => return Ok(()),
        Err(e) => return Err(format!("error at line {} of {lines}: {e}", e.line)),
    };
    let package = Package {
        name: "hcas_msgs".into(),
        messages: vec![spec],
    };
    let options = Options {
        own_package: "hcas_msgs".into(),
        trait_path: "crate::RosMessage".into(),
    };
    match generate(&[package], &options) {
        Ok(code) if code.contains("pub struct Fuzz") => Ok(()),
        Ok(_) => Err("generated code lacks the struct".into()),
        Err(_) => Ok(()),
    }
}
