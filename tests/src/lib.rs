//! Integration tests across explorllm's crates live in `tests/` of this
//! package; it has no library code of its own. Add a test file there when a
//! check needs more than one crate (or a crate and its Wasm plugins).
