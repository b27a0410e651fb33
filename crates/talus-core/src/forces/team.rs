//! A team of helper threads that serve the force passes of a chain of cycles by spinning
//! between them, instead of waiting inside rayon.
//!
//! A rayon worker with nothing to do goes to sleep after a short while, and waking it costs
//! about 17 µs on a virtual machine. With two parallel regions per cycle and cycles of
//! 200–300 µs (20k balls on two cores), those wakes are several per cent of the run. A team
//! keeps its helpers busy-waiting on a job counter for the chain's length, so a pass reaches
//! them within a fraction of a microsecond.
//!
//! The helpers are rayon tasks of the caller's pool (one per other thread). Between jobs they
//! run whatever rayon work is pending (`rayon::yield_now`), so the caller's own parallel
//! work (a list rebuild) keeps every thread. No job waits on a helper that has not taken its
//! share: the caller takes every share that no helper has claimed, so a job finishes even
//! where no helper ever starts (a pool busy with other work). Only a share that a helper has
//! claimed is waited for, and it is being run.
//!
//! Because its helpers run pending rayon work, one could take up another team's helper and
//! spin in it on top of its own, and the two would wait on each other for ever. So the
//! process leads one team at a time: a chain that starts while another leads one runs on
//! rayon tasks. The work a helper may take up otherwise (another world's rayon tasks, in a
//! process that cycles several) only delays its own team's passes, whose caller then runs
//! the shares itself. A world's passes use the team only where that world leads it
//! (`Schedule`'s `led`), never a team that its thread happens to lead for another world.
//! [`crate::World`] leads one only when asked to (`set_spinning_team`).

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};

/// One job: run share `t` of the current pass.
type Job<'a> = &'a (dyn Fn(usize) + Sync);

/// The state that the caller and its helpers share.
pub(crate) struct Team {
    /// The number of shares of each job: the pool's thread count.
    shares: usize,
    /// Counts the jobs posted; a helper takes up a job when it changes.
    epoch: AtomicU64,
    /// The next share to claim (share 0 is the caller's); reset for each job.
    next: AtomicUsize,
    /// Shares 1.. finished in the current job.
    done: AtomicUsize,
    /// The current job (a pointer to the caller's `Job` on its stack).
    job: AtomicPtr<Job<'static>>,
    /// A share's panic, to be raised in the caller.
    panicked: AtomicBool,
    stop: AtomicBool,
}

thread_local! {
    /// The team that the calling thread leads, while it runs a chain with one.
    static LEAD: Cell<*const Team> = const { Cell::new(std::ptr::null()) };
}

/// Whether a team is led anywhere in the process (one at a time: see the module's notes).
static ANY: AtomicBool = AtomicBool::new(false);

impl Team {
    /// Run `body` with a team of the current pool's other threads, when the pool has more
    /// than one; the force passes that `body` runs on this thread use it
    /// ([`Team::with_lead`]).
    pub(crate) fn lead<R>(body: impl FnOnce() -> R + Send) -> R
    where
        R: Send,
    {
        let shares = rayon::current_num_threads();
        if shares < 2
            || ANY
                .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
                .is_err()
        {
            return body();
        }
        let team = Team {
            shares,
            epoch: AtomicU64::new(0),
            next: AtomicUsize::new(shares),
            done: AtomicUsize::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
        };
        rayon::scope(|s| {
            for _ in 1..shares {
                s.spawn(|_| team.serve());
            }
            // Stops the helpers however `body` ends (a panic included), so that the scope,
            // which waits for them, ends too.
            struct Release<'a>(&'a Team);
            impl Drop for Release<'_> {
                fn drop(&mut self) {
                    LEAD.with(|l| l.set(std::ptr::null()));
                    self.0.stop.store(true, Ordering::Release);
                    ANY.store(false, Ordering::Release);
                }
            }
            let _release = Release(&team);
            LEAD.with(|l| l.set(&team));
            body()
        })
    }

    /// The team this thread leads, if any.
    pub(crate) fn with_lead<R>(f: impl FnOnce(Option<&Team>) -> R) -> R {
        let t = LEAD.with(|l| l.get());
        // SAFETY: `lead` sets the pointer to a team that outlives the setting, on this
        // thread, and clears it before the team ends.
        f(unsafe { t.as_ref() })
    }

    /// The number of shares of each job.
    pub(crate) fn shares(&self) -> usize {
        self.shares
    }

    /// Run `share(t)` for t in 0..shares, share 0 here and the others where a helper claims
    /// them (here too, if none does); returns when all are done.
    pub(crate) fn run(&self, share: Job<'_>) {
        let job: Job<'static> =
            // SAFETY: the pointer is read only by helpers that claim a share of this job, and
            // this function returns only after each claimed share is done.
            unsafe { std::mem::transmute::<Job<'_>, Job<'static>>(share) };
        let mut job = job;
        self.done.store(0, Ordering::Relaxed);
        self.job
            .store(&mut job as *mut Job<'static>, Ordering::Relaxed);
        // Publishes the job and the reset count with the claims (`next` is read by AcqRel).
        self.next.store(1, Ordering::Release);
        self.epoch.fetch_add(1, Ordering::Release);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| share(0)));
        // Shares no helper has claimed yet are run here.
        loop {
            let t = self.next.fetch_add(1, Ordering::AcqRel);
            if t >= self.shares {
                break;
            }
            self.finish(t, share);
        }
        let mut spins = 0u32;
        while self.done.load(Ordering::Acquire) < self.shares - 1 {
            spins = spins.wrapping_add(1);
            pause(spins);
        }
        if let Err(p) = r {
            std::panic::resume_unwind(p);
        }
        if self.panicked.swap(false, Ordering::Relaxed) {
            panic!("a force pass's share panicked on a helper thread");
        }
    }

    /// Run share t and count it done.
    fn finish(&self, t: usize, share: Job<'_>) {
        let ok = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| share(t))).is_ok();
        if !ok {
            self.panicked.store(true, Ordering::Relaxed);
        }
        self.done.fetch_add(1, Ordering::Release);
    }

    /// A helper's loop: claim and run shares of each new job until stopped; run pending
    /// rayon work meanwhile.
    fn serve(&self) {
        let mut seen = 0;
        let mut idle = 0u32;
        while !self.stop.load(Ordering::Acquire) {
            let e = self.epoch.load(Ordering::Acquire);
            if e != seen {
                seen = e;
                idle = 0;
                loop {
                    let t = self.next.fetch_add(1, Ordering::AcqRel);
                    if t >= self.shares {
                        break;
                    }
                    // SAFETY: a claimed share's job stays in place until it is done (`run`);
                    // the claim (AcqRel on `next`) sees the job `run` stored before it reset
                    // `next`.
                    let job = unsafe { *self.job.load(Ordering::Relaxed) };
                    self.finish(t, job);
                }
                continue;
            }
            // Pending rayon work of the caller (a rebuild's parallel parts) now and then;
            // a probe of the pool costs more than a look at the counter.
            idle = idle.wrapping_add(1);
            if idle.is_multiple_of(64) {
                rayon::yield_now();
            } else {
                pause(idle);
            }
        }
    }
}

