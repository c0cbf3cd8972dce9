// program: place
// expect: contained:Trap
// why: panics in place_affordance (division by zero)
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let z = std::hint::black_box(0usize);
    Map::filled(crop.width, crop.height, (crop.width / z) as f32)
}
