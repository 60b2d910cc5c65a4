//! `hcas bag info` and `hcas bag recover`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use hcas_bag::{write_copy, Bag, BagInfo, BagOptions};

use crate::cli::BagCommand;
use crate::commands::report::open_bag;

pub fn bag(c: BagCommand) -> Result<()> {
    match c {
        BagCommand::Info { bag, recover } => {
            let b = open_bag(&bag, recover)?;
            print!("{}", BagInfo::of(&b)?);
            Ok(())
        }
        BagCommand::Recover { bag, output } => recover(&bag, output),
    }
}

/// `<bag>.recovered.mcap` beside `bag` (`x.mcap` → `x.recovered.mcap`).
fn default_output(bag: &Path) -> PathBuf {
    let stem = bag
        .file_stem()
        .map_or_else(|| "bag".into(), |s| s.to_string_lossy().into_owned());
    bag.with_file_name(format!("{stem}.recovered.mcap"))
}

fn recover(input: &Path, output: Option<PathBuf>) -> Result<()> {
    let out = output.unwrap_or_else(|| default_output(input));
    if std::path::absolute(&out)? == std::path::absolute(input)? {
        bail!(
            "{}: the output would overwrite the bag being recovered; name another with -o",
            out.display()
        );
    }
    let bag = Bag::recover(input)?;
    let summary = write_copy(&bag, &out, BagOptions::default())?;
    let rec = bag.recovery();
    println!(
        "read {} messages from {} complete chunks of {}{}",
        summary.messages,
        rec.map_or(0, |r| r.chunks),
        input.display(),
        rec.and_then(|r| r.stopped_by.as_deref())
            .map_or_else(String::new, |why| format!(" (reading stopped at {why})"))
    );
    println!(
        "wrote {} ({} topics, {} chunks, with summary and indexes)",
        out.display(),
        summary.channels,
        summary.chunks
    );
    Ok(())
}
