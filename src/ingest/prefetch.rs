//! Work done ahead on the rayon pool, handed out in the order it is asked for: the chunk
//! decompression (and CRC check) of the MCAP reader.
//!
//! A [`Prefetch`] knows the order in which its keys will probably be taken (the *plan*: the
//! chunks in the order [`super::Messages`] loads them). Taking a key starts the work of the
//! next keys of the plan on the pool, at most `window` of them started and not yet taken, so
//! memory is bounded by the window (window × the largest chunk), not by the file. A key is
//! always done exactly once: by a pool thread that started it, or, when it was not started yet
//! (or was never planned), by the thread that takes it. A taker waits only for work a pool
//! thread is actually running, so taking from inside a rayon worker cannot deadlock, and
//! `RAYON_NUM_THREADS=1` still works (one pool thread ahead of the taker).
//!
//! The results are the same values, in the same order of taking, as doing the work inline:
//! the warnings and errors built from them come out exactly as without prefetching.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};

enum State<T> {
    Queued,
    Running,
    Done(T),
    Claimed,
}

struct Job<T> {
    state: Mutex<State<T>>,
    ready: Condvar,
}

impl<T> Job<T> {
    fn lock(&self) -> MutexGuard<'_, State<T>> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// On a pool thread: does the work unless the taker claimed it first.
    fn run(&self, work: impl FnOnce() -> T) {
        {
            let mut s = self.lock();
            if !matches!(*s, State::Queued) {
                return;
            }
            *s = State::Running;
        }
        let out = work();
        *self.lock() = State::Done(out);
        self.ready.notify_all();
    }

    /// On the taking thread: the result, doing the work here if no pool thread started it.
    fn claim(&self, work: impl FnOnce() -> T) -> T {
        let mut s = self.lock();
        loop {
            match std::mem::replace(&mut *s, State::Claimed) {
                State::Queued => {
                    drop(s);
                    return work();
                }
                State::Done(out) => return out,
                State::Running => {
                    *s = State::Running;
                    s = self.ready.wait(s).unwrap_or_else(PoisonError::into_inner);
                }
                State::Claimed => unreachable!("a prefetched key is taken once"),
            }
        }
    }
}

struct Inner<T> {
    /// Index of the next key of the plan to start.
    next: usize,
    started: HashMap<u64, Arc<Job<T>>>,
    taken: HashSet<u64>,
}

/// Results of `work(key)` computed ahead on the rayon pool; see the module documentation.
pub(crate) struct Prefetch<T, F> {
    work: Arc<F>,
    plan: Vec<u64>,
    window: usize,
    cancel: Arc<AtomicBool>,
    inner: RefCell<Inner<T>>,
}

/// Jobs started and not yet taken: one per pool thread, plus one, so a pool thread finds the
/// next job when it finishes one while the taker is busy with the messages of a chunk.
pub(crate) fn default_window() -> usize {
    rayon::current_num_threads().max(1) + 1
}

impl<T, F> Prefetch<T, F>
where
    T: Send + 'static,
    F: Fn(u64) -> T + Send + Sync + 'static,
{
    pub(crate) fn new(work: F, plan: Vec<u64>, window: usize) -> Self {
        Prefetch {
            work: Arc::new(work),
            plan,
            window: window.max(1),
            cancel: Arc::new(AtomicBool::new(false)),
            inner: RefCell::new(Inner {
                next: 0,
                started: HashMap::new(),
                taken: HashSet::new(),
            }),
        }
    }

    /// `work(key)`: the result computed ahead, or computed now.
    pub(crate) fn take(&self, key: u64) -> T {
        let job = {
            let mut inner = self.inner.borrow_mut();
            inner.taken.insert(key);
            let job = inner.started.remove(&key);
            self.fill(&mut inner);
            job
        };
        let work = || (self.work)(key);
        match job {
            Some(job) => job.claim(work),
            None => work(),
        }
    }

    fn fill(&self, inner: &mut Inner<T>) {
        while inner.started.len() < self.window && inner.next < self.plan.len() {
            let key = self.plan[inner.next];
            inner.next += 1;
            if inner.taken.contains(&key) || inner.started.contains_key(&key) {
                continue;
            }
            let job = Arc::new(Job {
                state: Mutex::new(State::Queued),
                ready: Condvar::new(),
            });
            inner.started.insert(key, Arc::clone(&job));
            let (work, cancel) = (Arc::clone(&self.work), Arc::clone(&self.cancel));
            rayon::spawn(move || {
                if !cancel.load(Ordering::Relaxed) {
                    job.run(|| work(key));
                }
            });
        }
    }
}

impl<T, F> Drop for Prefetch<T, F> {
    /// Jobs not started yet are dropped unstarted when the read ends early.
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn every_key_is_done_once_whatever_the_order_of_taking() {
        let calls = Arc::new(AtomicUsize::new(0));
        let c = Arc::clone(&calls);
        let p = Prefetch::new(
            move |k| {
                c.fetch_add(1, Ordering::SeqCst);
                k * 10
            },
            (0..50).collect(),
            3,
        );
        // In plan order, then out of order, then keys never planned.
        for k in 0..20 {
            assert_eq!(p.take(k), k * 10);
        }
        for k in [40, 21, 20, 49, 100, 22] {
            assert_eq!(p.take(k), k * 10);
        }
        for k in (23..40).chain(41..49) {
            assert_eq!(p.take(k), k * 10);
        }
        assert_eq!(calls.load(Ordering::SeqCst), 51);
        assert!(p.inner.borrow().started.is_empty());
    }

    #[test]
    fn at_most_the_window_is_started_ahead() {
        let p = Prefetch::new(|k| k, (0..100).collect(), 4);
        p.take(0);
        assert_eq!(p.inner.borrow().started.len(), 4);
        assert_eq!(p.inner.borrow().next, 5);
    }

    #[test]
    fn taking_from_inside_the_pool_does_not_deadlock() {
        use rayon::prelude::*;
        let sums: Vec<u64> = (0..8u64)
            .into_par_iter()
            .map(|i| {
                let p = Prefetch::new(move |k| k + i, (0..64).collect(), 8);
                (0..64).map(|k| p.take(k)).sum()
            })
            .collect();
        for (i, s) in sums.iter().enumerate() {
            assert_eq!(*s, (0..64).sum::<u64>() + 64 * i as u64);
        }
    }
}
