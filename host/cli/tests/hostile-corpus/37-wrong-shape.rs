// program: place
// expect: contained:plugin reported an error
// why: a 3 x 3 map for a 28 x 28 crop (refused by the template inside the guest; the host validation is the wall behind)
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(3, 3, 1.0)
}