/// One wait of a spin: a pause, and now and then the processor to another thread (where the
/// pool has more threads than the machine has cores, the awaited one may need it).
#[inline]
fn pause(spins: u32) {
    if spins.is_multiple_of(4096) {
        std::thread::yield_now();
    } else {
        std::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    /// The process leads one team at a time: these tests take turns, so that each leads one.
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());

    /// Every share of every job runs exactly once, with a pool of three threads and without
    /// a team (one thread).
    #[test]
    fn every_share_runs_once() {
        let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let counts: Vec<AtomicU32> = (0..3).map(|_| AtomicU32::new(0)).collect();
            pool.install(|| {
                Team::lead(|| {
                    for _ in 0..2000 {
                        Team::with_lead(|t| match t {
                            Some(t) => t.run(&|s| {
                                counts[s].fetch_add(1, Ordering::Relaxed);
                            }),
                            None => {
                                counts[0].fetch_add(1, Ordering::Relaxed);
                            }
                        });
                        // The caller's own parallel work goes on meanwhile.
                        let sum: u64 = {
                            use rayon::prelude::*;
                            (0..1000u64).into_par_iter().sum()
                        };
                        assert_eq!(sum, 499_500);
                    }
                })
            });
            let c: Vec<u32> = counts.iter().map(|c| c.load(Ordering::Relaxed)).collect();
            if threads == 3 {
                assert_eq!(c, vec![2000, 2000, 2000]);
            } else {
                assert_eq!(c[0], 2000);
            }
        }
    }

    /// A share that panics on a helper raises the panic in the caller, and the team ends.
    #[test]
    fn a_helpers_panic_reaches_the_caller() {
        let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = pool.install(|| {
            std::panic::catch_unwind(|| {
                Team::lead(|| {
                    Team::with_lead(|t| {
                        t.unwrap().run(&|s| {
                            if s == 1 {
                                panic!("share 1");
                            }
                        })
                    })
                })
            })
        });
        // The share's own panic (where the caller ran share 1) or the helper's report.
        let p = r.expect_err("the share's panic must reach the caller");
        let msg = (p.downcast_ref::<&str>().map(|s| s.to_string()))
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        assert!(
            msg == "share 1" || msg.contains("panicked on a helper thread"),
            "{msg}"
        );
        // The team is released: the next chain leads one again.
        assert!(!ANY.load(Ordering::Acquire));
    }

    /// While one team is led, a second chain runs without one (its passes on rayon tasks),
    /// and the first keeps its own.
    #[test]
    fn one_team_at_a_time() {
        let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            Team::lead(|| {
                assert!(Team::with_lead(|t| t.is_some()));
                Team::lead(|| assert!(ANY.load(Ordering::Acquire)));
                // The inner chain led nothing, so the outer team is still this thread's.
                assert!(Team::with_lead(|t| t.is_some()));
            })
        });
        assert!(!ANY.load(Ordering::Acquire));
    }
}
