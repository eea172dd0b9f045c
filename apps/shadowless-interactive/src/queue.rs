//! A bounded queue between the loop's threads that never blocks its producer: when full, the
//! oldest item goes (and is counted), so a camera is never held up by a slow consumer and the
//! consumer always gets the newest frames. And the thread pools of the loop's own work.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Duration;

struct State<T> {
    items: VecDeque<T>,
    closed: bool,
    dropped: u64,
}

/// The queue.
pub struct Latest<T> {
    depth: usize,
    state: Mutex<State<T>>,
    ready: Condvar,
}

impl<T> Latest<T> {
    /// A queue of at most `depth` items (at least 1).
    pub fn new(depth: usize) -> Self {
        Latest {
            depth: depth.max(1),
            state: Mutex::new(State { items: VecDeque::new(), closed: false, dropped: 0 }),
            ready: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, State<T>> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Add `item`, dropping the oldest when full.
    pub fn push(&self, item: T) {
        let mut s = self.lock();
        if s.items.len() == self.depth {
            s.items.pop_front();
            s.dropped += 1;
        }
        s.items.push_back(item);
        self.ready.notify_one();
    }

    /// No more items will come; [`Latest::pop`] returns `None` once the queue is empty.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    /// The oldest item, waiting for one; `None` when closed and empty. Wakes at least every
    /// `tick` to let the caller check for a stop (returning `Some(None)` then).
    pub fn pop(&self, tick: Duration) -> Option<Option<T>> {
        let mut s = self.lock();
        loop {
            if let Some(item) = s.items.pop_front() {
                return Some(Some(item));
            }
            if s.closed {
                return None;
            }
            let (g, timeout) = self.ready.wait_timeout(s, tick).unwrap_or_else(|e| e.into_inner());
            s = g;
            if timeout.timed_out() && s.items.is_empty() && !s.closed {
                return Some(None);
            }
        }
    }

    /// Items dropped because the consumer fell behind.
    pub fn dropped(&self) -> u64 {
        self.lock().dropped
    }
}

/// A thread pool of its own, a thread per core, its threads named `{name}-{i}`: on rayon's
/// global pool work queues behind the simulated twins' rendering (`docs/interactive.md`).
pub(crate) fn own_pool(name: &'static str, flag: &str) -> anyhow::Result<rayon::ThreadPool> {
    let threads = std::thread::available_parallelism().map_or(2, std::num::NonZeroUsize::get);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(move |i| format!("{name}-{i}"))
        .build()
        .map_err(|e| anyhow::anyhow!("{flag}: starting its threads: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_queue_drops_its_oldest_and_a_closed_one_drains() {
        let q = Latest::new(2);
        for k in 0..5 {
            q.push(k);
        }
        assert_eq!(q.dropped(), 3);
        assert_eq!(q.pop(Duration::from_millis(1)), Some(Some(3)));
        assert_eq!(q.pop(Duration::from_millis(1)), Some(Some(4)));
        assert_eq!(q.pop(Duration::from_millis(1)), Some(None));
        q.push(7);
        q.close();
        assert_eq!(q.pop(Duration::from_millis(1)), Some(Some(7)));
        assert_eq!(q.pop(Duration::from_millis(1)), None);
        // A consumer waiting on another thread is woken by the close.
        let q = std::sync::Arc::new(Latest::<u8>::new(1));
        let waiter = {
            let q = q.clone();
            std::thread::spawn(move || q.pop(Duration::from_secs(60)))
        };
        std::thread::sleep(Duration::from_millis(20));
        q.close();
        assert_eq!(waiter.join().unwrap(), None);
    }
}
