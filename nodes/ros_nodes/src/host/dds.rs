//! A [`StepNode`] over DDS.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use futures::future::BoxFuture;
use hcas_msgs::RosMessage;
use hcas_ros::{ros_warn, Publisher, RosNode, Subscription};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::{stepping, Inbox, Offer, StepNode, UavNodeParams};
use crate::messages::{with_type, Message, Stamped, TypeVisitor};

/// What a subscription forwards to the step loop: input index and message, or why
/// a sample could not be read.
type Arrival = (usize, Result<Message, String>);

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
                let arrival = match sub.recv().await {
                    Ok(m) => Ok(Arc::new(m) as Message),
                    Err(e) => Err(e.to_string()),
                };
                let failed = arrival.is_err();
                if tx.send((index, arrival)).is_err() {
                    return;
                }
                if failed {
                    // A reader that keeps failing must not spin.
                    tokio::time::sleep(Duration::from_millis(10)).await;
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
    depth: usize,
    _entity: std::marker::PhantomData<E>,
}

impl<'a, P, E> Create<'a, P, E> {
    fn new(node: &'a mut RosNode<P>, topic: &'a str, depth: usize) -> Self {
        Self {
            node,
            topic,
            depth,
            _entity: std::marker::PhantomData,
        }
    }
}

impl<P: Send + Sync + 'static> TypeVisitor for Create<'_, P, Box<dyn Forward>> {
    type Output = Result<Box<dyn Forward>>;
    fn visit<M: RosMessage + Stamped>(self) -> Self::Output {
        Ok(Box::new(
            self.node.subscription::<M>(self.topic, self.depth)?,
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
        Ok(Box::new(self.node.publisher::<M>(self.topic, self.depth)?))
    }
}

/// Rejected messages counted by topic and reason. A warning is due at the 1st, 10th,
/// 100th, … of each (so a flood cannot flood the log).
#[derive(Debug, Default)]
struct Rejections {
    counts: std::collections::BTreeMap<(String, &'static str), u64>,
}

impl Rejections {
    /// Counts one; the count so far when a warning is due.
    fn count(&mut self, topic: &str, reason: &'static str) -> Option<u64> {
        let n = self.counts.entry((topic.to_string(), reason)).or_default();
        *n += 1;
        let mut due = 1;
        while due < *n {
            due = due.saturating_mul(10);
        }
        (due == *n).then_some(*n)
    }

    /// `topic reason ×n, …`, or `None` when nothing was rejected.
    fn summary(&self) -> Option<String> {
        (!self.counts.is_empty()).then(|| {
            self.counts
                .iter()
                .map(|((t, r), n)| format!("{t} {r} ×{n}"))
                .collect::<Vec<_>>()
                .join(", ")
        })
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
        let create =
            Create::<_, Box<dyn Forward>>::new(&mut node, input.topic, input.depth(fleet_len));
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
        let create =
            Create::<_, Box<dyn Publish>>::new(&mut node, output.topic, output.depth.of(fleet_len));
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
    let result: Result<()> = async {
        loop {
            while let Some(k) = inbox.ready(Instant::now()) {
                let outputs = step_node
                    .step(&inbox.inputs(k, Some(&log)))
                    .with_context(|| format!("{fqn}: step {k}"))?;
                publish_all(spec, &pubs, outputs.iter().cloned()).await?;
                inbox.done(k, outputs, Instant::now());
            }
            let timeout = inbox.timeout_at().map(tokio::time::Instant::from_std);
            let deadline = inbox.realtime_deadline_at().map(tokio::time::Instant::from_std);
            tokio::select! {
                _ = shutdown.wait() => return Ok(()),
                a = rx.recv() => match a {
                    Some((i, Ok(m))) => match inbox.offer(i, m, Instant::now()) {
                        Offer::Resend(step) => publish_all(spec, &pubs, inbox.resend(step)).await?,
                        offer => {
                            if let Some(reason) = offer.rejection() {
                                let detail = match &offer {
                                    Offer::Invalid(e) => e.to_string(),
                                    Offer::WrongUav(id) => format!("uav_id {id}"),
                                    Offer::TooFarAhead(k) => format!("step {k}"),
                                    _ => String::new(),
                                };
                                if let Some(n) = rejections.count(inbox.name(i), reason) {
                                    ros_warn!(log, "{}: message rejected ({reason}: {detail}); {n} so far", inbox.name(i));
                                }
                            }
                        }
                    },
                    Some((i, Err(e))) => {
                        if let Some(n) = rejections.count(inbox.name(i), "unreadable") {
                            ros_warn!(log, "{}: sample dropped, unreadable: {e}; {n} so far", inbox.name(i));
                        }
                    }
                    None => return Ok(()),
                },
                _ = tokio::time::sleep_until(deadline.unwrap_or_else(tokio::time::Instant::now)), if deadline.is_some() => {}
                _ = tokio::time::sleep_until(timeout.unwrap_or_else(tokio::time::Instant::now)), if timeout.is_some() => {
                    return Err(inbox.timeout_error(&fqn));
                }
            }
        }
    }
    .await;
    if let Some(w) = step_node.finish() {
        ros_warn!(log, "{w}");
    }
    if let Some(summary) = rejections.summary() {
        ros_warn!(log, "messages rejected: {summary}");
    }
    hcas_ros::logging::shutting_down();
    for f in forwarders {
        f.abort();
        let _ = f.await;
    }
    drop(pubs);
    node.shutdown().await;
    result
}

#[cfg(test)]
mod tests {
    use super::Rejections;

    #[test]
    fn rejections_warn_at_the_first_tenth_and_hundredth_of_each() {
        let mut r = Rejections::default();
        let due: Vec<u64> = (0..150)
            .filter_map(|_| r.count("/uav1/cmd/dmpc", "invalid field"))
            .collect();
        assert_eq!(due, vec![1, 10, 100]);
        assert_eq!(r.count("/fleet/intent", "invalid field"), Some(1));
        assert_eq!(
            r.summary().unwrap(),
            "/fleet/intent invalid field ×1, /uav1/cmd/dmpc invalid field ×150"
        );
        assert_eq!(Rejections::default().summary(), None);
    }
}
