//! Cache hints for the chunk tasks on samples larger than the caches: a
//! task asks for the bonds and grains of the blocks it will evaluate a few
//! blocks ahead (a prefetch instruction per cache line; it reads nothing
//! and changes no result).

use crate::state::Grains;

/// Blocks ahead whose bonds and grains i a chunk task asks the cache for
/// (the hardware's prefetchers alone left the lanes waiting for memory at
/// 1e6 discs: +14 % particle-steps/s with the hints at 8 blocks, +11 % at 4;
/// docs/performance.md).
pub(super) const AHEAD: usize = 8;

/// Grains from which the chunk tasks give cache hints (at 1e5 discs, whose
/// ~30 MB the caches hold, the hints cost 2–3 %).
pub(super) const HINTS_FROM: usize = 1 << 18;

/// The grain arrays a chunk task streams.
pub(super) fn grain_streams(g: &Grains) -> [Stream; 10] {
    [
        Stream::of(&g.force),
        Stream::of(&g.torque),
        Stream::of(&g.velocity),
        Stream::of(&g.angular_velocity),
        Stream::of(&g.position),
        Stream::of(&g.angle),
        Stream::of(&g.rotation),
        Stream::of(&g.radius),
        Stream::of(&g.reference_position),
        Stream::of(&g.inv_mass),
    ]
}

/// An array by its address, for cache hints only (no reference to it is
/// made, so that it may be written through chunks meanwhile).
#[derive(Clone, Copy)]
pub(super) struct Stream {
    start: usize,
    item: usize,
    len: usize,
}

impl Stream {
    pub fn of<T>(s: &[T]) -> Self {
        Stream { start: s.as_ptr() as usize, item: std::mem::size_of::<T>(), len: s.len() }
    }

    /// Asks the cache for items a..b (clipped to the array).
    #[inline]
    pub fn fetch(&self, a: usize, b: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            let b = b.min(self.len);
            let (from, to) = (self.start + a * self.item, self.start + b * self.item);
            for line in (from & !63..to).step_by(64) {
                // SAFETY: a prefetch reads nothing and cannot fault.
                unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(line as *const i8) };
            }
        }
    }
}
