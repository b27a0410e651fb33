//! How the force passes' items (the pair pass's force blocks, the gather's chunks of balls)
//! are shared among the threads. A pass's items are cut into one contiguous share per
//! thread, where their times, as measured the last cycle that ran them, add up to equal
//! parts: the shares follow the load as it moves, and no share is split or stolen from. At
//! one thread the items run in a plain loop, without a parallel region. Against rayon's
//! splitting of the items (one per task), whole loop: 0.96–0.98 at one thread, 0.96–1.00 at
//! two (box20k, col20k, flow20k).
//!
//! Which thread runs an item changes no result: its work is the same whoever runs it, and
//! the results are taken in item order.

use super::team::Team;
use crate::shared::SharedMut;
use rayon::prelude::*;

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
            // SAFETY: item b is in the calling thread's share alone.
            unsafe { *times.get(b) = t0.elapsed().as_secs_f64() };
            r
        };
        let cuts = cuts(times, threads);
        let times = SharedMut::new(times.as_mut_slice());
        if threads == 1 || items <= 1 {
            // No other thread to share with: the same loop without a parallel region.
            return (0..items).map(|b| timed(b, &times)).collect();
        }
        let share =
            |t: usize| -> Vec<R> { (cuts[t]..cuts[t + 1]).map(|b| timed(b, &times)).collect() };
        // A chain with a team hands the shares to its spinning helpers.
        let led = Team::with_lead(|team| {
            let team = team.filter(|t| self.led && t.shares() == threads)?;
            let mut parts: Vec<Option<Vec<R>>> = (0..threads).map(|_| None).collect();
            let slots = SharedMut::new(parts.as_mut_slice());
            // SAFETY: share t writes slot t alone.
            team.run(&|t| unsafe { *slots.get(t) = Some(share(t)) });
            Some(parts.into_iter().flatten().flatten().collect())
        });
        if let Some(r) = led {
            return r;
        }
        // One task per share; rayon runs them where it likes (and inside a caller's own
        // parallel work, where the pool is busy, as it can).
        let parts: Vec<Vec<R>> = (0..threads)
            .into_par_iter()
            .with_max_len(1)
            .map(share)
            .collect();
        parts.into_iter().flatten().collect()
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
