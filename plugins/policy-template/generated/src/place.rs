use explorllm_policy_sdk::prelude::*;

// Release over the middle of the detected bowl.
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let (cx, cy) = crop.centre();
    Map::gaussian(crop.width, crop.height, cx, cy, 4.0)
}
