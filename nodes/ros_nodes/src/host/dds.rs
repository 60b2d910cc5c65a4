//! A [`StepNode`] over DDS.

use std::sync::Arc;
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use futures::future::BoxFuture;
use hcas_msgs::RosMessage;
use hcas_ros::ros2_client::gid::Gid;
use hcas_ros::ros2_client::QosProfile;
use hcas_ros::{Logger, Publisher, RosNode, Subscription, WriterNames};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::{stepping, Inbox, Offer, StepNode, UavNodeParams};
use crate::boundary::{Admit, Gate, Rejections, UNIDENTIFIED_WRITER};
use crate::diagnostics::Reporter;
use crate::messages::{with_type, Message, Stamped, TypeVisitor};
use crate::writers::Writers;

/// What a subscription forwards to the step loop: input index and message with its
/// writer's GID, or why a sample could not be read.
type Arrival = (usize, Result<(Message, Gid), String>);

trait Forward: Send + Sync {
    fn topic(&self) -> &str;
    fn forward(self: Box<Self>, index: usize, tx: mpsc::UnboundedSender<Arrival>)
        -> JoinHandle<()>;
}

impl<M: RosMessage + Stamped> Forward for Subscription<M> {
    fn topic(&self) -> &str {
        Subscription::topic(self)
    }

    fn forward(
        self: Box<Self>,
        index: usize,
        tx: mpsc::UnboundedSender<Arrival>,
    ) -> JoinHandle<()> {
        let sub = Arc::new(*self);
        tokio::spawn(async move {
            loop {
                let arrival = match sub.recv_with_info().await {
                    Ok((m, info)) => Ok((Arc::new(m) as Message, info.publisher_gid())),
                    Err(e) => Err(e.to_string()),
                };
                if tx.send((index, arrival)).is_err() {
                    return;
                }
            }
        })
    }
}

/// Creates a subscription (`E` = [`Box<dyn Forward>`]) or a publisher (`E` =
/// [`Box<dyn Publish>`]) of the type visited.
struct Create<'a, P, E> {
    node: &'a mut RosNode<P>,
    topic: &'a str,
    qos: QosProfile,
    _entity: std::marker::PhantomData<E>,
}

impl<'a, P, E> Create<'a, P, E> {
    /// Reliable, keep-last `depth`; transient-local where `latched`.
    fn new(node: &'a mut RosNode<P>, topic: &'a str, depth: usize, latched: bool) -> Self {
        Self {
            node,
            topic,
            qos: hcas_ros::reliable_or_latched(depth, latched),
            _entity: std::marker::PhantomData,
        }
    }
}

impl<P: Send + Sync + 'static> TypeVisitor for Create<'_, P, Box<dyn Forward>> {
    type Output = Result<Box<dyn Forward>>;
    fn visit<M: RosMessage + Stamped>(self) -> Self::Output {
        Ok(Box::new(
            self.node.subscription_with_qos::<M>(self.topic, self.qos)?,
        ))
    }
}

trait Publish: Send + Sync {
    fn publish<'a>(&'a self, m: &'a Message) -> BoxFuture<'a, Result<()>>;
}

impl<M: RosMessage + Stamped> Publish for Publisher<M> {
    fn publish<'a>(&'a self, m: &'a Message) -> BoxFuture<'a, Result<()>> {
        Box::pin(async move {
            let m = m.as_any().downcast_ref::<M>().ok_or_else(|| {
                anyhow!(
                    "{}: a {} message for a {} topic",
                    Publisher::topic(self),
                    m.type_name(),
                    M::TYPE_NAME
                )
            })?;
            self.publish_async(m.clone()).await?;
            Ok(())
        })
    }
}

impl<P: Send + Sync + 'static> TypeVisitor for Create<'_, P, Box<dyn Publish>> {
    type Output = Result<Box<dyn Publish>>;
    fn visit<M: RosMessage + Stamped>(self) -> Self::Output {
        Ok(Box::new(
            self.node.publisher_with_qos::<M>(self.topic, self.qos)?,
        ))
    }
}

