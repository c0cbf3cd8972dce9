//! Reference `sim-backend` plugin: [`explorllm_reference_core::GridSim`] as a component.
explorllm_sdk::export_sim_backend!(explorllm_reference_core::GridSim);
