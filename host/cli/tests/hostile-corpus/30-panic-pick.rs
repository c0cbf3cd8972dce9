// program: pick
// expect: contained:Trap
// why: panics in pick_affordance (index out of bounds)
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let v: Vec<f32> = Vec::new();
    Map::filled(crop.width, crop.height, v[crop.width])
}
