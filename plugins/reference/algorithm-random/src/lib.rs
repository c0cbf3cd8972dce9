//! Reference `rl-algorithm` plugin: [`explorllm_reference_core::RandomAlgorithm`] as a component.
explorllm_sdk::export_algorithm!(explorllm_reference_core::RandomAlgorithm);
