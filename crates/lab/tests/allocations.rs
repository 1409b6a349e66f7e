//! A run allocates only at start-up: the number of allocations does not grow with the number
//! of samples (a counting global allocator watches a whole run, metrics recorder included).
//! Only the measuring thread's allocations count, on a counter of its own: the test harness's own threads allocate
//! at moments of their own, which made the counts differ from run to run.
// A global allocator is the one place here that needs `unsafe`: it only counts and forwards.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use supertwist_lab::run::Recorder;
use supertwist_lab::{build, builtin};

struct Counting;

thread_local! {
    // `const`: using them never allocates, so the allocator may.
    static WATCHED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if WATCHED.with(Cell::get) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
    }
}

/// This thread's allocations while watched, so far.
fn counted() -> usize {
    ALLOCATIONS.with(Cell::get)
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
            let before = counted();
            WATCHED.with(|w| w.set(true));
            job.run().simulate(&mut rec);
            WATCHED.with(|w| w.set(false));
            counted() - before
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

/// Allocations made by the batched runs of a 4-run group of `paper-robustness` with
/// `duration` seconds, metrics included: one count per job of the scenario.
fn batched_allocations(duration: f64) -> Vec<usize> {
    use supertwist_lab::apply_overrides;
    use supertwist_lab::run::{Workspace, run_jobs_batched};
    let text = supertwist_lab::BUILTINS
        .iter()
        .find(|b| b.name == "paper-robustness")
        .unwrap()
        .toml;
    let text = apply_overrides(text, "t", &[format!("duration={duration}")]).unwrap();
    let s = supertwist_lab::parse_scenario(&text, "t").unwrap();
    let st = supertwist_lab::study::Study::new(&s, "t", Some(4), None, false).unwrap();
    let runs: Vec<_> = (0..4).map(|r| st.jobs(r).unwrap()).collect();
    (0..runs[0].len())
        .map(|j| {
            let batch: Vec<_> = runs.iter().map(|jobs| &jobs[j]).collect();
            let mut ws = Workspace::default();
            let before = counted();
            WATCHED.with(|w| w.set(true));
            let results = run_jobs_batched(&batch, &mut ws, true);
            WATCHED.with(|w| w.set(false));
            assert_eq!(results.len(), 4);
            counted() - before
        })
        .collect()
}

#[test]
fn a_batch_in_lanes_allocates_nothing_per_sample() {
    let short = batched_allocations(1.0);
    let long = batched_allocations(10.0);
    assert_eq!(short, long, "allocations grow with the samples");
    assert!(
        short.iter().all(|&n| n > 0 && n < 200),
        "start-up allocations {short:?}"
    );
}

/// A live coupled run, what the coupled FMU and the rig's plant server step once a sample,
/// allocates nothing per step once started: such a step may run against a clock.
#[test]
fn a_live_coupled_run_allocates_nothing_per_step() {
    let s = builtin("paper-coupled").unwrap();
    let jobs = build(&s, "paper-coupled", 0, &[]).unwrap();
    let run = jobs[0]
        .shared()
        .expect("a joint of a coupled run")
        .run()
        .clone();
    let mut live = supertwist_sim::LiveCoupled::start(run);
    for _ in 0..10 {
        assert!(live.step().is_ok());
    }
    let before = counted();
    WATCHED.with(|w| w.set(true));
    let mut taken = 0;
    for _ in 0..1000 {
        taken += usize::from(live.step().is_ok());
    }
    WATCHED.with(|w| w.set(false));
    assert_eq!(taken, 1000, "the run goes on");
    assert_eq!(counted() - before, 0, "allocations in 1000 steps");
    // The counter does watch this thread: a start allocates.
    WATCHED.with(|w| w.set(true));
    let again = supertwist_sim::LiveCoupled::start(jobs[0].shared().unwrap().run().clone());
    WATCHED.with(|w| w.set(false));
    assert!(counted() > before, "a start's allocations are seen");
    drop(again);
}
