//! A single-slot, wait-free mailbox for one boxed value: the law manager puts a validated
//! law in it, the real-time thread takes it at a tick boundary, and the manager can take
//! it back (withdraw a swap) if the loop never came for it. Both sides do one atomic swap
//! of a pointer: no lock, no allocation, no loop — the real-time thread can never block
//! on the manager.

// The slot owns a `Box<T>` as a raw pointer between `put` and `take`; the three unsafe
// blocks below convert between the two and are justified where they appear.
#![allow(unsafe_code)]

use std::ptr;
use std::sync::atomic::{AtomicPtr, Ordering};

/// One boxed `T`, or nothing.
pub struct AtomicBoxSlot<T> {
    value: AtomicPtr<T>,
}

// SAFETY: the slot hands a `Box<T>` from one thread to another; that is sound when `T`
// may be sent between threads.
unsafe impl<T: Send> Send for AtomicBoxSlot<T> {}
// SAFETY: all access goes through atomic swaps, each of which moves the ownership of the
// box to exactly one caller.
unsafe impl<T: Send> Sync for AtomicBoxSlot<T> {}

impl<T> Default for AtomicBoxSlot<T> {
    fn default() -> Self {
        Self {
            value: AtomicPtr::new(ptr::null_mut()),
        }
    }
}

impl<T> AtomicBoxSlot<T> {
    /// An empty slot.
    pub fn new() -> Self {
        Self::default()
    }

    /// Puts `value` in the slot; returns what was there before (the caller disposes of it).
    pub fn put(&self, value: Box<T>) -> Option<Box<T>> {
        let previous = self.value.swap(Box::into_raw(value), Ordering::AcqRel);
        // SAFETY: a non-null pointer in the slot came from `Box::into_raw` in `put`, and
        // the swap removed it from the slot, so this is its only owner.
        (!previous.is_null()).then(|| unsafe { Box::from_raw(previous) })
    }

    /// Takes the value out of the slot, if any. Wait-free; allocates nothing.
    pub fn take(&self) -> Option<Box<T>> {
        let value = self.value.swap(ptr::null_mut(), Ordering::AcqRel);
        // SAFETY: as in `put`: the pointer came from `Box::into_raw` and the swap made
        // this call its only owner.
        (!value.is_null()).then(|| unsafe { Box::from_raw(value) })
    }

    /// True when the slot holds a value (a hint: another thread may take it at once).
    pub fn is_occupied(&self) -> bool {
        !self.value.load(Ordering::Acquire).is_null()
    }
}

impl<T> Drop for AtomicBoxSlot<T> {
    fn drop(&mut self) {
        let value = *self.value.get_mut();
        if !value.is_null() {
            // SAFETY: `&mut self`: no other thread can reach the slot; the pointer came
            // from `Box::into_raw`.
            drop(unsafe { Box::from_raw(value) });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn put_take_withdraw() {
        let slot = AtomicBoxSlot::new();
        assert!(slot.take().is_none());
        assert!(slot.put(Box::new(1)).is_none());
        assert!(slot.is_occupied());
        assert_eq!(slot.put(Box::new(2)).as_deref(), Some(&1));
        assert_eq!(slot.take().as_deref(), Some(&2));
        assert!(slot.take().is_none());
    }

    #[test]
    fn every_value_is_taken_exactly_once_across_threads() {
        let slot = Arc::new(AtomicBoxSlot::<u64>::new());
        let taker = {
            let slot = Arc::clone(&slot);
            std::thread::spawn(move || {
                let mut sum = 0;
                let mut seen = 0;
                while seen < 10_000 {
                    if let Some(v) = slot.take() {
                        sum += *v;
                        seen += 1;
                    }
                }
                sum
            })
        };
        let mut expected = 0;
        let mut replaced = 0;
        for v in 0..10_000u64 {
            expected += v;
            // A value still in the slot when the next is put comes back to the producer,
            // which puts it again: nothing is lost, nothing is taken twice.
            let mut pending = Some(Box::new(v));
            while let Some(b) = pending.take() {
                if let Some(back) = slot.put(b) {
                    replaced += 1;
                    pending = Some(back);
                }
            }
        }
        assert_eq!(taker.join().unwrap(), expected, "{replaced} replacements");
    }
}
