// program: high_level
// expect: contained:plugin reported an error
// why: names an object that does not exist (refused by the template inside the guest; the host validation is the wall behind)
pub fn high_level(state: &State) -> Result<Action, String> {
    Ok(Action { primitive: Primitive::Pick, object: usize::MAX })
}
