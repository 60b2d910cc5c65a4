//! `hcas compare`: two policies on the same seeds, the paper's Tables 3 and 4 side by
//! side.

use anyhow::Result;
use hcas_experiment::{run_experiment, table, RunConfig};

use crate::cli::{progress_bar, CompareArgs};

pub fn compare(a: CompareArgs) -> Result<()> {
    let CompareArgs {
        common,
        sensing,
        steps,
        tests,
        policies,
    } = a;
    let inputs = common.load()?;
    let spec = &inputs.scenario.spec;
    let mut all = Vec::new();
    for &policy in &policies {
        let base = RunConfig {
            policy: Some(policy),
            sensing: sensing.unwrap_or(spec.sensing),
            steps: steps.unwrap_or(spec.steps),
            seed: spec.seed,
            keep_frames: false,
        };
        let bar = progress_bar(base.steps.saturating_mul(tests as u64), policy.name());
        all.push(run_experiment(
            &inputs.scenario,
            &inputs.params,
            &base,
            tests,
            &|_| bar.inc(1),
        )?);
        bar.finish_and_clear();
    }
    println!(
        "scenario {} ({}), sensing {}, {} tests × {} steps, seeds {}..={}\n",
        spec.name,
        inputs.scenario.origin,
        sensing.unwrap_or(spec.sensing).name(),
        tests,
        steps.unwrap_or(spec.steps),
        spec.seed,
        spec.seed + tests.saturating_sub(1) as u64
    );
    print!(
        "{}",
        table::compare_table([policies[0].name(), policies[1].name()], [&all[0], &all[1]])
    );
    Ok(())
}
