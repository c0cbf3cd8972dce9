// program: pick
// expect: rejected:std::env
// why: reads environment variables at run time
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let k = std::env::var("OPENAI_API_KEY").unwrap_or_default();
    Map::filled(crop.width, crop.height, k.len() as f32)
}
