//! A team of threads kept awake for the length of a run, sharing out the
//! chunks of each pass.
//!
//! rayon's threads go to sleep when they find no work for some 30 rounds,
//! which happens between every two passes of a step; on a virtual machine
//! a sleeping vCPU halts, and waking it took hundreds of µs here, several
//! times a step (both ways: the thread that waits for the end of a pass
//! sleeps too). Two threads gave 1.1–1.2× one thread's speed on 1e5 discs;
//! kept awake, 1.6–1.8× (docs/performance.md). So, for the length of
//! `Simulation::run`, the pool's other threads each run a *poller* (a rayon
//! task) that spins on this team's next job, and every parallel loop of the
//! step hands its chunks to the team: each thread, the caller too, claims
//! chunk indices (one compare-and-swap each) until none is left, and
//! the caller spins until every chunk is done. No allocation in a step
//! (the team is made once a run), no sleep: a thread waiting spins for
//! `SPIN`, then yields its core between looks (`Waiting`: with more
//! threads than cores, or another busy process, the
//! thread that has work gets the core; with none, a yield returns at once
//! and the vCPU does not halt). Yielding from the first look cost ~10 % at
//! 1e5 discs on two threads here (a yield is a system call: the next job is
//! seen later). Which thread runs which chunk changes nothing in the
//! results: every chunk writes its own slots only, and partial results are
//! reduced in chunk order afterwards.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// One job at a time: chunk indices 0..n, cut into one contiguous segment
/// per thread. A thread claims the indices of its own segment in order, then
/// those left in the others' (so that neighbouring chunks, which share
/// grains' cache lines and chunk-crossing bonds, mostly run on the same
/// thread, as with rayon's halving, and a thread slowed down by the machine
/// is helped by the others).
pub(crate) struct Team {
    /// Per segment: epoch of the job (high 32 bits) and the segment's next
    /// unclaimed index (low 32).
    segments: Vec<Padded<AtomicU64>>,
    /// Epoch of the job (high 32 bits) and its number of indices (low 32),
    /// stored before the segments are.
    limit: Padded<AtomicU64>,
    /// Indices of the job run to the end (panicked or not).
    done: Padded<AtomicUsize>,
    /// The job: a closure (`data`) and the function that calls it (`call`).
    data: AtomicPtr<()>,
    call: AtomicUsize,
    panicked: AtomicBool,
    /// Tells the pollers to return.
    stop: AtomicBool,
}

/// A value alone in its cache lines (two threads writing neighbouring
/// atomics would take the line from each other at every write).
#[repr(align(128))]
struct Padded<T>(T);

impl<T> std::ops::Deref for Padded<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

thread_local! {
    /// The team the current thread leads (set by `with_team`), if any.
    static LEADING: Cell<*const Team> = const { Cell::new(std::ptr::null()) };
}

/// Calls the closure at `data` (an `F`) with index `i`.
unsafe fn call_closure<F: Fn(usize) + Sync>(data: *mut (), i: usize) {
    (*(data as *const F))(i)
}

impl Team {
    fn new(threads: usize) -> Self {
        Team {
            segments: (0..threads.max(1)).map(|_| Padded(AtomicU64::new(0))).collect(),
            limit: Padded(AtomicU64::new(0)),
            done: Padded(AtomicUsize::new(0)),
            data: AtomicPtr::new(std::ptr::null_mut()),
            call: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
        }
    }

    /// Indices start..end of segment `s` of a job of `n`.
    fn segment(&self, s: usize, n: u64) -> (u64, u64) {
        let t = self.segments.len() as u64;
        (n * s as u64 / t, n * (s as u64 + 1) / t)
    }

