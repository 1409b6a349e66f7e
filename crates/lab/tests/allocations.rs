//! A run allocates only at start-up: the number of allocations does not grow with the number
//! of samples (a counting global allocator watches a whole run, metrics recorder included).
//! Only the measuring thread's allocations count: the test harness's own threads allocate
//! at moments of their own, which made the counts differ from run to run.
// A global allocator is the one place here that needs `unsafe`: it only counts and forwards.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use supertwist_lab::runner::Recorder;
use supertwist_lab::{build, builtin};
use supertwist_sim::simulate;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // `const`: reading it never allocates, so the allocator may consult it.
    static WATCHED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if WATCHED.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by one run of every job of `name` with `duration` seconds.
fn allocations(name: &str, duration: f64, keep_rows: bool) -> Vec<usize> {
    let mut s = builtin(name).unwrap();
    s.duration = duration;
    build(&s, name, 0, &[])
        .unwrap()
        .iter()
        .map(|job| {
            let mut rec = Recorder::new(keep_rows);
            let before = ALLOCATIONS.load(Ordering::Relaxed);
            WATCHED.with(|w| w.set(true));
            simulate(&job.setup, &job.law, &mut rec).unwrap();
            WATCHED.with(|w| w.set(false));
            ALLOCATIONS.load(Ordering::Relaxed) - before
        })
        .collect()
}

#[test]
fn a_run_allocates_nothing_per_sample() {
    for name in ["nominal", "paper"] {
        for keep in [false, true] {
            let short = allocations(name, 1.0, keep);
            let long = allocations(name, 10.0, keep);
            assert_eq!(
                short, long,
                "{name} (trajectory kept: {keep}): allocations grow with the samples"
            );
            assert!(
                short.iter().all(|&n| n < 64),
                "{name}: start-up allocations {short:?}"
            );
            // The start-up allocations are seen: the allocator does watch the run.
            assert!(short.iter().all(|&n| n > 0), "{name}: nothing counted");
        }
    }
}
