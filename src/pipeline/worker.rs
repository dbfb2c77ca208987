//! Training in the background: a worker thread runs a job (the pipeline, or any closure),
//! streams its events over a channel, can be cancelled, and turns a panic inside the job into
//! an error message instead of taking the caller (the app) down.
//!
//! Cancelling sets a flag the job's event callback returns as `ControlFlow::Break`; the
//! pipeline checks it after every optimiser step of every GP-LVM fit, between stages, and its
//! structure search is quick at the stream counts it runs exactly (≤ 20), so a cancel lands
//! within one iteration.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the worker reports.
#[derive(Debug)]
pub enum Report<E, T> {
    /// An event of the job (progress, intermediate states).
    Event(E),
    /// The job finished.
    Done(T),
    /// The job returned an error or panicked; the message says which.
    Failed(String),
    /// The job stopped because it was cancelled.
    Cancelled,
}

/// A running job.
pub struct Worker<E, T> {
    cancel: Arc<AtomicBool>,
    reports: Receiver<Report<E, T>>,
    handle: Option<JoinHandle<()>>,
}

/// The job's side: send events, learn of a cancel.
pub struct Context<E, T> {
    cancel: Arc<AtomicBool>,
    reports: Sender<Report<E, T>>,
}

impl<E, T> Context<E, T> {
    /// Sends an event; `Break` once the job has been cancelled.
    pub fn send(&self, event: E) -> ControlFlow<()> {
        let _ = self.reports.send(Report::Event(event));
        self.flow()
    }

    /// `Break` once the job has been cancelled.
    pub fn flow(&self) -> ControlFlow<()> {
        if self.cancel.load(Ordering::Relaxed) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

impl<E: Send + 'static, T: Send + 'static> Worker<E, T> {
    /// Starts `job` on its own thread. The job returns `Ok(T)`, or `Err(message)`; a job that
    /// returns after a cancel is reported as cancelled whatever it returned.
    pub fn spawn<F>(job: F) -> Worker<E, T>
    where
        F: FnOnce(&Context<E, T>) -> Result<T, String> + Send + 'static,
    {
        let cancel = Arc::new(AtomicBool::new(false));
        let (tx, reports) = channel::<Report<E, T>>();
        let ctx = Context {
            cancel: cancel.clone(),
            reports: tx,
        };
        let handle = std::thread::Builder::new()
            .name("latentbn-worker".into())
            .spawn(move || {
                let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(&ctx)));
                let cancelled = ctx.cancelled();
                let report = match outcome {
                    _ if cancelled => Report::Cancelled,
                    Ok(Ok(t)) => Report::Done(t),
                    Ok(Err(message)) => Report::Failed(message),
                    Err(p) => {
                        Report::Failed(format!("training panicked: {}", panic_message(p.as_ref())))
                    }
                };
                let _ = ctx.reports.send(report);
            })
            .expect("a thread");
        Worker {
            cancel,
            reports,
            handle: Some(handle),
        }
    }

    /// The next report if there is one (never blocks: for a UI frame).
    pub fn poll(&self) -> Option<Report<E, T>> {
        self.reports.try_recv().ok()
    }

    /// Waits up to `timeout` for the next report.
    pub fn wait(&self, timeout: Duration) -> Option<Report<E, T>> {
        self.reports.recv_timeout(timeout).ok()
    }

    /// Asks the job to stop.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether the thread has ended.
    pub fn finished(&self) -> bool {
        self.handle.as_ref().is_none_or(JoinHandle::is_finished)
    }

    /// Cancels and waits up to `timeout` for the thread to end; true when it did.
    pub fn stop(&mut self, timeout: Duration) -> bool {
        self.cancel();
        let start = Instant::now();
        while !self.finished() {
            if start.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        true
    }
}

impl<E, T> Drop for Worker<E, T> {
    /// Dropping a worker cancels it; the thread ends on its own (it is not joined here, so
    /// closing a window never waits on training).
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_job_is_a_failure_message_and_the_caller_goes_on() {
        let w: Worker<u32, ()> = Worker::spawn(|ctx| {
            let _ = ctx.send(1);
            panic!("injected failure in training");
        });
        let mut seen = Vec::new();
        loop {
            match w.wait(Duration::from_secs(5)).expect("a report") {
                Report::Event(e) => seen.push(e),
                Report::Failed(m) => {
                    assert!(m.contains("injected failure in training"), "{m}");
                    break;
                }
                other => panic!("unexpected {other:?}"),
            }
        }
        assert_eq!(seen, vec![1]);
        let w: Worker<(), ()> = Worker::spawn(|_| Err("stream 'x': column 'c' is constant".into()));
        assert!(
            matches!(w.wait(Duration::from_secs(5)), Some(Report::Failed(m)) if m.contains("constant"))
        );
    }

    #[test]
    fn cancel_stops_a_long_job_quickly() {
        let mut w: Worker<usize, ()> = Worker::spawn(|ctx| {
            for i in 0.. {
                std::thread::sleep(Duration::from_millis(5));
                if ctx.send(i).is_break() {
                    return Ok(());
                }
            }
            Ok(())
        });
        assert!(matches!(
            w.wait(Duration::from_secs(5)),
            Some(Report::Event(_))
        ));
        let t = Instant::now();
        assert!(w.stop(Duration::from_secs(1)));
        assert!(
            t.elapsed() < Duration::from_millis(200),
            "{:?}",
            t.elapsed()
        );
        let mut last = None;
        while let Some(r) = w.poll() {
            last = Some(r);
        }
        assert!(matches!(last, Some(Report::Cancelled)), "{last:?}");
    }
}
