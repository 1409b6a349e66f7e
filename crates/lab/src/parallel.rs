//! The one way supertwist spreads work over threads: a [`Pool`] maps `f(i)` over `0..n` on a
//! fixed number of threads and returns the results in index order, so that no result depends
//! on the thread count or on which thread computed it.
//!
//! Each thread works with a workspace `W` (buffers it reuses from one item to the next); the
//! pool keeps the workspaces between calls, so that a workflow which maps again and again (a
//! tune's generations, the sensitivity sweeps) allocates for its first items only. Workspaces
//! hold buffers, never results.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Threads and their workspaces; see the [module](self).
#[derive(Debug)]
pub struct Pool<W> {
    threads: usize,
    spare: Mutex<Vec<W>>,
}

/// The number of threads `threads` asks for: 0 is every core.
pub fn threads(threads: usize) -> usize {
    if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    }
}

impl<W: Default + Send> Pool<W> {
    /// A pool of `threads` threads (0: every core).
    pub fn new(threads: usize) -> Self {
        Pool {
            threads: self::threads(threads),
            spare: Mutex::new(Vec::new()),
        }
    }

    /// How many threads it runs at most.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// `f(i, workspace)` for `i` in `0..n`, in index order. Items are handed out one at a
    /// time from a shared counter, so a slow item never holds up a thread's queue.
    pub fn map<T: Send>(&self, n: usize, f: &(dyn Fn(usize, &mut W) -> T + Sync)) -> Vec<T> {
        let threads = self.threads.min(n).max(1);
        let next = AtomicUsize::new(0);
        let work = || {
            let mut mine = Vec::new();
            let mut ws = self.take();
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    self.give_back(ws);
                    break mine;
                }
                mine.push((i, f(i, &mut ws)));
            }
        };
        // The calling thread is one of the workers. Were it to wait for them instead, the
        // last one spawned could start on the core of the first, while the caller's core
        // idles until the scheduler moves it: on this project's machine that cost `nominal`
        // some 2 ms of its 6 on two threads.
        let mut out: Vec<(usize, T)> = std::thread::scope(|scope| {
            // A thread the system refuses is one worker fewer: the queue is shared, so the
            // result is the same.
            let workers: Vec<_> = (1..threads)
                .map_while(|_| std::thread::Builder::new().spawn_scoped(scope, work).ok())
                .collect();
            let mut all = work();
            for w in workers {
                all.extend(w.join().expect("a worker thread panicked"));
            }
            all
        });
        out.sort_by_key(|(i, _)| *i);
        out.into_iter().map(|(_, t)| t).collect()
    }

    fn take(&self) -> W {
        self.spare
            .lock()
            .ok()
            .and_then(|mut spare| spare.pop())
            .unwrap_or_default()
    }

    fn give_back(&self, ws: W) {
        if let Ok(mut spare) = self.spare.lock() {
            spare.push(ws);
        }
    }
}

/// `f(i)` for `i` in `0..n` on `threads` threads (0: every core), in index order: a
/// [`Pool`] for one call, without workspaces.
pub fn map<T: Send>(n: usize, threads: usize, f: &(dyn Fn(usize) -> T + Sync)) -> Vec<T> {
    Pool::<()>::new(threads).map(n, &|i, _| f(i))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_keep_index_order_whatever_the_thread_count() {
        let square = |i: usize| i * i;
        let one = map(1000, 1, &square);
        assert_eq!(one, (0..1000).map(square).collect::<Vec<_>>());
        for threads in [2, 3, 8, 64] {
            assert_eq!(map(1000, threads, &square), one);
        }
        assert!(map(0, 4, &square).is_empty());
    }

    #[test]
    fn workspaces_are_kept_between_calls() {
        // A workspace counts the items it served: after two calls of 10 items on one thread,
        // the one workspace served all 20.
        let pool = Pool::<usize>::new(1);
        let served = |_: usize, ws: &mut usize| {
            *ws += 1;
            *ws
        };
        pool.map(10, &served);
        assert_eq!(pool.map(10, &served).last(), Some(&20));
    }
}
