//! "No allocation in the time loop" (issue 6), counted: a global allocator
//! around the system's that counts allocations and the bytes held while a
//! run is watched. Once a first run has sized every buffer, steps that
//! rebuild the Verlet lists, detect contacts with platens and share their
//! passes between two threads allocate nothing; the spatial sort (every
//! `sort_interval` steps, 1 000 by default) allocates its permutation tables
//! and frees them before the next step (kept, they would cost ≈ 37 bytes a
//! disc, past the 300 a disc the issue allows at 1e6).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use common::{hex_patch, platens_around};
use grainlink::{Config, Simulation};

/// The system's allocator, counting allocations and reallocations while `COUNTING`.
struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
/// Bytes allocated less bytes freed while counting (wrapping: frees of
/// blocks allocated before count below zero).
static HELD: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call is passed to the system's allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            HELD.fetch_add(layout.size() as u64, Ordering::Relaxed);
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if COUNTING.load(Ordering::Relaxed) {
            HELD.fetch_sub(layout.size() as u64, Ordering::Relaxed);
        }
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            HELD.fetch_add((new_size as u64).wrapping_sub(layout.size() as u64), Ordering::Relaxed);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations made by `f` from any thread, and the bytes they still hold
/// after it (as i64: negative when `f` freed more than it allocated).
fn allocations_in(f: impl FnOnce()) -> (u64, i64) {
    let (before, held) = (ALLOCATIONS.load(Ordering::Relaxed), HELD.load(Ordering::Relaxed));
    COUNTING.store(true, Ordering::SeqCst);
    f();
    COUNTING.store(false, Ordering::SeqCst);
    (ALLOCATIONS.load(Ordering::Relaxed) - before, HELD.load(Ordering::Relaxed).wrapping_sub(held) as i64)
}

/// The patch of the test below, on `threads` threads, sorted every
/// `sort_interval` steps, after its first 300 steps.
fn compressed_patch(threads: usize, sort_interval: u64) -> Simulation {
    let (g, b) = hex_patch(70, 70);
    let plat = platens_around(&g, 1.0);
    let config = Config { local_damping: 0.2, sort_interval, skin_fraction: 0.02, ..Config::default() };
    let mut sim = Simulation::new(config, &g, &b, &plat, threads).unwrap();
    sim.run(300).unwrap();
    sim
}

/// A 4 900-grain bonded patch (five chunks, so parallel on two threads)
/// compressed between platens at 1 m/s (at 2 m/s the platens, whose regularised
/// Coulomb friction grips, break edge bonds: events would grow their list), the
/// Verlet skin 0.02 radii (rebuilt
/// every few steps as the platen comes down). After a first run of 300
/// steps (buffers sized), 600 more steps with their rebuilds make no
/// allocation but what starting a run makes (two on two threads: the team
/// of pollers), on one thread and two; sorted every 100 steps, each sort
/// makes at most its 9 (the grains' keys and two permutations and flags,
/// the bonds' permutation, cursor and flags, the two contact lists' rows),
/// all freed by the end. (One test in this file: the count is the process's.)
#[test]
fn steps_allocate_nothing_but_the_spatial_sorts_tables_which_they_free() {
    for threads in [1, 2] {
        let mut sim = compressed_patch(threads, 100_000);
        // A run's own set-up: on two threads the team of pollers (a task
        // each, and the team's table); nothing on one.
        let (setup, _) = allocations_in(|| sim.run(1).unwrap());
        assert!(setup <= if threads == 1 { 0 } else { 2 }, "{threads} thread(s): {setup} allocations to start a run");
        let rebuilds = sim.neighbour_rebuilds();
        let (n, held) = allocations_in(|| sim.run(600).unwrap());
        let rebuilt = sim.neighbour_rebuilds() - rebuilds;
        assert!(rebuilt >= 3, "the window has rebuilds ({rebuilt})");
        assert!(sim.platen_contacts.list.pairs.len() > 10, "grains touch the platens");
        assert_eq!(sim.events.len(), 0, "no bond breaks (events would grow their list)");
        assert_eq!(
            (n, held),
            (setup, 0),
            "{threads} thread(s): allocations and bytes held after 600 steps with {rebuilt} rebuilds"
        );

        let mut sim = compressed_patch(threads, 100);
        let step = sim.step;
        let (n, held) = allocations_in(|| sim.run(600).unwrap());
        let sorts = (step + 1..=sim.step).filter(|s| s % 100 == 0).count() as u64;
        assert_eq!(sorts, 6);
        assert!(n <= 9 * sorts + setup, "{threads} thread(s): {n} allocations in 600 steps with {sorts} sorts");
        assert_eq!(held, 0, "{threads} thread(s): the sorts' tables are freed ({n} allocations)");
    }
}
