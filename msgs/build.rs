//! Generates the Rust message types into `$OUT_DIR`:
//! - `messages.rs` from `msg/*.msg` (package `hcas_msgs`, module `msg`) and
//!   `ros_std/<pkg>/msg/*.msg` (modules `<pkg>::msg`), included by `src/lib.rs`;
//! - `fixture.rs` from `tests/fixture/msg/*.msg`, a test-only package that uses every
//!   `.msg` feature the generator supports.

use std::path::{Path, PathBuf};

use hcas_msggen::{generate, load_package, Error, Options, Package};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Error> {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo"));

    let mut packages = vec![load(&root.join("msg"), "hcas_msgs")?];
    let std_root = root.join("ros_std");
    watch(&std_root);
    for dir in sorted_entries(&std_root)? {
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        packages.push(load(&dir.join("msg"), name)?);
    }
    write(
        &out_dir.join("messages.rs"),
        &generate(&packages, &options("hcas_msgs"))?,
    )?;

    let fixture = load(&root.join("tests/fixture/msg"), "hcas_fixture_msgs")?;
    write(
        &out_dir.join("fixture.rs"),
        &generate(&[fixture], &options("hcas_fixture_msgs"))?,
    )
}

fn options(own_package: &str) -> Options {
    Options {
        own_package: own_package.to_string(),
        trait_path: "crate::RosMessage".to_string(),
    }
}

/// Loads one package and asks cargo to rerun when its directory or any of its files change.
fn load(msg_dir: &Path, package: &str) -> Result<Package, Error> {
    watch(msg_dir);
    let package = load_package(package, msg_dir)?;
    for spec in &package.messages {
        println!("cargo:rerun-if-changed={}", spec.file);
    }
    Ok(package)
}

fn watch(path: &Path) {
    println!("cargo:rerun-if-changed={}", path.display());
}

fn sorted_entries(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let io_error = |e: std::io::Error| Error {
        file: dir.display().to_string(),
        line: 0,
        message: e.to_string(),
    };
    let mut dirs = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io_error)? {
        let path = entry.map_err(io_error)?.path();
        if path.is_dir() {
            dirs.push(path);
        }
    }
    dirs.sort();
    Ok(dirs)
}

fn write(path: &Path, text: &str) -> Result<(), Error> {
    std::fs::write(path, text).map_err(|e| Error {
        file: path.display().to_string(),
        line: 0,
        message: e.to_string(),
    })
}
