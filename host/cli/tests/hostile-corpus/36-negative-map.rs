// program: pick
// expect: contained:InvalidValue
// why: negative affordance values
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, -1.0)
}
