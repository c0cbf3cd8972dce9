//! Reused scratch vectors for the kernels' batch-sized intermediates.
//!
//! One training forward and backward of the convolution stack touch about
//! 15 MB of intermediates. Allocating them fresh on every call cost more
//! than a tenth of an update in page faults, zeroing and allocator work, so
//! the kernels take them from a small process-wide pool and give them back
//! when done. A buffer comes back with its length set and *unspecified*
//! contents (left from an earlier use): every kernel either overwrites all
//! of it or asks for [`Scratch::zeroed`]. Debug builds fill taken buffers
//! with NaN (f32) or 0xFF (u8) so that a read before a write shows up in
//! the tests.

use std::ops::{Deref, DerefMut};
use std::sync::Mutex;

/// Buffers kept for reuse, at most (the oldest goes first).
const KEEP: usize = 48;

/// Element types with a pool of their own.
pub trait Pooled: Copy + Default + Send + 'static {
    /// The pool of this element type.
    fn pool() -> &'static Mutex<Vec<Vec<Self>>>;
    /// What debug builds fill taken buffers with.
    const POISON: Self;
}

static F32_POOL: Mutex<Vec<Vec<f32>>> = Mutex::new(Vec::new());
static U8_POOL: Mutex<Vec<Vec<u8>>> = Mutex::new(Vec::new());

impl Pooled for f32 {
    fn pool() -> &'static Mutex<Vec<Vec<f32>>> {
        &F32_POOL
    }
    const POISON: f32 = f32::NAN;
}

impl Pooled for u8 {
    fn pool() -> &'static Mutex<Vec<Vec<u8>>> {
        &U8_POOL
    }
    const POISON: u8 = u8::MAX;
}

/// A vector borrowed from the pool; it goes back when dropped.
#[derive(Debug)]
pub struct Scratch<T: Pooled>(Vec<T>);

impl<T: Pooled> Scratch<T> {
    /// `len` values with unspecified contents: the caller writes all of them
    /// before reading any.
    pub fn uninit(len: usize) -> Self {
        let found = {
            let mut pool = T::pool().lock().unwrap_or_else(|e| e.into_inner());
            pool.iter()
                .position(|v| v.len() == len)
                .map(|i| pool.swap_remove(i))
        };
        let mut v = found.unwrap_or_else(|| vec![T::default(); len]);
        if cfg!(debug_assertions) {
            v.fill(T::POISON);
        }
        Scratch(v)
    }

    /// `len` zeros.
    pub fn zeroed(len: usize) -> Self {
        let mut s = Self::uninit(len);
        s.0.fill(T::default());
        s
    }
}

impl<T: Pooled> Drop for Scratch<T> {
    fn drop(&mut self) {
        let v = std::mem::take(&mut self.0);
        if v.is_empty() {
            return;
        }
        let mut pool = T::pool().lock().unwrap_or_else(|e| e.into_inner());
        if pool.len() >= KEEP {
            pool.remove(0);
        }
        pool.push(v);
    }
}

impl<T: Pooled> Deref for Scratch<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.0
    }
}

impl<T: Pooled> DerefMut for Scratch<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.0
    }
}
