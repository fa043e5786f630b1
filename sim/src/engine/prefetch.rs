//! Software prefetch: a hint that data will be read soon, for data the hardware prefetchers
//! cannot foresee (the third place the project allows `unsafe`, ARCHITECTURE.md).
//!
//! The wrapper takes a slice, so the addresses are those of live values (the last line's may
//! lie past the slice's end, within that line); the instruction itself never faults and
//! changes nothing a program can observe, on any address.
#![allow(unsafe_code)]

/// Bytes of a cache line.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const LINE: usize = 64;

/// Number of cache lines holding part of `bytes` bytes from address `addr`.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn lines_spanned(addr: usize, bytes: usize) -> usize {
    if bytes == 0 { 0 } else { (addr % LINE + bytes - 1) / LINE + 1 }
}

/// Asks for every cache line holding part of `xs` to be brought into every cache level (a
/// no-op on other architectures than x86-64).
#[inline(always)]
pub(super) fn prefetch<T>(xs: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let start = xs.as_ptr().cast::<i8>();
        for k in 0..lines_spanned(start as usize, std::mem::size_of_val(xs)) {
            // SAFETY: PREFETCHT0 only hints the cache; it reads no memory a program can
            // observe and never faults, whatever the address (here one in each line that
            // `xs` covers).
            unsafe { _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(k * LINE)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = xs;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_spanned_counts_from_the_first_bytes_line_to_the_last_bytes() {
        assert_eq!(lines_spanned(128, 0), 0);
        assert_eq!(lines_spanned(128, 1), 1);
        assert_eq!(lines_spanned(128, 64), 1);
        assert_eq!(lines_spanned(128, 65), 2);
        // A 24-byte value at offset 48 straddles two lines; at offset 40 it fits in one.
        assert_eq!(lines_spanned(64 + 48, 24), 2);
        assert_eq!(lines_spanned(64 + 40, 24), 1);
        // Five 32-byte wall outputs from offset 32: bytes 32..192, three lines.
        assert_eq!(lines_spanned(32, 160), 3);
    }

    #[test]
    fn prefetch_accepts_empty_and_unaligned_slices() {
        let v: Vec<u8> = (0..=255).collect();
        prefetch(&v[..0]);
        prefetch(&v[3..200]);
        assert_eq!(v[199], 199);
    }
}
