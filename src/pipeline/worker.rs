//! The planner on its own thread, for links whose control loop must not wait for a
//! plan (FRI answers every 1-5 ms; a plan takes a few milliseconds, a cold one ~100).
//!
//! The worker owns its [`Planner`] (built inside the thread: the planner's compiled
//! model is not `Send`). The control loop submits a planning input when the worker
//! is idle and polls for the result on every tick, so it never blocks; a plan then
//! takes effect when it arrives, which is what a real robot sees.

use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::Instant;

use super::error::{PipelineError, Result};
use crate::plan::{Plan, PlanStats, PlanningInput};
use crate::planner::{Planner, PlannerConfig, PlannerError, PlannerVariant};

/// What the control loop asks of the worker.
enum Request {
    /// Prime the planner with a stored guess ([`Planner::prime`]).
    Prime(Box<PlanningInput>),
    /// Plan (or re-plan).
    Plan(Box<PlanningInput>),
}

/// One finished request.
#[derive(Debug)]
pub(crate) struct Finished {
    /// `t0` of the input it was planned from (s).
    pub t0: f64,
    /// The plan, or why there is none.
    pub result: std::result::Result<Plan, PlannerError>,
    /// Wall-clock time of the planner call (ms).
    pub mmto_ms: f64,
}

/// A priming reply: the stored guess's statistics.
type Primed = std::result::Result<PlanStats, PlannerError>;

/// Replies of the worker thread.
enum Reply {
    Primed(Primed),
    Planned(Finished),
}

/// A planner running on a background thread.
pub(crate) struct PlannerWorker {
    requests: Option<Sender<Request>>,
    replies: Receiver<Reply>,
    busy: bool,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for PlannerWorker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlannerWorker")
            .field("busy", &self.busy)
            .finish()
    }
}

fn disconnected() -> PipelineError {
    PipelineError::input("planner thread", "stopped unexpectedly")
}

impl PlannerWorker {
    /// Starts the thread with a planner of `config` and `variant`.
    ///
    /// # Errors
    /// An invalid configuration, or a thread that cannot be spawned.
    pub fn spawn(config: PlannerConfig, variant: PlannerVariant) -> Result<Self> {
        // Validate here so that a bad configuration is an error of the caller, not a
        // silent thread exit.
        config
            .validate()
            .map_err(|e| PipelineError::input("planner", e.to_string()))?;
        let (requests, inbox) = mpsc::channel::<Request>();
        let (outbox, replies) = mpsc::channel::<Reply>();
        let thread = std::thread::Builder::new()
            .name("planner".to_owned())
            .spawn(move || serve(config, variant, &inbox, &outbox))
            .map_err(|e| PipelineError::input("planner thread", e.to_string()))?;
        Ok(Self {
            requests: Some(requests),
            replies,
            busy: false,
            thread: Some(thread),
        })
    }

    /// Primes the planner with a stored guess and waits for it (done before a run).
    ///
    /// # Errors
    /// A stopped thread; the planner's own error is returned inside.
    pub fn prime(&mut self, input: PlanningInput) -> Result<Primed> {
        if self.busy {
            return Err(PipelineError::input("planner thread", "busy"));
        }
        self.send(Request::Prime(Box::new(input)))?;
        match self.replies.recv().map_err(|_| disconnected())? {
            Reply::Primed(stats) => Ok(stats),
            Reply::Planned(_) => Err(PipelineError::input(
                "planner thread",
                "answered a prime with a plan",
            )),
        }
    }

    /// Whether a plan is being computed.
    pub fn is_busy(&self) -> bool {
        self.busy
    }

    /// Starts planning `input`; `false` (and nothing sent) while busy.
    ///
    /// # Errors
    /// A stopped thread.
    pub fn submit(&mut self, input: PlanningInput) -> Result<bool> {
        if self.busy {
            return Ok(false);
        }
        self.send(Request::Plan(Box::new(input)))?;
        self.busy = true;
        Ok(true)
    }

    /// The finished plan, if one arrived since the last poll (never blocks).
    ///
    /// # Errors
    /// A thread that stopped while a plan was due.
    pub fn poll(&mut self) -> Result<Option<Finished>> {
        if !self.busy {
            return Ok(None);
        }
        match self.replies.try_recv() {
            Ok(Reply::Planned(done)) => {
                self.busy = false;
                Ok(Some(done))
            }
            Ok(Reply::Primed(_)) => Err(PipelineError::input(
                "planner thread",
                "answered a plan with a prime",
            )),
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => Err(disconnected()),
        }
    }

    fn send(&self, request: Request) -> Result<()> {
        self.requests
            .as_ref()
            .ok_or_else(disconnected)?
            .send(request)
            .map_err(|_| disconnected())
    }
}

impl Drop for PlannerWorker {
    fn drop(&mut self) {
        // Closing the channel ends the thread after its current plan.
        self.requests = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The thread's loop: one reply per request until the channel closes.
fn serve(
    config: PlannerConfig,
    variant: PlannerVariant,
    inbox: &Receiver<Request>,
    outbox: &Sender<Reply>,
) {
    let Ok(mut planner) = Planner::new(config, variant) else {
        return; // validated by `spawn`; dropping the outbox reports the stop
    };
    while let Ok(request) = inbox.recv() {
        let reply = match request {
            Request::Prime(input) => Reply::Primed(planner.prime(&input)),
            Request::Plan(input) => {
                let start = Instant::now();
                let result = planner.plan(&input);
                Reply::Planned(Finished {
                    t0: input.t0,
                    result,
                    mmto_ms: start.elapsed().as_secs_f64() * 1e3,
                })
            }
        };
        if outbox.send(reply).is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_config_is_an_error_of_the_caller() {
        let config = PlannerConfig {
            tol: -1.0,
            ..PlannerConfig::default()
        };
        assert!(PlannerWorker::spawn(config, PlannerVariant::Aware).is_err());
    }

    #[test]
    fn an_idle_worker_has_nothing_to_poll_and_stops_on_drop() {
        let mut worker = PlannerWorker::spawn(PlannerConfig::default(), PlannerVariant::Aware)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(!worker.is_busy());
        assert!(worker.poll().unwrap_or_else(|e| panic!("{e}")).is_none());
        drop(worker);
    }
}
