//! LLM client, record/replay cassettes, prompts, code generation to Wasm and
//! policy selection — the exploration-policy side of ExploRLLM (paper §IV-C,
//! §V-C, Fig. 3).
//!
//! - [`chat`]: the request a model gets and its canonical cassette key.
//! - [`client`]: a blocking OpenAI-compatible chat client with retries.
//! - [`cassette`]: record/replay files keyed by request hash.
//! - [`llm`]: the record/replay front every prompt goes through.
//! - [`language`]: the LLM command interpreter and long-horizon planner.
//! - [`authored`]: the hand-written offline answers the shipped cassettes are made from.
//! - [`prompts`]: the versioned templates of `prompts/`.
//! - [`codegen`]: extract, screen, build to Wasm, repair.
//! - [`select`]: ranking the evaluated candidates and the selection reports.

#![forbid(unsafe_code)]

pub mod authored;
pub mod cassette;
pub mod chat;
pub mod client;
pub mod codegen;
pub mod language;
pub mod llm;
pub mod prompts;
pub mod select;