/// Publishes `outputs` on their publishers (`pubs`, by output index of `spec`).
async fn publish_all(
    spec: &super::NodeSpec,
    pubs: &[Box<dyn Publish>],
    outputs: impl IntoIterator<Item = (&'static str, Message)>,
) -> Result<()> {
    for (topic, m) in outputs {
        let i = spec
            .output(topic)
            .ok_or_else(|| anyhow!("{}: output {topic} is not declared", spec.name))?;
        pubs[i].publish(&m).await?;
    }
    Ok(())
}

/// Runs node `N` on `node` until shutdown (Ctrl-C, SIGTERM) or an error (a lockstep
/// input missing past `stepping.timeout_s`, a failed publish, a failed step).
pub async fn run<N: StepNode>(mut node: RosNode<N::Params>) -> Result<()> {
    let params = node.params();
    let common = params.common();
    let spec = N::SPEC;
    spec.check().map_err(|e| anyhow!(e))?;
    let fleet_len = common.fleet.len();
    let mut step_node = N::new(&params)?;
    let (tx, mut rx) = mpsc::unbounded_channel();
    let mut names = Vec::new();
    let mut forwarders = Vec::new();
    for (i, input) in spec.inputs.iter().enumerate() {
        let create = Create::<_, Box<dyn Forward>>::new(
            &mut node,
            input.topic,
            input.depth(fleet_len),
            input.latched(),
        );
        let sub = with_type(input.type_name, create)
            .ok_or_else(|| {
                anyhow!(
                    "{}: input {} of unknown type {}",
                    spec.name,
                    input.topic,
                    input.type_name
                )
            })?
            .with_context(|| format!("subscribe to {}", input.topic))?;
        names.push(sub.topic().to_string());
        forwarders.push(sub.forward(i, tx.clone()));
    }
    drop(tx);
    let mut pubs = Vec::new();
    for output in spec.outputs {
        let create = Create::<_, Box<dyn Publish>>::new(
            &mut node,
            output.topic,
            output.depth.of(fleet_len),
            output.latched,
        );
        let p = with_type(output.type_name, create)
            .ok_or_else(|| {
                anyhow!(
                    "{}: output {} of unknown type {}",
                    spec.name,
                    output.topic,
                    output.type_name
                )
            })?
            .with_context(|| format!("publish on {}", output.topic))?;
        pubs.push(p);
    }
    let writers = Writers::new(&names, &common.fleet, &node.ros_args().remaps)
        .with_context(|| format!("{}: resolve the owners of its inputs", spec.name))?;
    let mut graph = WriterNames::start(&mut node)?;
    let mut gate = Gate::new(writers);
    let mut inbox = Inbox::new(
        spec,
        stepping(common),
        common.uav_id,
        common.fleet.clone(),
        names,
    )?;
    let log = node.logger();
    let shutdown = node.shutdown_signal();
    let fqn = node.fully_qualified_name().to_string();
    let mut rejections = Rejections::default();
    let mut reporter = Reporter::new(&mut node, common.vehicle.period_s)?;
    let mut last_done: Option<u64> = None;
    let result: Result<()> = async {
        loop {
            while let Some(k) = inbox.ready(Instant::now()) {
                let outputs = step_node
                    .step(&inbox.inputs(k, Some(&log)))
                    .with_context(|| format!("{fqn}: step {k}"))?;
                publish_all(spec, &pubs, outputs.iter().cloned()).await?;
                inbox.done(k, outputs, Instant::now());
                reporter.set_counters(step_node.counters());
                last_done = Some(k);
            }
            reporter.publish_if_due(&rejections, last_done, &log).await;
            let timeout = inbox.timeout_at().map(tokio::time::Instant::from_std);
            let deadline = inbox.realtime_deadline_at().map(tokio::time::Instant::from_std);
            let report = reporter.next_at(&rejections).map(tokio::time::Instant::from_std);
            tokio::select! {
                _ = tokio::time::sleep_until(report.unwrap_or_else(tokio::time::Instant::now)), if report.is_some() => {}
                _ = shutdown.wait() => return Ok(()),
                a = rx.recv() => match a {
                    Some((i, Ok((m, writer)))) => {
                        let uav_id = m.step_key().map_or(0, |k| k.uav_id);
                        let (admit, pushed_out) = gate.admit(&graph, i, uav_id, writer, m);
                        if let Some(j) = pushed_out {
                            rejections.reject(&log, inbox.name(j), UNIDENTIFIED_WRITER, "its writer is named by no node of the graph");
                        }
                        take(spec, &pubs, &mut inbox, &mut rejections, &log, i, admit).await?;
                    }
                    Some((i, Err(e))) => rejections.reject(&log, inbox.name(i), "unreadable", &e),
                    None => return Ok(()),
                },
                _ = graph.changed() => {
                    for (i, admit) in gate.release(&graph) {
                        take(spec, &pubs, &mut inbox, &mut rejections, &log, i, admit).await?;
                    }
                }
                _ = tokio::time::sleep_until(deadline.unwrap_or_else(tokio::time::Instant::now)), if deadline.is_some() => {}
                _ = tokio::time::sleep_until(timeout.unwrap_or_else(tokio::time::Instant::now)), if timeout.is_some() => {
                    return Err(anyhow!("{:#}{}", inbox.timeout_error(&fqn), gate.held_note()));
                }
            }
        }
    }
    .await;
    reporter.finish(&rejections, last_done, &log).await;
    hcas_ros::logging::shutting_down();
    for f in forwarders {
        f.abort();
        let _ = f.await;
    }
    drop(pubs);
    graph.close().await;
    node.shutdown().await;
    result
}

/// Offers an admitted sample of input `i` to the inbox, publishing the resend it may
/// ask for, or counts why it is not used.
async fn take(
    spec: &super::NodeSpec,
    pubs: &[Box<dyn Publish>],
    inbox: &mut Inbox,
    rejections: &mut Rejections,
    log: &Logger,
    i: usize,
    admit: Admit<Message>,
) -> Result<()> {
    let Some(m) = admit.into_sample(inbox.name(i), rejections, log) else {
        return Ok(());
    };
    match inbox.offer(i, m, Instant::now()) {
        Offer::Resend(step) => publish_all(spec, pubs, inbox.resend(step)).await?,
        offer => {
            if let Some(reason) = offer.rejection() {
                let detail = match &offer {
                    Offer::Invalid(e) => e.to_string(),
                    Offer::WrongUav(id) => format!("uav_id {id}"),
                    Offer::TooFarAhead(k) => format!("step {k}"),
                    _ => String::new(),
                };
                rejections.reject(log, inbox.name(i), reason, &detail);
            }
        }
    }
    Ok(())
}
