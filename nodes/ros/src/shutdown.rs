//! Clean shutdown on SIGINT and SIGTERM.
//!
//! [`Shutdown::install`] replaces the default action of SIGINT and SIGTERM (end the
//! process at once, no destructors, so peers keep seeing the node until its DDS lease
//! expires) with a flag the node's loop selects on:
//!
//! ```no_run
//! # async fn run(shutdown: hcas_ros::Shutdown) {
//! loop {
//!     tokio::select! {
//!         _ = shutdown.wait() => break,
//!         // msg = sub.recv() => { … }
//!     }
//! }
//! // then drop the entities and `node.shutdown().await` (see RosNode::shutdown)
//! # }
//! ```
//!
//! The first signal requests shutdown; a second one, should shutdown hang, exits the
//! process at once with status 128 + signal number, as shells report a killed process.
//! The signals are watched by a small thread of its own, so this works whatever
//! runtime (or none) the program uses, and before `install` returns.

use std::sync::{Arc, Mutex, OnceLock};

use tokio::sync::watch;

use crate::RosError;

/// Why shutdown was requested.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShutdownReason {
    /// SIGINT (Ctrl-C).
    Interrupt,
    /// SIGTERM (`kill`, `ros2 launch` ending, systemd).
    Terminate,
    /// [`Shutdown::request`] was called.
    Requested,
}

/// A shutdown flag: cloneable, waitable, set by a signal or by [`Shutdown::request`].
#[derive(Clone, Debug)]
pub struct Shutdown {
    tx: Arc<watch::Sender<Option<ShutdownReason>>>,
}

static PROCESS: OnceLock<Shutdown> = OnceLock::new();
static INSTALLING: Mutex<()> = Mutex::new(());

impl Shutdown {
    /// A flag no signal sets, only [`Shutdown::request`] (for tests and embedded use).
    pub fn manual() -> Self {
        Shutdown {
            tx: Arc::new(watch::channel(None).0),
        }
    }

    /// The process-wide flag set by SIGINT and SIGTERM. The first call installs the
    /// handlers (and returns once they are in place); later calls return the same flag.
    pub fn install() -> Result<Self, RosError> {
        let _one_at_a_time = INSTALLING.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(s) = PROCESS.get() {
            return Ok(s.clone());
        }
        let flag = Shutdown::manual();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), String>>();
        let handler = flag.clone();
        std::thread::Builder::new()
            .name("hcas-signals".into())
            .spawn(move || watch_signals(handler, ready_tx))
            .map_err(|e| RosError::Runtime(format!("cannot start the signal thread: {e}")))?;
        ready_rx
            .recv()
            .map_err(|_| {
                RosError::Runtime("the signal thread ended before installing handlers".into())
            })?
            .map_err(RosError::Runtime)?;
        Ok(PROCESS.get_or_init(|| flag).clone())
    }

    /// Requests shutdown (the first reason given is kept).
    pub fn request(&self) {
        self.set(ShutdownReason::Requested);
    }

    fn set(&self, reason: ShutdownReason) {
        self.tx.send_if_modified(|r| {
            if r.is_none() {
                *r = Some(reason);
                true
            } else {
                false
            }
        });
    }

    /// Whether shutdown was requested.
    pub fn is_requested(&self) -> bool {
        self.tx.borrow().is_some()
    }

    /// Why shutdown was requested, if it was.
    pub fn reason(&self) -> Option<ShutdownReason> {
        *self.tx.borrow()
    }

    /// Resolves once shutdown is requested (at once if it already was). Cancel-safe.
    pub async fn wait(&self) -> ShutdownReason {
        let mut rx = self.tx.subscribe();
        let reason = rx.wait_for(Option::is_some).await.map(|r| *r);
        // The sender lives in `self`, so the channel cannot close while we wait.
        reason.ok().flatten().unwrap_or(ShutdownReason::Requested)
    }
}

fn watch_signals(flag: Shutdown, ready: std::sync::mpsc::Sender<Result<(), String>>) {
    use tokio::signal::unix::{signal, SignalKind};
    let rt = match tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            let _ = ready.send(Err(format!("cannot build the signal runtime: {e}")));
            return;
        }
    };
    rt.block_on(async move {
        let (mut int, mut term) = match (
            signal(SignalKind::interrupt()),
            signal(SignalKind::terminate()),
        ) {
            (Ok(i), Ok(t)) => (i, t),
            (Err(e), _) | (_, Err(e)) => {
                let _ = ready.send(Err(format!("cannot install SIGINT/SIGTERM handlers: {e}")));
                return;
            }
        };
        let _ = ready.send(Ok(()));
        let mut signalled = false;
        loop {
            let (reason, signo) = tokio::select! {
                _ = int.recv() => (ShutdownReason::Interrupt, 2),
                _ = term.recv() => (ShutdownReason::Terminate, 15),
            };
            if signalled {
                // Second signal: the clean path is stuck; leave now.
                std::process::exit(128 + signo);
            }
            signalled = true;
            flag.set(reason);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn manual_flag_wakes_waiters_and_keeps_the_first_reason() {
        let s = Shutdown::manual();
        assert!(!s.is_requested());
        let waiter = {
            let s = s.clone();
            tokio::spawn(async move { s.wait().await })
        };
        s.request();
        assert_eq!(waiter.await.unwrap(), ShutdownReason::Requested);
        s.set(ShutdownReason::Interrupt);
        assert_eq!(s.reason(), Some(ShutdownReason::Requested));
        // Waiting after the fact returns at once.
        assert_eq!(s.wait().await, ShutdownReason::Requested);
    }
}
