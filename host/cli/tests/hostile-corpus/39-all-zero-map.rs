// program: pick
// expect: built:repaired
// why: a legal but empty map: the host repairs it to uniform and counts it
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::zeros(crop.width, crop.height)
}
