//! `hcas scenario grid`: a scale scenario written to a file.

use anyhow::{Context, Result};
use hcas_experiment::grid::GridSpec;

use crate::cli::GridArgs;

pub fn grid(a: GridArgs) -> Result<()> {
    // clap bounded every count by MAX_UAVS or MAX_OBSTACLES: they fit a usize.
    let uavs = a.uavs as usize;
    let defaults = GridSpec::with_uavs(uavs);
    let spec = GridSpec {
        spacing_m: a.spacing_m,
        buildings: a.buildings.map_or(defaults.buildings, |b| b as usize),
        birds: a.birds.map_or(defaults.birds, |b| b as usize),
        steps: a.steps,
        seed: a.seed,
        ..defaults
    };
    let name = a.name.unwrap_or_else(|| format!("scale-{uavs}"));
    let text = spec.yaml(&name)?;
    std::fs::write(&a.output, &text).with_context(|| format!("write {}", a.output.display()))?;
    println!(
        "wrote {} ({uavs} UAVs, {} buildings, {} birds, {} bytes)",
        a.output.display(),
        spec.buildings,
        spec.birds,
        text.len()
    );
    Ok(())
}
