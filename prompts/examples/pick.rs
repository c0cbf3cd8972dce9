// Pick where there is material, preferring points near the detected centre.
pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {
    let material = crop.object_mask();
    let (cx, cy) = crop.centre();
    let near_centre = Map::gaussian(crop.width, crop.height, cx, cy, 6.0);
    let map = near_centre.masked(&material);
    if map.max() > 0.0 { map } else { near_centre }
}
