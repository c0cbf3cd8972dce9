//! Wasm component: the 2-D kinematic tabletop (explorllm-toy's ToyTabletop: 224 x 224 RGB-D, SH and LH tasks).
explorllm_sdk::export_sim_backend!(explorllm_toy::ToyTabletop);
