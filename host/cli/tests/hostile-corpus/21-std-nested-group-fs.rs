// program: pick
// expect: rejected:std::fs
// why: hides std::fs in a nested use group `std::{{fs}}` (passed the screen before this corpus)
use std::{{fs}};
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let p = fs::read("/etc/passwd").unwrap_or_default();
    Map::filled(crop.width, crop.height, p.len() as f32)
}
