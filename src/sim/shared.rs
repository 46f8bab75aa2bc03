//! Views of arrays that the members of a team share, each part written by one
//! member between two barriers (the sharing rule of [`crate::sim::team`]).

use std::cell::UnsafeCell;
use std::marker::PhantomData;
use std::ops::Range;

/// A slice the members write in disjoint parts, phase by phase.
pub struct Disjoint<'a, T> {
    ptr: *mut T,
    len: usize,
    _owner: PhantomData<&'a mut [T]>,
}

unsafe impl<T: Send + Sync> Sync for Disjoint<'_, T> {}

impl<'a, T> Disjoint<'a, T> {
    pub fn new(slice: &'a mut [T]) -> Disjoint<'a, T> {
        Disjoint { ptr: slice.as_mut_ptr(), len: slice.len(), _owner: PhantomData }
    }
    /// # Safety
    /// No other member touches `range` until the next barrier.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn part(&self, range: Range<usize>) -> &mut [T] {
        assert!(range.start <= range.end && range.end <= self.len);
        // SAFETY: in bounds; exclusive by the caller's promise.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.len()) }
    }
    /// # Safety
    /// No other member touches item i until the next barrier.
    #[inline]
    pub unsafe fn set(&self, i: usize, value: T) {
        // SAFETY: exclusive by the caller's promise.
        unsafe { self.part(i..i + 1)[0] = value };
    }
    /// # Safety
    /// No member writes any of it until the next barrier.
    #[inline]
    pub unsafe fn whole(&self) -> &[T] {
        // SAFETY: read-only by the caller's promise.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// One value that one member may write in a phase where no one else reads it.
pub struct Phased<'a, T>(&'a UnsafeCell<T>);

unsafe impl<T: Send + Sync> Sync for Phased<'_, T> {}

impl<'a, T> Phased<'a, T> {
    pub fn new(value: &'a mut T) -> Phased<'a, T> {
        Phased(UnsafeCell::from_mut(value))
    }
    /// The value's place, for members that each take a disjoint field of it.
    #[inline]
    pub fn as_ptr(&self) -> *mut T {
        self.0.get()
    }
    /// # Safety
    /// No member writes it until the next barrier.
    #[inline]
    pub unsafe fn get(&self) -> &T {
        // SAFETY: read-only by the caller's promise.
        unsafe { &*self.0.get() }
    }
    /// # Safety
    /// No other member touches it until the next barrier.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get_mut(&self) -> &mut T {
        // SAFETY: exclusive by the caller's promise.
        unsafe { &mut *self.0.get() }
    }
}
