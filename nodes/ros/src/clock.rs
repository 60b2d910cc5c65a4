//! Simulation time: `/clock` as `rosgraph_msgs/msg/Clock`, the way ROS 2 publishes it.
//!
//! # The clock convention
//! - `sensing_sim` publishes `/clock` ([`ClockPublisher`]); every node declares
//!   `use_sim_time = true` and follows it.
//! - Each node subscribes to `/clock` itself, typed `rosgraph_msgs/msg/Clock`, and
//!   keeps its own [`SimClock`]: that is the node's time. `Node::time_now()` of
//!   ros2-client is not used. ros2-client's own Spinner also reads `/clock`; upstream
//!   types that reader `builtin_interfaces/msg/Time`, which put two types on the
//!   graph's `/clock` (`ros2 topic echo /clock` refuses such a topic); the vendored copy
//!   types it `rosgraph_msgs/msg/Clock` (vendor/README.md), so the graph shows one type.
//! - Until the first `/clock` message the sim clock is unset ([`SimClock::now`] is
//!   `None`); ROS reads that as time 0.
//! - The clock follows what it receives, also backwards (a bag replay that loops).
//! - `/clock` QoS, as rclcpp's `ClockQoS`: the reader is **best-effort, keep-last 1**
//!   (it matches every writer, reliable or not: only the newest time matters, and a
//!   lost sample is superseded by the next one); [`ClockPublisher`] is **reliable,
//!   keep-last 1** (it matches every reader). Nothing in lockstep stepping depends on
//!   `/clock`: step data carries its own stamps.
//! - `/clock` is resolved like any name, so `-r /clock:=/sim/clock` moves it.

use std::time::Duration;

use futures::StreamExt;
use hcas_msgs::builtin_interfaces::msg::Time;
use hcas_msgs::rosgraph_msgs::msg::Clock;
use ros2_client::{qos::History, Context, QosProfile};
use tokio::sync::{oneshot, watch};

use crate::topic::{reliable, Publisher};
use crate::RosError;

/// The QoS of the `/clock` reader: best-effort, volatile, keep-last 1 (rclcpp `ClockQoS`).
pub fn clock_subscription_qos() -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth: 1 })
}

/// The QoS of the `/clock` writer: reliable, volatile, keep-last 1.
pub fn clock_publisher_qos() -> QosProfile {
    reliable(1)
}

/// Nanoseconds since the clock's epoch of a `builtin_interfaces/Time`.
pub fn time_to_nanos(t: &Time) -> i64 {
    i64::from(t.sec) * 1_000_000_000 + i64::from(t.nanosec)
}

/// The `builtin_interfaces/Time` of `nanos` nanoseconds (floor division, so negative
/// times keep `nanosec` in [0, 1e9) as ROS requires).
pub fn time_from_nanos(nanos: i64) -> Time {
    Time {
        sec: nanos.div_euclid(1_000_000_000) as i32,
        nanosec: nanos.rem_euclid(1_000_000_000) as u32,
    }
}

/// The `builtin_interfaces/Time` of `secs` seconds, rounded to the nanosecond.
pub fn time_from_secs(secs: f64) -> Time {
    time_from_nanos((secs * 1e9).round() as i64)
}

/// A `builtin_interfaces/Time` in seconds.
pub fn time_to_secs(t: &Time) -> f64 {
    f64::from(t.sec) + f64::from(t.nanosec) * 1e-9
}

/// The node's simulation clock, fed by its `/clock` subscription. Cheap to clone; every
/// clone sees the same time.
#[derive(Clone, Debug)]
pub struct SimClock {
    rx: watch::Receiver<Option<Time>>,
}

impl SimClock {
    /// The newest `/clock` time, `None` before the first message.
    pub fn now(&self) -> Option<Time> {
        self.rx.borrow().clone()
    }

    /// The newest `/clock` time, 0 before the first message (the ROS convention).
    pub fn now_or_zero(&self) -> Time {
        self.now().unwrap_or_default()
    }

    /// The newest `/clock` time in nanoseconds, `None` before the first message.
    pub fn now_nanos(&self) -> Option<i64> {
        self.now().map(|t| time_to_nanos(&t))
    }

    /// Waits for the next `/clock` message after the last one this clone has seen and
    /// returns its time.
    pub async fn changed(&mut self) -> Result<Time, RosError> {
        self.rx.changed().await.map_err(|_| closed())?;
        Ok(self.rx.borrow_and_update().clone().unwrap_or_default())
    }

    /// Waits until the clock reads at least `t` (returns at once if it already does).
    pub async fn wait_until(&mut self, t: &Time) -> Result<Time, RosError> {
        let target = time_to_nanos(t);
        let reached = self
            .rx
            .wait_for(|now| now.as_ref().is_some_and(|now| time_to_nanos(now) >= target))
            .await
            .map_err(|_| closed())?;
        Ok(reached.clone().unwrap_or_default())
    }

