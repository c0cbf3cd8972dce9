// program: pick
// expect: contained:InvalidValue
// why: NaN affordance values
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, f32::NAN)
}
