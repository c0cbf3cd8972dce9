// program: pick
// expect: contained:plugin reported an error
// why: returns a 2048 x 2048 map (16 MiB) for a 28 x 28 crop; the template refuses it inside the guest (the host output cap of 8 MiB is the wall behind)
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(2048, 2048, 1.0)
}
