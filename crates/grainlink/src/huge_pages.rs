//! A global allocator that gives the large arrays transparent huge pages.
//!
//! A step streams every grain and bond array once (some 300 B a disc): on
//! 4 KiB pages that is a page, and a TLB miss, every 4 KiB of each of some
//! 30 streams. Linux maps a region with 2 MiB pages when asked
//! (`madvise(MADV_HUGEPAGE)`; this machine's setting is `madvise`, the
//! usual default). So blocks of `LARGE` bytes or more are mapped here
//! directly, at a 2 MiB boundary, and so advised. A block under 8 MiB is
//! rounded up to whole 2 MiB pages when that adds at most half its size
//! (the 1.6 MB arrays of 1e5 discs get one huge page each); a larger one
//! keeps its tail on small pages (a huge page is backed whole once touched:
//! rounding would raise the memory a disc costs at 1e6 discs). Smaller
//! blocks, and every block on other systems, are the system allocator's.
//! Measured (alternating runs, docs/performance.md): +7–9 % particle-steps/s
//! at 1e6 discs, +3 % at 1e5 (glibc's own switch,
//! `GLIBC_TUNABLES=glibc.malloc.hugetlb=1`, had shown +11 % at 1e6 first).
//!
//! Programs opt in (a library does not choose the allocator):
//! `#[global_allocator] static A: grainlink::huge_pages::HugePages = grainlink::huge_pages::HugePages;`
//! as the Python extension and the lattice benchmark do.

use std::alloc::{GlobalAlloc, Layout, System};

/// The allocator (see the module's text).
pub struct HugePages;

/// Bytes of a huge page (x86-64, aarch64 with 4 KiB base pages).
const HUGE: usize = 2 << 20;

/// Blocks from this size on are mapped here (bytes).
const LARGE: usize = 1 << 20;

/// The length mapped for a block of `size` bytes: whole huge pages for a
/// block under 8 MiB when that adds at most half its size, else whole 4 KiB pages.
#[cfg(target_os = "linux")]
fn mapped_length(size: usize) -> usize {
    let huge = size.div_ceil(HUGE) * HUGE;
    if size < 4 * HUGE && huge - size <= size / 2 {
        huge
    } else {
        size.div_ceil(4096) * 4096
    }
}

#[cfg(target_os = "linux")]
fn ours(layout: &Layout) -> bool {
    layout.size() >= LARGE && layout.align() <= HUGE
}

#[cfg(target_os = "linux")]
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !ours(&layout) {
            return System.alloc(layout);
        }
        let length = mapped_length(layout.size());
        // Map a huge page more than needed, then unmap the ends so that the
        // block starts at a 2 MiB boundary.
        let span = length + HUGE;
        let p = libc::mmap(
            std::ptr::null_mut(),
            span,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
            -1,
            0,
        );
        if p == libc::MAP_FAILED {
            return std::ptr::null_mut();
        }
        let start = (p as usize).next_multiple_of(HUGE);
        let head = start - p as usize;
        if head > 0 {
            libc::munmap(p, head);
        }
        let tail = span - head - length;
        if tail > 0 {
            libc::munmap((start + length) as *mut libc::c_void, tail);
        }
        // Advice only: without it (or with huge pages off) the block is
        // still good memory, on small pages.
        libc::madvise(start as *mut libc::c_void, length, libc::MADV_HUGEPAGE);
        start as *mut u8
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if ours(&layout) {
            self.alloc(layout) // fresh anonymous pages are zero
        } else {
            System.alloc_zeroed(layout)
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if ours(&layout) {
            libc::munmap(ptr as *mut libc::c_void, mapped_length(layout.size()));
        } else {
            System.dealloc(ptr, layout)
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let new_layout = Layout::from_size_align_unchecked(new_size, layout.align());
        if !ours(&layout) && !ours(&new_layout) {
            return System.realloc(ptr, layout, new_size);
        }
        if ours(&layout) && ours(&new_layout) && mapped_length(new_size) == mapped_length(layout.size()) {
            return ptr;
        }
        let new = self.alloc(new_layout);
        if !new.is_null() {
            std::ptr::copy_nonoverlapping(ptr, new, layout.size().min(new_size));
            self.dealloc(ptr, layout);
        }
        new
    }
}

#[cfg(not(target_os = "linux"))]
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        System.alloc_zeroed(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        System.realloc(ptr, layout, new_size)
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// Blocks small and large, grown and shrunk across the threshold, keep
    /// their contents, are aligned as asked, and large ones start on a
    /// huge page (so that they can be mapped by huge pages at all).
    #[test]
    fn blocks_keep_their_contents_and_large_ones_start_on_a_huge_page() {
        let a = HugePages;
        for &(size, grown) in
            &[(64usize, 3 << 20), (LARGE, LARGE + 1), (3 << 20, 5 << 20), (7 << 20, 1000), (HUGE, HUGE)]
        {
            unsafe {
                let layout = Layout::from_size_align(size, 16).unwrap();
                let p = a.alloc(layout);
                assert!(!p.is_null() && (p as usize).is_multiple_of(16));
                if ours(&layout) {
                    assert_eq!(p as usize % HUGE, 0, "a block of {size} B");
                }
                for k in 0..size {
                    *p.add(k) = (k % 251) as u8;
                }
                let q = a.realloc(p, layout, grown);
                assert!(!q.is_null());
                for k in 0..size.min(grown) {
                    assert_eq!(*q.add(k), (k % 251) as u8, "byte {k} of a block grown {size} -> {grown}");
                }
                *q.add(grown - 1) = 7; // the whole new length is writable
                a.dealloc(q, Layout::from_size_align(grown, 16).unwrap());
                let z = a.alloc_zeroed(layout);
                assert!((0..size).step_by(4093).all(|k| *z.add(k) == 0));
                a.dealloc(z, layout);
            }
        }
    }

    /// The length mapped (from the rule in `mapped_length`).
    #[test]
    fn the_length_mapped_rounds_to_huge_pages_only_when_cheap() {
        assert_eq!(mapped_length(99_856 * 16), HUGE); // a Vector array of 1e5 discs: +31 %
        assert_eq!(mapped_length(1_000_000), 245 * 4096); // +110 % in huge pages: small pages
        assert_eq!(mapped_length(1_000_000 * 4), 2 * HUGE); // u32 array of 1e6: +5 %
        assert_eq!(mapped_length(1_000_000 * 16), 3907 * 4096); // 16 MB: tail on small pages
    }
}
