//! Loops that run in parallel (rayon) on large problems and serially
//! otherwise. Work is cut into fixed chunks of `CHUNK` items whatever the
//! number of threads, and each chunk's partial result is kept in its own
//! slot and summed in chunk order afterwards: both ways, and any number of
//! threads, give the same bits.

/// Items per chunk (the unit of parallel work and of partial sums).
pub const CHUNK: usize = 1024;

/// `zip_for_each!(parallel, [a, b, c], |(index, ((x, y), z))| ...)`: zips the
/// mutable iterators of the slices (rayon's when `parallel`), enumerates, and
/// applies the closure (written once, compiled for both ways).
#[macro_export]
macro_rules! zip_for_each {
    ($par:expr, [$first:expr $(, $rest:expr)*], $f:expr) => {{
        if $par {
            use rayon::prelude::*;
            $first.par_iter_mut().with_min_len($crate::par::CHUNK) $(.zip($rest.par_iter_mut()))* .enumerate().for_each($f)
        } else {
            $first.iter_mut() $(.zip($rest.iter_mut()))* .enumerate().for_each($f)
        }
    }};
}

/// `for_chunks!(parallel, partial, [a, b, c], |offset, ((a, b), c)| -> T)`:
/// cuts the (equally long) slices into the same chunks of `CHUNK` items,
/// runs the closure on each chunk (rayon's tasks when `parallel`) with the
/// index of its first item, and stores what chunk `c` returns in `partial[c]`
/// (resized, no allocation once grown). Read `partial` in order to reduce.
#[macro_export]
macro_rules! for_chunks {
    ($par:expr, $partial:expr, [$first:expr $(, $rest:expr)*], $f:expr) => {{
        let chunks = $first.len().div_ceil($crate::par::CHUNK);
        $partial.resize(chunks, Default::default());
        let f = $f;
        if $par {
            use rayon::prelude::*;
            $first.par_chunks_mut($crate::par::CHUNK) $(.zip($rest.par_chunks_mut($crate::par::CHUNK)))*
                .zip($partial.par_iter_mut())
                .enumerate()
                .for_each(|(c, (s, p))| *p = f(c * $crate::par::CHUNK, s))
        } else {
            $first.chunks_mut($crate::par::CHUNK) $(.zip($rest.chunks_mut($crate::par::CHUNK)))*
                .zip($partial.iter_mut())
                .enumerate()
                .for_each(|(c, (s, p))| *p = f(c * $crate::par::CHUNK, s))
        }
    }};
}

/// Per-chunk partial results of one pass: four sums (added in chunk order),
/// a maximum, and a flag of the chunk's own (read per chunk, not reduced).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Partial {
    pub a: f64,
    pub b: f64,
    pub c: f64,
    pub d: f64,
    pub max: f64,
    pub flag: bool,
}

/// The reduction of the partials, in chunk order.
pub fn reduce(partial: &[Partial]) -> Partial {
    let mut r = Partial::default();
    for p in partial {
        r.a += p.a;
        r.b += p.b;
        r.c += p.c;
        r.d += p.d;
        r.max = r.max.max(p.max);
    }
    r
}
