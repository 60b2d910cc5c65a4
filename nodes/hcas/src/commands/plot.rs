//! `hcas plot`: a scenario drawn as SVG, optionally flown first.

use anyhow::{Context, Result};
use hcas_experiment::{run, RunConfig};

use crate::cli::PlotArgs;
use crate::drawing;

pub fn plot(a: PlotArgs) -> Result<()> {
    let PlotArgs {
        common,
        policy,
        sensing,
        steps,
        seed,
        out,
    } = a;
    let inputs = common.load()?;
    let config = RunConfig {
        policy,
        sensing: sensing.unwrap_or(inputs.scenario.spec.sensing),
        steps,
        seed: seed.unwrap_or(inputs.scenario.spec.seed),
        keep_frames: true,
    };
    let run_out = run(&inputs.scenario, &inputs.params, &config, |_| {})?;
    drawing::write(&out, &inputs.scenario, &run_out.frames, &run_out.metrics)
        .with_context(|| format!("writing plot {}", out.display()))?;
    println!("plot written to {}", out.display());
    Ok(())
}
