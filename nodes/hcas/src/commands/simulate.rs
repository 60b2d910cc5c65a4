//! `hcas simulate`: one scenario in-process, its metrics, optionally its plot and bag.

use anyhow::{Context, Result};
use hcas_experiment::run::run_observed;
use hcas_experiment::{run, table, RunConfig};

use crate::cli::{policy_name, progress_bar, SimulateArgs};
use crate::drawing;
use crate::sim_record::{SimRecorder, SimSinks};

pub fn simulate(a: SimulateArgs) -> Result<()> {
    let SimulateArgs {
        common,
        run: args,
        seed,
        plot,
        bag,
        record,
        foxglove,
        rate,
    } = a;
    let inputs = common.load()?;
    let config = RunConfig {
        policy: args.policy,
        sensing: args.sensing.unwrap_or(inputs.scenario.spec.sensing),
        steps: args.steps.unwrap_or(inputs.scenario.spec.steps),
        seed: seed.unwrap_or(inputs.scenario.spec.seed),
        keep_frames: plot.is_some(),
    };
    let live = foxglove.start("hcas simulate")?;
    let rate = rate.or(live.is_some().then_some(1.0));
    let filter = record.filter()?;
    let sinks = SimSinks {
        bag: (!bag.no_bag).then(|| {
            (
                bag.bag_dir.as_path(),
                &filter,
                record.options(hcas_bag::BagOptions::default()),
            )
        }),
        live,
        rate,
    };
    let mut recorder = if sinks.bag.is_none() && sinks.live.is_none() && sinks.rate.is_none() {
        None
    } else {
        let spec = &inputs.scenario.spec;
        let info = hcas_bag::RunInfo {
            scenario: spec.name.clone(),
            seed: config.seed,
            policy: policy_name(config.policy, &inputs),
            sensing: config.sensing.name().to_string(),
            radius_safe_m: inputs.params.sim.regions.radius_safe_m,
            period_s: inputs.params.sim.vehicle.period_s,
            steps: config.steps,
            uav_ids: spec.uav_ids(),
            judge: Some(hcas_bag::JudgeInfo {
                speed_m_s: inputs.params.sim.vehicle.speed_m_s,
                max_heading_rate_rad_s: inputs.params.sim.vehicle.max_heading_rate_rad_s,
                oracle: inputs.params.sim.oracle,
            }),
        };
        Some(SimRecorder::create(&info, &inputs.params, sinks)?)
    };
    let bar = progress_bar(config.steps, "simulate");
    let out = match recorder.as_mut() {
        Some(r) => run_observed(&inputs.scenario, &inputs.params, &config, |_| bar.inc(1), r)?,
        None => run(&inputs.scenario, &inputs.params, &config, |_| bar.inc(1))?,
    };
    bar.finish_and_clear();
    let written = recorder.map(SimRecorder::finish).transpose()?.flatten();
    println!(
        "scenario {} ({}), policy {}, sensing {}, seed {}, {} steps\n",
        inputs.scenario.spec.name,
        inputs.scenario.origin,
        policy_name(config.policy, &inputs),
        config.sensing.name(),
        config.seed,
        config.steps
    );
    print!("{}", table::run_table(&out.metrics));
    print!("\n{}", table::run_failures(&out.metrics));
    if let Some(path) = plot {
        let drawn = drawing::RunPlot::of_scenario(
            &inputs.scenario,
            &inputs.params,
            &out.frames,
            &out.metrics,
        );
        drawing::write(&path, &drawn)
            .with_context(|| format!("writing plot {}", path.display()))?;
        println!("\nplot written to {}", path.display());
    }
    if let Some(b) = written {
        println!(
            "\nbag written to {} ({} messages)",
            b.path.display(),
            b.messages
        );
    }
    Ok(())
}
