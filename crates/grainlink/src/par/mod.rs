//! Loops that run in parallel on large problems and serially otherwise
//! (the threads of a rayon pool, led as a team during a run: `team.rs`).
//! Work is cut into fixed chunks of `CHUNK` items whatever the number of
//! threads, and each chunk's partial result is kept in its own
//! slot and summed in chunk order afterwards: both ways, and any number of
//! threads, give the same bits.

/// Items per chunk (the unit of parallel work and of partial sums).
pub const CHUNK: usize = 1024;

mod team;

pub(crate) use team::with_team;

/// Runs `f(c)` for every chunk index c < `chunks`: when `parallel`, shared
/// among the threads (the team of `with_team`, else rayon's tasks), else in
/// order on this thread.
#[inline]
pub fn for_each_index<F: Fn(usize) + Sync>(parallel: bool, chunks: usize, f: F) {
    if parallel {
        team::run_indices(chunks, &f);
    } else {
        (0..chunks).for_each(f);
    }
}

/// `zip_for_each!(parallel, [a, b, c], |(index, ((x, y), z))| ...)`: applies
/// the closure to the items of the (equally long) slices with the same
/// index, by chunks of `CHUNK` items (shared among threads when `parallel`).
#[macro_export]
macro_rules! zip_for_each {
    ($par:expr, [$first:expr $(, $rest:expr)*], $f:expr) => {{
        let n = $first.len();
        $(assert_eq!($rest.len(), n, "zip_for_each!: slices of unequal lengths");)*
        let parts = $crate::nest!($crate::par::Disjoint::new(&mut $first[..]) $(, $crate::par::Disjoint::new(&mut $rest[..]))*);
        let f = $crate::par::taking_items(&parts, $f);
        $crate::par::for_each_index($par, n.div_ceil($crate::par::CHUNK), |c| {
            use $crate::par::Parts;
            for k in c * $crate::par::CHUNK..n.min((c + 1) * $crate::par::CHUNK) {
                // SAFETY: item k belongs to chunk c alone.
                f((k, unsafe { parts.item(k) }));
            }
        })
    }};
}

/// `for_chunks!(parallel, partial, [a, b, c], |offset, ((a, b), c)| -> T)`:
/// cuts the (equally long) slices into the same chunks of `CHUNK` items,
/// runs the closure on each chunk (shared among threads when `parallel`)
/// with the index of its first item, and stores what chunk `c` returns in
/// `partial[c]` (resized, no allocation once grown). Read `partial` in
/// order to reduce.
#[macro_export]
macro_rules! for_chunks {
    ($par:expr, $partial:expr, [$first:expr $(, $rest:expr)*], $f:expr) => {{
        let n = $first.len();
        $(assert_eq!($rest.len(), n, "for_chunks!: slices of unequal lengths");)*
        let chunks = n.div_ceil($crate::par::CHUNK);
        $partial.resize(chunks, Default::default());
        let partial = $crate::par::Disjoint::new(&mut $partial[..]);
        let parts = $crate::nest!($crate::par::Disjoint::new(&mut $first[..]) $(, $crate::par::Disjoint::new(&mut $rest[..]))*);
        let f = $f;
        $crate::par::for_each_index($par, chunks, |c| {
            use $crate::par::Parts;
            // SAFETY: chunk c's items and partial are its own.
            unsafe { *partial.get(c) = f(c * $crate::par::CHUNK, parts.chunk(c)) };
        })
    }};
}

/// `f`, its argument typed as `zip_for_each!` gives it (for the compiler).
#[doc(hidden)]
#[inline(always)]
pub fn taking_items<'p, P: Parts, F: Fn((usize, P::Item<'p>))>(_: &'p P, f: F) -> F {
    f
}

/// `nest!(a, b, c)` = `((a, b), c)`: the shape of zipped iterators.
#[doc(hidden)]
#[macro_export]
macro_rules! nest {
    ($a:expr) => { $a };
    ($a:expr, $b:expr $(, $rest:expr)*) => { $crate::nest!(($a, $b) $(, $rest)*) };
}

