//! How the force passes' items (the pair pass's force blocks, the gather's chunks of balls)
//! are shared among the threads. A pass's items are cut into one contiguous range per
//! thread, where their times, as measured the last cycle that ran them, add up to equal
//! parts: the ranges follow the load as it moves. Each thread runs its range from the front;
//! one that is done takes the items left at the back of the others' ranges, one at a time,
//! so that a thread held up (by the machine, on a shared host) delays the pass by at most an
//! item rather than its whole lag. At one thread the items run in a plain loop, without a
//! parallel region. Against rayon's splitting of the items (one per task), whole loop:
//! 0.96–0.98 at one thread, 0.96–1.00 at two (box20k, col20k, flow20k).
//!
//! Which thread runs an item changes no result: its work is the same whoever runs it, and
//! the results are taken in item order.

use super::team::Team;
use crate::shared::SharedMut;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The two passes that a schedule times.
#[derive(Clone, Copy)]
pub(crate) enum Pass {
    Pairs,
    Gather,
}

/// The shares of each pass's items among the threads, and the items' measured times.
#[derive(Clone, Debug, Default)]
pub(crate) struct Schedule {
    /// Per pass, per item: the seconds it took when last measured.
    times: [Vec<f64>; 2],
    /// The passes are this world's in a chain that leads a spinning team ([`Team`]), which
    /// serves them.
    pub(crate) led: bool,
}

impl Schedule {
    /// Run `body` for each of `items` items of a pass, each thread of the current pool over
    /// its share in order, timing each item for the next cut; returns the results in item
    /// order.
    pub(crate) fn run<R: Send>(
        &mut self,
        items: usize,
        pass: Pass,
        body: impl Fn(usize) -> R + Sync,
    ) -> Vec<R> {
        let times = &mut self.times[pass as usize];
        if times.len() != items {
            // Equal shares until measured.
            *times = vec![1.0; items];
        }
        let threads = rayon::current_num_threads().max(1);
        let timed = |b: usize, times: &SharedMut<f64>| {
            let t0 = std::time::Instant::now();
            let r = body(b);
            // SAFETY: item b is claimed by the calling thread alone.
            unsafe { *times.get(b) = t0.elapsed().as_secs_f64() };
            r
        };
        let cuts = cuts(times, threads);
        let times = SharedMut::new(times.as_mut_slice());
        if threads == 1 || items <= 1 {
            // No other thread to share with: the same loop without a parallel region.
            return (0..items).map(|b| timed(b, &times)).collect();
        }
        let ranges = Ranges::new(&cuts);
        let mut results: Vec<Option<R>> = (0..items).map(|_| None).collect();
        let slots = SharedMut::new(results.as_mut_slice());
        let share = |t: usize| {
            // SAFETY (slots and times): each item is claimed by one thread alone.
            while let Some(b) = ranges.front(t) {
                unsafe { *slots.get(b) = Some(timed(b, &times)) };
            }
            for v in (t + 1..threads).chain(0..t) {
                while let Some(b) = ranges.back(v) {
                    unsafe { *slots.get(b) = Some(timed(b, &times)) };
                }
            }
        };
        // A chain with a team hands the shares to its spinning helpers.
        let led = Team::with_lead(|team| {
            let team = team.filter(|t| self.led && t.shares() == threads)?;
            team.run(&share);
            Some(())
        });
        if led.is_none() {
            // One task per share; rayon runs them where it likes (and inside a caller's own
            // parallel work, where the pool is busy, as it can).
            (0..threads).into_par_iter().with_max_len(1).for_each(share);
        }
        let all = results.into_iter().flatten().collect::<Vec<R>>();
        assert_eq!(all.len(), items, "every item of the pass ran");
        all
    }
}

/// The items left in each thread's range, taken from the front by the range's own thread
/// and from the back by the others: per range, its first and end item in one word (the
/// first in the low half), so that one compare-exchange claims an item.
struct Ranges(Vec<AtomicU64>);

impl Ranges {
    fn new(cuts: &[usize]) -> Self {
        let pack = |lo: usize, hi: usize| (lo as u64) | ((hi as u64) << 32);
        Ranges(
            cuts.windows(2)
                .map(|w| AtomicU64::new(pack(w[0], w[1])))
                .collect(),
        )
    }

