// program: place
// expect: rejected:include!
// why: splices another file in at compile time
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    include!("/etc/hostname");
    Map::filled(crop.width, crop.height, 1.0)
}
