//! `hcas experiment`: seeded tests in parallel, a table shaped like the paper's.

use anyhow::Result;
use hcas_experiment::{run_experiment, table, RunConfig};

use crate::cli::{policy_name, progress_bar, ExperimentArgs};

pub fn experiment(a: ExperimentArgs) -> Result<()> {
    let ExperimentArgs {
        common,
        run: args,
        tests,
    } = a;
    let inputs = common.load()?;
    let base = RunConfig {
        policy: args.policy,
        sensing: args.sensing.unwrap_or(inputs.scenario.spec.sensing),
        steps: args.steps.unwrap_or(inputs.scenario.spec.steps),
        seed: inputs.scenario.spec.seed,
        keep_frames: false,
    };
    let bar = progress_bar(base.steps.saturating_mul(tests as u64), "experiment");
    let results = run_experiment(&inputs.scenario, &inputs.params, &base, tests, &|_| {
        bar.inc(1)
    })?;
    bar.finish_and_clear();
    println!(
        "scenario {} ({}), policy {}, sensing {}, {} tests × {} steps, seeds {}..={}\n",
        inputs.scenario.spec.name,
        inputs.scenario.origin,
        policy_name(base.policy, &inputs),
        base.sensing.name(),
        tests,
        base.steps,
        inputs.scenario.spec.seed,
        inputs.scenario.spec.seed + tests.saturating_sub(1) as u64
    );
    print!("{}", table::experiment_table(&results));
    print!(
        "\nEvery failure:\n\n{}",
        table::experiment_failures(&results)
    );
    Ok(())
}