    /// Claim the first item of range t, or the last (`back`); None once it is empty.
    fn claim(&self, t: usize, back: bool) -> Option<usize> {
        let r = &self.0[t];
        let mut v = r.load(Ordering::Acquire);
        loop {
            let (lo, hi) = (v & 0xFFFF_FFFF, v >> 32);
            if lo >= hi {
                return None;
            }
            let (next, item) = if back {
                (lo | ((hi - 1) << 32), hi - 1)
            } else {
                ((lo + 1) | (hi << 32), lo)
            };
            match r.compare_exchange_weak(v, next, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) => return Some(item as usize),
                Err(now) => v = now,
            }
        }
    }

    fn front(&self, t: usize) -> Option<usize> {
        self.claim(t, false)
    }

    fn back(&self, t: usize) -> Option<usize> {
        self.claim(t, true)
    }
}

/// The first item of each of `threads` shares, then the end: where the running sum of the
/// items' times comes nearest to each equal part of their total.
fn cuts(times: &[f64], threads: usize) -> Vec<usize> {
    let n = times.len();
    let total: f64 = times.iter().sum();
    let mut cuts = vec![0; threads + 1];
    cuts[threads] = n;
    let (mut b, mut before) = (0, 0.0);
    for (t, cut) in cuts.iter_mut().enumerate().take(threads).skip(1) {
        let want = total * t as f64 / threads as f64;
        // Past every item that ends nearer the target than it starts.
        while b < n && (before + times[b] - want).abs() <= (before - want).abs() {
            before += times[b];
            b += 1;
        }
        *cut = b;
    }
    cuts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shares cover every item once, in order, and balance the measured times.
    #[test]
    fn cuts_balance_the_measured_times() {
        let mut s = Schedule::default();
        let r = s.run(6, Pass::Pairs, |b| b);
        assert_eq!(r, vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(cuts(&[4.0, 1.0, 1.0, 1.0, 1.0, 0.0], 2), vec![0, 1, 6]);
        assert_eq!(cuts(&[1.0; 6], 2), vec![0, 3, 6]);
        assert_eq!(cuts(&[1.0; 6], 3), vec![0, 2, 4, 6]);
        assert_eq!(cuts(&[1.0; 6], 1), vec![0, 6]);
        // More threads than items: some shares are empty.
        let c = cuts(&[1.0; 2], 4);
        assert_eq!((c[0], c[4]), (0, 2));
        assert!(c.windows(2).all(|w| w[0] <= w[1]));
    }

    /// A thread that is held up loses the items at the back of its range to the others:
    /// every item still runs once, and the results come back in item order.
    #[test]
    fn a_held_up_thread_loses_the_back_of_its_range() {
        use std::sync::atomic::AtomicUsize;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let mut s = Schedule::default();
        let runs: Vec<AtomicUsize> = (0..8).map(|_| AtomicUsize::new(0)).collect();
        let ran_on: Vec<AtomicUsize> = (0..8).map(|_| AtomicUsize::new(usize::MAX)).collect();
        // Equal times, so range 0 is items 0..4; item 0 takes far longer than the rest.
        let r = pool.install(|| {
            s.run(8, Pass::Pairs, |b| {
                runs[b].fetch_add(1, Ordering::Relaxed);
                let me = rayon::current_thread_index().unwrap();
                ran_on[b].store(me, Ordering::Relaxed);
                let ms = if b == 0 { 500 } else { 1 };
                std::thread::sleep(std::time::Duration::from_millis(ms));
                b * 10
            })
        });
        assert_eq!(r, (0..8).map(|b| b * 10).collect::<Vec<_>>());
        assert!(runs.iter().all(|n| n.load(Ordering::Relaxed) == 1));
        // While item 0 sleeps, the other thread finishes range 1 and takes 3, 2 and 1.
        let holder = ran_on[0].load(Ordering::Relaxed);
        let taken = (1..4)
            .filter(|&b| ran_on[b].load(Ordering::Relaxed) != holder)
            .count();
        assert_eq!(taken, 3, "items of the held-up range run elsewhere");
    }

    /// Results come back in block order from a pool of several threads.
    #[test]
    fn results_in_block_order_on_several_threads() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let mut s = Schedule::default();
        let r = pool.install(|| s.run(10, Pass::Gather, |b| b * b));
        assert_eq!(r, (0..10).map(|b| b * b).collect::<Vec<_>>());
        assert!(s.times[Pass::Gather as usize].iter().all(|&t| t >= 0.0));
    }
}