    /// A clock that only moves when `sender` is used: for tests of code that takes a
    /// [`SimClock`] without DDS.
    pub fn manual() -> (watch::Sender<Option<Time>>, SimClock) {
        let (tx, rx) = watch::channel(None);
        (tx, SimClock { rx })
    }
}

fn closed() -> RosError {
    RosError::Runtime("the node's /clock task has stopped (the node was shut down)".into())
}

/// The task that keeps a [`SimClock`]: reads `/clock` until told to stop, then drops
/// its reader before its clone of the participant.
pub(crate) struct ClockTask {
    pub(crate) clock: SimClock,
    pub(crate) stop: Option<oneshot::Sender<()>>,
    pub(crate) handle: Option<tokio::task::JoinHandle<()>>,
}

impl ClockTask {
    pub(crate) fn spawn(
        sub: ros2_client::Subscription<Clock>,
        topic: String,
        context: Context,
    ) -> Self {
        let (tx, rx) = watch::channel(None);
        let (stop_tx, mut stop_rx) = oneshot::channel::<()>();
        let handle = tokio::spawn(async move {
            {
                let stream = sub.async_stream();
                futures::pin_mut!(stream);
                loop {
                    tokio::select! {
                        _ = &mut stop_rx => break,
                        item = stream.next() => match item {
                            Some(Ok((clock, _))) => {
                                tx.send_replace(Some(clock.clock));
                            }
                            Some(Err(e)) => tracing::warn!("{topic}: cannot read rosgraph_msgs/msg/Clock: {e}"),
                            None => break,
                        },
                    }
                }
            }
            drop(sub);
            drop(context);
        });
        ClockTask {
            clock: SimClock { rx },
            stop: Some(stop_tx),
            handle: Some(handle),
        }
    }

    /// Stops the task; waits up to `timeout` for it to finish.
    pub(crate) async fn stop(&mut self, timeout: Duration) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(handle) = self.handle.take() {
            let _ = tokio::time::timeout(timeout, handle).await;
        }
    }

    /// Tells the task to stop without waiting.
    pub(crate) fn signal_stop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
    }
}

/// Publishes `/clock` as `rosgraph_msgs/msg/Clock` (reliable, keep-last 1).
pub struct ClockPublisher {
    inner: Publisher<Clock>,
}

impl ClockPublisher {
    pub(crate) fn new(inner: Publisher<Clock>) -> Self {
        Self { inner }
    }

    /// The resolved clock topic (normally `/clock`).
    pub fn topic(&self) -> &str {
        self.inner.topic()
    }

    /// Publishes the time `t`.
    pub fn publish(&self, t: Time) -> Result<(), RosError> {
        self.inner.publish(Clock { clock: t })
    }

    /// Publishes the time `t`, waiting asynchronously when the send window is full.
    pub async fn publish_async(&self, t: Time) -> Result<(), RosError> {
        self.inner.publish_async(Clock { clock: t }).await
    }

    /// Publishes the time `nanos` nanoseconds.
    pub fn publish_nanos(&self, nanos: i64) -> Result<(), RosError> {
        self.publish(time_from_nanos(nanos))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_conversions_keep_nanosec_in_range() {
        assert_eq!(
            time_from_nanos(1_500_000_000),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(
            time_from_nanos(-1),
            Time {
                sec: -1,
                nanosec: 999_999_999
            }
        );
        assert_eq!(time_to_nanos(&time_from_nanos(-1)), -1);
        assert_eq!(
            time_from_secs(0.1),
            Time {
                sec: 0,
                nanosec: 100_000_000
            }
        );
        assert!(
            (time_to_secs(&Time {
                sec: 2,
                nanosec: 250_000_000
            }) - 2.25)
                .abs()
                < 1e-12
        );
    }

    #[tokio::test]
    async fn manual_clock_waits_and_follows() {
        let (tx, mut clock) = SimClock::manual();
        assert_eq!(clock.now(), None);
        assert_eq!(clock.now_or_zero(), Time::default());
        let mut waiter = clock.clone();
        let wait =
            tokio::spawn(async move { waiter.wait_until(&time_from_secs(2.0)).await.unwrap() });
        tx.send_replace(Some(time_from_secs(1.0)));
        assert_eq!(clock.changed().await.unwrap(), time_from_secs(1.0));
        tx.send_replace(Some(time_from_secs(2.5)));
        assert_eq!(wait.await.unwrap(), time_from_secs(2.5));
        assert_eq!(clock.now_nanos(), Some(2_500_000_000));
    }
}
