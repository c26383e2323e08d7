//! `NativePolicy::step` and `reset` never allocate (a counting global allocator in this test
//! binary only).
//!
//! Only the measuring thread's allocations are counted: libtest's main thread and any other
//! thread in the process may allocate while the test runs (a CI machine saw 4 such
//! allocations in a process-wide count), and those say nothing about `step`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use policy::synthetic::SyntheticModel;
use policy::{Method, NativePolicy};

struct Counting;

thread_local! {
    /// Allocations made by this thread (const-initialised: reading it never allocates).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count_one() {
    // `try_with`: a thread being torn down may still free or allocate after its TLS is gone.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

fn allocations_on_this_thread() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_counter_sees_this_threads_allocations() {
    let before = allocations_on_this_thread();
    let boxed = std::hint::black_box(Box::new([0u8; 64]));
    assert_eq!(allocations_on_this_thread() - before, 1);
    drop(boxed);
}

#[test]
fn step_and_reset_do_not_allocate() {
    for method in [Method::Sm4ch, Method::SmWoForce] {
        let dir = tempfile::tempdir().unwrap();
        SyntheticModel::paper(method, "residual", 5).write(dir.path()).unwrap();
        let mut policy = NativePolicy::load(dir.path()).unwrap();
        let mut x = [0.0f64; 9];
        let before = allocations_on_this_thread();
        let mut sum = 0.0;
        for k in 0..1000 {
            #[allow(clippy::disallowed_methods)] // test input only; its bits do not matter
            let v = (k as f64 * 0.01).sin();
            x[k % 9] = v;
            sum += policy.step(&x)[0];
            if k == 500 {
                policy.reset();
            }
        }
        let after = allocations_on_this_thread();
        assert!(sum.is_finite());
        assert_eq!(after - before, 0, "{method:?}: step allocated {} times", after - before);
    }
}
