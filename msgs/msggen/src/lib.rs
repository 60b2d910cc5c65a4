//! `hcas_msggen`: reads ROS 2 `.msg` files and generates the Rust message types of
//! `hcas_msgs` (it is that crate's build dependency).
//!
//! Written by hand, on purpose. The ROS tooling (`rosidl`) is Python and CMake. On
//! crates.io, `roslibrust_codegen` (0.26) does parse `.msg` files offline, and it reads
//! hcas's files the same way. But its schema text is ROS 1 `gendeps` style, not the
//! `ros2msg` text rosbag2 writes. It rejects or miscompiles 8 of the fixture's 31 lines.
//! It also more than doubles the crate's dependencies and build time. The measurements
//! and the decision are in `docs/msg-codegen.md`.
//!
//! The parser follows `rosidl_adapter` 4.9 (ROS 2 Kilted): see [`parse`] for the syntax,
//! and the interop tests (`tests/interop/`) for the check that the real `rosidl`
//! pipeline reads the same files the same way.
//!
//! The generated code ([`codegen`]) maps
//! `bool`→`bool`, `byte`/`char`/`uint8`→`u8`, `intN`/`uintN`/`floatN`→`iN`/`uN`/`fN`,
//! `string`/`string<=N`→`String`, `T[]`/`T[<=N]`→`Vec<T>`, `T[N]`→`[T; N]`
//! (through `serde_big_array` when `N > 32`) and a message type to its struct, with
//! fields in `.msg` order, which is their CDR wire order.
//!
//! ```text
//! let pkg = hcas_msggen::load_package("hcas_msgs", "msgs/msg".as_ref())?;
//! let code = hcas_msggen::codegen::generate(&[pkg], &options)?;
//! ```

pub mod codegen;
pub mod parse;

use std::fmt;
use std::path::Path;

pub use codegen::{full_definition, generate, Options};
pub use parse::{parse_message, MessageSpec};

/// An error in a `.msg` file (or in reading it), located by file and line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    /// The file the error is in.
    pub file: String,
    /// The 1-based line number; 0 when the error concerns the whole file.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(f, "{}:{}: {}", self.file, self.line, self.message)
        }
    }
}

impl std::error::Error for Error {}

/// The messages of one ROS 2 package.
#[derive(Debug, Clone, PartialEq)]
pub struct Package {
    /// The package name, e.g. `std_msgs`.
    pub name: String,
    /// Its messages, sorted by name.
    pub messages: Vec<MessageSpec>,
}

/// Reads and parses every `*.msg` file of `msg_dir` as the messages of package `name`.
pub fn load_package(name: &str, msg_dir: &Path) -> Result<Package, Error> {
    let io_error = |path: &Path, e: std::io::Error| Error {
        file: path.display().to_string(),
        line: 0,
        message: e.to_string(),
    };
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(msg_dir).map_err(|e| io_error(msg_dir, e))? {
        let path = entry.map_err(|e| io_error(msg_dir, e))?.path();
        if path.extension().is_some_and(|ext| ext == "msg") {
            paths.push(path);
        }
    }
    paths.sort();
    let mut messages = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(&path).map_err(|e| io_error(&path, e))?;
        let type_name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default();
        messages.push(parse_message(
            name,
            type_name,
            &text,
            &path.display().to_string(),
        )?);
    }
    Ok(Package {
        name: name.to_string(),
        messages,
    })
}
