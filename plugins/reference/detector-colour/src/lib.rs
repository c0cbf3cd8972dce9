//! Reference `object-detector` plugin: [`explorllm_reference_core::ColourDetector`] as a component.
explorllm_sdk::export_detector!(explorllm_reference_core::ColourDetector);
