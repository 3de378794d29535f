//! Large zeroed output buffers. Descriptor batches are hundreds of megabytes written once; with
//! 4 KiB pages the first-touch page faults cost as much as the rendering (perf, 2026-12-12), so on
//! Linux the buffer asks for transparent huge pages before it is touched.

use std::alloc::{alloc_zeroed, Layout};

/// A zero-filled `Vec<T>` of length `n` for plain numeric `T` (all-zero bytes are a valid zero).
pub fn zeroed<T: Copy + Default + bytemuck_free::Zeroable>(n: usize) -> Vec<T> {
    let bytes = n.saturating_mul(std::mem::size_of::<T>());
    if n == 0 || bytes < (4 << 20) {
        return vec![T::default(); n];
    }
    let layout = Layout::array::<T>(n).expect("size overflow checked by the caller");
    // SAFETY: `layout` has non-zero size; the pointer is checked for null; `alloc_zeroed` returns
    // memory that is valid for `n` values of a type whose all-zero bit pattern is a value
    // (guaranteed by `Zeroable`); the Vec takes ownership with the same layout and allocator.
    unsafe {
        let ptr = alloc_zeroed(layout) as *mut T;
        if ptr.is_null() {
            std::alloc::handle_alloc_error(layout);
        }
        advise_huge_pages(ptr as *mut u8, bytes);
        Vec::from_raw_parts(ptr, n, n)
    }
}

/// Marker for types whose all-zero bytes are a valid value.
pub mod bytemuck_free {
    /// # Safety
    /// Implement only for types whose all-zero bit pattern is a valid value.
    pub unsafe trait Zeroable {}
    unsafe impl Zeroable for f32 {}
    unsafe impl Zeroable for u8 {}
}

#[cfg(target_os = "linux")]
fn advise_huge_pages(ptr: *mut u8, bytes: usize) {
    const HUGE: usize = 2 << 20;
    let start = (ptr as usize).div_ceil(HUGE) * HUGE;
    let end = (ptr as usize + bytes) / HUGE * HUGE;
    if end > start {
        // SAFETY: the range lies inside an allocation we own; madvise only changes paging policy,
        // and a failure (e.g. THP disabled) is harmless, so its result is ignored.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages(_ptr: *mut u8, _bytes: usize) {}

#[cfg(test)]
mod tests {
    #[test]
    fn zeroed_buffers_are_zero_and_sized() {
        for n in [0usize, 7, 3 << 20] {
            let v: Vec<f32> = super::zeroed(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|&x| x == 0.0));
        }
    }
}
