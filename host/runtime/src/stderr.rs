//! The guest's stderr: keeps the last bytes written, never refuses a write.
//!
//! A panic message is the last thing a Rust guest writes before it traps,
//! so the tail is all the host needs to report it. Keeping only a tail (and
//! always accepting writes) means a chatty plugin costs a bounded amount of
//! memory and is never stopped for logging.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use wasmtime_wasi::cli::{IsTerminal, StdoutStream};
use wasmtime_wasi::p2::pipe::MemoryOutputPipe;
use wasmtime_wasi::p2::{OutputStream, Pollable, StreamResult};

/// Most bytes one `write` may hand over (what `check-write` grants).
const WRITE_PERMIT: usize = 4096;

/// A capped tail of everything written; clones share the buffer.
#[derive(Clone)]
pub(crate) struct TailPipe {
    tail: Arc<Mutex<VecDeque<u8>>>,
    capacity: usize,
}

impl TailPipe {
    /// A pipe keeping the last `capacity` bytes.
    pub(crate) fn new(capacity: usize) -> Self {
        TailPipe {
            tail: Arc::new(Mutex::new(VecDeque::with_capacity(capacity))),
            capacity,
        }
    }

    /// The bytes kept, oldest first.
    pub(crate) fn contents(&self) -> Vec<u8> {
        self.tail
            .lock()
            .map(|t| t.iter().copied().collect())
            .unwrap_or_default()
    }
}

impl IsTerminal for TailPipe {
    fn is_terminal(&self) -> bool {
        false
    }
}

impl StdoutStream for TailPipe {
    fn p2_stream(&self) -> Box<dyn OutputStream> {
        Box::new(self.clone())
    }

    /// Only WASI 0.3 guests use this, and the host does not link 0.3: a
    /// zero-capacity pipe stands in so the trait is complete.
    fn async_stream(&self) -> Box<dyn tokio::io::AsyncWrite + Send + Sync> {
        Box::new(MemoryOutputPipe::new(0))
    }
}

#[wasmtime_wasi::async_trait]
impl Pollable for TailPipe {
    async fn ready(&mut self) {}
}

impl OutputStream for TailPipe {
    fn write(&mut self, bytes: bytes::Bytes) -> StreamResult<()> {
        if let Ok(mut tail) = self.tail.lock() {
            tail.extend(bytes.iter());
            let excess = tail.len().saturating_sub(self.capacity);
            tail.drain(..excess);
        }
        Ok(())
    }

    fn flush(&mut self) -> StreamResult<()> {
        Ok(())
    }

    fn check_write(&mut self) -> StreamResult<usize> {
        Ok(WRITE_PERMIT)
    }
}
