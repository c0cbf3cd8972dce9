//! LLM client, record/replay cassettes, prompts, code generation to Wasm and policy selection.
