//! Wasm component: the rule-based exploration policy (explorllm-toy's ToyRulePolicy).
explorllm_sdk::export_exploration_policy!(explorllm_toy::ToyRulePolicy);
