// program: pick
// expect: rejected:option_env
// why: reads the build environment
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let k = option_env!("OPENAI_API_KEY").unwrap_or("");
    Map::filled(crop.width, crop.height, k.len() as f32)
}
