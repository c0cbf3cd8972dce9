//! Wasm component: tabular Q-learning over the 9-D action (explorllm-toy's TabularLearner).
explorllm_sdk::export_algorithm!(explorllm_toy::TabularLearner);
