//! `hcas plot`: a scenario drawn as SVG or PNG, optionally flown first.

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
    let drawn = drawing::RunPlot::of_scenario(
        &inputs.scenario,
        &inputs.params,
        &run_out.frames,
        &run_out.metrics,
    );
    drawing::write(&out, &drawn).with_context(|| format!("writing plot {}", out.display()))?;
    println!("plot written to {}", out.display());
    Ok(())
}
