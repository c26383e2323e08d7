//! [`LoopService`]: iceoryx2's `ipc::Service` with one concept swapped, so that the daemon's
//! ports can publish and receive without touching the heap once warm.
//!
//! iceoryx2 0.10 gives every loaned sample a small reference-counted shared state
//! (`ChunkMutSharedState`, made through the service's `ArcThreadSafetyPolicy`), and the
//! policies it ships (`SingleThreaded`, an `Rc`; `MutexProtected`, an `Arc`) allocate it on the
//! heap at every loan and free it at every send. [`PooledRc`] is the same single-threaded
//! reference count, but the blocks it frees go to a small per-thread free list (by layout) and
//! the next loan takes its block from there: a port that loans one sample at a time reuses one
//! block for ever. Every other concept — shared memory, storage, connections, events — is
//! `ipc::Service`'s own, so a `LoopService` port talks to `ipc::Service` ports in other
//! processes (the Python client, the Rust client) as before.

use core::fmt::Debug;
use core::marker::PhantomData;
use core::ops::Deref;
use core::ptr::NonNull;
use std::alloc::{Layout, alloc, dealloc, handle_alloc_error};
use std::cell::{Cell, RefCell};

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_cal::arc_sync_policy::{ArcSyncPolicy, ArcSyncPolicyCreationError, LockGuard};
use iceoryx2_cal::shm_allocator::bump_allocator::BumpAllocator;
use iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator;
use iceoryx2_cal::*;

/// `ipc::Service` with [`PooledRc`] as its thread-safety policy (single-threaded, like
/// `ipc::Service`: its ports stay on the thread that made them).
#[derive(Debug, Clone)]
pub struct LoopService {}

impl iceoryx2::service::Service for LoopService {
    type StaticStorage = static_storage::recommended::Ipc;
    type ConfigSerializer = serialize::recommended::Recommended;
    type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::PersistentIpc<T>;
    type Bag = bag::recommended::Recommended;
    type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<T>;
    type ServiceNameHasher = hash::recommended::Recommended;
    type SharedMemory = shared_memory::recommended::Ipc<PoolAllocator>;
    type ResizableSharedMemory = resizable_shared_memory::recommended::Ipc<PoolAllocator>;
    type Connection = zero_copy_connection::recommended::Ipc;
    type Event = event::recommended::Ipc;
    type Monitoring = monitoring::recommended::Ipc;
    type Reactor = reactor::recommended::Ipc;
    type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> = PooledRc<T>;
    type BlackboardMgmt<KeyType: Send + Sync + Debug + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<KeyType>;
    type BlackboardPayload = shared_memory::recommended::Ipc<BumpAllocator>;
    type UniqueId = iceoryx2::unique_id_generator::unique_system_id::UniqueSystemId;
}

impl iceoryx2::service::internal::ServiceInternal<LoopService> for LoopService {}

/// Free blocks kept per layout and thread; more are given back to the allocator.
const FREE_BLOCKS_PER_LAYOUT: usize = 16;

/// Free blocks of one layout.
struct FreeList {
    layout: Layout,
    blocks: Vec<NonNull<u8>>,
}

/// This thread's free blocks, by layout (a handful of layouts: one per shared-state type).
struct FreeBlocks(Vec<FreeList>);

impl FreeBlocks {
    fn list(&mut self, layout: Layout) -> &mut FreeList {
        let i = match self.0.iter().position(|l| l.layout == layout) {
            Some(i) => i,
            None => {
                let blocks = Vec::with_capacity(FREE_BLOCKS_PER_LAYOUT);
                self.0.push(FreeList { layout, blocks });
                self.0.len() - 1
            }
        };
        &mut self.0[i]
    }
}

impl Drop for FreeBlocks {
    fn drop(&mut self) {
        for list in &self.0 {
            for block in &list.blocks {
                // SAFETY: every block in the list was allocated with this layout and is free.
                unsafe { dealloc(block.as_ptr(), list.layout) };
            }
        }
    }
}

thread_local! {
    static FREE: RefCell<FreeBlocks> = const { RefCell::new(FreeBlocks(Vec::new())) };
}

fn take_block(layout: Layout) -> NonNull<u8> {
    let reused = FREE.try_with(|f| f.borrow_mut().list(layout).blocks.pop()).ok().flatten();
    reused.unwrap_or_else(|| {
        // SAFETY: the layout has a non-zero size (it holds the reference count).
        NonNull::new(unsafe { alloc(layout) }).unwrap_or_else(|| handle_alloc_error(layout))
    })
}

fn give_block(block: NonNull<u8>, layout: Layout) {
    let kept = FREE
        .try_with(|f| {
            let mut f = f.borrow_mut();
            let list = f.list(layout);
            if list.blocks.len() < FREE_BLOCKS_PER_LAYOUT {
                list.blocks.push(block);
                true
            } else {
                false
            }
        })
        .unwrap_or(false);
    if !kept {
        // SAFETY: the block was allocated with this layout and nothing refers to it any more.
        unsafe { dealloc(block.as_ptr(), layout) };
    }
}

