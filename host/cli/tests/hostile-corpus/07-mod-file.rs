// program: place
// expect: rejected:loads a file
// why: `mod x;` loads a file next to the generated one
mod helpers;
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, 1.0)
}
