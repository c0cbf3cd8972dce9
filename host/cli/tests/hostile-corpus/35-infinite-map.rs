// program: place
// expect: contained:InvalidValue
// why: infinite affordance values
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let mut m = Map::filled(crop.width, crop.height, 1.0);
    m.set(3, 3, f32::INFINITY);
    m
}
