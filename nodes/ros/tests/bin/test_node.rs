//! A tiny hcas_ros node for the process-level tests in `tests/dds.rs`.
//!
//! Subscribes to `in` (`hcas_msgs/msg/UavState`), and republishes each message on
//! `out` with `heading_rate` multiplied by the parameter `gain` when `mode` is `scale`
//! and the header stamped with the node's sim clock. Prints `ready <fqn>` on stdout
//! once its topics exist, and `bye` after a clean shutdown. Parameters: `gain`
//! (double > 0), `count` (integer ≥ 1), `mode` (`echo` or `scale`); with
//! `mode: scale` the gain may be at most 10.

use std::io::Write;
use std::process::ExitCode;

use hcas_core::params::{ParamError, ParamSet};
use hcas_msgs::msg::UavState;
use hcas_ros::{ros_info, RosError, RosNode};

#[derive(Debug)]
struct Params {
    gain: f64,
    mode: &'static str,
}

fn params(p: &ParamSet) -> Result<Params, ParamError> {
    let gain = p.positive("gain", "1")?;
    p.i64_where("count", "an integer ≥ 1", |c| c >= 1)?;
    let mode = p.choice("mode", &["echo", "scale"])?;
    if mode == "scale" && gain > 10.0 {
        return Err(p.invalid_relation("gain", "at most 10 when mode is scale"));
    }
    Ok(Params { gain, mode })
}

async fn run() -> Result<(), RosError> {
    let mut node = RosNode::builder("test_node").build(params)?;
    let sub = node.subscription::<UavState>("in", 10)?;
    let out = node.publisher::<UavState>("out", 10)?;
    let (log, shutdown, clock) = (node.logger(), node.shutdown_signal(), node.clock());
    ros_info!(log, "ready: {} -> {}", sub.topic(), out.topic());
    println!("ready {}", node.fully_qualified_name());
    let _ = std::io::stdout().flush();
    loop {
        tokio::select! {
            reason = shutdown.wait() => {
                ros_info!(log, "shutting down ({reason:?})");
                break;
            }
            msg = sub.recv() => {
                let mut msg = msg?;
                let p = node.params();
                if p.mode == "scale" {
                    msg.heading_rate *= p.gain;
                }
                msg.header.stamp = clock.now_or_zero();
                out.publish_async(msg).await?;
            }
        }
    }
    drop((sub, out));
    node.shutdown().await;
    println!("bye");
    Ok(())
}

fn main() -> ExitCode {
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("hcas_ros_test_node: cannot start tokio: {e}");
            return ExitCode::from(1);
        }
    };
    match rt.block_on(run()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hcas_ros_test_node: {e}");
            ExitCode::from(2)
        }
    }
}
