//! What this machine's memory gives a loop that streams as many bytes per
//! item as the step does per disc, at the sample sizes of bench/scaling.py:
//! the yardstick for "flat time per particle-step from 1e3 to 1e6 discs".
//!
//!     cargo bench -p grainlink --bench memory_probe -- [work ...] [ahead=K] [two=L]
//!
//! Each item has 12 read-only and 12 read-and-written f64 arrays (288 bytes
//! of traffic an item, 96 of them written: the step moves ≈ 280 bytes a disc,
//! docs/performance.md), swept in order by blocks of 64 items as the step's
//! vector lanes are; per item, `work` correctly rounded square roots in
//! chains of independent lanes stand for the step's arithmetic (no memory
//! traffic); with `ahead=K`, a prefetch instruction for every cache line of
//! every array K blocks ahead (as the step's cache hints); with `two=L`, two
//! steps of every item a sweep, the second L items behind the first (what
//! two steps a sweep over memory could give, with the lag L its
//! dependencies need; docs/performance.md). Prints, for each amount of work, the best of 3 runs in ns an
//! item-step at each size and how much slower the slowest size is than the
//! fastest. Nothing in it is grainlink's: it measures the machine. Defaults:
//! work 0, 8 and 24 square roots an item. Under `cargo test` (no `--bench`
//! argument) it runs two small sizes once, as a check that it builds and runs.

#[global_allocator]
static ALLOCATOR: grainlink::huge_pages::HugePages = grainlink::huge_pages::HugePages;

use std::time::Instant;

/// Read-only and read-and-written arrays of f64 an item.
const READ: usize = 12;
const WRITTEN: usize = 12;
/// Items a block (as the bond lanes' blocks).
const BLOCK: usize = 64;

/// The arrays of one sample size.
struct Arrays {
    read: Vec<Vec<f64>>,
    written: Vec<Vec<f64>>,
}

impl Arrays {
    fn new(n: usize) -> Self {
        Arrays {
            read: (0..READ).map(|r| vec![1.0 + r as f64 * 1e-3; n]).collect(),
            written: (0..WRITTEN).map(|_| vec![0.5; n]).collect(),
        }
    }

    /// One sweep over every item (`ahead`: blocks ahead to prefetch, 0 none);
    /// with `lag` = Some(L), two steps of every item in the sweep, the second
    /// of a block L items (rounded up to blocks) behind the first, as two
    /// steps a sweep over memory would make them. Returns the item-steps made.
    fn sweep(&mut self, work: usize, ahead: usize, lag: Option<usize>) -> usize {
        let n = self.read[0].len();
        let blocks = n.div_ceil(BLOCK);
        match lag {
            None => {
                for q in 0..blocks {
                    self.block(q, work, ahead);
                }
                n
            }
            Some(lag) => {
                let behind = lag.div_ceil(BLOCK).max(1);
                for q in 0..blocks + behind {
                    if q < blocks {
                        self.block(q, work, ahead);
                    }
                    if q >= behind {
                        self.block(q - behind, work, 0);
                    }
                }
                2 * n
            }
        }
    }

    /// One step of the items of block q: read, arithmetic, write.
    #[inline]
    fn block(&mut self, q: usize, work: usize, ahead: usize) {
        let n = self.read[0].len();
        let b0 = q * BLOCK;
        let m = BLOCK.min(n - b0);
        if ahead > 0 && b0 + ahead * BLOCK + BLOCK <= n {
            let f = b0 + ahead * BLOCK;
            for a in self.read.iter().chain(self.written.iter()) {
                for l in (0..BLOCK).step_by(8) {
                    prefetch(&a[f + l]);
                }
            }
        }
        let mut tmp = [0.0f64; BLOCK];
        let tmp = &mut tmp[..m];
        for a in &self.read {
            for (t, &x) in tmp.iter_mut().zip(&a[b0..b0 + m]) {
                *t += x;
            }
        }
        for _ in 0..work {
            for t in tmp.iter_mut() {
                *t = (*t + 1.0).sqrt();
            }
        }
        for a in &mut self.written {
            for (y, &t) in a[b0..b0 + m].iter_mut().zip(tmp.iter()) {
                *y = *y * 0.5 + t * 1e-3;
            }
        }
    }

    fn checksum(&self) -> f64 {
        self.written.iter().map(|a| a.iter().sum::<f64>()).sum()
    }
}

/// Asks the cache for the line of `x` (nothing off x86-64).
#[inline(always)]
fn prefetch(x: &f64) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch of a valid address reads nothing and changes no value.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(x as *const f64 as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Best of `repeat` runs of ≈ `items` item-steps at `n` items: ns an item-step.
fn ns_per_item(n: usize, work: usize, ahead: usize, lag: Option<usize>, items: usize, repeat: usize) -> f64 {
    let mut a = Arrays::new(n);
    let sweeps = (items / n / if lag.is_some() { 2 } else { 1 }).max(1);
    a.sweep(work, ahead, lag); // first touch
    let mut best = f64::INFINITY;
    for _ in 0..repeat {
        let start = Instant::now();
        let mut steps = 0;
        for _ in 0..sweeps {
            steps += a.sweep(work, ahead, lag);
        }
        best = best.min(start.elapsed().as_secs_f64() * 1e9 / steps as f64);
    }
    assert!(a.checksum().is_finite(), "the sweeps stay finite");
    best
}

fn main() {
    let benching = std::env::args().any(|a| a == "--bench");
    let mut works: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let word = |prefix: &str| {
        std::env::args()
            .filter_map(|a| {
                a.strip_prefix(prefix)
                    .map(|k| k.parse::<usize>().unwrap_or_else(|_| panic!("{prefix}K: K a whole number, got {a}")))
            })
            .next()
    };
    let ahead = word("ahead=").unwrap_or(0);
    let lag = word("two=");
    if works.is_empty() {
        works = if benching { vec![0, 8, 24] } else { vec![8] };
    }
    let (sizes, items, repeat): (&[usize], usize, usize) = if benching {
        (&[1_000, 10_000, 100_000, 250_000, 1_000_000], 40_000_000, 3)
    } else {
        (&[1_000, 10_000], 200_000, 1)
    };
    let steps = match lag {
        None => "one step a sweep".to_string(),
        Some(l) => format!("two steps a sweep, the second {l} items behind"),
    };
    println!(
        "{} bytes an item ({} arrays read, {} read and written), blocks of {}, software prefetch {} blocks ahead, {}",
        8 * (READ + 2 * WRITTEN),
        READ,
        WRITTEN,
        BLOCK,
        ahead,
        steps
    );
    for &work in &works {
        let ns: Vec<f64> = sizes.iter().map(|&n| ns_per_item(n, work, ahead, lag, items, repeat)).collect();
        let row: Vec<String> = sizes.iter().zip(&ns).map(|(n, t)| format!("{n}: {t:.1}")).collect();
        let (lo, hi) = ns.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &t| (lo.min(t), hi.max(t)));
        println!(
            "work {work:>2} square roots an item, ns an item-step at {}; slowest over fastest {:.2}x",
            row.join(", "),
            hi / lo
        );
    }
}