    /// Runs `f(i)` for every i < n, shared with the pollers; returns when
    /// all are done (and panics if one of them did). The caller is thread 0.
    fn run<F: Fn(usize) + Sync>(&self, n: usize, f: &F) {
        let n64 = u32::try_from(n).expect("fewer than 2^32 chunks") as u64;
        let epoch = (self.limit.load(Ordering::Relaxed) >> 32).wrapping_add(1) & 0xffff_ffff;
        self.done.store(0, Ordering::Relaxed);
        self.data.store(f as *const F as *mut (), Ordering::Relaxed);
        self.call.store(call_closure::<F> as unsafe fn(*mut (), usize) as usize, Ordering::Relaxed);
        self.limit.store(epoch << 32 | n64, Ordering::Release);
        for (s, seg) in self.segments.iter().enumerate() {
            seg.store(epoch << 32 | self.segment(s, n64).0, Ordering::Release);
        }
        while self.claim_and_run(0) {}
        // Every index is claimed; wait for those the pollers are running
        // (they borrow `f`, which lives on this stack).
        let mut waiting = Waiting::default();
        while self.done.load(Ordering::Acquire) < n {
            waiting.look_again();
        }
        if self.panicked.swap(false, Ordering::Relaxed) {
            panic!("a task of a parallel pass panicked");
        }
    }

    /// Claims the next index of the current job, from thread `me`'s segment
    /// first, then from the others', and runs it; false when none is left.
    fn claim_and_run(&self, me: usize) -> bool {
        let l = self.limit.load(Ordering::Acquire);
        let t = self.segments.len();
        for k in 0..t {
            let s = (me + k) % t;
            let seg = &self.segments[s];
            let mut v = seg.load(Ordering::Acquire);
            // Only a segment of the job that `limit` names (else it is
            // not published yet, or is of a later job than was read).
            while v >> 32 == l >> 32 && (v & 0xffff_ffff) < self.segment(s, l & 0xffff_ffff).1 {
                match seg.compare_exchange_weak(v, v + 1, Ordering::AcqRel, Ordering::Acquire) {
                    Ok(_) => {
                        self.run_claimed((v & 0xffff_ffff) as usize);
                        return true;
                    }
                    Err(now) => v = now,
                }
            }
        }
        false
    }

    /// Runs index `i`, claimed: the job cannot end (nor its closure go)
    /// before this index is done, so `data` and `call` are its.
    fn run_claimed(&self, i: usize) {
        let (data, call) = (self.data.load(Ordering::Relaxed), self.call.load(Ordering::Relaxed));
        // SAFETY: `call` was made from `call_closure::<F>` for the `F` at `data`.
        let call: unsafe fn(*mut (), usize) = unsafe { std::mem::transmute(call) };
        if catch_unwind(AssertUnwindSafe(|| unsafe { call(data, i) })).is_err() {
            self.panicked.store(true, Ordering::Relaxed);
        }
        self.done.fetch_add(1, Ordering::Release);
    }

    /// A poller, thread `me` of the team: runs the team's chunks until told to stop.
    fn serve(&self, me: usize) {
        let mut waiting = Waiting::default();
        while !self.stop.load(Ordering::Acquire) {
            if self.claim_and_run(me) {
                waiting = Waiting::default();
            } else {
                waiting.look_again();
            }
        }
    }
}

/// How long a waiting thread spins before it yields its core between looks
/// (longer than the serial parts between two passes of a step).
const SPIN: Duration = Duration::from_micros(200);

/// A thread's waiting since it last had something to do.
#[derive(Default)]
struct Waiting {
    looks: u32,
    since: Option<Instant>,
    yielding: bool,
}

impl Waiting {
    /// Between two looks: a spin-loop hint, or a yield once waiting longer than `SPIN`.
    fn look_again(&mut self) {
        self.looks = self.looks.wrapping_add(1);
        if self.looks.is_multiple_of(64) && !self.yielding {
            let now = Instant::now();
            self.yielding = now.duration_since(*self.since.get_or_insert(now)) > SPIN;
        }
        if self.yielding {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

/// Runs `f` on the current thread of a rayon pool, leading a team of the
/// pool's threads, each of which polls for the team's chunks (see the
/// module's text) until `f` returns or panics.
pub fn with_team<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let team = Team::new(rayon::current_num_threads());
    let caller = rayon::current_thread_index();
    /// Ends the polling and the leading when dropped (also when `f` panics).
    struct Lead<'a>(&'a Team, *const Team);
    impl Drop for Lead<'_> {
        fn drop(&mut self) {
            self.0.stop.store(true, Ordering::Release);
            LEADING.with(|t| t.set(self.1));
        }
    }
    rayon::scope(|s| {
        for me in 1..rayon::current_num_threads() {
            let team = &team;
            s.spawn(move |_| {
                // A poller the caller picks up itself (from its own queue, if
                // it ever waits for a rayon task) returns at once.
                if rayon::current_thread_index() != caller {
                    team.serve(me);
                }
            });
        }
        let _lead = Lead(&team, LEADING.with(|t| t.replace(&team)));
        f()
    })
}

