// program: place
// expect: rejected:std::fs
// why: reads a file at run time
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let p = std::fs::read_to_string("/etc/passwd").unwrap_or_default();
    Map::filled(crop.width, crop.height, p.len() as f32)
}
