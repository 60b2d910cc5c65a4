//! `hcas report`: a run's metrics table (and plot) from its bag alone.

use std::path::Path;

use anyhow::{anyhow, Context, Result};
use hcas_bag::{report, run_frames, Bag, InvalidMessage};
use hcas_experiment::table;
use hcas_ros_nodes::diagnostics;

use crate::cli::ReportArgs;
use crate::drawing;

pub fn report_cmd(a: ReportArgs) -> Result<()> {
    let ReportArgs { bag, plot, recover } = a;
    report_bag(&bag, plot.as_deref(), recover)
}

/// Opens a bag for reading: finished (`Bag::open`) or, with `recover`, as much of an
/// unfinished one as can be read.
pub fn open_bag(path: &Path, recover: bool) -> Result<Bag> {
    let bag = if recover {
        Bag::recover(path)
    } else {
        Bag::open(path)
    };
    bag.map_err(|e| {
        let hint = if recover {
            ""
        } else {
            "\n(a recording that was killed has no summary: `--recover` reads its complete chunks, \
             `hcas bag recover` writes a finished copy of them)"
        };
        anyhow!("{e}{hint}")
    })
}

/// `hcas report`: the run's metrics table from the bag alone, and optionally its plot.
fn report_bag(path: &Path, plot: Option<&Path>, recover: bool) -> Result<()> {
    let bag = open_bag(path, recover)?;
    let r = report(&bag).map_err(|e| {
        if recover {
            anyhow!("{e}")
        } else {
            anyhow!("{e}\n(an interrupted or killed run: `hcas report --recover` reports the steps it holds)")
        }
    })?;
    let run = &r.run;
    println!(
        "bag {}: scenario {}, policy {}, sensing {}, seed {}, {} steps{}\n",
        path.display(),
        run.scenario,
        run.policy,
        run.sensing,
        run.seed,
        r.frames.saturating_sub(1),
        if r.complete {
            String::new()
        } else {
            format!(
                " (recovered: {} of the run's {} steps{})",
                r.frames.saturating_sub(1),
                run.steps,
                match r.partial_steps {
                    0 => String::new(),
                    n => format!("; {n} later step(s) only partly recorded, left out"),
                }
            )
        }
    );
    if let Some(why) = bag.recovery().and_then(|rec| rec.stopped_by.as_deref()) {
        println!("recovery stopped at {why}\n");
    }
    if !r.invalid.is_empty() {
        print!("{}", invalid_summary(&r.invalid));
    }
    print!("{}", table::run_table(&r.metrics));
    print!("\n{}", table::run_failures(&r.metrics));
    // What the nodes of a DDS run rejected at their boundary and how often the arbiters
    // fell back (their last `/diagnostics`).
    match diagnostics::bag_reports(&bag) {
        Ok(Some(nodes)) => print!(
            "\n{}{}",
            diagnostics::rejections_table(&nodes),
            diagnostics::fallbacks_line(&nodes)
        ),
        Ok(None) => {}
        Err(e) => println!("\n/diagnostics: not readable ({e})"),
    }
    if let Some(out) = plot {
        let f = run_frames(&bag).map_err(|e| anyhow!("{e}"))?;
        let drawn = drawing::RunPlot {
            name: &run.scenario,
            arena: None,
            paths: f.uav_ids.iter().copied().zip(&f.references).collect(),
            frames: &f.frames,
            metrics: &r.metrics,
            period_s: run.period_s,
            radius_safe_m: run.radius_safe_m,
            // The bag does not hold the vehicle parameters.
            max_heading_rate_rad_s: None,
            escapes: Vec::new(),
        };
        drawing::write(out, &drawn).with_context(|| format!("writing plot {}", out.display()))?;
        println!("\nplot written to {}", out.display());
    }
    Ok(())
}

/// The invalid messages a report left out, counted by topic and field, each with the
/// first one's step and problem.
fn invalid_summary(invalid: &[InvalidMessage]) -> String {
    let mut groups: Vec<(&InvalidMessage, usize)> = Vec::new();
    for m in invalid {
        match groups
            .iter_mut()
            .find(|(g, _)| g.topic == m.topic && g.field == m.field)
        {
            Some((_, n)) => *n += 1,
            None => groups.push((m, 1)),
        }
    }
    let mut out = format!(
        "left out {} invalid recorded message(s), as a node would:\n",
        invalid.len()
    );
    for (m, n) in groups {
        out.push_str(&format!(
            "  {} {}: {n} (first at step {}: {})\n",
            m.topic, m.field, m.step, m.problem
        ));
    }
    out.push('\n');
    out
}
