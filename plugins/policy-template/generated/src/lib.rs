//! The generated part of a policy: three modules written by the LLM, each
//! one file that the code pipeline replaces. This file is fixed.
//!
//! `forbid` cannot be lifted by anything inside the modules.
#![forbid(unsafe_code)]
#![allow(missing_docs, unused, clippy::all)]

pub mod high_level;
pub mod pick;
pub mod place;

pub use explorllm_policy_sdk as sdk;
