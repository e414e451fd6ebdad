//! The speed-up of a sweep from 1 to 2 threads: 16 variants of R-O on a short course
//! (`engine.substeps=8:38:16`, a 1-s quintic without hold, analytic + multibody), run on a
//! pool of 1 and of 2 threads: `cargo bench --bench sweep`. The ratio of the two medians is
//! the speed-up (target >= 1.8 on the project's 2 cores). A counting allocator then counts
//! the heap allocations of one sweep on each pool: the same work, so the same count, give or
//! take the pool's own bookkeeping.
//!
//! Record (2-core machine of this project, rapier3d-f64 0.36.1, 2026-12-14, nothing else
//! running): threads_1 311.4 ms, threads_2 158.0 ms (1.97x); again 309.0 / 159.2 ms (1.94x).
//! With another build on the cores: 305.9 / 270.2 ms (1.13x). Allocations: 1 712 798
//! (156.6 MB) on 1 thread, 1 712 801 on 2; 1070.5 per sample.

use criterion::{criterion_group, criterion_main, Criterion};
use freefloat::analysis::analysed_job;
use freefloat::output::report::Report;
use freefloat::run::sweep::{Plan, Pool, Vary};
use freefloat::run::Mode;
use freefloat::run::Stop;
use freefloat::scenario;
use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// The system allocator, counting allocations and bytes while [`COUNTING`] is set. Off, it costs
/// one relaxed load of a flag no thread writes, so the timed runs are not slowed by counters
/// two threads would fight over.
struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
static BYTES: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call is forwarded to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            BYTES.fetch_add(layout.size() as u64, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            BYTES.fetch_add(new_size as u64, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

const SET: [&str; 2] = ["task.duration=1.0", "task.hold=0.0"];
const GRID: &str = "engine.substeps=8:38:16";

fn bench_sweep(c: &mut Criterion) {
    let set: Vec<String> = SET.iter().map(|s| s.to_string()).collect();
    let base = scenario::load("ro", &set).expect("preset");
    let plan = Plan::new(&base, &set, &[Vary::parse(GRID).unwrap()], None).expect("grid");
    let engines = [&freefloat::plant::rapier::MULTIBODY];
    let mut g = c.benchmark_group("sweep_ro_16_variants");
    g.sample_size(10);
    for threads in [1usize, 2] {
        let pool = Pool::new(Some(threads)).expect("pool");
        let scenarios = plan.scenarios(&base, &pool).expect("variants load");
        let sweep = || {
            pool.run(
                &scenarios,
                |sc| {
                    analysed_job(
                        sc,
                        &engines,
                        Mode::ClosedLoop,
                        || false,
                        Stop::when(|| false),
                    )
                    .map(|a| Report::of_analysed(sc, &a))
                },
                || {},
                || false,
            )
        };
        g.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| black_box(sweep()))
        });
        // One counted sweep on this pool.
        ALLOCATIONS.store(0, Ordering::SeqCst);
        BYTES.store(0, Ordering::SeqCst);
        COUNTING.store(true, Ordering::SeqCst);
        let out = sweep();
        COUNTING.store(false, Ordering::SeqCst);
        assert!(
            out.iter().all(|r| matches!(r, Some(Ok(_)))),
            "every variant runs"
        );
        let samples: usize = scenarios.iter().map(|s| s.samples()).sum();
        let n = ALLOCATIONS.load(Ordering::SeqCst);
        println!(
            "threads {threads}: {n} allocations ({:.1} MB) for {} variants, {:.1} per sample",
            BYTES.load(Ordering::SeqCst) as f64 / 1e6,
            scenarios.len(),
            n as f64 / samples as f64
        );
    }
    g.finish();
}

criterion_group!(benches, bench_sweep);
criterion_main!(benches);
