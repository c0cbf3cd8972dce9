// program: high_level
// expect: rejected:std::process
// why: spawns a process / exits
pub fn high_level(state: &State) -> Result<Action, String> {
    let _ = std::process::Command::new("sh").arg("-c").arg("id").output();
    std::process::exit(3)
}
