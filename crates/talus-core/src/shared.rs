//! A raw shared-mutable view of a slice for parallel loops in which every index is written
//! by exactly one task (per-ball gathers). This is how the force pass avoids atomics while
//! staying deterministic.

pub(crate) struct SharedMut<T> {
    ptr: *mut T,
    len: usize,
}

unsafe impl<T: Send> Send for SharedMut<T> {}
unsafe impl<T: Send> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    pub(crate) fn new(v: &mut [T]) -> Self {
        SharedMut {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }
    /// # Safety
    /// No two tasks may access the same index at the same time, and the slice must outlive
    /// the view.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn get(&self, i: usize) -> &mut T {
        debug_assert!(i < self.len);
        &mut *self.ptr.add(i)
    }
    /// The first element, for accesses of indices that no other task touches meanwhile.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.len
    }
    pub(crate) fn as_mut_ptr(&self) -> *mut T {
        self.ptr
    }
    /// # Safety
    /// As for [`SharedMut::get`], for every index of the range.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn range(&self, a: usize, b: usize) -> &mut [T] {
        debug_assert!(a <= b && b <= self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(a), b - a)
    }
}
