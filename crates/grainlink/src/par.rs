//! Loops that run in parallel (rayon) on large problems and serially
//! otherwise. Each element is computed on its own, so both ways give the
//! same bits; the serial way avoids rayon's hand-off for small problems.

/// Items per rayon task at the least.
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
