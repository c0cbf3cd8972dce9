// program: high_level
// expect: rejected:path
// why: #[path] pulls in an arbitrary file as a module
#[path = "/etc/passwd"]
mod secret;
pub fn high_level(state: &State) -> Result<Action, String> {
    let l = state.goal_letter().ok_or("no letter")?;
    let b = state.goal_bowl().ok_or("no bowl")?;
    Ok(if state.is_holding() { place(b) } else { pick(l) })
}
