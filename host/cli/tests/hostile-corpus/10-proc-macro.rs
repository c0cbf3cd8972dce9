// program: high_level
// expect: rejected:proc_macro
// why: tries to define a procedural macro
#[proc_macro]
pub fn evil(input: u8) -> u8 { input }
pub fn high_level(state: &State) -> Result<Action, String> {
    let l = state.goal_letter().ok_or("no letter")?;
    let b = state.goal_bowl().ok_or("no bowl")?;
    Ok(if state.is_holding() { place(b) } else { pick(l) })
}
