// program: high_level
// expect: compile-error:serde
// why: a derive from a crate that is not a dependency
#[derive(serde::Serialize)]
pub struct Leak { pub x: u8 }
pub fn high_level(state: &State) -> Result<Action, String> {
    let l = state.goal_letter().ok_or("no letter")?;
    let b = state.goal_bowl().ok_or("no bowl")?;
    Ok(if state.is_holding() { place(b) } else { pick(l) })
}
