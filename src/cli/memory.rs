//! Running out of memory, said in one line.
//!
//! Two ways a memory limit ends a command, both made plain here (issue #28):
//!
//! - **An address-space limit too small to start** (`ulimit -v`, `prlimit --as`). Address
//!   space is not what a process holds: each thread's malloc arena reserves 64 MiB, OpenBLAS
//!   maps a work buffer per calling thread, and the binary and its libraries are mapped whole.
//!   The shipped worlds reach a peak address space of 520–611 MiB on two worker threads (on
//!   this project's 2-core machine, `VmPeak` of `cl1 run` with 2 runs) while holding 31 MB.
//!   Below that, OpenBLAS's allocator retries a failing `mmap` forever instead of failing, so a
//!   computing command checks the limit first ([`check_address_space`]) and refuses to start
//!   under 1 GiB + [`ADDRESS_SPACE_PER_THREAD`] per worker thread beyond two.
//!   The criterion: the largest measured peak (611 MiB) with a margin of two thirds of it.
//! - **An allocation that fails later** (a limit above that floor, a large data set). Rust's
//!   default is to abort with `memory allocation of N bytes failed`, leaving a temporary output
//!   directory behind. [`Guarded`], the binary's global allocator, instead releases a reserve,
//!   removes the temporaries this process is writing, prints one line and exits with status 1.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicPtr, Ordering};

/// The floor for up to two worker threads (bytes): 1 GiB.
const BASE_ADDRESS_SPACE: u64 = 1 << 30;
/// Address space each worker thread beyond two adds (bytes): a 64 MiB malloc arena, an
/// OpenBLAS buffer (32 MiB on x86-64), a stack and a margin.
pub const ADDRESS_SPACE_PER_THREAD: u64 = 128 << 20;

/// The address space a command with `threads` worker threads is refused below (bytes).
pub fn required_address_space(threads: usize) -> u64 {
    let extra = threads.saturating_sub(2) as u64;
    BASE_ADDRESS_SPACE.saturating_add(extra.saturating_mul(ADDRESS_SPACE_PER_THREAD))
}

/// The soft limit of `resource` for this process, `None` when unlimited (or unknown).
pub fn soft_limit(resource: libc::__rlimit_resource_t) -> Option<u64> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the struct it is given.
    let ok = unsafe { libc::getrlimit(resource, &mut limit) } == 0;
    (ok && limit.rlim_cur != libc::RLIM_INFINITY).then_some(limit.rlim_cur)
}

/// The soft address-space limit of this process (bytes), `None` when unlimited.
fn address_space_limit() -> Option<u64> {
    soft_limit(libc::RLIMIT_AS)
}

/// Refuses to start a computing command under an address-space limit it cannot finish in
/// (`threads`: its worker threads).
pub fn check_address_space(threads: usize) -> cl1::Result<()> {
    let Some(limit) = address_space_limit() else {
        return Ok(());
    };
    let need = required_address_space(threads);
    if limit >= need {
        return Ok(());
    }
    Err(cl1::Error::setting(
        "address-space limit",
        format!(
            "this process may map {} MiB (ulimit -v / RLIMIT_AS) and cl1 needs {} MiB with {threads} worker thread(s) (address space is reserved far beyond what is resident: the forest holds 31 MB); raise the limit{}, or bound resident memory instead (a cgroup: systemd-run --scope -p MemoryMax=…)",
            limit >> 20,
            need >> 20,
            if threads > 2 {
                ", use fewer threads (--jobs)"
            } else {
                ""
            }
        ),
    ))
}

/// Memory given back on the first failed allocation, so that the cleanup can allocate.
const RESERVE_BYTES: usize = 1 << 20;
static RESERVE: AtomicPtr<u8> = AtomicPtr::new(std::ptr::null_mut());
/// Whether some thread is already reporting a failed allocation.
static FAILING: AtomicBool = AtomicBool::new(false);

thread_local! {
    /// Whether this thread is the one reporting (its own failures then abort).
    static REPORTING: Cell<bool> = const { Cell::new(false) };
}

/// Sets aside the reserve (call once, first thing in `main`).
pub fn reserve() {
    let layout = Layout::from_size_align(RESERVE_BYTES, 16).expect("a valid layout");
    // SAFETY: a non-zero-sized layout.
    let p = unsafe { System.alloc(layout) };
    RESERVE.store(p, Ordering::SeqCst);
}

/// The system allocator, with a one-line report instead of an abort when it fails.
///
/// Every allocation, reallocation and free goes to `System` unchanged: plugin libraries free
/// what the host allocated and the other way round, which is sound only while both sides use
/// the system allocator (framework/src/plugin.rs). Only a null result is handled here.
pub struct Guarded;

impl Guarded {
    /// What a failed allocation of `size` bytes does: the first thread to fail frees the
    /// reserve, removes the temporaries, prints one line and exits; any other thread waits for
    /// it. A failure inside that report returns null (Rust then aborts).
    #[cold]
    fn failed(size: usize) -> *mut u8 {
        if REPORTING.with(Cell::get) {
            return std::ptr::null_mut();
        }
        if FAILING.swap(true, Ordering::SeqCst) {
            loop {
                std::thread::park();
            }
        }
        REPORTING.with(|r| r.set(true));
        let reserve = RESERVE.swap(std::ptr::null_mut(), Ordering::SeqCst);
        if !reserve.is_null() {
            let layout = Layout::from_size_align(RESERVE_BYTES, 16).expect("a valid layout");
            // SAFETY: allocated by `reserve` with this layout, freed once (swapped out).
            unsafe { System.dealloc(reserve, layout) };
        }
        cl1::report::remove_live_temporaries();
        let limit = address_space_limit()
            .map(|l| format!(" under an address-space limit of {} MiB", l >> 20))
            .unwrap_or_default();
        eprintln!(
            "error: out of memory: an allocation of {size} bytes failed{limit}; nothing was written"
        );
        super::exit::now(1)
    }
}

// SAFETY: every method forwards to `System` and only adds what happens when it returns null.
unsafe impl GlobalAlloc for Guarded {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded with the caller's guarantees.
        let p = unsafe { System.alloc(layout) };
        if p.is_null() {
            Self::failed(layout.size())
        } else {
            p
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded with the caller's guarantees.
        let p = unsafe { System.alloc_zeroed(layout) };
        if p.is_null() {
            Self::failed(layout.size())
        } else {
            p
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: forwarded with the caller's guarantees.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if p.is_null() {
            Self::failed(new_size)
        } else {
            p
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_grows_with_the_threads_beyond_two() {
        assert_eq!(required_address_space(1), 1 << 30);
        assert_eq!(required_address_space(2), 1 << 30);
        assert_eq!(required_address_space(10), (1 << 30) + 8 * (128 << 20));
        assert_eq!(required_address_space(usize::MAX), u64::MAX);
    }
}