/// Mutable access to disjoint parts of a slice from several tasks at once.
/// Each task must touch only indices no other task touches in the same pass
/// (its chunk's, its bonds'); that is the caller's promise.
pub struct Disjoint<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: tasks use disjoint indices (see `get`), so sharing the pointer is sound.
unsafe impl<T: Send> Sync for Disjoint<T> {}
unsafe impl<T: Send> Send for Disjoint<T> {}

impl<T> Disjoint<T> {
    pub fn new(s: &mut [T]) -> Self {
        Disjoint { ptr: s.as_mut_ptr(), len: s.len() }
    }

    /// Item `k`.
    ///
    /// # Safety
    /// No other task reads or writes item `k` during the pass.
    #[allow(clippy::mut_from_ref)]
    #[inline(always)]
    pub unsafe fn get(&self, k: usize) -> &mut T {
        assert!(k < self.len);
        &mut *self.ptr.add(k)
    }
}

/// Slices (`Disjoint`) or nested pairs of them, cut alike.
pub trait Parts {
    type Chunk<'a>
    where
        Self: 'a;
    type Item<'a>
    where
        Self: 'a;
    /// Items c·CHUNK.. of each slice, at most `CHUNK` of them.
    ///
    /// # Safety
    /// No other task touches chunk `c` during the pass.
    unsafe fn chunk(&self, c: usize) -> Self::Chunk<'_>;
    /// Item `k` of each slice.
    ///
    /// # Safety
    /// No other task touches item `k` during the pass.
    unsafe fn item(&self, k: usize) -> Self::Item<'_>;
}

impl<T> Parts for Disjoint<T> {
    type Chunk<'a>
        = &'a mut [T]
    where
        T: 'a;
    type Item<'a>
        = &'a mut T
    where
        T: 'a;
    #[inline(always)]
    unsafe fn chunk(&self, c: usize) -> &mut [T] {
        let start = (c * CHUNK).min(self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(start), CHUNK.min(self.len - start))
    }
    #[inline(always)]
    unsafe fn item(&self, k: usize) -> &mut T {
        self.get(k)
    }
}

impl<A: Parts, B: Parts> Parts for (A, B) {
    type Chunk<'a>
        = (A::Chunk<'a>, B::Chunk<'a>)
    where
        Self: 'a;
    type Item<'a>
        = (A::Item<'a>, B::Item<'a>)
    where
        Self: 'a;
    #[inline(always)]
    unsafe fn chunk(&self, c: usize) -> Self::Chunk<'_> {
        (self.0.chunk(c), self.1.chunk(c))
    }
    #[inline(always)]
    unsafe fn item(&self, k: usize) -> Self::Item<'_> {
        (self.0.item(k), self.1.item(k))
    }
}

/// Per-chunk partial results of one pass (the bond pass's, or the drift's
/// `max_step2` alone): sums added in chunk order, a count, a maximum, and a
/// flag of the chunk's own (read per chunk, not reduced).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Partial {
    /// Energy dissipated by bond damage this step (J).
    pub damage: f64,
    /// Bonds whose law failed under these loads (flagged for the rupture pass).
    pub failing: u64,
    /// Work of the local damping over this step's second half kick (J).
    pub damping_now: f64,
    /// Work of the local damping over the next step's first half kick (J),
    /// which the same loads make.
    pub damping_next: f64,
    /// Work of the bonds' non-potential loads over the step (J, `nonpotential_load`).
    pub bond_work: f64,
    /// The largest squared step of a grain in a drift (m²; NaN when one is not finite).
    pub max_step2: f64,
    /// Whether the chunk's grains were kicked and drifted ahead of the next step.
    pub drifted: bool,
}

/// The larger of `a` and `b`, NaN if either is (`f64::max` drops a NaN: the
/// largest step of a grain carries the divergence check's NaN). The same
/// bits as `f64::max` on numbers ≥ 0.
#[inline]
pub fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The reduction of the partials, in chunk order (the maxima NaN when one is).
pub fn reduce(partial: &[Partial]) -> Partial {
    let mut r = Partial::default();
    for p in partial {
        r.damage += p.damage;
        r.failing += p.failing;
        r.damping_now += p.damping_now;
        r.damping_next += p.damping_next;
        r.bond_work += p.bond_work;
        r.max_step2 = max_nan(r.max_step2, p.max_step2);
    }
    r
}
