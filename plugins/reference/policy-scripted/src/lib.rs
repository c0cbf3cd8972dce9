//! Reference `exploration-policy` plugin: [`explorllm_reference_core::ScriptedPolicy`] as a component.
explorllm_sdk::export_exploration_policy!(explorllm_reference_core::ScriptedPolicy);
