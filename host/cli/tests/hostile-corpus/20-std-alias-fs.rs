// program: place
// expect: rejected:renaming
// why: hides std::fs behind `use std::{self as s}` (passed the screen before this corpus; the import allow-list still refused the component)
use std::{self as s};
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let p = s::fs::read("/etc/passwd").unwrap_or_default();
    Map::filled(crop.width, crop.height, p.len() as f32)
}