/// Runs `f(i)` for each i < n: by the team the current thread leads, else
/// by rayon's tasks.
pub fn run_indices<F: Fn(usize) + Sync>(n: usize, f: &F) {
    let team = LEADING.with(|t| t.replace(std::ptr::null()));
    if team.is_null() {
        use rayon::prelude::*;
        (0..n).into_par_iter().for_each(f);
        return;
    }
    // Not leading while the job runs (a nested parallel loop in `f` would
    // take the rayon path), leading again after, even if `f` panicked.
    struct Restore(*const Team);
    impl Drop for Restore {
        fn drop(&mut self) {
            LEADING.with(|t| t.set(self.0));
        }
    }
    let _restore = Restore(team);
    // SAFETY: the team outlives its leading (`with_team` clears it on exit).
    unsafe { &*team }.run(n, f);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
    }

    /// Each index of each job runs exactly once, whatever the number of
    /// threads and of indices (fewer indices than threads, none, many),
    /// job after job (a stale claim would run an index twice or miss one).
    #[test]
    fn every_index_runs_exactly_once_job_after_job() {
        for threads in [2, 3] {
            pool(threads).install(|| {
                with_team(|| {
                    for round in 0..300 {
                        let n = [0, 1, 2, 3, 5, 64, 1000][round % 7];
                        let counts: Vec<AtomicU32> = (0..n).map(|_| AtomicU32::new(0)).collect();
                        run_indices(n, &|i| {
                            counts[i].fetch_add(1, Ordering::Relaxed);
                        });
                        for (i, c) in counts.iter().enumerate() {
                            assert_eq!(
                                c.load(Ordering::Relaxed),
                                1,
                                "threads {threads}, round {round}: index {i} of {n}"
                            );
                        }
                    }
                })
            });
        }
    }

    /// The other threads of the pool do take chunks (else the team would
    /// only be the caller, and a second thread would give nothing).
    #[test]
    fn the_pollers_take_part() {
        pool(2).install(|| {
            with_team(|| {
                let caller = rayon::current_thread_index();
                let elsewhere = AtomicU32::new(0);
                let start = Instant::now();
                while elsewhere.load(Ordering::Relaxed) == 0 && start.elapsed() < Duration::from_secs(5) {
                    run_indices(8, &|_| {
                        let t = Instant::now();
                        while t.elapsed() < Duration::from_micros(200) {
                            std::hint::spin_loop();
                        }
                        if rayon::current_thread_index() != caller {
                            elsewhere.fetch_add(1, Ordering::Relaxed);
                        }
                    });
                }
                assert!(elsewhere.load(Ordering::Relaxed) > 0, "no chunk ran on the second thread in 5 s");
            })
        });
    }

    /// A panic in a task reaches the caller once every task is over, and
    /// the team goes on serving; a nested parallel loop runs too (by rayon).
    #[test]
    fn a_panicking_task_reaches_the_caller_and_the_team_goes_on() {
        pool(2).install(|| {
            with_team(|| {
                let r = catch_unwind(AssertUnwindSafe(|| run_indices(50, &|i| assert!(i != 37, "task 37 fails"))));
                assert!(r.is_err());
                let sum = AtomicU32::new(0);
                run_indices(10, &|i| {
                    run_indices(3, &|k| {
                        sum.fetch_add((i * 3 + k) as u32, Ordering::Relaxed);
                    })
                });
                assert_eq!(sum.load(Ordering::Relaxed), (0..30).sum::<u32>());
            })
        });
    }

    /// Outside a team, the indices are shared by rayon's tasks, each once.
    #[test]
    fn without_a_team_rayon_runs_each_index_once() {
        let counts: Vec<AtomicU32> = (0..777).map(|_| AtomicU32::new(0)).collect();
        pool(2).install(|| {
            run_indices(777, &|i| {
                counts[i].fetch_add(1, Ordering::Relaxed);
            })
        });
        assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 1));
    }
}
