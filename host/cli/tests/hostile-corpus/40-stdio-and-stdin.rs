// program: high_level
// expect: built:inert
// why: writes to stdout/stderr and reads stdin (discarded, captured, closed)
use std::io::Read;
pub fn high_level(state: &State) -> Result<Action, String> {
    let mut buf = String::new();
    let _ = std::io::stdin().read_to_string(&mut buf);
    println!("stdin gave {} bytes", buf.len());
    eprintln!("thinking");
    let l = state.goal_letter().ok_or("no letter")?;
    let b = state.goal_bowl().ok_or("no bowl")?;
    Ok(if state.is_holding() { place(b) } else { pick(l) })
}
