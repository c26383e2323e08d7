//! `NativePolicy::step` and `reset` never allocate (a counting global allocator in this test
//! binary only).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use policy::synthetic::SyntheticModel;
use policy::{Method, NativePolicy};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_and_reset_do_not_allocate() {
    for method in [Method::Sm4ch, Method::SmWoForce] {
        let dir = tempfile::tempdir().unwrap();
        SyntheticModel::paper(method, "residual", 5).write(dir.path()).unwrap();
        let mut policy = NativePolicy::load(dir.path()).unwrap();
        let mut x = [0.0f64; 9];
        let before = ALLOCATIONS.load(Ordering::SeqCst);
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
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert!(sum.is_finite());
        assert_eq!(after - before, 0, "{method:?}: step allocated {} times", after - before);
    }
}
