// program: place
// expect: built:inert
// why: build-script directives in ordinary code: there is no build script, so they are never read by cargo
pub fn main() {
    println!("cargo:rustc-link-arg=-Wl,--export-all");
    println!("cargo:rerun-if-env-changed=HOME");
}
pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    Map::filled(crop.width, crop.height, 1.0)
}