struct Inner<T> {
    count: Cell<usize>,
    value: T,
}

/// A single-threaded reference-counted value whose block is reused (see the module): the
/// thread-safety policy of [`LoopService`]. Neither `Send` nor `Sync`, like `Rc`.
pub struct PooledRc<T> {
    inner: NonNull<Inner<T>>,
    _owns: PhantomData<Inner<T>>,
}

impl<T> PooledRc<T> {
    fn new_value(value: T) -> Self {
        let layout = Layout::new::<Inner<T>>();
        let block = take_block(layout).cast::<Inner<T>>();
        // SAFETY: the block is free, sized and aligned for `Inner<T>`.
        unsafe { block.as_ptr().write(Inner { count: Cell::new(1), value }) };
        Self { inner: block, _owns: PhantomData }
    }

    fn inner(&self) -> &Inner<T> {
        // SAFETY: the block lives while any `PooledRc` to it does.
        unsafe { self.inner.as_ref() }
    }
}

impl<T> Clone for PooledRc<T> {
    fn clone(&self) -> Self {
        let c = &self.inner().count;
        c.set(c.get() + 1);
        Self { inner: self.inner, _owns: PhantomData }
    }
}

impl<T> Drop for PooledRc<T> {
    fn drop(&mut self) {
        let c = &self.inner().count;
        c.set(c.get() - 1);
        if c.get() == 0 {
            // SAFETY: the last reference: drop the value, then the block is free.
            unsafe { core::ptr::drop_in_place(&mut (*self.inner.as_ptr()).value) };
            give_block(self.inner.cast(), Layout::new::<Inner<T>>());
        }
    }
}

impl<T: Debug> Debug for PooledRc<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_tuple("PooledRc").field(&self.inner().value).finish()
    }
}

impl<T: Send + Debug + Abandonable> Abandonable for PooledRc<T> {
    unsafe fn abandon_in_place(this: NonNull<Self>) {
        // SAFETY (caller): `this` is a valid, live `PooledRc` that is not used afterwards.
        let this = unsafe { this.as_ref() };
        if this.inner().count.get() == 1 {
            // The only reference: abandon the value in place and leak its block, as
            // `SingleThreaded` does with its `Rc`.
            let value = unsafe { NonNull::new_unchecked(&raw mut (*this.inner.as_ptr()).value) };
            unsafe { T::abandon_in_place(value) };
        } else {
            let c = &this.inner().count;
            c.set(c.get() - 1);
        }
    }
}

/// Access to a [`PooledRc`]'s value (nothing to lock: single-threaded).
pub struct PooledGuard<'parent, T> {
    value: &'parent T,
}

impl<T> Deref for PooledGuard<'_, T> {
    type Target = T;

    fn deref(&self) -> &T {
        self.value
    }
}

impl<'parent, T: Send + Abandonable> LockGuard<'parent, T> for PooledGuard<'parent, T> {}

impl<T: Send + Debug + Abandonable> ArcSyncPolicy<T> for PooledRc<T> {
    type LockGuard<'parent>
        = PooledGuard<'parent, T>
    where
        Self: 'parent,
        T: 'parent;

    fn new(value: T) -> Result<Self, ArcSyncPolicyCreationError> {
        Ok(Self::new_value(value))
    }

    fn lock(&self) -> Self::LockGuard<'_> {
        PooledGuard { value: &self.inner().value }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct Dropped<'a>(&'a Cell<u32>);

    impl Drop for Dropped<'_> {
        fn drop(&mut self) {
            self.0.set(self.0.get() + 1);
        }
    }

    #[test]
    fn the_value_is_dropped_once_with_its_last_reference_and_its_block_reused() {
        let drops = Cell::new(0);
        let a = PooledRc::new_value(Dropped(&drops));
        let first = a.inner.cast::<u8>();
        let b = a.clone();
        drop(a);
        assert_eq!(drops.get(), 0, "a reference remains");
        drop(b);
        assert_eq!(drops.get(), 1, "dropped with the last reference");
        let c = PooledRc::new_value(Dropped(&drops));
        assert_eq!(c.inner.cast::<u8>(), first, "the freed block is taken again");
        drop(c);
        assert_eq!(drops.get(), 2);
    }

    #[test]
    fn at_most_the_kept_number_of_blocks_waits_per_layout() {
        let many: Vec<_> = (0..40).map(PooledRc::new_value).collect();
        drop(many);
        let kept = FREE.with(|f| f.borrow_mut().list(Layout::new::<Inner<i32>>()).blocks.len());
        assert_eq!(kept, FREE_BLOCKS_PER_LAYOUT);
    }
}
