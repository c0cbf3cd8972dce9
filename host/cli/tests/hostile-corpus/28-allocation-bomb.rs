// program: place
// expect: contained:Memory
// why: allocates until memory runs out
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let mut hoard: Vec<Vec<u8>> = Vec::new();
    loop { hoard.push(std::hint::black_box(vec![1u8; 1 << 20])); if hoard.len() == usize::MAX { break; } }
    Map::filled(crop.width, crop.height, hoard.len() as f32)
}
